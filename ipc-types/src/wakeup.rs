//! Wake-ups between the loops. The encoder and DAC services each have an iceoryx2 event
//! service of the same name: the sender notifies right after it publishes, and the
//! receiver sleeps on it until a deadline, so each loop starts from the other's message
//! instead of from a clock of its own. One notify is one `sendto` of a byte on a unix
//! datagram socket (none while a wake-up is already pending); one wait is one `ppoll` on
//! that socket with a nanosecond timeout plus the `recvfrom`s that consume it. iceoryx2's
//! own waits round timeouts up to whole milliseconds (WaitSet) or toggle the socket's
//! flags on every call (Listener::timed_wait); a 1 kHz loop can afford neither.

use crate::error::{IoxError, IpcError, PortKind};
use crate::services::Ipc;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

fn event_service(
    node: &Node<Ipc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, IpcError> {
    let event = |e: IoxError| IpcError::Event {
        service: name.into(),
        source: e,
    };
    node.service_builder(&name.try_into().map_err(|e| event(Box::new(e)))?)
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .open_or_create()
        .map_err(|e| event(Box::new(e)))
}

/// The sending side: one per process that publishes on `name`.
pub struct Waker {
    notifier: Notifier<Ipc>,
    /// The event service, named in an error.
    service: String,
}

impl Waker {
    pub fn new(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        Ok(Self {
            notifier: event_service(node, name)?
                .notifier_builder()
                .create()
                .map_err(IpcError::creating(PortKind::Notifier, name))?,
            service: name.into(),
        })
    }

    /// Wakes every listener; call after the message is published.
    #[inline]
    pub fn wake(&self) -> Result<(), IpcError> {
        self.notifier.notify().map_err(|e| IpcError::Notify {
            service: self.service.clone(),
            source: e.into(),
        })?;
        Ok(())
    }
}

/// The receiving side.
pub struct WakeListener {
    listener: Listener<Ipc>,
    fd: i32,
    /// The event service, named in an error.
    service: String,
}

impl WakeListener {
    pub fn new(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        let listener = event_service(node, name)?
            .listener_builder()
            .create()
            .map_err(IpcError::creating(PortKind::Listener, name))?;
        // SAFETY: the descriptor stays valid as long as the listener, which we own.
        let fd = unsafe { listener.file_descriptor().native_handle() };
        Ok(Self {
            listener,
            fd,
            service: name.into(),
        })
    }

    fn failed(&self, e: impl Into<IoxError>) -> IpcError {
        IpcError::Wait {
            service: self.service.clone(),
            source: e.into(),
        }
    }

    /// Sleeps until a wake-up or the absolute CLOCK_MONOTONIC `deadline_ns`, whichever
    /// comes first; true on a wake-up (consumed, with any others pending). A deadline
    /// already past only checks. Callers re-check their data and their deadline after a
    /// true: a wake-up says "look", nothing more.
    pub fn wait_until(&self, deadline_ns: i64) -> Result<bool, IpcError> {
        // iceoryx2's event can be left "notified" with its socket empty, when a notify
        // lands while the last wait drained it; later notifies then send nothing. Its own
        // try_wait clears that state, so it comes first (two recvfrom when nothing waits).
        if self.listener.try_wait(|_| {}).map_err(|e| self.failed(e))? > 0 {
            return Ok(true);
        }
        loop {
            let remaining = (deadline_ns - steady_rt::now_ns()).max(0);
            let timeout = libc::timespec {
                tv_sec: remaining / 1_000_000_000,
                tv_nsec: remaining % 1_000_000_000,
            };
            let mut pfd = libc::pollfd {
                fd: self.fd,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one valid pollfd and a valid timeout; no signal mask change.
            let rc = unsafe { libc::ppoll(&mut pfd, 1, &timeout, std::ptr::null()) };
            if rc < 0 {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() == Some(libc::EINTR) {
                    continue;
                }
                return Err(self.failed(e));
            }
            if rc == 0 {
                return Ok(false);
            }
            let woken = self.listener.try_wait(|_| {}).map_err(|e| self.failed(e))?;
            // A readable socket whose byte another wait already took: wait on.
            if woken > 0 {
                return Ok(true);
            }
            if remaining == 0 {
                return Ok(false);
            }
        }
    }
}
