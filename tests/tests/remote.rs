//! The remote bridge (`steadyctl remote serve`) beside a real daemon, and clients over
//! Zenoh: on loopback TCP read-only, and over mutual TLS with access control, where only
//! a listed certificate commands and every other name gets nothing.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use steady_remote::client::Remote;
use steady_remote::endpoint::Endpoint;
use steady_tests::{Rig, command};

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The bridge, once it says it serves; killed if a failed test drops it running.
pub struct Bridge(pub Option<Child>);

impl Drop for Bridge {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Bridge {
    pub fn start(prefix: &str, args: &[&str]) -> Self {
        Self::start_with(command("steadyctl").args(["--prefix", prefix]).args(args))
    }

    /// The bridge `cmd` starts (in a network namespace of its own, say).
    pub fn start_with(cmd: &mut std::process::Command) -> Self {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.starts_with("serving steady/"), "bridge said {line:?}");
        Self(Some(child))
    }

    /// Stops it; what it wrote to stderr.
    /// Over mutual TLS with `certs`'s bridge certificate, commands allowed to what the
    /// access control `acl_file` lists.
    pub fn commanding(
        prefix: &str,
        arm: &str,
        certs: &Path,
        endpoint: &str,
        acl_file: &Path,
        more: &[&str],
    ) -> Self {
        let tls = certs.join("bridge").to_string_lossy().into_owned();
        let acl = acl_file.to_string_lossy().into_owned();
        let mut args = vec!["--arm", arm, "--tls-dir", &tls, "remote", "serve"];
        args.extend(["--listen", endpoint, "--acl", &acl, "--allow-commands"]);
        args.extend_from_slice(more);
        Self::start(prefix, &args)
    }

    pub fn pid(&self) -> u32 {
        self.0.as_ref().map_or(0, Child::id)
    }

    pub fn stop(mut self) -> String {
        let child = self.0.take().expect("running");
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    }
}

pub fn steadyctl(args: &[&str]) -> std::process::Output {
    command("steadyctl").args(args).output().unwrap()
}

