//! The command line (names and JSON keys are a public interface: keep them).

use crate::error::LabError;
use crate::scenario::{Learner, Observer, Scenario, Task};
use clap::{Args, Parser, Subcommand, ValueEnum};
use nalgebra::Vector3;
use std::path::PathBuf;
use steady_control::safety::SafetyLimits;
use steady_control::{ImpedanceGains, VelocityEstimation};

#[derive(Debug, Parser)]
#[command(
    name = "steady-lab",
    version,
    about = "The Git-impedance controller against the PHANTOM model, faster than real time"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Kinematics and dynamics at one configuration.
    Model(ModelArgs),
    /// Simulate one scenario.
    Run(RunArgs),
    /// Run every simulation of the paper and write figures, CSVs and report.md.
    Reproduce(ReproduceArgs),
    /// Evaluate the paper's sufficient convergence condition over the workspace.
    Certify(CertifyArgs),
}

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Joint angles, rad.
    #[arg(long, value_parser = steady_cli::parse_vector::<Vector3<f64>>, allow_hyphen_values = true)]
    pub q: Vector3<f64>,
    /// Joint velocities, rad/s.
    #[arg(long, value_parser = steady_cli::parse_vector::<Vector3<f64>>, allow_hyphen_values = true)]
    pub qd: Option<Vector3<f64>>,
    /// Point payload at the end effector, kg.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub payload: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioArg {
    Setpoint,
    Track,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LearnerArg {
    Git,
    Deluca,
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObserverArg {
    None,
    Ndob,
}

/// How joint velocity is estimated from encoder counts (with --encoder).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VelocityArg {
    /// steadyd's default (docs/control.md, "Velocity from encoder counts").
    Default,
    /// Backward difference through a first-order low-pass (--velocity-hz: its cutoff).
    LowPass,
    /// First-order adaptive windowing (--foaw-window: the longest window, samples).
    Foaw,
    /// The model-based observer (--velocity-hz, --interaction-hz, --tracking-hz: its
    /// bandwidths).
    Observer,
}

/// The desired velocity during the start-up interpolation (12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StartupVelocityArg {
    /// (12) as printed: xdot_d scaled by t / t1 (0 for a set-point while x_d moves).
    Scaled,
    /// The derivative of the interpolated x_d, so the damping follows the ramp.
    Interpolated,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// Table I, simulations: Km = 38.44, Dm = 12.40.
    Simulation,
    /// Table I, experiments: Km = 7.29, Dm = 5.40.
    Experiment,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[arg(long, value_enum)]
    pub scenario: ScenarioArg,
    /// Payload at the end effector, kg (attached at --attach-at, else from the start).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub payload: f64,
    #[arg(long, allow_hyphen_values = true)]
    pub attach_at: Option<f64>,
    #[arg(long, value_enum, default_value_t = LearnerArg::Git)]
    pub learner: LearnerArg,
    #[arg(long, value_enum, default_value_t = ObserverArg::None)]
    pub observer: ObserverArg,
    /// Learning rate per update (0.001 per 1 ms sample by default).
    #[arg(long, allow_hyphen_values = true)]
    pub eta: Option<f64>,
    /// Iteration period T_it, s (one sample by default).
    #[arg(long, allow_hyphen_values = true)]
    pub t_it: Option<f64>,
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub gamma: f64,
    /// Stiffness Km, N/m (isotropic).
    #[arg(long, allow_hyphen_values = true)]
    pub km: Option<f64>,
    /// Damping Dm, N s/m (isotropic).
    #[arg(long, allow_hyphen_values = true)]
    pub dm: Option<f64>,
    #[arg(long, value_parser = steady_cli::parse_vector::<Vector3<f64>>, allow_hyphen_values = true)]
    pub set_point: Option<Vector3<f64>>,
    /// Simulated time, s (15 for setpoint, four trajectory periods for track).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// The controller's masses and inertias off by this fraction.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub model_error: f64,
    /// Joint friction in the plant.
    #[arg(long)]
    pub friction: bool,
    /// Through encoder counts, DAC codes and the velocity filter, as the hardware path.
    #[arg(long)]
    pub encoder: bool,
    /// The velocity estimator the encoder path uses.
    #[arg(long, value_enum, default_value_t = VelocityArg::Default)]
    pub velocity: VelocityArg,
    /// The low-pass cutoff or the observer's quiet bandwidth, Hz (each has its default).
    #[arg(long, allow_hyphen_values = true)]
    pub velocity_hz: Option<f64>,
    /// The observer's tracking bandwidth, Hz: the residual beyond two counts of its
    /// prediction corrects at this one.
    #[arg(long, allow_hyphen_values = true)]
    pub tracking_hz: Option<f64>,
    /// The observer's bandwidth within the band while pHRI is on, Hz.
    #[arg(long, allow_hyphen_values = true)]
    pub interaction_hz: Option<f64>,
    /// FOAW's longest window, samples.
    #[arg(long)]
    pub foaw_window: Option<usize>,
    #[arg(long, value_enum, default_value_t = Preset::Simulation)]
    pub preset: Preset,
    #[arg(long, value_enum, default_value_t = StartupVelocityArg::Scaled)]
    pub startup_velocity: StartupVelocityArg,
    /// RK4 sub-steps per 1 ms period.
    #[arg(long, default_value_t = 2)]
    pub substeps: u32,
    /// The paper's ideal actuator: no torque ratings, no safety limits. Without it the
    /// run has steadyd's safety monitor, and stops where steadyd would.
    #[arg(long)]
    pub ideal_actuator: bool,
    /// Write the time series (CSV) and plots (PNG) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    #[arg(long, default_value = "runs/reproduce")]
    pub out: PathBuf,
    /// Every run through encoder counts and DAC codes, its velocity estimated by this
    /// estimator (the paper's figures otherwise have the exact velocity).
    #[arg(long, value_enum)]
    pub encoder: Option<VelocityArg>,
}

