//! steadyd from its configuration to its exit: resolve and check everything, claim the
//! prefix, lock memory and hold PM QoS, start the service thread, then the RT thread, and
//! report how the run went. One line for each thing refused on the way.

use crate::config::{Config, Timing};
use crate::error::DaemonError;
use crate::link::{FromRt, ToRt};
use crate::rt::{self, Queues, RtConfig, RtSummary};
use crate::sample_source::Sync;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_control::cycle::CycleConfig;
use steady_control::{SetPoint, StandardReference};
use steady_ipc::ServiceNames;
use steady_ipc::files::OutputDir;
use steady_ipc::services::InstanceLock;

/// The service thread's nice value: CFS gives it about nine times an ordinary thread's
/// share of a busy core, never more than it asks for.
const SERVICE_NICE: i32 = -10;
/// How long a lockstep cycle waits for the sample answering its command.
const LOCKSTEP_WAIT_NS: i64 = 50_000_000;

pub struct Options {
    pub config: Config,
    pub prefix: String,
    pub lockstep: bool,
    /// Lockstep only: run as fast as the plant answers.
    pub no_pacing: bool,
}

pub fn run(o: Options) -> Result<(), DaemonError> {
    let plan = plan(o)?;
    // Before any thread starts: two daemons must never drive one plant. Held to the end.
    let _instance = claim_instance(&plan.names)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(DaemonError::Signals)?;
    }
    // Process-wide, before any thread maps its ports, so that no page faults come later.
    let memory_locked = steady_rt::demand_right(
        plan.timing.profile,
        "steadyd",
        "mlockall",
        "memory is not locked",
        steady_rt::lock_memory(),
    )?;
    // Held until the process ends: the kernel drops the request when the file closes.
    let pm_qos = plan.timing.cpu_dma_latency_us.and_then(hold_pm_qos);
    say_how(&plan, pm_qos.as_ref());
    let rights = Rights {
        profile: plan.timing.profile,
        memory_locked,
    };
    let summary = run_threads(plan, rights, stop)?;
    drop(pm_qos);
    report(&summary);
    Ok(())
}

/// Everything the options ask for, resolved and checked before anything is claimed.
struct Plan {
    config: Config,
    names: ServiceNames,
    timing: Timing,
    sync: Sync,
    cycle: CycleConfig,
    folders: Folders,
    view: Option<crate::view::View>,
}

fn plan(o: Options) -> Result<Plan, DaemonError> {
    let config = o.config;
    if let Some(core) = config.core
        && !steady_rt::core_exists(core)
    {
        return Err(DaemonError::NoSuchCore(core));
    }
    if o.no_pacing && !o.lockstep {
        return Err(DaemonError::NoPacingWhileFree);
    }
    let names = ServiceNames::new(&o.prefix)?;
    steady_rt::check_priority("priority", config.priority)?;
    let timing = timing(&config, o.lockstep)?;
    let sync = match (o.lockstep, timing.phase_offset_ns) {
        (true, _) => Sync::Lockstep {
            pacing: !o.no_pacing,
            wait_ns: LOCKSTEP_WAIT_NS,
        },
        (false, None) => Sync::Event,
        (false, Some(offset_ns)) => Sync::Phase { offset_ns },
    };
    let controller = config.controller()?;
    let cycle = CycleConfig {
        reference: StandardReference::SetPoint(SetPoint(config.set_point_m.into())),
        pinned_calibration_id: config.plant.pinned_calibration_id()?,
        stale_timeout_ns: (timing.stale_timeout_ms * 1e6).round() as i64,
        safety: config.safety.limits()?,
        limits: config.limits,
        ..CycleConfig::steadyd(controller, o.lockstep)
    };
    // Refused here, before any thread starts, rather than on the RT thread.
    steady_control::cycle::ControlCycle::new(cycle)?;
    // A folder that cannot be written fails now, not at the first fault.
    let folders = Folders {
        blackbox: OutputDir::prepare("blackbox_dir", &config.blackbox_dir)?,
        hdr: OutputDir::prepare("hdr_dir", &config.hdr_dir)?,
    };
    let view = config
        .view_root
        .as_deref()
        .map(crate::view::View::prepare)
        .transpose()?;
    Ok(Plan {
        config,
        names,
        timing,
        sync,
        cycle,
        folders,
        view,
    })
}

fn claim_instance(names: &ServiceNames) -> Result<InstanceLock, DaemonError> {
    let instance = steady_ipc::services::claim_instance(names, "steadyd")?;
    if instance.dead_nodes_cleaned > 0 {
        eprintln!(
            "steadyd: removed the stale iceoryx2 resources of {} dead process node(s)",
            instance.dead_nodes_cleaned
        );
    }
    Ok(instance)
}

fn hold_pm_qos(us: u32) -> Option<steady_rt::PmQosGuard> {
    match steady_rt::hold_cpu_dma_latency(us) {
        Ok(guard) => Some(guard),
        Err(e) => {
            eprintln!("steadyd: PM QoS refused: {e}");
            None
        }
    }
}