#[test]
fn a_loopback_bridge_serves_the_status_and_every_telemetry_sample_in_order() {
    let rig = Rig::start("remote", &[], &["--clock", "lockstep"]);
    let port = free_port().to_string();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bridge = Bridge::start(
        &rig.names.prefix,
        &["--arm", "a1", "remote", "serve", "--listen", &endpoint],
    );
    let remote = Remote::connect(
        &Endpoint::parse(&endpoint).unwrap(),
        "a1",
        None,
        Duration::from_secs(2),
    )
    .unwrap();
    let timing = remote.subscribe("/timing").unwrap();
    let mut cycles = Vec::new();
    let since = Instant::now();
    while cycles.len() < 200 && since.elapsed() < Duration::from_secs(20) {
        if let Ok(Some(sample)) = timing.recv_timeout(Duration::from_millis(500)) {
            assert_eq!(
                sample.encoding().to_string(),
                "application/protobuf;timing.Timing"
            );
            let at = sample.attachment().expect("the cycle number").to_bytes();
            cycles.push(u64::from_le_bytes(at[..8].try_into().unwrap()));
        }
    }
    assert_eq!(cycles.len(), 200, "telemetry samples in 20 s");
    // The 100 Hz telemetry of a 1 kHz loop: every tenth cycle, none lost, none reordered.
    let steps: Vec<u64> = cycles.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(steps.iter().all(|&d| d == 10), "cycle steps {steps:?}");

    let local = rig.status();
    let out = steadyctl(&["--remote", &endpoint, "--arm", "a1", "--json", "status"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let remote_status: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(remote_status["mode"], local_mode(&rig), "{remote_status}");
    assert!(remote_status["cycle"].as_u64().unwrap() >= local.cycle);
    let out = steadyctl(&["--remote", &endpoint, "--arm", "a1", "--json", "stats"]);
    let stats: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(stats["cycles"].as_u64().unwrap() >= 2000, "{stats}");
    let out = steadyctl(&["--remote", &endpoint, "--arm", "a1", "watch", "--once"]);
    let frame = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && frame.contains("holding"), "{frame}");
    // Read-only: a command is not even sent without a certificate.
    let out = steadyctl(&["--remote", &endpoint, "--arm", "a1", "hold"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("mutual TLS"));
    let said = bridge.stop();
    assert!(said.contains("any user of this machine sees"), "{said}");
    assert!(said.contains("queries, 0 of them commands"), "{said}");
}

#[test]
fn a_remote_recording_of_an_every_cycle_bridge_holds_every_cycle_in_order() {
    let rig = Rig::start("remote-rec", &[], &["--clock", "lockstep"]);
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let bridge = Bridge::start(
        &rig.names.prefix,
        &[
            "--arm",
            "a3",
            "remote",
            "serve",
            "--listen",
            &endpoint,
            "--every-cycle",
        ],
    );
    let dir = std::env::temp_dir().join(format!("steady-remote-rec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("remote.mcap");
    let file = file.to_str().unwrap();
    let args = [
        "--remote", &endpoint, "--arm", "a3", "--json", "record", file,
    ];
    let out = steadyctl(&[&args[..], &["--for", "2"]].concat());
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{said}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &summary["recording"];
    assert_eq!(summary["ended"], "duration_reached", "{summary}");
    assert_eq!(r["dropped_cycles"], 0, "{summary}");
    let cycles = r["cycles"].as_u64().unwrap();
    assert!(cycles >= 1000, "{summary}");
    assert_eq!(
        r["last_cycle"].as_u64().unwrap() - r["first_cycle"].as_u64().unwrap() + 1,
        cycles,
        "{summary}"
    );
    // The same file a local recording is: its CSV export has a row per cycle.
    let csv = dir.join("csv");
    let out = steadyctl(&["--json", "export", file, "--csv", csv.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let exported: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        exported["csv"]["/joint_states"]["rows"], cycles,
        "{exported}"
    );
    bridge.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

fn local_mode(rig: &Rig) -> serde_json::Value {
    let out = steadyctl(&["--prefix", &rig.names.prefix, "--json", "status"]);
    serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["mode"].clone()
}

#[test]
fn a_bridge_refuses_a_door_it_cannot_guard_in_one_line() {
    let port = free_port().to_string();
    for (args, needle) in [
        (
            vec!["remote", "serve", "--listen", "tcp/0.0.0.0:PORT"],
            "needs mutual TLS",
        ),
        (
            vec!["remote", "serve", "--listen", "tls/127.0.0.1:PORT"],
            "give --tls-dir",
        ),
        (
            vec![
                "remote",
                "serve",
                "--listen",
                "tcp/127.0.0.1:PORT",
                "--allow-commands",
            ],
            "need an access-control file",
        ),
    ] {
        let args: Vec<String> = args.iter().map(|a| a.replace("PORT", &port)).collect();
        let out = command("steadyctl").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// A CA, the bridge's certificate and clients' ones, made as docs/remote.md makes them.
pub fn certificates(dir: &Path) -> PathBuf {
    certificates_for(dir, "127.0.0.1")
}

/// As `certificates`, the bridge's for `bridge_ip`; with an operator's certificate that
/// expired in 2020 (`expired`).
pub fn certificates_for(dir: &Path, bridge_ip: &str) -> PathBuf {
    let sh = |script: &str| {
        let out = std::process::Command::new("sh")
            .arg("-ec")
            .arg(script)
            .current_dir(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let ca = |name: &str| {
        format!(
            "openssl req -x509 -newkey rsa:2048 -nodes -keyout {name}.key -out {name}.pem -days 30 \
             -subj /CN={name} -addext basicConstraints=critical,CA:TRUE \
             -addext keyUsage=critical,keyCertSign,cRLSign 2>/dev/null"
        )
    };
    // cert NAME CA DIR [SAN]: a key and a certificate signed by CA, in DIR with the CA.
    let cert = |name: &str, ca: &str, out: &str, usage: &str| {
        format!(
            "mkdir -p {out}\n\
             openssl req -newkey rsa:2048 -nodes -keyout {out}/key.pem -out {out}.csr -subj /CN={name} 2>/dev/null\n\
             printf '{usage}\\nbasicConstraints=CA:FALSE\\n' > {out}.ext\n\
             openssl x509 -req -in {out}.csr -CA {ca}.pem -CAkey {ca}.key -CAcreateserial \
               -out {out}/cert.pem -days 30 -extfile {out}.ext 2>/dev/null\n\
             cp lab-ca.pem {out}/ca.pem\n\
             echo {name} > {out}/name"
        )
    };
    sh(&ca("lab-ca"));
    sh(&ca("rogue-ca"));
    sh(&cert(
        "bridge",
        "lab-ca",
        "bridge",
        &format!("subjectAltName=IP:{bridge_ip}\\nextendedKeyUsage=serverAuth,clientAuth"),
    ));
    for name in ["operator", "viewer"] {
        sh(&cert(name, "lab-ca", name, "extendedKeyUsage=clientAuth"));
    }
    sh(&cert(
        "operator",
        "rogue-ca",
        "rogue",
        "extendedKeyUsage=clientAuth",
    ));
    // A viewer that claims the operator's name in its key.
    sh("cp -r viewer impostor && echo operator > impostor/name");
    // The operator's name, signed by the lab's CA, valid only in January 2020.
    sh(
        "printf '[ca]\\ndefault_ca = lab\\n[lab]\\ndatabase = index.txt\\nnew_certs_dir = .\\n\
        serial = serial.txt\\ndefault_md = sha256\\npolicy = any\\n[any]\\ncommonName = supplied\\n' > ca.cnf\n\
        : > index.txt\n\
        echo 1000 > serial.txt\n\
        mkdir -p expired\n\
        openssl req -newkey rsa:2048 -nodes -keyout expired/key.pem -out expired.csr -subj /CN=operator 2>/dev/null\n\
        printf 'extendedKeyUsage=clientAuth\\nbasicConstraints=CA:FALSE\\n' > expired.ext\n\
        openssl ca -batch -config ca.cnf -cert lab-ca.pem -keyfile lab-ca.key -in expired.csr \
          -out expired/cert.pem -startdate 20200101000000Z -enddate 20200201000000Z \
          -extfile expired.ext -notext 2>/dev/null\n\
        cp lab-ca.pem expired/ca.pem\n\
        echo operator > expired/name",
    );
    dir.to_path_buf()
}

/// Deny by default: the operator sees and commands arm `arm`, the viewer sees its
/// telemetry only (as docs/remote.md's example).
pub fn acl(arm: &str) -> String {
    r#"{
  enabled: true,
  default_permission: "deny",
  rules: [
    { id: "telemetry_in", messages: ["declare_subscriber"], flows: ["ingress"], permission: "allow", key_exprs: ["steady/ARM/telemetry/**", "steady/ARM/cycle"] },
    { id: "telemetry_out", messages: ["put"], flows: ["egress"], permission: "allow", key_exprs: ["steady/ARM/telemetry/**", "steady/ARM/cycle"] },
    { id: "status_in", messages: ["query"], flows: ["ingress"], permission: "allow", key_exprs: ["steady/ARM/status", "steady/ARM/stats/*", "steady/ARM/plant/status"] },
    { id: "status_out", messages: ["reply"], flows: ["egress"], permission: "allow", key_exprs: ["steady/ARM/status", "steady/ARM/stats/*", "steady/ARM/plant/status"] },
    { id: "queryables_out", messages: ["declare_queryable"], flows: ["egress"], permission: "allow", key_exprs: ["steady/ARM/status", "steady/ARM/stats/*", "steady/ARM/plant/status", "steady/ARM/command/*", "steady/ARM/plant/command/*"] },
    { id: "operator_in", messages: ["query"], flows: ["ingress"], permission: "allow", key_exprs: ["steady/ARM/command/operator", "steady/ARM/plant/command/operator"] },
    { id: "operator_out", messages: ["reply"], flows: ["egress"], permission: "allow", key_exprs: ["steady/ARM/command/operator", "steady/ARM/plant/command/operator"] },
  ],
  subjects: [
    { id: "operator", cert_common_names: ["operator"] },
    { id: "viewer", cert_common_names: ["viewer"] },
  ],
  policies: [
    { subjects: ["operator"], rules: ["telemetry_in", "telemetry_out", "status_in", "status_out", "queryables_out", "operator_in", "operator_out"] },
    { subjects: ["viewer"], rules: ["telemetry_in", "telemetry_out"] },
  ],
}"#
    .replace("ARM", arm)
}

#[test]
fn over_mutual_tls_only_the_listed_certificate_commands_and_is_logged_by_name() {
    let dir = std::env::temp_dir().join(format!("steady-remote-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let certs = certificates(&dir);
    let acl_file = dir.join("acl.json5");
    std::fs::write(&acl_file, acl("a2")).unwrap();
    let rig = Rig::start("remote-tls", &[], &["--clock", "lockstep"]);
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let tls = |who: &str| certs.join(who).to_string_lossy().into_owned();
    let bridge = Bridge::commanding(&rig.names.prefix, "a2", &certs, &endpoint, &acl_file, &[]);
    let ctl = |who: &str, what: &str| {
        let tls = tls(who);
        let mut args = vec![
            "--remote",
            &endpoint,
            "--arm",
            "a2",
            "--tls-dir",
            &tls,
            "--timeout-ms",
            "1000",
        ];
        args.extend(what.split(' '));
        let out = steadyctl(&args);
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned()
                + &String::from_utf8_lossy(&out.stderr),
        )
    };
    let (ok, said) = ctl("operator", "hold");
    assert!(ok, "{said}");
    assert!(said.contains("holding the current pose"), "{said}");
    let (ok, said) = ctl("operator", "status");
    assert!(ok && said.contains("set-point"), "{said}");
    // A simulation event goes to the plant, which applies it.
    let (ok, said) = ctl("operator", "payload attach 0.02");
    assert!(ok && said.contains("payload 20.0 g"), "{said}");
    let (ok, said) = ctl("operator", "--json stats");
    assert!(ok, "{said}");
    let stats: serde_json::Value = serde_json::from_str(said.trim()).unwrap();
    assert!(stats["cycles"].as_u64().unwrap() > 0, "{stats}");
    // What changes the arm's host is not served to the network at all.
    let (ok, said) = ctl("operator", "stats --reset");
    assert!(!ok && said.contains("not served over --remote"), "{said}");
    // Read-only: neither the status nor a command reaches the daemon.
    for (who, what) in [
        ("viewer", "status"),
        ("viewer", "stats"),
        ("viewer", "hold"),
        ("viewer", "payload detach"),
        ("impostor", "hold"),
        ("impostor", "payload detach"),
    ] {
        let (ok, said) = ctl(who, what);
        assert!(!ok, "{who} {what}: {said}");
        assert!(said.contains("no answer"), "{who} {what}: {said}");
    }
    // Without a certificate of the lab's CA there is no connection at all.
    let (ok, said) = ctl("rogue", "status");
    assert!(!ok && said.contains("cannot reach a bridge"), "{said}");
    let out = steadyctl(&["--remote", &endpoint, "--arm", "a2", "status"]);
    assert!(!out.status.success());
    let said = bridge.stop();
    assert!(
        said.contains("command kind 4 from operator: result 0"),
        "{said}"
    );
    assert!(
        said.contains("plant command kind 2 from operator: result 0"),
        "{said}"
    );
    // The viewer's and the impostor's queries never reached the bridge.
    assert!(!said.contains("from viewer"), "{said}");
    assert!(said.contains("queries, 2 of them commands"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}