#[derive(Debug, Args)]
pub struct CertifyArgs {
    #[arg(long, allow_hyphen_values = true)]
    pub km: Option<f64>,
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub gamma: f64,
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub payload: f64,
    /// The learned term carries all gravity, not just the payload.
    #[arg(long)]
    pub all_gravity: bool,
    #[arg(long, value_enum, default_value_t = Preset::Simulation)]
    pub preset: Preset,
    #[arg(long)]
    pub json: bool,
}

pub fn preset_gains(
    preset: Preset,
    km: Option<f64>,
    dm: Option<f64>,
) -> Result<ImpedanceGains, LabError> {
    let base = match preset {
        Preset::Simulation => ImpedanceGains::table_i_simulation(),
        Preset::Experiment => ImpedanceGains::table_i_experiment(),
    };
    let km = km.unwrap_or(base.stiffness_n_per_m().x);
    let dm = dm.unwrap_or(base.damping_n_s_per_m().x);
    Ok(ImpedanceGains::isotropic(km, dm)?)
}

impl ReproduceArgs {
    /// The estimator every run goes through encoder counts with, if asked.
    pub fn encoder_velocity(&self) -> Result<Option<VelocityEstimation>, LabError> {
        Ok(self.encoder.map(|v| match v {
            VelocityArg::Default => VelocityEstimation::default(),
            VelocityArg::LowPass => VelocityEstimation::low_pass(),
            VelocityArg::Foaw => VelocityEstimation::adaptive_window(),
            VelocityArg::Observer => VelocityEstimation::observer(),
        }))
    }
}

