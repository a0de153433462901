//! The read-only telemetry view (`view_root`): steadyd relays its telemetry and cycles into
//! a second IPC root, for a wider group than the operators (docs/deployment.md, "A
//! read-only telemetry view"). iceoryx2 cannot make a reader read-only (a subscriber
//! writes its registration into the service), so the view is a root of its own: the relay
//! has no node in the operator root (the service thread hands it what it publishes through
//! a queue), it reads nothing in the view root, and the view's services admit one writer,
//! the relay. A viewer sees what operators see and reaches nothing of the arm.

use crate::error::DaemonError;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_cli::FileError;
use steady_ipc::access::{self, Admission, IpcRoot};
use steady_ipc::services;
use steady_ipc::{ServiceNames, Telemetry};

/// What the service thread hands the relay: each as it publishes it in the operator root.
#[derive(Debug, Clone, Copy)]
pub enum Relayed {
    /// A `telemetry` record (decimated, for live views).
    Live(Telemetry),
    /// A `cycles` record (every cycle, for recorders).
    Cycle(Telemetry),
}

/// Eight seconds of cycles: the relay drains it every 2 ms.
pub const QUEUE: usize = 8192;
const DRAIN_EVERY: Duration = Duration::from_millis(2);

/// A view root checked at start: steadyd's own, not the operator root, not open to others.
pub struct View {
    root: IpcRoot,
    admission: Admission,
}

impl View {
    pub fn prepare(view_root: &Path) -> Result<Self, DaemonError> {
        let root = IpcRoot::at(view_root.to_path_buf());
        let admission =
            access::prepare_view_root(&root, access::ipc_root()).map_err(DaemonError::View)?;
        Ok(Self { root, admission })
    }

    pub fn path(&self) -> &Path {
        &self.root.path
    }
}

/// The relay's thread, ended once `done` is set and the queue is drained. A failure is one
/// line and ends the view only: the arm's loop goes on.
pub fn start(
    view: View,
    names: ServiceNames,
    queue: rtrb::Consumer<Relayed>,
    done: Arc<AtomicBool>,
    rt_core: Option<usize>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("steadyd-view".into())
        .spawn(move || {
            if let Some(core) = rt_core {
                steady_rt::keep_off_core(core);
            }
            if let Err(e) = relay(&view, &names, queue, &done) {
                eprintln!(
                    "steadyd: the telemetry view at {} stopped: {e}",
                    view.root.path.display()
                );
            }
        })
}

fn relay(
    view: &View,
    names: &ServiceNames,
    mut queue: rtrb::Consumer<Relayed>,
    done: &AtomicBool,
) -> Result<(), DaemonError> {
    let _keeper = access::Keeper::start(&view.root, view.admission);
    let node = services::node_at("steadyd-view", &view.root)?;
    node.try_cleanup_dead_nodes();
    let telemetry = services::publisher(&services::view_telemetry(&node, names)?)?;
    let cycles = services::publisher(&services::view_cycles(&node, names)?)?;
    let _marker = Marker::write(&view.root.path, names)?;
    services::share_now();
    // A viewer's misuse (its segment gone) costs a record for that viewer, not the view.
    let mut errors = crate::client_errors::ClientErrors::default();
    loop {
        // Read before the queue is drained: all the service thread sent is in it then.
        let finished = done.load(Ordering::Acquire);
        while let Ok(item) = queue.pop() {
            let (sent, what) = match item {
                Relayed::Live(t) => (telemetry.send_copy(t), "relaying telemetry to the view"),
                Relayed::Cycle(t) => (cycles.send_copy(t), "relaying cycles to the view"),
            };
            if let Err(e) = sent {
                errors.note(what, &e);
            }
        }
        if finished {
            return Ok(());
        }
        std::thread::sleep(DRAIN_EVERY);
    }
}

/// `VIEW_MARKER` in the view root, removed at the relay's end: its first line names the
/// operator root, so that a client here is told where commands are served.
struct Marker(PathBuf);

impl Marker {
    fn write(root: &Path, names: &ServiceNames) -> Result<Self, FileError> {
        let path = root.join(access::VIEW_MARKER);
        let failed = |action, e| FileError::new(action, &path, e);
        // The view's group may write in its root: whatever is there (a link planted to
        // make this process write elsewhere) is removed, never followed, and made anew.
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(failed("replace", e));
            }
            _ => {}
        }
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o640)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(|e| failed("write", e))?;
        writeln!(
            file,
            "{}\ntelemetry of prefix '{}', relayed read-only by steadyd (pid {})",
            access::ipc_root().path.display(),
            names.prefix,
            std::process::id()
        )
        .map_err(|e| failed("write", e))?;
        Ok(Self(path))
    }
}

impl Drop for Marker {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
