//! steadyd's configuration: TOML, every field optional, Table I's simulation column by
//! default. See daemon/config/steadyd.toml for a documented example.

use crate::error::ConfigError;
use nalgebra::Vector3;
use serde::Deserialize;
use steady_control::cycle::{Combination, CommandLimits};
use steady_control::safety::SafetyLimits;
use steady_control::{ControllerConfig, GitConfig, ImpedanceGains, StartupVelocity};
use steady_model::TorqueLimits;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub period_us: u32,
    /// Core the RT thread is pinned to, and its SCHED_FIFO priority.
    pub core: Option<usize>,
    pub priority: i32,
    pub gains: Gains,
    pub learning: Learning,
    pub set_point_m: [f64; 3],
    pub startup_s: f64,
    /// The desired velocity during the start-up interpolation: "interpolated" (the
    /// default), the derivative of the interpolated set-point, or "scaled", (12) as the
    /// paper prints it (docs/control.md).
    pub startup_velocity: String,
    pub timing: TimingConfig,
    /// Publish telemetry every this many cycles (1 = every cycle).
    pub telemetry_every: u32,
    /// The calibration is the plant's own; a table here is refused with that reason.
    pub calibration: Option<toml::Value>,
    pub plant: PlantConfig,
    pub safety: SafetyConfig,
    /// What a client may command (steady_control::cycle::CommandLimits).
    pub limits: CommandLimits,
    /// Where the black box is written on every fault (relative to the working directory).
    pub blackbox_dir: std::path::PathBuf,
    /// Where `steadyctl stats --hdr NAME` has the histogram log written (a file name in
    /// it, never a path), relative to the working directory.
    pub hdr_dir: std::path::PathBuf,
    /// A second IPC root that steadyd relays its telemetry into, read-only, for a wider
    /// group than the operators (docs/deployment.md); none by default.
    pub view_root: Option<std::path::PathBuf>,
}

/// How the loop is clocked and how much silence it tolerates (docs/performance.md).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// "general" (an ordinary Linux host: 40 ms of silence before the stale fault) or
    /// "strict" (a PREEMPT_RT host: 5 ms).
    pub profile: String,
    /// Overrides the profile's stale timeout, ms.
    pub stale_timeout_ms: Option<f64>,
    /// "event": each cycle starts on the plant's sample; "phase": on a timer locked to
    /// the last sample's publish time plus `phase_offset_us`.
    pub sync: String,
    pub phase_offset_us: f64,
    /// Hold /dev/cpu_dma_latency at `cpu_dma_latency_us` while running (PM QoS).
    pub hold_cpu_dma_latency: bool,
    pub cpu_dma_latency_us: u32,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            profile: "general".into(),
            stale_timeout_ms: None,
            sync: "event".into(),
            phase_offset_us: 100.0,
            hold_cpu_dma_latency: true,
            cpu_dma_latency_us: 0,
        }
    }
}

/// The free-running loop's clocking, resolved and checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub profile: steady_rt::TimingProfile,
    pub stale_timeout_ms: f64,
    /// None: event-driven; Some: phase-locked at this offset.
    pub phase_offset_ns: Option<i64>,
    pub cpu_dma_latency_us: Option<u32>,
}

impl TimingConfig {
    pub fn resolve(&self, period_ms: f64) -> Result<Timing, ConfigError> {
        let profile: steady_rt::TimingProfile = self.profile.parse()?;
        let stale_timeout_ms = steady_rt::profile::check_stale_timeout_ms(
            "stale_timeout_ms",
            self.stale_timeout_ms.unwrap_or(profile.stale_timeout_ms()),
            period_ms,
        )?;
        // Read only with sync = "phase", but a NaN in the file is an error either way.
        steady_model::validate::finite("phase_offset_us", self.phase_offset_us)?;
        let phase_offset_ns = match self.sync.as_str() {
            "event" => None,
            "phase" => {
                let us = self.phase_offset_us;
                if !(0.0..period_ms * 1000.0).contains(&us) {
                    return Err(ConfigError::PhaseOffset {
                        value: us,
                        period_us: period_ms * 1000.0,
                    });
                }
                Some((us * 1000.0).round() as i64)
            }
            other => return Err(ConfigError::Sync(other.to_string())),
        };
        let cpu_dma_latency_us = if self.hold_cpu_dma_latency {
            if self.cpu_dma_latency_us > steady_rt::pm_qos::MAX_LATENCY_US {
                return Err(ConfigError::DmaLatency {
                    value: self.cpu_dma_latency_us,
                    max: steady_rt::pm_qos::MAX_LATENCY_US,
                });
            }
            Some(self.cpu_dma_latency_us)
        } else {
            None
        };
        Ok(Timing {
            profile,
            stale_timeout_ms,
            phase_offset_ns,
            cpu_dma_latency_us,
        })
    }
}