impl RunArgs {
    fn velocity_estimation(&self) -> Result<VelocityEstimation, LabError> {
        let unused = |flag: &'static str| {
            Err(LabError::FlagDoesNotApply {
                flag,
                velocity: match self.velocity {
                    VelocityArg::Default => "default",
                    VelocityArg::LowPass => "low-pass",
                    VelocityArg::Foaw => "foaw",
                    VelocityArg::Observer => "observer",
                },
            })
        };
        let velocity = match self.velocity {
            VelocityArg::Default => {
                if self.velocity_hz.is_some() {
                    return unused("--velocity-hz");
                }
                VelocityEstimation::default()
            }
            VelocityArg::LowPass => VelocityEstimation::LowPass {
                cutoff_hz: self
                    .velocity_hz
                    .unwrap_or(steady_control::DEFAULT_VELOCITY_CUTOFF_HZ),
            },
            VelocityArg::Observer => {
                // A bandwidth not given is its default, or the one below it if higher.
                let quiet_hz = self
                    .velocity_hz
                    .unwrap_or(steady_control::DEFAULT_OBSERVER_QUIET_HZ);
                let interaction_hz = self
                    .interaction_hz
                    .unwrap_or(steady_control::DEFAULT_OBSERVER_INTERACTION_HZ.max(quiet_hz));
                let tracking_hz = self
                    .tracking_hz
                    .unwrap_or(steady_control::DEFAULT_OBSERVER_TRACKING_HZ.max(interaction_hz));
                VelocityEstimation::Observer {
                    bandwidths: steady_control::ObserverBandwidths {
                        quiet_hz,
                        interaction_hz,
                        tracking_hz,
                    },
                    band_counts: steady_control::DEFAULT_OBSERVER_BAND_COUNTS,
                }
            }
            VelocityArg::Foaw => {
                if self.velocity_hz.is_some() {
                    return unused("--velocity-hz");
                }
                VelocityEstimation::adaptive_window_of(
                    self.foaw_window
                        .unwrap_or(steady_control::DEFAULT_FOAW_WINDOW),
                )
            }
        };
        if self.foaw_window.is_some() && self.velocity != VelocityArg::Foaw {
            return unused("--foaw-window");
        }
        if self.tracking_hz.is_some() && self.velocity != VelocityArg::Observer {
            return unused("--tracking-hz");
        }
        if self.interaction_hz.is_some() && self.velocity != VelocityArg::Observer {
            return unused("--interaction-hz");
        }
        velocity.validate(
            crate::scenario::PERIOD_S,
            &steady_model::Calibration::default().encoder_resolution_rad(),
        )?;
        Ok(velocity)
    }

    /// The scenario these arguments describe, validated.
    pub fn scenario(&self) -> Result<Scenario, LabError> {
        let task = match self.scenario {
            ScenarioArg::Setpoint => Task::SetPoint,
            ScenarioArg::Track => Task::Track,
        };
        let defaults = Scenario::default();
        let duration_s = self.duration.unwrap_or(match task {
            Task::SetPoint => 15.0,
            Task::Track => 4.0 * defaults.square.period_s(),
        });
        steady_model::validate::non_negative("payload_kg", self.payload)?;
        let payload_events = match (self.payload > 0.0, self.attach_at) {
            (false, _) => Vec::new(),
            (true, None) => vec![(0.0, self.payload)],
            (true, Some(at)) => vec![(
                steady_model::validate::non_negative("attach_at_s", at)?,
                self.payload,
            )],
        };
        let scenario = Scenario {
            task,
            learner: match self.learner {
                LearnerArg::Git => Learner::Git,
                LearnerArg::Deluca => Learner::DeLuca,
                LearnerArg::None => Learner::None,
            },
            observer: match self.observer {
                ObserverArg::None => Observer::None,
                ObserverArg::Ndob => Observer::Ndob,
            },
            set_point_m: self.set_point.unwrap_or(defaults.set_point_m),
            gains: preset_gains(self.preset, self.km, self.dm)?,
            gamma: self.gamma,
            eta: self.eta.unwrap_or(defaults.eta),
            t_it_s: self.t_it.unwrap_or(defaults.t_it_s),
            duration_s,
            payload_events,
            model_error: self.model_error,
            friction: self.friction,
            encoder: self.encoder,
            velocity: self.velocity_estimation()?,
            startup_velocity: match self.startup_velocity {
                StartupVelocityArg::Scaled => steady_control::StartupVelocity::Scaled,
                StartupVelocityArg::Interpolated => steady_control::StartupVelocity::Interpolated,
            },
            substeps: self.substeps,
            safety: if self.ideal_actuator {
                SafetyLimits::ideal_actuator()
            } else {
                SafetyLimits::default()
            },
            ..defaults
        };
        scenario.validate()?;
        Ok(scenario)
    }
}
