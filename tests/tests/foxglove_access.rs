//! `steadyctl foxglove` on loopback admits only users the IPC
//! root admits. Before, a local user in no group of the project connected to the port and
//! called `/phri {"on": true}`: accepted. Now the stranger's connection is closed with a
//! sentence naming the group, its call reaches nothing, and an operator's call goes
//! through. Read-only serving turns the stranger away alike: the telemetry and the fault
//! sentence stay with the root's group. Real users (access.rs's), so it needs root.

use crate::access::{
    GROUP, Killed, OPERATOR, STRANGER, as_user, group_root, is_root, remove_shared_memory,
    start_service,
};
use std::path::Path;
use std::process::Stdio;
use steady_tests::unique_prefix;

/// A WebSocket client in the Python standard library, run as another user: it offers
/// `foxglove.sdk.v1`, sends `/phri {"on": true}` (service 1) at once, and prints what it
/// gets: `status <http status>`, `text <op>`, `binary <opcode>`, `close <code> <reason>`.
const PEER: &str = r#"
import base64, json, os, socket, struct, sys
port = int(sys.argv[1])
s = socket.create_connection(("127.0.0.1", port), timeout=10)
key = base64.b64encode(os.urandom(16)).decode()
s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
           f"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
buf = b""
while b"\r\n\r\n" not in buf:
    buf += s.recv(4096)
head, buf = buf.split(b"\r\n\r\n", 1)
print("status", head.split(b" ")[1].decode(), flush=True)
call = b"\x02" + struct.pack("<III", 1, 1, 4) + b"json" + json.dumps({"on": True}).encode()
mask = os.urandom(4)
s.sendall(bytes([0x82, 0x80 | len(call)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(call)))
def read(n):
    global buf
    while len(buf) < n:
        more = s.recv(65536)
        if not more:
            raise EOFError
        buf += more
    out, buf = buf[:n], buf[n:]
    return out
try:
    while True:
        b0, b1 = read(2)
        n = b1 & 0x7F
        if n == 126: n = struct.unpack(">H", read(2))[0]
        elif n == 127: n = struct.unpack(">Q", read(8))[0]
        payload = read(n)
        op = b0 & 0x0F
        if op == 1:
            message = json.loads(payload)
            print("text", message["op"], message.get("message", ""), flush=True)
            if message["op"] == "serviceCallFailure": break
        elif op == 2:
            print("binary", payload[0], flush=True)
            if payload[0] == 3: break
        elif op == 8:
            print("close", struct.unpack(">H", payload[:2])[0], payload[2:].decode(), flush=True)
            break
except (EOFError, socket.timeout) as e:
    print("ended", type(e).__name__, flush=True)
"#;

/// `steadyctl foxglove` as the operator, once it listens: (server, port).
fn serve_as_operator(root: &Path, bin: &Path, prefix: &str, extra: &[&str]) -> (Killed, u16) {
    let mut args = vec!["foxglove", "--prefix", prefix, "--port", "0"];
    args.extend(extra);
    let mut server = Killed(
        as_user(OPERATOR, root, &bin.join("steadyctl"), &args)
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
    let port = steady_tests::foxglove_port(server.0.stdout.take().unwrap());
    (server, port)
}

/// What the Python peer saw, as `user`. The system's Python, which every user may run
/// (scripts/test installs it).
fn peer_as(user: &str, root: &Path, port: u16) -> Vec<String> {
    let out = as_user(
        user,
        root,
        Path::new("/usr/bin/python3"),
        &["-c", PEER, &port.to_string()],
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "python peer as {user}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

fn phri_enabled(root: &Path, bin: &Path, prefix: &str) -> bool {
    let out = as_user(
        OPERATOR,
        root,
        &bin.join("steadyctl"),
        &["status", "--json", "--prefix", prefix],
    )
    .output()
    .unwrap();
    let status: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    status["phri_enabled"].as_bool().unwrap()
}

#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn a_stranger_on_the_loopback_port_is_refused_and_reaches_neither_commands_nor_telemetry() {
    assert!(is_root(), "needs root: it makes real users");
    let (dir, bin, root) = group_root("foxglove");
    let prefix = unique_prefix("fox-access");
    let (_plant, _daemon) = start_service(&dir, &bin, &root, &prefix, &[]);
    assert!(!phri_enabled(&root, &bin, &prefix));

    for extra in [&["--allow-commands"][..], &[]] {
        let (_server, port) = serve_as_operator(&root, &bin, &prefix, extra);
        let seen = peer_as(STRANGER, &root, port);
        assert_eq!(
            seen.first().map(String::as_str),
            Some("status 101"),
            "{seen:?}"
        );
        let closed = seen
            .iter()
            .find(|l| l.starts_with("close "))
            .unwrap_or_else(|| panic!("the stranger's connection was not closed: {seen:?}"));
        assert!(
            closed.starts_with("close 1008 ")
                && closed.contains(&format!("{STRANGER} is not in group {GROUP}")),
            "{closed}"
        );
        assert!(
            !seen
                .iter()
                .any(|l| l.starts_with("text") || l.starts_with("binary")),
            "the stranger was served: {seen:?}"
        );
        assert!(
            !phri_enabled(&root, &bin, &prefix),
            "the stranger's /phri went through"
        );
    }

    // The operator, on the same port, is served and commands.
    let (_server, port) = serve_as_operator(&root, &bin, &prefix, &["--allow-commands"]);
    // pHRI waits for the hold to settle (the daemon says so): asked again until it has.
    let since = std::time::Instant::now();
    let seen = loop {
        let seen = peer_as(OPERATOR, &root, port);
        if seen.iter().any(|l| l == "binary 3") {
            break seen;
        }
        assert!(
            seen.iter().any(|l| l.contains("the hold has not settled"))
                && since.elapsed() < std::time::Duration::from_secs(30),
            "the operator's /phri: {seen:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(500));
    };
    for expected in [
        "text serverInfo",
        "text advertise",
        "text advertiseServices",
    ] {
        assert!(
            seen.iter().any(|l| l.trim_end() == expected),
            "no {expected}: {seen:?}"
        );
    }
    assert!(phri_enabled(&root, &bin, &prefix));
    drop((_server, _daemon, _plant));
    remove_shared_memory(&root);
    let _ = std::fs::remove_dir_all(&dir);
}
