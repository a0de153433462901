//! Two hosts: the arm's (plant, daemon and bridge, in this network namespace) and a
//! client machine (a network namespace of its own), joined by a veth pair with addresses
//! of their own. Across it: the relayed cycles and the ROS 2 node's joint states arrive in
//! order, none lost on a quiet host; only the listed
//! certificate commands; none, a rogue CA's, an expired and a read-only one are refused;
//! the link cut for 2 s and restored leaves the loop unaffected, and the bridge and a
//! client recover by themselves with nothing leaked. Needs root (namespaces); the same
//! tests on loopback run without (remote.rs).

use crate::remote::{Bridge, acl, certificates_for, free_port};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use steady_tests::{Rig, binary};

/// A client host: a network namespace joined to this one by a veth pair, removed (with
/// its end of the pair, and so the other) when dropped.
struct ClientHost {
    netns: String,
    /// This side's end.
    veth: String,
    arm_ip: String,
}

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "ip {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

impl ClientHost {
    fn new() -> Self {
        let n = std::process::id() % 100_000;
        let (netns, veth, peer) = (
            format!("steady-client-{n}"),
            format!("stv{n}a"),
            format!("stv{n}b"),
        );
        let subnet = format!("10.213.{}", n % 250);
        let (arm_ip, client_ip) = (format!("{subnet}.1"), format!("{subnet}.2"));
        ip(&["netns", "add", &netns]);
        let host = Self {
            netns,
            veth,
            arm_ip,
        };
        ip(&[
            "link", "add", &host.veth, "type", "veth", "peer", "name", &peer,
        ]);
        ip(&["link", "set", &peer, "netns", &host.netns]);
        ip(&[
            "addr",
            "add",
            &format!("{}/24", host.arm_ip),
            "dev",
            &host.veth,
        ]);
        ip(&["link", "set", &host.veth, "up"]);
        let inside = |args: &[&str]| {
            let mut all = vec!["netns", "exec", &host.netns, "ip"];
            all.extend_from_slice(args);
            ip(&all);
        };
        inside(&["addr", "add", &format!("{client_ip}/24"), "dev", &peer]);
        inside(&["link", "set", &peer, "up"]);
        inside(&["link", "set", "lo", "up"]);
        host
    }

    /// steadyctl on the client host.
    fn steadyctl(&self, args: &[&str]) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.netns])
            .arg(binary("steadyctl"))
            .args(args);
        c
    }

    fn link(&self, up: bool) {
        ip(&["link", "set", &self.veth, if up { "up" } else { "down" }]);
    }
}

impl Drop for ClientHost {
    fn drop(&mut self) {
        let _ = Command::new("ip")
            .args(["netns", "del", &self.netns])
            .status();
    }
}

fn said(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
}

/// The bridge's open descriptors and resident memory (kB).
fn fds_and_rss(pid: u32) -> (usize, u64) {
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .count();
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let rss = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap();
    (fds, rss)
}

