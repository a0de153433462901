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

type EventFactory = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

/// How many ports may notify and listen on an event service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fanout {
    pub notifiers: usize,
    pub listeners: usize,
}

impl Fanout {
    /// Between the two loops, or the loop and its client services: one each, and a
    /// successor's while one is replaced.
    pub const PAIR: Self = Self {
        notifiers: 2,
        listeners: 2,
    };
    /// Clients to the one server that serves them (and its successor).
    pub const TO_SERVER: Self = Self {
        notifiers: 32,
        listeners: 2,
    };
    /// The server to its clients.
    pub const TO_CLIENTS: Self = Self {
        notifiers: 2,
        listeners: 32,
    };
}

fn event_service(node: &Node<Ipc>, name: &str) -> Result<EventFactory, IpcError> {
    let event = |e: IoxError| IpcError::Event {
        service: name.into(),
        source: e,
    };
    node.service_builder(&name.try_into().map_err(|e| event(Box::new(e)))?)
        .event()
        .max_notifiers(Fanout::PAIR.notifiers)
        .max_listeners(Fanout::PAIR.listeners)
        .open_or_create()
        .map_err(|e| event(Box::new(e)))
}

/// An event service a serving process makes and every other process only opens (as
/// `services::settle` does the others), so no client makes it with slots of its own.
pub fn served_event(
    node: &Node<Ipc>,
    name: &str,
    fanout: Fanout,
) -> Result<EventFactory, IpcError> {
    let service_name: iceoryx2::prelude::ServiceName =
        name.try_into().map_err(|e| IpcError::Event {
            service: name.into(),
            source: Box::new(e),
        })?;
    let builder = || node.service_builder(&service_name).event();
    crate::services::settle(
        node,
        name,
        || {
            builder()
                .max_notifiers(fanout.notifiers)
                .max_listeners(fanout.listeners)
                .open_or_create()
        },
        || builder().open(),
    )
}

/// The sending side: one per process that publishes on `name`.
pub struct Waker {
    notifier: Notifier<Ipc>,
    /// The event service, named in an error.
    service: String,
}

impl Waker {
    pub fn new(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        Self::on(&event_service(node, name)?, name)
    }

    /// A waker on an event service already made or opened (`served_event`).
    pub fn on(event: &EventFactory, name: &str) -> Result<Self, IpcError> {
        Ok(Self {
            notifier: event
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
        Self::on(&event_service(node, name)?, name)
    }

    /// A listener on an event service already made or opened (`served_event`).
    pub fn on(event: &EventFactory, name: &str) -> Result<Self, IpcError> {
        let listener = event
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
        wait_any(&[self], deadline_ns)
    }

    /// Consumes the wake-ups pending, without waiting: whether there were any.
    fn take(&self) -> Result<bool, IpcError> {
        Ok(self.listener.try_wait(|_| {}).map_err(|e| self.failed(e))? > 0)
    }
}

/// `wait_until` on several listeners at once (a server woken by its clients or by the
/// loop): true once any of them is woken, each one's wake-ups consumed.
pub fn wait_any(listeners: &[&WakeListener], deadline_ns: i64) -> Result<bool, IpcError> {
    const MAX: usize = 4;
    // iceoryx2's event can be left "notified" with its socket empty, when a notify lands
    // while the last wait drained it; later notifies then send nothing. Its own try_wait
    // clears that state, so it comes first (two recvfrom when nothing waits).
    let Some(first) = listeners.first() else {
        return Ok(false);
    };
    let mut woken = false;
    for l in listeners {
        woken |= l.take()?;
    }
    if woken {
        return Ok(true);
    }
    let mut fds = [libc::pollfd {
        fd: -1,
        events: libc::POLLIN,
        revents: 0,
    }; MAX];
    let n = listeners.len().min(MAX);
    for (pfd, l) in fds.iter_mut().zip(listeners) {
        pfd.fd = l.fd;
    }
    loop {
        let remaining = (deadline_ns - steady_rt::now_ns()).max(0);
        let timeout = libc::timespec {
            tv_sec: remaining / 1_000_000_000,
            tv_nsec: remaining % 1_000_000_000,
        };
        for pfd in &mut fds[..n] {
            pfd.revents = 0;
        }
        // SAFETY: `n` valid pollfds and a valid timeout; no signal mask change.
        let rc = unsafe {
            libc::ppoll(
                fds.as_mut_ptr(),
                n as libc::nfds_t,
                &timeout,
                std::ptr::null(),
            )
        };
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() == Some(libc::EINTR) {
                continue;
            }
            return Err(first.failed(e));
        }
        if rc == 0 {
            return Ok(false);
        }
        for l in listeners {
            woken |= l.take()?;
        }
        // A readable socket whose byte another wait already took: wait on.
        if woken {
            return Ok(true);
        }
        if remaining == 0 {
            return Ok(false);
        }
    }
}
