//! The Python package (python/) against the real binaries: it installs with
//! `pip install './python[plot,remote]'` into a virtual environment of its own
//! (target/python-venv, made on the first run, with iceoryx2==0.10.0, matplotlib and
//! eclipse-zenoh from PyPI; rosbags, mcap and mcap-ros2-support for the ROS 2 tests), its
//! message declarations match the Rust layouts, and its client drives a real steadyd and
//! steady-plant, locally and through the remote bridge (`steadyctl remote serve`). The
//! tests themselves are python/tests/ (unittest).

use std::path::{Path, PathBuf};
use std::process::Command;
use steady_tests::binary;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// target/<profile>/, where the binaries are.
fn profile_dir() -> PathBuf {
    binary("steadyd").parent().unwrap().to_path_buf()
}

fn run(command: &mut Command) -> String {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{command:?} failed:\n{said}");
    said
}

/// The environment, made once and reused; the package reinstalled on every run, so that
/// the tests run the checkout's code. One test binary at a time (a lock file).
fn venv() -> PathBuf {
    let target = profile_dir().parent().unwrap().to_path_buf();
    let venv = target.join("python-venv");
    let lock = std::fs::File::create(target.join("python-venv.lock")).unwrap();
    // SAFETY: flock on a descriptor this function holds until it returns.
    assert_eq!(
        unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&lock), libc::LOCK_EX) },
        0
    );
    let python = venv.join("bin/python");
    if !python.exists() {
        let made = Command::new("python3")
            .arg("-m")
            .arg("venv")
            .arg(&venv)
            .output();
        match made {
            Ok(out) if out.status.success() => {}
            Ok(out) => panic!(
                "python3 -m venv failed (Debian: apt install python3-venv): {}",
                String::from_utf8_lossy(&out.stderr)
            ),
            Err(e) => panic!("python3 is needed for the Python package's tests: {e}"),
        }
    }
    let package = workspace().join("python");
    run(Command::new(&python).args(["-m", "pip", "install", "-q", "--upgrade", "pip"]));
    run(Command::new(&python)
        .args(["-m", "pip", "install", "-q"])
        .arg(format!("{}[plot,remote]", package.display())));
    // A CDR decoder and ROS 2 message definitions steady did not write, for test_ros2.py;
    // an MCAP reader and a decoder from a file's own ros2msg schemas, for test_ros2_bag.py.
    run(Command::new(&python).args([
        "-m",
        "pip",
        "install",
        "-q",
        "rosbags==0.11.9",
        "mcap==1.6.0",
        "mcap-ros2-support==0.6.0",
    ]));
    venv
}

#[test]
fn the_python_package_installs_matches_the_layouts_and_drives_a_real_daemon() {
    let venv = venv();
    let layouts = profile_dir().join("examples/layouts");
    assert!(
        layouts.exists(),
        "{} not built: run scripts/test (a workspace test run builds the examples)",
        layouts.display()
    );
    // From another folder: the installed package is the one imported.
    let work = std::env::temp_dir().join(format!("steady-python-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    let said = run(Command::new(venv.join("bin/python"))
        .args(["-m", "unittest", "discover", "-v", "-s"])
        .arg(workspace().join("python/tests"))
        .arg("-t")
        .arg(workspace().join("python/tests"))
        .env("STEADY_BIN_DIR", profile_dir())
        .env(steady_ipc::access::IPC_ROOT_ENV, steady_tests::ipc_root())
        .env("STEADY_LAYOUTS", &layouts)
        .env("MPLBACKEND", "Agg")
        .current_dir(&work));
    assert!(said.contains("OK"), "{said}");
    let ran: usize = said
        .lines()
        .find_map(|l| {
            l.strip_prefix("Ran ")?
                .split_whitespace()
                .next()?
                .parse()
                .ok()
        })
        .unwrap_or(0);
    // Every test the package has ran: none skipped, none missed by discovery.
    let written: usize = std::fs::read_dir(workspace().join("python/tests"))
        .unwrap()
        .filter_map(|e| std::fs::read_to_string(e.unwrap().path()).ok())
        .map(|text| text.matches("    def test_").count())
        .sum();
    assert!(written >= 16, "{written} tests in python/tests");
    assert_eq!(ran, written, "{ran} of {written} Python tests ran:\n{said}");
    assert!(!said.contains("skipped"), "{said}");
    let _ = std::fs::remove_dir_all(&work);
}