/// The safety limits (steady_control::safety); defaults are the motors' ratings and the
/// device's marketed force.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    pub continuous_torque_nm: [f64; 3],
    pub peak_torque_nm: [f64; 3],
    pub force_max_n: f64,
    pub workspace_min_m: [f64; 3],
    pub workspace_max_m: [f64; 3],
    pub speed_max_m_per_s: f64,
    pub learned_force_max_n: f64,
    pub torque_rate_max_nm_per_s: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        let l = SafetyLimits::default();
        Self {
            continuous_torque_nm: l.torque.continuous_nm.into(),
            peak_torque_nm: l.torque.peak_nm.into(),
            force_max_n: l.force_max_n,
            workspace_min_m: l.workspace_min_m.into(),
            workspace_max_m: l.workspace_max_m.into(),
            speed_max_m_per_s: l.speed_max_m_per_s,
            learned_force_max_n: l.learned_force_max_n,
            torque_rate_max_nm_per_s: l.torque_rate_max_nm_per_s,
        }
    }
}

impl SafetyConfig {
    pub fn limits(&self) -> Result<SafetyLimits, ConfigError> {
        // Named as the file names them; SafetyLimits::validate names its own fields.
        for (key, values) in [
            ("continuous_torque_nm", &self.continuous_torque_nm),
            ("peak_torque_nm", &self.peak_torque_nm),
            ("workspace_min_m", &self.workspace_min_m),
            ("workspace_max_m", &self.workspace_max_m),
        ] {
            for v in values {
                steady_model::validate::finite(key, *v).map_err(ConfigError::value("safety"))?;
            }
        }
        let l = SafetyLimits {
            torque: TorqueLimits {
                continuous_nm: self.continuous_torque_nm.into(),
                peak_nm: self.peak_torque_nm.into(),
            },
            thermal: steady_control::thermal::MotorThermal::default(),
            force_max_n: self.force_max_n,
            workspace_min_m: self.workspace_min_m.into(),
            workspace_max_m: self.workspace_max_m.into(),
            speed_max_m_per_s: self.speed_max_m_per_s,
            learned_force_max_n: self.learned_force_max_n,
            torque_rate_max_nm_per_s: self.torque_rate_max_nm_per_s,
        };
        l.validate().map_err(ConfigError::value("safety"))?;
        Combination::rated(&l).map_err(ConfigError::unsafe_at("[safety]"))?;
        Ok(l)
    }
}

/// What steadyd expects of its plant.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Adopt only the calibration with this fingerprint (hex, as `steadyctl status` shows
    /// it); without it, steadyd adopts the one the plant publishes.
    pub calibration_id: Option<String>,
}

impl PlantConfig {
    pub fn pinned_calibration_id(&self) -> Result<Option<u64>, ConfigError> {
        self.calibration_id
            .as_deref()
            .map(|text| {
                let digits = text.trim_start_matches("0x");
                u64::from_str_radix(digits, 16)
                    .map_err(|_| ConfigError::CalibrationId(text.to_string()))
            })
            .transpose()
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Learning {
    pub gamma: f64,
    pub eta: f64,
    pub t_it_s: f64,
    pub bound_n: Option<f64>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            period_us: 1000,
            core: None,
            priority: 80,
            gains: Gains::default(),
            learning: Learning::default(),
            set_point_m: steady_control::cycle::defaults::SET_POINT_M,
            startup_s: 2.0,
            // The ramp's own velocity: (12) as printed runs the tool 4 mm past the
            // set-point at start; the lab keeps it for the paper's figures.
            startup_velocity: StartupVelocity::Interpolated.name().into(),
            timing: TimingConfig::default(),
            telemetry_every: 10,
            calibration: None,
            plant: PlantConfig::default(),
            safety: SafetyConfig::default(),
            limits: CommandLimits::default(),
            blackbox_dir: "runs/steadyd".into(),
            hdr_dir: "runs/steadyd".into(),
            view_root: None,
        }
    }
}