/// The run's timing and the view, one line each.
fn say_how(plan: &Plan, pm_qos: Option<&steady_rt::PmQosGuard>) {
    eprintln!(
        "steadyd: timing profile {} (stale fault after {} ms without a sample); {}; cpu_dma_latency {}",
        plan.timing.profile,
        plan.timing.stale_timeout_ms,
        describe(plan.sync),
        pm_qos.map_or("not held".to_string(), |g| format!(
            "held at {} us",
            g.latency_us
        ))
    );
    if let Some(view) = &plan.view {
        eprintln!(
            "steadyd: telemetry relayed read-only into {}",
            view.path().display()
        );
    }
}

fn timing(config: &Config, lockstep: bool) -> Result<Timing, DaemonError> {
    let mut timing = config.timing.resolve(config.period_s() * 1e3)?;
    if lockstep {
        // Not real time: each cycle waits up to 50 ms for its answer.
        timing.stale_timeout_ms = timing
            .stale_timeout_ms
            .max(steady_rt::TimingProfile::LOCKSTEP_TIMEOUT_MS);
    }
    Ok(timing)
}

fn describe(sync: Sync) -> String {
    match sync {
        Sync::Event => "each cycle starts on the plant's sample".to_string(),
        Sync::Phase { offset_ns } => format!(
            "each cycle phase-locked to the plant's sample + {} us",
            offset_ns / 1000
        ),
        Sync::Lockstep { .. } => "lockstep".to_string(),
    }
}

fn spawn<T: Send + 'static>(
    thread: &'static str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<std::thread::JoinHandle<T>, DaemonError> {
    std::thread::Builder::new()
        .name(format!("steadyd-{thread}"))
        .spawn(f)
        .map_err(|e| DaemonError::Thread {
            thread,
            reason: e.to_string(),
        })
}

/// This run's session: random and nonzero, in every DacCommand, so that a plant applies
/// one daemon's commands only (docs/ipc.md, "One writer per plant"). From getrandom; if
/// the kernel refuses, the clock and the pid mixed (splitmix64), still unique per start.
pub fn session_id() -> u64 {
    let mut bytes = [0u8; 8];
    // SAFETY: a buffer of the length passed.
    let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
    let drawn = u64::from_ne_bytes(bytes);
    if n == bytes.len() as isize && drawn != 0 {
        return drawn;
    }
    let seed = steady_rt::now_ns() as u64 ^ (u64::from(std::process::id()) << 32);
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (z ^ (z >> 31)).max(1)
}

/// The folders steadyd writes into, checked at start.
struct Folders {
    blackbox: OutputDir,
    hdr: OutputDir,
}

/// What the OS granted, and what a refusal means (the timing profile).
struct Rights {
    profile: steady_rt::TimingProfile,
    memory_locked: bool,
}

/// The link thread first, its ports open and the client services serving, then the RT
/// thread; both joined.
fn run_threads(
    plan: Plan,
    rights: Rights,
    stop: Arc<AtomicBool>,
) -> Result<RtSummary, DaemonError> {
    let rt_done = Arc::new(AtomicBool::new(false));
    let (queues, to_rt, from_rt) = queues(plan.cycle.pinned_calibration_id);
    let link = start_link(&plan, to_rt, from_rt, &stop, &rt_done)?;
    let rt = start_rt(plan, rights, queues, stop)?;
    let summary = rt.join().map_err(|_| DaemonError::Panicked("RT"));
    // Release: the link thread that sees it sees all the RT thread queued.
    rt_done.store(true, Ordering::Release);
    let link = link.join().map_err(|_| DaemonError::Panicked("link"));
    let link = link?;
    let summary = summary??;
    link?;
    Ok(summary)
}

/// The wait-free queues between the RT thread and the link thread: the RT thread's ends,
/// and the link thread's.
fn queues(pinned_calibration_id: Option<u64>) -> (Queues, ToRt, FromRt) {
    let (cmd_tx, cmd_rx) = rtrb::RingBuffer::new(crate::link::PENDING);
    let (reply_tx, reply_rx) = rtrb::RingBuffer::new(crate::link::PENDING);
    let (out_tx, out_rx) = rtrb::RingBuffer::new(8192);
    // Ten seconds of cycle timings: the link thread drains it every millisecond.
    let (timing_tx, timing_rx) = rtrb::RingBuffer::new(10_000);
    let (blackbox_tx, blackbox_rx) = rtrb::RingBuffer::new(4 * crate::blackbox::CYCLES);
    let (calibration_tx, calibration_rx) = rtrb::RingBuffer::new(8);
    let rt = Queues {
        commands: cmd_rx,
        calibrations: calibration_rx,
        out: out_tx,
        replies: reply_tx,
        timings: timing_tx,
        blackbox: blackbox_tx,
    };
    let to_rt = ToRt {
        commands: cmd_tx,
        calibrations: calibration_tx,
        pinned_calibration_id,
    };
    let from_rt = FromRt {
        outbound: out_rx,
        replies: reply_rx,
        timings: timing_rx,
        cycles: blackbox_rx,
    };
    (rt, to_rt, from_rt)
}

type Thread<T> = std::thread::JoinHandle<Result<T, DaemonError>>;

