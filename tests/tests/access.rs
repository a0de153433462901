//! Who may command: steadyd and steady-plant run as a service user under an IPC
//! root of mode 2770 whose group is the operator group. A member of the group runs
//! steadyctl's commands; any other user gets one line naming the group and reaches nothing;
//! a root made by another user is refused at start; a viewers' group reads the telemetry
//! view steadyd relays into a root of its own, and reaches nothing else. Real local users,
//! made by the test: it needs root (CI runs as root) and says so otherwise.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use steady_tests::{binary, unique_prefix};

pub(crate) const SERVICE: &str = "steadyt-svc";
pub(crate) const OPERATOR: &str = "steadyt-op";
pub(crate) const STRANGER: &str = "steadyt-other";
pub(crate) const GROUP: &str = "steadyt-ops";
const VIEWER: &str = "steadyt-viewer";
const VIEW_GROUP: &str = "steadyt-view";

pub(crate) fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

fn run(program: &str, args: &[&str]) -> Output {
    Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"))
}

/// The group and the three users, made once (idempotent: a second run finds them).
fn make_users() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(make_users_now);
}

fn make_users_now() {
    let _ = run("groupadd", &["-f", GROUP]);
    let _ = run("groupadd", &["-f", VIEW_GROUP]);
    let service_groups = format!("{GROUP},{VIEW_GROUP}");
    for (user, groups) in [
        (SERVICE, service_groups.as_str()),
        (OPERATOR, GROUP),
        (STRANGER, ""),
        (VIEWER, VIEW_GROUP),
    ] {
        if run("id", &[user]).status.success() {
            continue;
        }
        let mut args = vec!["-M", "-s", "/usr/sbin/nologin", "-U"];
        if !groups.is_empty() {
            args.extend(["-G", groups]);
        }
        args.push(user);
        let made = run("useradd", &args);
        assert!(made.status.success(), "useradd {user}: {made:?}");
    }
    // A service user made by an earlier run, before the viewers' group.
    let added = run("usermod", &["-aG", VIEW_GROUP, SERVICE]);
    assert!(added.status.success(), "usermod: {added:?}");
}

/// The binaries where every user may run them (the checkout may not be), once for all the
/// tests here: hard links when the folders share a file system (copying 250 MB of debug
/// binaries while another test's loops start stalls them past their stale timeout).
fn install_binaries() -> PathBuf {
    static BIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        let bin = std::env::temp_dir().join(format!("steady-access-bin-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&bin);
        std::fs::create_dir_all(&bin).unwrap();
        for name in ["steadyd", "steady-plant", "steadyctl"] {
            let (from, to) = (binary(name), bin.join(name));
            if std::fs::hard_link(&from, &to).is_err() {
                std::fs::copy(&from, &to).unwrap();
            }
        }
        std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
        // Links left behind would pin every earlier build's binaries on the disk.
        // SAFETY: atexit with a function that takes nothing and only removes files.
        unsafe { libc::atexit(remove_binaries) };
        bin
    })
    .clone()
}