impl Default for Gains {
    /// Table I's simulation column (isotropic).
    fn default() -> Self {
        let table_i = ImpedanceGains::table_i_simulation();
        Self {
            stiffness_n_per_m: table_i.stiffness_n_per_m().x,
            damping_n_s_per_m: table_i.damping_n_s_per_m().x,
        }
    }
}

impl Default for Learning {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            eta: 0.001,
            t_it_s: 0.001,
            bound_n: Some(5.0),
        }
    }
}

impl Config {
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let shown = || path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: shown(),
            reason: e.to_string(),
        })?;
        toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: shown(),
            reason: e.message().to_string(),
        })
    }

    pub fn period_s(&self) -> f64 {
        self.period_us as f64 * 1e-6
    }

    /// The controller's configuration, validated; the error names the value.
    pub fn controller(&self) -> Result<ControllerConfig, ConfigError> {
        let period_s = self.period_s();
        if !(100..=100_000).contains(&self.period_us) {
            return Err(ConfigError::Period(self.period_us));
        }
        if self.telemetry_every == 0 {
            return Err(ConfigError::TelemetryEvery);
        }
        self.timing.resolve(period_s * 1e3)?;
        let gains =
            ImpedanceGains::isotropic(self.gains.stiffness_n_per_m, self.gains.damping_n_s_per_m)?;
        let l = &self.learning;
        let git =
            GitConfig::new(l.gamma, l.eta, l.t_it_s).and_then(|g| g.with_bound_n(l.bound_n))?;
        let config = ControllerConfig {
            period_s,
            gains,
            git,
            startup_s: self.startup_s,
            startup_velocity: StartupVelocity::parse(&self.startup_velocity)
                .ok_or_else(|| ConfigError::StartupVelocity(self.startup_velocity.clone()))?,
            ..ControllerConfig::table_i_simulation(period_s)?
        };
        config.validate()?;
        steady_control::workspace::check_set_point(
            &steady_model::PhantomModel::default(),
            &Vector3::from(self.set_point_m),
        )
        .map_err(ConfigError::SetPoint)?;
        self.limits
            .validate()
            .map_err(ConfigError::value("limits"))?;
        // What the daemon starts with must be what a client would be allowed to set.
        self.limits
            .gains(self.gains.stiffness_n_per_m, self.gains.damping_n_s_per_m)
            .map_err(ConfigError::value("gains"))?;
        if self.calibration.is_some() {
            return Err(ConfigError::CalibrationMoved);
        }
        self.plant.pinned_calibration_id()?;
        let safety = self.safety.limits()?;
        // Git saturates at its bound: above the monitor's limit, a heavy tool would fault
        // the arm instead of sagging on a saturated learned force.
        if let Some(bound_n) = l.bound_n
            && bound_n > safety.learned_force_max_n
        {
            return Err(ConfigError::LearningBound {
                bound_n,
                max_n: safety.learned_force_max_n,
            });
        }
        // The same rules the cycle applies to every command (cycle::combination).
        let model = steady_model::PhantomModel::default();
        let rules = Combination::new(&model, &safety, &config, &self.limits)?;
        rules
            .point("set_point_m", &Vector3::from(self.set_point_m))
            .map_err(ConfigError::unsafe_at("set_point_m"))?;
        rules
            .gains(&config.gains, &config.git)
            .map_err(ConfigError::unsafe_at("[gains] with [learning]"))?;
        Ok(config)
    }
}
