//! Background load for `steadyctl bench --load`: ordinary (SCHED_OTHER, unpinned) threads
//! that compete with the RT loops for the caches, the memory bus and the scheduler. They
//! run through the whole bench, bare-loop phases included, so the comparison stays fair.

use crate::RigError;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use steady_ipc::IpcError;
use steady_ipc::iceoryx2::prelude::*;
use steady_ipc::services;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LoadKind {
    None,
    /// One thread per core, each sweeping 64 MiB with read-modify-writes.
    Cpu,
    /// A publisher and a subscriber moving 64 KiB messages over iceoryx2 as fast as they can.
    Ipc,
}

impl LoadKind {
    pub fn name(self) -> &'static str {
        match self {
            LoadKind::None => "none",
            LoadKind::Cpu => "cpu",
            LoadKind::Ipc => "ipc",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            LoadKind::None => "no background load",
            LoadKind::Cpu => {
                "one SCHED_OTHER thread per core, unpinned, each sweeping a 64 MiB buffer (beyond \
                 the last-level cache) with a read-modify-write per cache line"
            }
            LoadKind::Ipc => {
                "a SCHED_OTHER publisher and subscriber, unpinned, moving 64 KiB messages over \
                 a private iceoryx2 service as fast as they can, each message written and read \
                 in full"
            }
        }
    }
}

/// Beyond a server's last-level cache, so the sweep goes to memory.
const SWEEP_BYTES: usize = 64 << 20;
const IPC_BYTES: usize = 64 << 10;
type Block = [u8; IPC_BYTES];

pub struct Load {
    kind: LoadKind,
    stop: Arc<AtomicBool>,
    /// Sweeps (cpu) or messages received (ipc) so far.
    pub work: Arc<AtomicU64>,
    threads: Vec<JoinHandle<Result<(), IpcError>>>,
}

impl Load {
    pub fn start(kind: LoadKind, prefix: &str) -> Result<Self, RigError> {
        let mut load = Self {
            kind,
            stop: Arc::new(AtomicBool::new(false)),
            work: Arc::new(AtomicU64::new(0)),
            threads: Vec::new(),
        };
        match kind {
            LoadKind::None => {}
            LoadKind::Cpu => {
                let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
                for i in 0..cores {
                    let (stop, work) = (Arc::clone(&load.stop), Arc::clone(&load.work));
                    load.spawn(&format!("load-cpu-{i}"), move || {
                        sweep(&stop, &work);
                        Ok(())
                    })?;
                }
            }
            LoadKind::Ipc => {
                let service = format!("{prefix}/bench/load");
                let (stop, work) = (Arc::clone(&load.stop), Arc::clone(&load.work));
                let name = service.clone();
                load.spawn("load-ipc-sub", move || subscribe(&name, &stop, &work))?;
                let stop = Arc::clone(&load.stop);
                load.spawn("load-ipc-pub", move || publish(&service, &stop))?;
            }
        }
        Ok(load)
    }

    fn spawn(
        &mut self,
        name: &str,
        f: impl FnOnce() -> Result<(), IpcError> + Send + 'static,
    ) -> Result<(), RigError> {
        let t = std::thread::Builder::new()
            .name(name.into())
            .spawn(f)
            .map_err(|source| RigError::Thread {
                what: format!("{} load", self.kind.name()),
                source,
            })?;
        self.threads.push(t);
        Ok(())
    }

    /// Stops the threads; an IPC failure inside them is reported here.
    pub fn stop(self) -> Result<u64, RigError> {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads {
            t.join()
                .map_err(|_| RigError::Panicked("a load thread"))??;
        }
        Ok(self.work.load(Ordering::Relaxed))
    }
}

fn sweep(stop: &AtomicBool, work: &AtomicU64) {
    let mut buf = vec![1u64; SWEEP_BYTES / 8];
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    while !stop.load(Ordering::Relaxed) {
        // A 64-byte stride touches every cache line; the xorshift keeps the work real.
        for i in (0..buf.len()).step_by(8) {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            buf[i] = buf[i].wrapping_add(x);
        }
        std::hint::black_box(&buf);
        work.fetch_add(1, Ordering::Relaxed);
    }
}

fn factory(
    node: &Node<services::Ipc>,
    name: &str,
) -> Result<
    steady_ipc::iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        services::Ipc,
        Block,
        (),
    >,
    IpcError,
> {
    node.service_builder(&name.try_into().map_err(IpcError::opening(name))?)
        .publish_subscribe::<Block>()
        .subscriber_max_buffer_size(8)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(IpcError::opening(name))
}

fn publish(name: &str, stop: &AtomicBool) -> Result<(), IpcError> {
    let node = services::node("steadyctl-load-pub")?;
    let publisher = services::publisher(&factory(&node, name)?)?;
    let mut n = 0u8;
    while !stop.load(Ordering::Relaxed) {
        let sample = publisher
            .loan_uninit()
            .map_err(IpcError::loaning("a load block"))?;
        n = n.wrapping_add(1);
        let sent = sample.write_payload([n; IPC_BYTES]).send();
        sent.map_err(IpcError::sending("a load block"))?;
    }
    Ok(())
}

fn subscribe(name: &str, stop: &AtomicBool, work: &AtomicU64) -> Result<(), IpcError> {
    let node = services::node("steadyctl-load-sub")?;
    let subscriber = services::subscriber(&factory(&node, name)?, 8)?;
    while !stop.load(Ordering::Relaxed) {
        let mut any = false;
        while let Some(sample) = subscriber
            .receive()
            .map_err(IpcError::receiving("a load block"))?
        {
            let sum: u64 = sample.payload().iter().map(|&b| u64::from(b)).sum();
            std::hint::black_box(sum);
            work.fetch_add(1, Ordering::Relaxed);
            any = true;
        }
        if !any {
            std::thread::yield_now();
        }
    }
    Ok(())
}