fn recording(out: Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", said(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
#[ignore = "makes network namespaces: needs root (scripts/test runs it as root)"]
fn across_a_veth_commands_need_the_listed_certificate_and_a_cut_link_recovers_by_itself() {
    let host = ClientHost::new();
    let dir = std::env::temp_dir().join(format!("steady-two-hosts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let certs = certificates_for(&dir, &host.arm_ip);
    let acl_file = dir.join("acl.json5");
    std::fs::write(&acl_file, acl("h1")).unwrap();
    let rig = Rig::start("two-hosts", &[], &["--clock", "lockstep"]);
    let endpoint = format!("tls/{}:{}", host.arm_ip, free_port());
    let tls = |who: &str| certs.join(who).to_string_lossy().into_owned();
    let bridge = Bridge::commanding(
        &rig.names.prefix,
        "h1",
        &certs,
        &endpoint,
        &acl_file,
        &["--every-cycle", "--ros2"],
    );
    let remote = |who: &str, args: &[&str]| -> Command {
        let tls = tls(who);
        let mut all = vec![
            "--remote",
            &endpoint,
            "--arm",
            "h1",
            "--tls-dir",
            &tls,
            "--timeout-ms",
            "2000",
        ];
        all.extend_from_slice(args);
        host.steadyctl(&all)
    };
    let run = |who: &str, args: &[&str]| remote(who, args).output().unwrap();

    // Commands: the listed certificate only.
    let out = run("operator", &["hold"]);
    assert!(out.status.success(), "{}", said(&out));
    for who in ["viewer", "impostor"] {
        let out = run(who, &["hold"]);
        assert!(
            !out.status.success() && said(&out).contains("no answer"),
            "{who}: {}",
            said(&out)
        );
    }
    for who in ["rogue", "expired"] {
        let out = run(who, &["status"]);
        assert!(
            !out.status.success() && said(&out).contains("cannot reach a bridge"),
            "{who}: {}",
            said(&out)
        );
    }
    let out = host
        .steadyctl(&["--remote", &endpoint, "--arm", "h1", "status"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "no certificate: {}", said(&out));
    let plain = endpoint.replace("tls/", "tcp/");
    let out = host
        .steadyctl(&["--remote", &plain, "--arm", "h1", "status"])
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "plain TCP to a TLS port: {}",
        said(&out)
    );

    // Telemetry: every cycle, in order, to the read-only name.
    let file = dir.join("viewer.mcap");
    let summary = recording(run(
        "viewer",
        &["--json", "record", file.to_str().unwrap(), "--for", "2"],
    ));
    steady_tests::assert_relayed_in_order(&summary);

    // The ROS 2 node's joint states, every cycle, to the read-only name: in order, and no
    // more lost than the relayed cycles may be.
    let out = run(
        "viewer",
        &["--json", "remote", "probe", "--ros2", "--for", "2"],
    );
    assert!(out.status.success(), "{}", said(&out));
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (got, missing) = (
        p["cycles"].as_u64().unwrap(),
        p["missing"].as_u64().unwrap(),
    );
    assert!(got >= 1000, "JointState samples in 2 s at 1 kHz: {p}");
    assert_eq!(p["reordered"], 0, "{p}");
    assert!(missing * 200 <= got + missing, "{p}");

    // The link cut for 2 s while a client records, then restored.
    let long = dir.join("through-the-cut.mcap");
    let recorder = remote(
        "operator",
        &["--json", "record", long.to_str().unwrap(), "--for", "10"],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let before = fds_and_rss(bridge.pid());
    let stats = |rig: &Rig| rig.clients.stats(false, None).unwrap();
    let (s0, c0) = (stats(&rig), rig.status());
    host.link(false);
    std::thread::sleep(Duration::from_secs(2));
    let (s1, c1) = (stats(&rig), rig.status());
    host.link(true);
    // The loop went on as if nothing happened: holding, no fault, no stale cycle.
    assert_eq!(c1.mode, c0.mode, "the mode changed during the cut");
    assert_eq!(c1.fault_bits, 0, "{}", c1.fault_reason.text());
    assert!(
        c1.cycle - c0.cycle >= 1000,
        "{} cycles in the 2 s cut",
        c1.cycle - c0.cycle
    );
    assert_eq!(
        s1.stale_cycles, s0.stale_cycles,
        "stale cycles during the cut"
    );
    // The client recovers by itself: the recording goes on past the cut to its end.
    let out = recorder.wait_with_output().unwrap();
    let summary = recording(out);
    let r = &summary["recording"];
    assert_eq!(summary["ended"], "duration_reached", "{summary}");
    assert!(
        r["last_cycle"].as_u64().unwrap() > c1.cycle + 2000,
        "nothing recorded after the cut (restored at cycle {}): {summary}",
        c1.cycle
    );
    // A new client, too, and the bridge holds no more than before.
    let since = Instant::now();
    while !run("operator", &["status"]).status.success() {
        assert!(
            since.elapsed() < Duration::from_secs(15),
            "no status after the cut"
        );
    }
    let after = fds_and_rss(bridge.pid());
    assert!(
        after.0 <= before.0 + 2,
        "descriptors {} -> {}",
        before.0,
        after.0
    );
    assert!(
        after.1 < before.1 + 20_000,
        "RSS {} kB -> {} kB",
        before.1,
        after.1
    );
    let said_by_bridge = bridge.stop();
    assert!(
        said_by_bridge.contains("command kind 4 from operator: result 0"),
        "{said_by_bridge}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    drop(host);
    assert!(
        !Path::new(&format!(
            "/run/netns/steady-client-{}",
            std::process::id() % 100_000
        ))
        .exists()
    );
}
