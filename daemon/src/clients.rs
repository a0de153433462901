//! `steadyd --serve-clients`: the client services' process (`gate`, `service`). steadyd
//! starts it with its prefix, folders and view root; it prints `ready` once it serves, or
//! the one line that says why it cannot, and exits when the loop's last word has come,
//! on SIGTERM, or when the thread of steadyd that started it ends.

use crate::error::DaemonError;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_ipc::gate::READY;

#[derive(clap::Parser)]
#[command(name = "steadyd --serve-clients")]
pub struct ClientsCli {
    #[arg(long)]
    serve_clients: bool,
    #[arg(long)]
    prefix: String,
    #[arg(long)]
    hdr_dir: PathBuf,
    #[arg(long)]
    view_root: Option<PathBuf>,
    /// steadyd's pid: the services end with it.
    #[arg(long)]
    parent_pid: Option<i32>,
}

pub fn serve(cli: ClientsCli) -> Result<(), DaemonError> {
    let mut said_ready = false;
    let result = serve_until_done(cli, &mut said_ready);
    if let Err(e) = &result
        && !said_ready
    {
        // steadyd reads this line as the reason its client services could not start.
        println!("{e}");
        let _ = std::io::stdout().flush();
    }
    result
}

fn serve_until_done(cli: ClientsCli, said_ready: &mut bool) -> Result<(), DaemonError> {
    // SAFETY: prctl and getppid have no preconditions.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) };
    if let Some(parent) = cli.parent_pid
        && unsafe { libc::getppid() } != parent
    {
        return Err(DaemonError::ParentGone(parent));
    }
    let names = steady_ipc::ServiceNames::new(&cli.prefix)?;
    steady_ipc::access::declare_serving();
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))
        .map_err(DaemonError::Signals)?;
    // A Ctrl-C in steadyd's terminal reaches this process too: steadyd ends it after the
    // loop's last word, so that every pending command is answered.
    // SAFETY: ignoring a signal has no preconditions.
    unsafe { libc::signal(libc::SIGINT, libc::SIG_IGN) };
    let hdr_dir = steady_ipc::files::OutputDir::prepare("hdr_dir", &cli.hdr_dir)?;
    let view_done = Arc::new(AtomicBool::new(false));
    let (to_view, view_thread) = match cli.view_root.as_deref() {
        Some(root) => {
            let view = crate::view::View::prepare(root)?;
            let (tx, rx) = rtrb::RingBuffer::new(crate::view::QUEUE);
            let thread = crate::view::start(view, names.clone(), rx, Arc::clone(&view_done), None)
                .map_err(|e| DaemonError::Thread {
                    thread: "view",
                    reason: e.to_string(),
                })?;
            (Some(tx), Some(thread))
        }
        None => (None, None),
    };
    let outputs = crate::service::Outputs {
        hdr_dir,
        view: to_view,
    };
    let served = crate::service::run(names, outputs, Arc::clone(&stop), || {
        println!("{READY}");
        let _ = std::io::stdout().flush();
        *said_ready = true;
    });
    // Release: the relay that sees it sees all the services queued.
    view_done.store(true, Ordering::Release);
    if let Some(thread) = view_thread {
        thread.join().map_err(|_| DaemonError::Panicked("view"))?;
    }
    served
}