extern "C" fn remove_binaries() {
    let bin = std::env::temp_dir().join(format!("steady-access-bin-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(bin);
}

/// The users made, a fresh folder for the test and, in it, an IPC root of the service
/// user's, mode 2770, of the operator group: (folder, binaries, root).
pub(crate) fn group_root(tag: &str) -> (PathBuf, PathBuf, PathBuf) {
    make_users();
    let dir = std::env::temp_dir().join(format!("steady-access-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let root = dir.join("ipc");
    service_root(&root, GROUP);
    (dir, install_binaries(), root)
}

/// A root of the service user's at `path`, mode 2770, of `group`: what tmpfiles.d makes.
fn service_root(path: &Path, group: &str) {
    let made = run(
        "install",
        &[
            "-d",
            "-o",
            SERVICE,
            "-g",
            group,
            "-m",
            "2770",
            path.to_str().unwrap(),
        ],
    );
    assert!(made.status.success(), "{made:?}");
}

/// `program` as `user` under `root`, in the folder next to the root that the service
/// user owns (its black box and histogram logs go there).
pub(crate) fn as_user(user: &str, root: &Path, program: &Path, args: &[&str]) -> Command {
    as_user_with(user, &[], root, program, args)
}

/// `as_user` with more setpriv options (capabilities).
fn as_user_with(
    user: &str,
    setpriv: &[&str],
    root: &Path,
    program: &Path,
    args: &[&str],
) -> Command {
    let work = root.with_file_name("work");
    if !work.exists() {
        let made = run(
            "install",
            &["-d", "-o", SERVICE, "-m", "0755", work.to_str().unwrap()],
        );
        assert!(made.status.success(), "{made:?}");
    }
    let mut command = Command::new("setpriv");
    command
        .args(setpriv)
        .args(["--reuid", user, "--regid", user, "--init-groups", "--"])
        .arg(program)
        .args(args)
        .env("STEADY_IPC_ROOT", root)
        .current_dir(&work)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

/// Stopped with SIGTERM when dropped (SIGKILL after 5 s), so that it removes its files.
pub(crate) struct Killed(pub(crate) Child);
impl Drop for Killed {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let since = Instant::now();
        while since.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Removes what is left of a test root's shared memory (its processes are stopped).
pub(crate) fn remove_shared_memory(root: &Path) {
    let prefix = steady_ipc::access::IpcRoot::at(root.to_path_buf()).file_prefix();
    let rt_prefix = steady_ipc::access::rt_prefix_of(root);
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(&prefix) || rt_prefix.as_ref().is_some_and(|p| name.starts_with(p)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Who owns a file, its group and mode.
type Owned = (PathBuf, u32, u32, u32);

fn owned(path: PathBuf) -> Option<Owned> {
    let meta = std::fs::symlink_metadata(&path).ok()?;
    let (uid, gid, mode) = (meta.uid(), meta.gid(), meta.mode() & 0o7777);
    Some((path, uid, gid, mode))
}

/// Every file under `top` (but `skip`) and every shared memory object of `shm_prefix`.
fn files_of(top: &Path, skip: Option<&Path>, shm_prefix: &str) -> Vec<Owned> {
    let mut files = Vec::new();
    let mut stack = vec![top.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            if Some(entry.path().as_path()) == skip {
                continue;
            }
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(entry.path());
            }
            files.extend(owned(entry.path()));
        }
    }
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        if entry.file_name().to_string_lossy().starts_with(shm_prefix) {
            files.extend(owned(entry.path()));
        }
    }
    files
}

/// The loop's own files (`access::rt_root`): its directory, what is in it, and its
/// shared memory.
fn rt_files(root: &Path) -> Vec<Owned> {
    let rt = root.join(steady_ipc::access::RT_DIR);
    let prefix = steady_ipc::access::rt_prefix_of(root).expect("the loop's prefix");
    let mut files: Vec<Owned> = owned(rt.clone()).into_iter().collect();
    files.extend(files_of(&rt, None, &prefix));
    files
}

/// Every file under the root (but the loop's own) and every shared memory object of this
/// root.
fn steady_files(root: &Path) -> Vec<Owned> {
    let rt = root.join(steady_ipc::access::RT_DIR);
    files_of(
        root,
        Some(&rt),
        &steady_ipc::access::IpcRoot::at(root.to_path_buf()).file_prefix(),
    )
}

/// steady-plant and steadyd as the service user under `root` (steadyd with `daemon_args`
/// too), once an operator's `status` shows them holding. Their stderr goes to files in
/// `dir`, shown if they never do.
pub(crate) fn start_service(
    dir: &Path,
    bin: &Path,
    root: &Path,
    prefix: &str,
    daemon_args: &[&str],
) -> (Killed, Killed) {
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let logs = || {
        ["plant.log", "steadyd.log"]
            .map(|name| std::fs::read_to_string(dir.join(name)).unwrap_or_default())
            .join("\n")
    };
    let plant = Killed(
        as_user(
            SERVICE,
            root,
            &bin.join("steady-plant"),
            &["sim", "--prefix", prefix, "--clock", "free"],
        )
        .stderr(log("plant.log"))
        .spawn()
        .unwrap(),
    );
    let mut args = vec!["--prefix", prefix];
    args.extend(daemon_args);
    let daemon = Killed(
        as_user(SERVICE, root, &bin.join("steadyd"), &args)
            .stderr(log("steadyd.log"))
            .spawn()
            .unwrap(),
    );
    let since = Instant::now();
    loop {
        let status = as_user(
            OPERATOR,
            root,
            &bin.join("steadyctl"),
            &["status", "--prefix", prefix],
        )
        .output()
        .unwrap();
        if String::from_utf8_lossy(&status.stdout).contains("holding") {
            return (plant, daemon);
        }
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "the operator never saw Holding: {status:?}; the service said: {}",
            logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A folder `user` may write in (for its recordings).
fn user_dir(path: &Path, user: &str) -> PathBuf {
    let made = run(
        "install",
        &["-d", "-o", user, "-m", "0755", path.to_str().unwrap()],
    );
    assert!(made.status.success(), "{made:?}");
    path.to_path_buf()
}

/// Asserts `out` failed with exit 1 and one line containing `expected`.
fn one_line_refusal(out: &Output, expected: &str, what: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{what}: {err}");
    assert!(
        err.contains(expected) && err.lines().count() == 1,
        "{what}: {err}"
    );
}

fn uid_of(user: &str) -> u32 {
    String::from_utf8(run("id", &["-u", user]).stdout)
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn operators_command_strangers_are_told_the_group_and_reach_nothing() {
    assert!(is_root(), "needs root: it makes real users");
    let (dir, bin, root) = group_root("access");
    let prefix = unique_prefix("access");
    let p = ["--prefix", prefix.as_str()];
    let (_plant, _daemon) = start_service(&dir, &bin, &root, &prefix, &[]);
    let ctl = |user: &str, args: &[&str]| -> Output {
        let mut all = args.to_vec();
        all.extend(p);
        as_user(user, &root, &bin.join("steadyctl"), &all)
            .output()
            .unwrap()
    };

    // An operator: commands, stats, a recording; each answered.
    let record = user_dir(&dir.join("rec"), OPERATOR).join("operator.mcap");
    for args in [
        vec!["status"],
        vec!["set", "km=300"],
        vec!["hold"],
        vec!["stats"],
        vec!["watch", "--once"],
        vec!["record", record.to_str().unwrap(), "--for", "0.5"],
    ] {
        let out = ctl(OPERATOR, &args);
        assert!(
            out.status.success(),
            "operator `steadyctl {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(std::fs::metadata(&record).unwrap().len() > 1000);

    // A stranger: one line naming the group, exit 1, for every command.
    for args in [
        vec!["status"],
        vec!["hold"],
        vec!["set", "km=300"],
        vec!["stats"],
    ] {
        one_line_refusal(
            &ctl(STRANGER, &args),
            &format!("you are not in group {GROUP}"),
            &format!("stranger `{}`", args.join(" ")),
        );
    }

    // Nothing of this root is open to others, everything is the group's, and no file the
    // operator's commands made is left behind.
    let operator = uid_of(OPERATOR);
    let group = steady_ipc::access::group_id(GROUP).unwrap();
    let files = steady_files(&root);
    assert!(files.len() > 20, "{files:?}");
    for (path, uid, gid, mode) in &files {
        assert_eq!(
            mode & 0o007,
            0,
            "{} is open to others: {mode:04o}",
            path.display()
        );
        assert_eq!(*gid, group, "{} is not the group's", path.display());
        assert_ne!(*uid, operator, "{} left by the operator", path.display());
    }
    // The stranger cannot open the daemon's shared memory directly either.
    let shm = files
        .iter()
        .find(|(path, ..)| {
            path.starts_with("/dev/shm") && path.to_string_lossy().ends_with(".data")
        })
        .expect("a data segment");
    let read = as_user(
        STRANGER,
        &root,
        Path::new("/bin/cat"),
        &[shm.0.to_str().unwrap()],
    )
    .output()
    .unwrap();
    assert!(!read.status.success());
    assert!(String::from_utf8_lossy(&read.stderr).contains("Permission denied"));

    // The memory the arm is driven through (encoder samples, DAC
    // commands) is the service user's alone: an operator can neither read, write nor
    // truncate it (before: it was the group's, 0660, and a truncated file killed steadyd
    // with SIGBUS).
    let service = uid_of(SERVICE);
    let loop_files = rt_files(&root);
    assert!(loop_files.len() > 10, "{loop_files:?}");
    // The directory shuts out everyone else (iceoryx2 makes its folders in it 0750), and
    // each shared memory object, reachable by name in /dev/shm, is the owner's alone.
    for (path, uid, _, mode) in &loop_files {
        let reachable =
            path.starts_with("/dev/shm") || path == &root.join(steady_ipc::access::RT_DIR);
        if reachable {
            assert_eq!(
                mode & 0o077,
                0,
                "{} is open to the group: {mode:04o}",
                path.display()
            );
        }
        assert_eq!(
            *uid,
            service,
            "{} is not the service user's",
            path.display()
        );
    }
    let segment = loop_files
        .iter()
        .find(|(path, ..)| {
            path.starts_with("/dev/shm") && path.to_string_lossy().ends_with(".data")
        })
        .expect("a data segment of the loop");
    for (program, args) in [
        (
            "/usr/bin/truncate",
            vec!["-s", "0", segment.0.to_str().unwrap()],
        ),
        ("/bin/cat", vec![segment.0.to_str().unwrap()]),
    ] {
        let tried = as_user(OPERATOR, &root, Path::new(program), &args)
            .output()
            .unwrap();
        assert!(
            !tried.status.success(),
            "the operator ran {program} on the loop's memory"
        );
        assert!(
            String::from_utf8_lossy(&tried.stderr).contains("Permission denied"),
            "{}",
            String::from_utf8_lossy(&tried.stderr)
        );
    }
    let status = ctl(OPERATOR, &["status"]);
    assert!(
        status.status.success(),
        "the loop still answers: {status:?}"
    );
    drop((_daemon, _plant));
    remove_shared_memory(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn a_root_another_user_made_first_is_refused_at_start_with_its_owner() {
    assert!(is_root(), "needs root: it makes real users");
    make_users();
    let dir = std::env::temp_dir().join(format!("steady-access-foreign-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bin = install_binaries();
    let root = dir.join("ipc");
    // The stranger got there first, open to all (the hazard of a fixed name in /tmp).
    run(
        "install",
        &["-d", "-o", STRANGER, "-m", "0777", root.to_str().unwrap()],
    );
    let prefix = unique_prefix("foreign-root");
    for program in ["steadyd", "steady-plant"] {
        let args: Vec<&str> = if program == "steady-plant" {
            vec!["sim", "--prefix", &prefix]
        } else {
            vec!["--prefix", &prefix]
        };
        let out = as_user(SERVICE, &root, &bin.join(program), &args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{program}: {err}");
        assert!(
            err.contains(&format!("owned by uid {}", uid_of(STRANGER)))
                && err.contains(root.to_str().unwrap()),
            "{program}: {err}"
        );
    }
    // Nothing was made in it.
    assert_eq!(std::fs::read_dir(&root).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The service user gets SCHED_FIFO and locked memory the standard way (CAP_SYS_NICE and
/// CAP_IPC_LOCK, as deploy/steadyd.service grants them), never as root; under the strict
/// profile a refused right is fatal, in one line.
#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn the_service_user_runs_real_time_with_capabilities_and_strict_refuses_without() {
    assert!(is_root(), "needs root: it makes real users");
    let (dir, bin, root) = group_root("caps");
    let prefix = unique_prefix("caps");
    let caps = "+sys_nice,+ipc_lock";
    let mut granted = as_user_with(
        SERVICE,
        &["--inh-caps", caps, "--ambient-caps", caps],
        &root,
        &bin.join("steadyd"),
        &["--prefix", &prefix],
    );
    granted.stdout(Stdio::null());
    let daemon = granted.spawn().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(daemon.id() as i32, libc::SIGTERM) };
    let out = daemon.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        !err.contains("mlockall refused") && !err.contains("SCHED_FIFO 80 refused"),
        "{err}"
    );
    // Without them, strict: one line, exit 1, nothing run.
    let strict = dir.join("strict.toml");
    std::fs::write(&strict, "[timing]\nprofile = \"strict\"\n").unwrap();
    std::fs::set_permissions(&strict, std::fs::Permissions::from_mode(0o644)).unwrap();
    let out = as_user(
        SERVICE,
        &root,
        &bin.join("steadyd"),
        &["--prefix", &prefix, "--config", strict.to_str().unwrap()],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("steadyd: mlockall refused")
            && last.contains("the timing profile is strict: not running without it"),
        "{err}"
    );
    remove_shared_memory(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Telemetry opened to a wider read-only group: steadyd relays it into a view root of the
/// viewers' group. A viewer records it there; the view serves no command, the operator
/// root does not admit the viewer, and the view does not admit operators or strangers.
#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn viewers_record_the_telemetry_view_and_reach_nothing_else() {
    assert!(is_root(), "needs root: it makes real users");
    let (dir, bin, root) = group_root("view");
    let view = dir.join("view");
    service_root(&view, VIEW_GROUP);
    let prefix = unique_prefix("view");
    let (_plant, _daemon) = start_service(
        &dir,
        &bin,
        &root,
        &prefix,
        &["--view-root", view.to_str().unwrap()],
    );
    let ctl = |user: &str, under: &Path, args: &[&str]| -> Output {
        let mut all = args.to_vec();
        all.extend(["--prefix", prefix.as_str()]);
        as_user(user, under, &bin.join("steadyctl"), &all)
            .output()
            .unwrap()
    };
    let record = user_dir(&dir.join("rec"), VIEWER).join("viewer.mcap");
    let out = ctl(
        VIEWER,
        &view,
        &["record", record.to_str().unwrap(), "--for", "0.5", "--json"],
    );
    assert!(
        out.status.success(),
        "viewer `record`: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    steady_tests::assert_contiguous_recording(&summary);

    let operator_root = root.to_str().unwrap();
    for args in [vec!["status"], vec!["hold"], vec!["phri", "on"]] {
        let what = format!("viewer `{}`", args.join(" "));
        one_line_refusal(&ctl(VIEWER, &view, &args), operator_root, &what);
        one_line_refusal(
            &ctl(VIEWER, &root, &args),
            &format!("you are not in group {GROUP}"),
            &what,
        );
    }
    let elsewhere = user_dir(&dir.join("rec-op"), OPERATOR).join("x.mcap");
    for user in [OPERATOR, STRANGER] {
        one_line_refusal(
            &ctl(
                user,
                &view,
                &["record", elsewhere.to_str().unwrap(), "--for", "0.2"],
            ),
            &format!("you are not in group {VIEW_GROUP}"),
            &format!("{user} in the view"),
        );
    }
    // The arm held through it all.
    let status = ctl(OPERATOR, &root, &["status", "--json"]);
    let status: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(status["fault_bits"].as_f64(), Some(0.0), "{status}");
    assert_eq!(status["mode"], "holding", "{status}");

    // The view's files are the viewers' group's, none open to others, none left by the
    // viewer; the operator root's are not the viewers' group's.
    let view_group = steady_ipc::access::group_id(VIEW_GROUP).unwrap();
    let viewer = uid_of(VIEWER);
    let files = steady_files(&view);
    assert!(files.len() > 10, "{files:?}");
    for (path, uid, gid, mode) in &files {
        assert_eq!(mode & 0o007, 0, "{} is open to others", path.display());
        assert_eq!(*gid, view_group, "{} is not the viewers'", path.display());
        assert_ne!(*uid, viewer, "{} left by the viewer", path.display());
    }
    for (path, _, gid, _) in steady_files(&root) {
        assert_ne!(gid, view_group, "{} is the viewers'", path.display());
    }
    drop((_daemon, _plant));
    remove_shared_memory(&root);
    remove_shared_memory(&view);
    let _ = std::fs::remove_dir_all(&dir);
}
