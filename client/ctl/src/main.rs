mod commands;
mod status;
mod tools;
mod watch;

use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use steady_ipc::client::Clients;
use steady_ipc::{
    DaemonStatus, RESULT_OK, ServiceNames, daemon_request as dr, plant_request as pr,
};

#[derive(Parser)]
#[command(
    name = "steadyctl",
    version,
    about = "Talk to steadyd and the simulated plant"
)]
struct Cli {
    #[arg(long, global = true, default_value = steady_ipc::DEFAULT_PREFIX)]
    prefix: String,
    /// Print one JSON object.
    #[arg(long, global = true)]
    json: bool,
    /// How long to wait for an answer, ms.
    #[arg(long, global = true, default_value_t = 2000)]
    timeout_ms: u64,
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
enum Trajectory {
    ConcaveSquare,
}

#[derive(Subcommand)]
enum Cmd {
    /// Mode, pHRI, set-point, position, learned force, faults, timing.
    Status,
    /// pHRI on (move the tool by hand) or off (hold where it is).
    Phri { state: OnOff },
    /// Hold the current pose.
    Hold,
    /// Clear a latched fault: the daemon re-anchors at the measured pose and holds there.
    Reset,
    /// Move the set-point, smoothly over --over seconds.
    Setpoint {
        #[arg(value_parser = parse_vector, allow_hyphen_values = true)]
        x: [f64; 3],
        #[arg(long, default_value_t = 1.0)]
        over: f64,
    },
    /// Track a trajectory.
    Track {
        trajectory: Trajectory,
        #[arg(long, default_value_t = 0.02)]
        radius: f64,
        #[arg(long, default_value_t = std::f64::consts::TAU)]
        period: f64,
    },
    /// Learning on|off|reset, or save/load the learned term of a tool.
    Learn {
        action: String,
        name: Option<String>,
    },
    /// Change gains: km=V dm=V eta=V gamma=V t_it=V.
    Set { assignments: Vec<String> },
    /// Simulation: attach KG (total payload) or detach.
    Payload {
        action: String,
        #[arg(allow_hyphen_values = true)]
        kg: Option<f64>,
    },
    /// Simulation: push the tool with a force (N) for --for seconds.
    Push {
        #[arg(value_parser = parse_vector, allow_hyphen_values = true)]
        force: [f64; 3],
        #[arg(long = "for", default_value_t = 1.0)]
        for_s: f64,
    },
    /// A live terminal view; keys p (pHRI on/off), h (hold), q (quit).
    Watch {
        /// Print one frame as text and exit (for scripts and tests).
        #[arg(long)]
        once: bool,
    },
    /// The daemon's (or the plant's) timing histograms: p50 to p99.99, max and counts.
    Stats {
        /// The plant loop's figures instead of the daemon's.
        #[arg(long)]
        plant: bool,
        /// Clear the histograms after reading them.
        #[arg(long)]
        reset: bool,
        /// Have the daemon write them to FILE in HdrHistogram's interval-log format.
        #[arg(long)]
        hdr: Option<PathBuf>,
    },
    /// Launch the simulated plant and steadyd, pinned, and supervise them.
    Up {
        #[arg(long, default_value = "sim")]
        plant: String,
        #[arg(long, default_value = "free")]
        clock: String,
        #[arg(long, default_value_t = 1)]
        daemon_core: usize,
        #[arg(long, default_value_t = 0)]
        plant_core: usize,
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Timing: steadyd and the plant pinned for --seconds, against the OS limit (a bare
    /// clock_nanosleep loop on the daemon's core and priority) before and after.
    Bench {
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
        /// Each baseline run (bare loop without and with PM QoS, cyclictest), before and
        /// after (default: a sixth of --seconds).
        #[arg(long)]
        bare_seconds: Option<f64>,
        /// What starts the daemon's cycles: the plant's sample (event, steadyd's default)
        /// or a timer phase-locked to it, to compare the two.
        #[arg(long, value_enum, default_value_t = steady_rig::bench::SyncArg::Event)]
        sync: steady_rig::bench::SyncArg,
        #[arg(long, value_enum, default_value_t = steady_rig::bench::load::LoadKind::None)]
        load: steady_rig::bench::load::LoadKind,
        /// Write HdrHistogram logs, percentiles.csv, PNG plots and bench.json here.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, default_value_t = 1)]
        daemon_core: usize,
        #[arg(long, default_value_t = 0)]
        plant_core: usize,
        /// SCHED_FIFO priority of the daemon's RT thread, the plant's loop and the bare loop.
        #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
        priority: i32,
    },
    /// Reliability: daemon and plant free-running under random commands, payloads, pushes
    /// and injected plant crashes; checks faults, RSS, RT allocations and NaN (exit 1 if not).
    Soak {
        #[arg(long, default_value_t = 1800.0)]
        seconds: f64,
        #[arg(long, default_value = "runs/soak")]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Kill the plant and start a new one this often, s (0: never).
        #[arg(long, default_value_t = 300.0)]
        kill_plant_every: f64,
    },
    /// Record every cycle of the daemon's telemetry to MCAP (for Foxglove), until Ctrl-C,
    /// --for seconds, or the daemon stops.
    Record {
        file: PathBuf,
        #[arg(long = "for")]
        for_s: Option<f64>,
        /// How long to wait for the daemon's first cycle, s.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
    },
    /// A recording as CSV: one file per channel in --csv DIR.
    Export {
        file: PathBuf,
        #[arg(long)]
        csv: PathBuf,
    },
    /// A recording as PNGs in --out DIR: position against set-point, learning, torques,
    /// timing.
    Plot {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// The scripted session of the paper's use, with a summary and a run folder.
    Demo {
        #[arg(long, default_value = "runs/demo")]
        out: PathBuf,
    },
}

fn parse_vector(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != 3 {
        return Err(format!("'{s}' needs three comma-separated numbers"));
    }
    Ok([v[0], v[1], v[2]])
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.to_string();
            eprintln!(
                "steadyctl: {}",
                text.lines()
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("steadyctl: {e}");
            ExitCode::FAILURE
        }
    }
}

fn connect(cli: &Cli) -> Result<Clients, String> {
    let names = ServiceNames::new(&cli.prefix).map_err(|e| e.to_string())?;
    Clients::new(&names, Duration::from_millis(cli.timeout_ms)).map_err(|e| e.to_string())
}

/// Prints the daemon's answer; a rejection is the error.
fn report(cli: &Cli, s: DaemonStatus, done: &str) -> Result<(), String> {
    if s.result != RESULT_OK {
        return Err(format!("refused: {}", s.reason.text()));
    }
    if cli.json {
        println!("{}", status::to_json(&s));
    } else if done.is_empty() {
        println!("{}", status::to_text(&s));
    } else {
        println!("{done}");
    }
    Ok(())
}

fn run(cli: Cli) -> Result<(), String> {
    let nan = f64::NAN;
    match &cli.command {
        Cmd::Up {
            plant,
            clock,
            daemon_core,
            plant_core,
            config,
        } => {
            if plant != "sim" {
                return Err(format!("--plant {plant}: only 'sim' exists yet"));
            }
            if clock != "free" && clock != "lockstep" {
                return Err(format!("--clock {clock}: use free or lockstep"));
            }
            return up(&cli, clock, *daemon_core, *plant_core, config.clone());
        }
        Cmd::Demo { out } => return steady_rig::demo::run(&cli.prefix, out, cli.json),
        Cmd::Record { file, for_s, wait } => {
            return commands::recording::record(&cli.prefix, file, *for_s, *wait, cli.json);
        }
        Cmd::Export { file, csv } => return commands::recording::export(file, csv, cli.json),
        Cmd::Plot { file, out } => return commands::recording::plot(file, out, cli.json),
        Cmd::Soak {
            seconds,
            out,
            seed,
            kill_plant_every,
        } => {
            let passed = steady_rig::soak::run(&steady_rig::soak::Options {
                prefix: cli.prefix.clone(),
                seconds: *seconds,
                out: out.clone(),
                seed: *seed,
                kill_plant_every_s: *kill_plant_every,
                json: cli.json,
            })?;
            return if passed {
                Ok(())
            } else {
                Err("the soak failed a check (see soak.json)".into())
            };
        }
        Cmd::Bench {
            seconds,
            bare_seconds,
            sync,
            load,
            out,
            daemon_core,
            plant_core,
            priority,
        } => {
            return steady_rig::bench::run(&steady_rig::bench::Options {
                prefix: cli.prefix.clone(),
                seconds: *seconds,
                bare_seconds: *bare_seconds,
                sync: *sync,
                load: *load,
                out: out.clone(),
                daemon_core: *daemon_core,
                plant_core: *plant_core,
                priority: *priority,
                json: cli.json,
            });
        }
        _ => {}
    }
    let c = connect(&cli)?;
    let daemon = |kind, v| c.daemon(kind, v).map_err(|e| e.to_string());
    match &cli.command {
        Cmd::Status => report(&cli, daemon(dr::STATUS, [0.0; 6])?, ""),
        Cmd::Phri { state: OnOff::On } => report(
            &cli,
            daemon(dr::PHRI_ON, [0.0; 6])?,
            "pHRI on: move the tool by hand",
        ),
        Cmd::Phri { state: OnOff::Off } => report(
            &cli,
            daemon(dr::PHRI_OFF, [0.0; 6])?,
            "pHRI off: holding the pose at the switch",
        ),
        Cmd::Hold => report(
            &cli,
            daemon(dr::HOLD, [0.0; 6])?,
            "holding the current pose",
        ),
        Cmd::Reset => report(
            &cli,
            daemon(dr::RESET_FAULT, [0.0; 6])?,
            "fault cleared: re-anchored at the measured pose, holding",
        ),
        Cmd::Setpoint { x, over } => report(
            &cli,
            daemon(dr::SET_POINT, [x[0], x[1], x[2], *over, 0.0, 0.0])?,
            "set-point moving",
        ),
        Cmd::Track {
            trajectory: Trajectory::ConcaveSquare,
            radius,
            period,
        } => report(
            &cli,
            daemon(
                dr::TRACK_CONCAVE_SQUARE,
                [*radius, *period, 0.0, 0.0, 0.0, 0.0],
            )?,
            "tracking the concave square",
        ),
        Cmd::Learn { action, name } => match (action.as_str(), name) {
            ("on", None) => report(&cli, daemon(dr::LEARN_ON, [0.0; 6])?, "learning on"),
            ("off", None) => report(
                &cli,
                daemon(dr::LEARN_OFF, [0.0; 6])?,
                "learning off: u frozen",
            ),
            ("reset", None) => report(
                &cli,
                daemon(dr::LEARN_RESET, [0.0; 6])?,
                "learned force reset to zero",
            ),
            ("save", Some(n)) => {
                tools::check_name(n)?;
                let s = daemon(dr::STATUS, [0.0; 6])?;
                let path = tools::save(n, s.learned_force_n)?;
                if cli.json {
                    println!(
                        "{}",
                        json!({"saved": n, "path": path, "learned_force_n": s.learned_force_n})
                    );
                } else {
                    println!(
                        "saved tool '{n}' (u_y {:.4} N) to {}",
                        s.learned_force_n[1],
                        path.display()
                    );
                }
                Ok(())
            }
            ("load", Some(n)) => {
                let u = tools::load(n)?;
                report(
                    &cli,
                    daemon(dr::LEARN_LOAD, [u[0], u[1], u[2], 0.0, 0.0, 0.0])?,
                    &format!("loaded tool '{n}' (u_y {:.4} N)", u[1]),
                )
            }
            (a, _) => Err(format!(
                "learn {a}: use on, off, reset, save NAME or load NAME"
            )),
        },
        Cmd::Set { assignments } => {
            let mut v = [nan; 6];
            if assignments.is_empty() {
                return Err("set needs km=V, dm=V, eta=V, gamma=V or t_it=V".into());
            }
            for a in assignments {
                let (k, x) = a.split_once('=').ok_or(format!("'{a}' is not key=value"))?;
                let x: f64 = x.parse().map_err(|_| format!("'{x}' is not a number"))?;
                let slot = match k {
                    "km" => 0,
                    "dm" => 1,
                    "eta" => 2,
                    "gamma" => 3,
                    "t_it" => 4,
                    other => {
                        return Err(format!(
                            "unknown gain '{other}': use km, dm, eta, gamma, t_it"
                        ));
                    }
                };
                v[slot] = x;
            }
            report(
                &cli,
                daemon(dr::SET_GAINS, v)?,
                "gains applied at the next cycle",
            )
        }
        Cmd::Payload { action, kg } => {
            let request = match (action.as_str(), kg) {
                ("attach", Some(kg)) => (pr::ATTACH_PAYLOAD, [*kg, 0.0, 0.0, 0.0, 0.0, 0.0]),
                ("detach", None) => (pr::DETACH_PAYLOAD, [0.0; 6]),
                (a, _) => return Err(format!("payload {a}: use 'attach KG' or 'detach'")),
            };
            plant(&cli, &c, request)
        }
        Cmd::Push { force, for_s } => plant(
            &cli,
            &c,
            (pr::PUSH, [force[0], force[1], force[2], *for_s, 0.0, 0.0]),
        ),
        Cmd::Watch { once: true } if cli.json => report(&cli, daemon(dr::STATUS, [0.0; 6])?, ""),
        Cmd::Watch { once: true } => {
            print!("{}", watch::snapshot(&c, 110, 16)?);
            Ok(())
        }
        Cmd::Watch { once: false } => {
            let mut terminal =
                ratatui::try_init().map_err(|e| format!("cannot open the terminal: {e}"))?;
            let result = watch::run(&mut terminal, &c);
            ratatui::restore();
            result
        }
        Cmd::Stats { plant, reset, hdr } => {
            // The other process writes the file, so give it an absolute path.
            let hdr = match hdr {
                Some(p) if p.is_absolute() => Some(p.clone()),
                Some(p) => Some(std::env::current_dir().map_err(|e| e.to_string())?.join(p)),
                None => None,
            };
            let path = hdr.as_ref().map(|p| p.display().to_string());
            if path.as_ref().is_some_and(|p| p.len() > 119) {
                return Err("--hdr path is longer than 119 bytes".into());
            }
            let st = if *plant {
                c.plant_stats(*reset, path.as_deref())
            } else {
                c.stats(*reset, path.as_deref())
            }
            .map_err(|e| e.to_string())?;
            if st.result != RESULT_OK {
                return Err(format!("refused: {}", st.reason.text()));
            }
            print_stats(&cli, &st, path.as_deref());
            Ok(())
        }
        Cmd::Up { .. }
        | Cmd::Demo { .. }
        | Cmd::Bench { .. }
        | Cmd::Soak { .. }
        | Cmd::Record { .. }
        | Cmd::Export { .. }
        | Cmd::Plot { .. } => {
            unreachable!("handled above")
        }
    }
}

fn print_stats(cli: &Cli, s: &steady_ipc::LoopStats, hdr: Option<&str>) {
    let figures = [
        ("wake_latency", &s.wake_latency),
        ("compute", &s.compute),
        ("step", &s.step),
        ("sensor_to_actuator", &s.sensor_to_actuator),
        ("period", &s.period),
    ];
    if cli.json {
        let mut obj = serde_json::Map::new();
        for (name, p) in figures {
            obj.insert(name.into(), steady_rig::bench::report::percentiles_json(p));
        }
        obj.insert("cycles".into(), json!(s.cycles));
        obj.insert("overruns".into(), json!(s.overruns));
        obj.insert("stale_cycles".into(), json!(s.stale_cycles));
        obj.insert("dropped_records".into(), json!(s.dropped_records));
        obj.insert(
            "rt_system_allocations".into(),
            json!(s.rt_system_allocations),
        );
        obj.insert("rt_pool_allocations".into(), json!(s.rt_pool_allocations));
        obj.insert("hdr_file".into(), json!(hdr));
        println!("{}", serde_json::Value::Object(obj));
        return;
    }
    println!(
        "{:<20}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
        "figure [us]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    for (name, p) in figures {
        let us = |v: i64| format!("{:.1}", v as f64 / 1e3);
        println!(
            "{:<20}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
            name,
            p.count,
            us(p.p50),
            us(p.p90),
            us(p.p99),
            us(p.p999),
            us(p.p9999),
            us(p.max)
        );
    }
    println!(
        "cycles {}, overruns {}, stale cycles {}, dropped records {}",
        s.cycles, s.overruns, s.stale_cycles, s.dropped_records
    );
    if s.rt_pool_allocations > 0 || s.rt_system_allocations > 0 {
        println!(
            "RT thread since warm-up: {} blocks from its pool, {} calls into the system allocator",
            s.rt_pool_allocations, s.rt_system_allocations
        );
    }
    if let Some(h) = hdr {
        println!("histograms written to {h}");
    }
}

/// Simulation events go to the plant, and only to a simulated one.
fn plant(cli: &Cli, c: &Clients, (kind, values): (u32, [f64; 6])) -> Result<(), String> {
    let s = c.plant(pr::STATUS, [0.0; 6]).map_err(|e| e.to_string())?;
    if s.backend != 1 {
        return Err("the plant is hardware: payloads and pushes exist only in simulation".into());
    }
    let r = c.plant(kind, values).map_err(|e| e.to_string())?;
    if r.result != RESULT_OK {
        return Err(format!("refused: {}", r.reason.text()));
    }
    if cli.json {
        println!(
            "{}",
            json!({"ok": true, "payload_kg": r.payload_kg, "x_m": r.x_m})
        );
    } else {
        println!("done: payload {:.1} g", r.payload_kg * 1e3);
    }
    Ok(())
}

fn up(
    cli: &Cli,
    clock: &str,
    daemon_core: usize,
    plant_core: usize,
    config: Option<PathBuf>,
) -> Result<(), String> {
    ServiceNames::new(&cli.prefix).map_err(|e| e.to_string())?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, std::sync::Arc::clone(&stop)).map_err(|e| e.to_string())?;
    }
    let launch = steady_rig::launcher::Launch {
        prefix: cli.prefix.clone(),
        clock: clock.into(),
        daemon_core: Some(daemon_core),
        plant_core: Some(plant_core),
        config,
        priority: None,
        quiet: false,
        log_dir: None,
        plant_args: Vec::new(),
    };
    let mut children = launch.start()?;
    eprintln!(
        "steadyctl: plant and daemon up under prefix '{}'; Ctrl-C stops both",
        cli.prefix
    );
    loop {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            children.stop();
            eprintln!("steadyctl: stopped both");
            return Ok(());
        }
        if let Some(why) = children.died() {
            children.stop();
            return Err(format!("{why}; stopped the other"));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
