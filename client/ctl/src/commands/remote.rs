//! `steadyctl remote serve`, and the remote client the other subcommands use with
//! --remote.

use crate::cli::{Cli, RemoteCmd, RosNodeArgs};
use crate::error::CtlError;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use steady_ipc::ServiceNames;
use steady_remote::bridge::{self, Options};
use steady_remote::client::Remote;
use steady_remote::endpoint::Endpoint;
use steady_remote::ros2::Ros2Options;

pub fn connect(cli: &Cli) -> Result<Remote, CtlError> {
    let endpoint = Endpoint::parse(cli.remote.as_deref().unwrap_or_default())?;
    Ok(Remote::connect(
        &endpoint,
        &cli.arm,
        cli.tls_dir.as_deref(),
        Duration::from_millis(cli.timeout_ms),
    )?)
}

pub fn remote(cli: &Cli, command: &RemoteCmd) -> Result<(), CtlError> {
    match command {
        RemoteCmd::Serve {
            listen,
            acl,
            allow_commands,
            every_cycle,
            wait,
            ros2,
            node,
            ros2_caller,
        } => {
            if !*ros2 && !ros2_caller.is_empty() {
                return Err(CtlError::CallersNeedRos2);
            }
            let ros2 = ros2_options(cli, *ros2, node, ros2_caller);
            serve(
                cli,
                listen,
                acl,
                (*allow_commands, *every_cycle),
                *wait,
                ros2,
            )
        }
        RemoteCmd::Probe {
            for_s,
            stall,
            ros2,
            node,
        } => {
            let ros2 = ros2_options(cli, *ros2, node, &[]);
            probe(cli, *for_s, *stall, ros2.as_ref())
        }
    }
}

/// The ROS 2 node's options, with --ros2.
fn ros2_options(
    cli: &Cli,
    on: bool,
    node: &RosNodeArgs,
    callers: &[String],
) -> Option<Ros2Options> {
    on.then(|| Ros2Options {
        domain: node.ros_domain,
        namespace: node.namespace.clone(),
        arm: cli.arm.clone(),
        callers: callers.to_vec(),
    })
}

/// One subscriber measured, as one JSON object (for scripts/bench-remote) or a line.
fn probe(cli: &Cli, for_s: f64, stall: bool, ros2: Option<&Ros2Options>) -> Result<(), CtlError> {
    let for_ = steady_rig::args::seconds("--for", for_s)?;
    let remote = connect(cli)?;
    let p = match ros2 {
        Some(o) => steady_remote::probe::probe_ros2(&remote, o, for_)?,
        None => steady_remote::probe::probe(&remote, for_, stall)?,
    };
    let q = |x: f64| p.latency_ns.value_at_quantile(x);
    if cli.json {
        println!(
            "{}",
            serde_json::json!({
                "seconds": p.seconds,
                "cycles": p.cycles,
                "missing": p.missing,
                "reordered": p.reordered,
                "samples": p.samples,
                "bytes": p.bytes,
                "bytes_per_s": p.bytes as f64 / p.seconds,
                "latency_ns": {"p50": q(0.5), "p90": q(0.9), "p99": q(0.99), "max": p.latency_ns.max()},
            })
        );
    } else {
        println!(
            "{} cycles ({} missing, {} out of order), {:.0} kB/s in {} samples; latency p50 {:.0} us, p99 {:.0} us, max {:.0} us",
            p.cycles,
            p.missing,
            p.reordered,
            p.bytes as f64 / p.seconds / 1e3,
            p.samples,
            q(0.5) as f64 / 1e3,
            q(0.99) as f64 / 1e3,
            p.latency_ns.max() as f64 / 1e3
        );
    }
    Ok(())
}

fn serve(
    cli: &Cli,
    listen: &str,
    acl: &Option<std::path::PathBuf>,
    (allow_commands, every_cycle): (bool, bool),
    wait: f64,
    ros2: Option<Ros2Options>,
) -> Result<(), CtlError> {
    let options = Options {
        names: ServiceNames::new(&cli.prefix)?,
        arm: cli.arm.clone(),
        listen: Endpoint::parse(listen)?,
        tls_dir: cli.tls_dir.clone(),
        acl: acl.clone(),
        allow_commands,
        every_cycle,
        timeout: Duration::from_millis(cli.timeout_ms),
        wait_for_daemon: steady_rig::args::seconds("--wait", wait)?,
        ros2,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, Arc::clone(&stop)).map_err(CtlError::Signals)?;
    }
    let ros2_said = match &options.ros2 {
        Some(r) if allow_commands && !r.callers.is_empty() => format!(
            "; a ROS 2 node in {} with services for {}",
            r.namespace,
            r.callers.join(", ")
        ),
        Some(r) => format!("; a ROS 2 node in {}", r.namespace),
        None => String::new(),
    };
    let served = bridge::serve(&options, &stop, || {
        let mode = if allow_commands {
            "commands allowed"
        } else {
            "read-only"
        };
        println!(
            "serving steady/{}/** on {} ({mode}{ros2_said})",
            cli.arm,
            options.listen.zenoh()
        );
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
    })?;
    eprintln!(
        "steadyctl remote: served {} cycles, {} queries, {} of them commands",
        served.cycles, served.queries, served.commands
    );
    Ok(())
}