/// Returns once the link thread is set up; if that failed, its error is the one to report.
fn start_link(
    plan: &Plan,
    to_rt: ToRt,
    from_rt: FromRt,
    stop: &Arc<AtomicBool>,
    rt_done: &Arc<AtomicBool>,
) -> Result<Thread<()>, DaemonError> {
    // Its own low-priority thread: formatting and writing a file never delays a reply.
    let blackbox = crate::blackbox::Writer::start(plan.folders.blackbox.clone(), plan.config.core)
        .map_err(|e| DaemonError::Thread {
            thread: "blackbox",
            reason: e.to_string(),
        })?;
    let outputs = crate::link::Outputs {
        blackbox,
        gate: gate(plan),
    };
    let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
    let (names, stop, rt_done) = (plan.names.clone(), Arc::clone(stop), Arc::clone(rt_done));
    let rt_core = plan.config.core;
    let link = spawn("link", move || {
        keep_link_off_the_loop(rt_core);
        crate::link::run(names, to_rt, from_rt, outputs, stop, rt_done, ready_tx)
    })?;
    if ready_rx.recv().is_err() {
        return Err(match link.join() {
            Ok(Err(e)) => e,
            _ => DaemonError::ServiceNotReady,
        });
    }
    Ok(link)
}

/// The client services' process, with the prefix, the histogram folder and the view.
fn gate(plan: &Plan) -> steady_ipc::gate::Gate {
    let mut args: Vec<std::ffi::OsString> = vec![
        "--prefix".into(),
        plan.names.prefix.clone().into(),
        "--hdr-dir".into(),
        plan.folders.hdr.path().into(),
    ];
    if let Some(view) = &plan.view {
        args.extend(["--view-root".into(), view.path().into()]);
    }
    steady_ipc::gate::Gate::new(steady_ipc::gate::GateSpec {
        who: "steadyd",
        args,
    })
}

fn keep_link_off_the_loop(rt_core: Option<usize>) {
    // The RT core is the RT thread's alone (the client services, started from this
    // thread, inherit its cores and its nice value).
    if let Some(core) = rt_core
        && !steady_rt::keep_off_core(core)
    {
        eprintln!("steadyd: could not keep the link thread off core {core}");
    }
    // Ahead of the host's ordinary work (a build, a browser): this thread drains the RT
    // thread's queues (the black box, the timings), and the client services answer
    // commands.
    if !steady_rt::set_thread_nice(SERVICE_NICE) {
        eprintln!(
            "steadyd: the link thread and the client services run at nice 0, not {SERVICE_NICE} (CAP_SYS_NICE refused): a loaded host may delay their replies"
        );
    }
}

/// The RT thread, pinned and SCHED_FIFO where the OS grants it.
fn start_rt(
    plan: Plan,
    rights: Rights,
    queues: Queues,
    stop: Arc<AtomicBool>,
) -> Result<Thread<RtSummary>, DaemonError> {
    let Plan {
        config,
        names,
        sync,
        cycle,
        ..
    } = plan;
    let (core, priority, telemetry_every) = (config.core, config.priority, config.telemetry_every);
    let session_id = session_id();
    spawn("rt", move || {
        if let Some(core) = core
            && !steady_rt::pin_to_core(core)
        {
            eprintln!("steadyd: could not pin the RT thread to core {core}");
        }
        let sched_fifo = steady_rt::demand_right(
            rights.profile,
            "steadyd",
            &format!("SCHED_FIFO {priority}"),
            "running SCHED_OTHER",
            steady_rt::set_fifo_priority(priority),
        )?;
        let cfg = RtConfig {
            cycle,
            names,
            sync,
            telemetry_every,
            sched_fifo,
            memory_locked: rights.memory_locked,
            session_id,
        };
        rt::run(cfg, queues, stop)
    })
}

fn report(summary: &RtSummary) {
    let w = steady_ipc::timing::percentiles(&summary.timing.wake_latency);
    let c = steady_ipc::timing::percentiles(&summary.timing.compute);
    eprintln!(
        "steadyd: RT thread allocations after warm-up: {} in project code, {} inside iceoryx2 calls, over {} cycles; {} from the RT pool, {} calls into the system allocator",
        summary.project_allocations,
        summary.ipc_allocations,
        summary.measured_cycles,
        summary.pool_allocations,
        summary.system_allocator_calls
    );
    eprintln!(
        "steadyd: stopped after {} cycles; {} overruns, {} stale samples; wake latency p50 {} ns p99 {} ns max {} ns; compute p50 {} ns p99 {} ns; final command {}",
        summary.cycles,
        summary.overruns,
        summary.stale_samples,
        w.p50,
        w.p99,
        w.max,
        c.p50,
        c.p99,
        if summary.final_command_zero {
            "zero torque"
        } else {
            "NOT zero"
        }
    );
}

#[cfg(test)]
mod tests {
    #[test]
    fn each_start_draws_its_own_nonzero_session() {
        let ids: std::collections::BTreeSet<u64> = (0..64).map(|_| super::session_id()).collect();
        assert_eq!(ids.len(), 64);
        assert!(!ids.contains(&0));
    }
}
