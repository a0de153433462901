//! The `record`, `export` and `plot` commands: arguments checked, one line (or one JSON
//! object) out.

use crate::error::CtlError;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use steady_ipc::ServiceNames;
use steady_record::{Ended, RecordOptions, RecordSummary};

/// `record`: Foxglove's channels, or with `ros2` (the namespace) a ROS 2 bag.
pub fn record(
    cli: &crate::cli::Cli,
    file: &Path,
    force: bool,
    for_s: Option<f64>,
    wait_s: f64,
    ros2: Option<&str>,
) -> Result<(), CtlError> {
    let duration = for_s
        .map(|s| steady_rig::args::seconds("--for", s))
        .transpose()?;
    let wait_for_daemon = steady_rig::args::seconds("--wait", wait_s)?;
    // The namespace checked before anything is opened or waited for.
    let bag = ros2
        .map(|namespace| steady_ros2::Bag::new(namespace, &cli.arm))
        .transpose()?;
    let format = || -> Box<dyn steady_record::CycleFormat> {
        match &bag {
            Some(bag) => Box::new(bag.clone()),
            None => steady_record::foxglove_format(),
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, Arc::clone(&stop)).map_err(CtlError::Signals)?;
    }
    let options = RecordOptions {
        file,
        force,
        duration,
        wait_for_daemon,
        keep_off_core: None,
        session: ros2
            .map(|namespace| {
                BTreeMap::from([("ros2_namespace".to_string(), namespace.to_string())])
            })
            .unwrap_or_default(),
        format: &format,
    };
    let (summary, ended, rejected) = if cli.remote.is_some() {
        let remote = super::remote::connect(cli)?;
        let mut source =
            steady_remote::record::RelayedCycles::subscribe(&remote, remote_origin(cli))?;
        steady_record::record_from(&mut source, &options, &stop)?
    } else {
        let names = ServiceNames::new(&cli.prefix)?;
        steady_record::record(&names, &options, &stop)?
    };
    if cli.remote.is_some() && summary.dropped_cycles > 0 {
        eprintln!(
            "steadyctl: {} of {} cycles were not relayed: a bridge relays 100 Hz unless served with --every-cycle",
            summary.dropped_cycles,
            summary.last_cycle.saturating_sub(summary.first_cycle) + 1
        );
    }
    match ros2 {
        Some(namespace) => print_bag_summary(&summary, ended, rejected, namespace, cli.json),
        None => print_summary(&summary, ended, rejected, cli.json),
    }
    Ok(())
}

/// `foxglove`: serves until Ctrl-C (the local daemon, or with --remote a bridge's
/// relayed cycles); says where once it listens.
pub fn foxglove(
    cli: &crate::cli::Cli,
    bind: &str,
    port: u16,
    allow_commands: bool,
    wait_s: f64,
) -> Result<(), CtlError> {
    // Before anything is opened: a remote view is read-only.
    if cli.remote.is_some() && allow_commands {
        return Err(CtlError::RemoteFoxgloveCommands);
    }
    let wait = steady_rig::args::seconds("--wait", wait_s)?;
    let stop = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, Arc::clone(&stop)).map_err(CtlError::Signals)?;
    }
    let mode = match (&cli.remote, allow_commands) {
        (Some(endpoint), _) => format!("read-only, from the bridge at {endpoint}, arm {}", cli.arm),
        (None, true) => "commands allowed".to_string(),
        (None, false) => "read-only".to_string(),
    };
    let on_listening = |port| {
        println!(
            "serving ws://{bind}:{port} ({mode}): open it in Foxglove, layout docs/foxglove/steady.json"
        );
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
    };
    let served = if cli.remote.is_some() {
        foxglove_remote(cli, bind, port, wait, &stop, on_listening)?
    } else {
        let options = steady_foxglove::Options {
            names: ServiceNames::new(&cli.prefix)?,
            bind: bind.to_string(),
            port,
            allow_commands,
            timeout: std::time::Duration::from_millis(cli.timeout_ms),
            wait_for_daemon: wait,
        };
        steady_foxglove::serve(&options, &stop, on_listening)?
    };
    eprintln!(
        "steadyctl foxglove: served {} telemetry records ({} of another version refused)",
        served.records, served.rejected
    );
    Ok(())
}

