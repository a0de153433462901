//! The remote bridge (`steadyctl remote serve`) beside a real daemon, and clients over
//! Zenoh: on loopback TCP read-only, and over mutual TLS with access control, where only
//! a listed certificate commands and every other name gets nothing.

use crate::foxglove as fox;
use ::foxglove::Decode;
use ::foxglove::messages::JointStates;
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant, SystemTime};
use steady_ipc::Mode;
use steady_remote::client::Remote;
use steady_remote::endpoint::Endpoint;
use steady_tests::{Rig, command};
use tungstenite::Message;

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
    steady_tests::assert_relayed_in_order(&summary);
    let cycles = r["cycles"].as_u64().unwrap();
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

/// `steadyctl --remote … foxglove`: a Foxglove client of this machine's port is served the
/// local server's channels from a loopback bridge's relayed cycles: `/joint_states`
/// decoded, in order, at this host's wall time; `/timing` every tenth cycle (the bridge's
/// 100 Hz); `/pose` where the daemon holds the arm. An arm the bridge does not serve is
/// said in one line.
#[test]
fn foxglove_from_a_bridge_serves_the_local_channels_from_the_relayed_cycles() {
    let rig = Rig::start("remote-fox", &[], &["--clock", "lockstep"]);
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let bridge = Bridge::start(
        &rig.names.prefix,
        &["--arm", "a5", "remote", "serve", "--listen", &endpoint],
    );
    // No --prefix: no daemon runs under the default one, so all it serves is the bridge's.
    let (server, port) = fox::start_steadyctl(&[
        "--remote", &endpoint, "--arm", "a5", "foxglove", "--port", "0",
    ]);
    let mut socket = fox::connect(port);
    let seen = fox::read_until(&mut socket, "advertise");
    let info = &seen["serverInfo"];
    let name = info["name"].as_str().unwrap();
    assert!(
        name.contains(&format!("the bridge at {endpoint} (arm a5)")),
        "{name}"
    );
    let capabilities = info["capabilities"].as_array().unwrap();
    assert!(
        !capabilities.iter().any(|c| c == "services"),
        "{capabilities:?}"
    );
    let channels = fox::channel_ids(&seen["advertise"]);
    assert_eq!(channels.len(), steady_record::channels::TOPICS.len());
    for (topic, schema) in steady_record::channels::TOPICS {
        assert_eq!(channels[topic].2, schema, "{topic}");
    }
    let timing_type = prost_reflect::DescriptorPool::decode(&channels["/timing"].3[..])
        .unwrap()
        .get_message_by_name("timing.Timing")
        .unwrap();
    fox::subscribe(
        &mut socket,
        &channels,
        &[(1, "/joint_states"), (2, "/timing"), (3, "/pose")],
    );
    let (mut joints, mut cycles) = (Vec::new(), BTreeMap::new());
    let mut last_pose = None;
    let since = Instant::now();
    while joints.len() < 100 || cycles.len() < 100 || last_pose.is_none() {
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "{} /joint_states, {} /timing in 20 s",
            joints.len(),
            cycles.len()
        );
        let Message::Binary(bytes) = socket.read().unwrap() else {
            continue;
        };
        let Some((sub, log_time, payload)) = fox::data(&bytes) else {
            continue;
        };
        match sub {
            1 => joints.push((log_time, joint_positions(&payload, log_time))),
            2 => {
                let timing =
                    prost_reflect::DynamicMessage::decode(timing_type.clone(), payload.as_slice())
                        .unwrap();
                let cycle = timing.get_field_by_name("cycle").unwrap().as_u64().unwrap();
                cycles.insert(log_time, cycle);
            }
            3 => {
                let pose = ::foxglove::messages::PoseInFrame::decode(payload.as_slice()).unwrap();
                let p = pose.pose.unwrap().position.unwrap();
                last_pose = Some([p.x, p.y, p.z]);
            }
            other => panic!("subscription {other}"),
        }
    }
    let wall = since.elapsed();
    // In order, at this host's wall time (one host: the arm's clock is this one).
    let stamps: Vec<u64> = joints.iter().map(|(t, _)| *t).collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
    let now_ns = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let last = *stamps.last().unwrap();
    assert!(
        now_ns.abs_diff(last) < 2_000_000_000,
        "{last} against {now_ns}"
    );
    assert!(
        last - stamps[0] <= wall.as_nanos() as u64 + 100_000_000,
        "{} ns of log time in {wall:?}",
        last - stamps[0]
    );
    // The bridge's 100 Hz: every tenth cycle, none lost, each with its /joint_states.
    let numbers: Vec<u64> = cycles.values().copied().collect();
    let steps: Vec<u64> = numbers.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(steps.iter().all(|&d| d == 10), "cycle steps {steps:?}");
    let paired = cycles.keys().filter(|t| stamps.contains(t)).count();
    assert!(paired >= 90, "{paired} of {} cycles on both", cycles.len());
    for (_, q) in &joints {
        assert!(q.iter().all(|a| a.is_finite() && a.abs() < 3.2), "{q:?}");
    }
    let held = rig.status().x_m;
    let served = last_pose.unwrap();
    for (h, s) in held.iter().zip(&served) {
        assert!((s - h).abs() < 0.002, "{served:?} against {held:?}");
    }
    drop(server);

    // An arm the bridge does not serve: silence, said in one line after --wait.
    let out = steadyctl(&[
        "--remote", &endpoint, "--arm", "zz", "foxglove", "--port", "0", "--wait", "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "no telemetry from the bridge at {endpoint} (arm zz) within 1 s"
        )),
        "{err}"
    );
    bridge.stop();
}

/// A `/joint_states` message's three joint angles; its stamp is the frame's log time.
fn joint_positions(payload: &[u8], log_time: u64) -> [f64; 3] {
    let message = JointStates::decode(payload).unwrap();
    let stamp = message.timestamp.unwrap();
    assert_eq!(
        u64::from(stamp.sec()) * 1_000_000_000 + u64::from(stamp.nsec()),
        log_time
    );
    let names: Vec<&str> = message.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["joint_1", "joint_2", "joint_3"]);
    let q: Vec<f64> = message.joints.iter().map(|j| j.position.unwrap()).collect();
    [q[0], q[1], q[2]]
}

/// Commands through Foxglove would be a second door to the arm beside the bridge's
/// access control: refused before anything is opened (no bridge is needed to see it).
#[test]
fn foxglove_over_remote_refuses_allow_commands_in_one_line() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let out = steadyctl(&[
        "--remote",
        &endpoint,
        "foxglove",
        "--port",
        "0",
        "--allow-commands",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--allow-commands is refused with --remote")
            && err.contains("with the operator's certificate"),
        "{err}"
    );
    assert_eq!(
        out.stdout.len(),
        0,
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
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
        // What runs on the arm's host takes no bridge (it would start a local daemon).
        (
            vec!["--remote", "tcp/127.0.0.1:PORT", "up"],
            "takes no bridge",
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
/// telemetry only, steady's keys and the ROS 2 node's `/steady` topics (as
/// docs/remote.md's example).
pub fn acl(arm: &str) -> String {
    r#"{
  enabled: true,
  default_permission: "deny",
  rules: [
    { id: "telemetry_in", messages: ["declare_subscriber"], flows: ["ingress"], permission: "allow", key_exprs: ["steady/ARM/telemetry/**", "steady/ARM/cycle", "0/steady/**"] },
    { id: "telemetry_out", messages: ["put"], flows: ["egress"], permission: "allow", key_exprs: ["steady/ARM/telemetry/**", "steady/ARM/cycle", "0/steady/**"] },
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