/// The bridge's relayed cycles, served as the local daemon's telemetry is.
fn foxglove_remote(
    cli: &crate::cli::Cli,
    bind: &str,
    port: u16,
    wait: std::time::Duration,
    stop: &AtomicBool,
    on_listening: impl FnOnce(u16),
) -> Result<steady_foxglove::Served, CtlError> {
    let remote = super::remote::connect(cli)?;
    let mut source = steady_remote::record::RelayedCycles::subscribe(&remote, remote_origin(cli))?;
    let options = steady_foxglove::ViewOptions {
        bind: bind.to_string(),
        port,
        wait_for_telemetry: wait,
    };
    Ok(steady_foxglove::serve_from(
        &mut source,
        &options,
        stop,
        on_listening,
    )?)
}

/// A remote source as the summaries and errors name it.
fn remote_origin(cli: &crate::cli::Cli) -> String {
    format!(
        "the bridge at {} (arm {})",
        cli.remote.as_deref().unwrap_or_default(),
        cli.arm
    )
}

/// A ROS 2 bag's summary: said to be one, with its namespace, then as any recording's.
fn print_bag_summary(s: &RecordSummary, ended: Ended, rejected: u64, namespace: &str, json: bool) {
    if json {
        println!(
            "{}",
            json!({"recording": s, "ended": ended, "rejected_messages": rejected,
                   "format": "ros2", "namespace": namespace})
        );
    } else {
        print!(
            "ROS 2 bag (MCAP profile ros2, topics under {namespace}, /tf, /diagnostics, /robot_description): "
        );
        print_summary(s, ended, rejected, false);
    }
}

pub fn print_summary(s: &RecordSummary, ended: Ended, rejected: u64, json: bool) {
    if json {
        println!(
            "{}",
            json!({"recording": s, "ended": ended, "rejected_messages": rejected})
        );
    } else {
        println!(
            "recorded {} cycles ({} to {}), {} dropped, {} messages, {} mode changes, {} fault changes, {:.1} MB to {} ({})",
            s.cycles,
            s.first_cycle,
            s.last_cycle,
            s.dropped_cycles,
            s.messages,
            s.mode_changes,
            s.fault_changes,
            s.bytes as f64 / 1e6,
            s.file.display(),
            match ended {
                Ended::Stopped => "stopped",
                Ended::DurationReached => "--for reached",
                Ended::DaemonShutDown => "the daemon shut down",
                Ended::DaemonSilent => "the daemon went silent",
                Ended::DaemonRestarted => "a new daemon started under the prefix",
            }
        );
    }
}

/// One line on stderr for a file cut off before its summary (a full disk, a crash).
fn note_cut_off(file: &Path) {
    if steady_record::read::is_cut_off(file) {
        eprintln!(
            "steadyctl: {} was cut off before its summary (a full disk or a crash): read up to its last whole chunk, no summary metadata",
            file.display()
        );
    }
}

pub fn export(file: &Path, dir: &Path, json: bool) -> Result<(), CtlError> {
    let written = steady_record::export::export_csv(file, dir)?;
    note_cut_off(file);
    if json {
        let files: BTreeMap<_, _> = written
            .iter()
            .map(|(topic, (path, rows))| (topic, json!({"file": path, "rows": rows})))
            .collect();
        println!("{}", json!({ "csv": files }));
    } else {
        for (topic, (path, rows)) in &written {
            println!("{topic}: {rows} rows -> {}", path.display());
        }
    }
    Ok(())
}

pub fn plot(file: &Path, dir: &Path, json: bool) -> Result<(), CtlError> {
    let written = steady_record::plot::plot(file, dir)?;
    note_cut_off(file);
    if json {
        println!("{}", json!({ "png": written }));
    } else {
        for path in &written {
            println!("{}", path.display());
        }
    }
    Ok(())
}
