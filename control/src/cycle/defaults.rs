//! steadyd's defaults, where the daemon, the lab and the tests take them from: a default
//! changed here changes all three.

use super::control_cycle::CycleConfig;
use super::limits::CommandLimits;
use crate::safety::SafetyLimits;
use crate::{ControllerConfig, SetPoint, StandardReference};
use nalgebra::Vector3;
use steady_model::{Calibration, PhantomModel};

/// A plant silent this long latches the stale fault: steadyd's general timing profile
/// (daemon/tests tie it to steady-rt's `TimingProfile::General`).
pub const STALE_TIMEOUT_NS: i64 = 40_000_000;
/// A fault or a stop fades the torque out over this many cycles: 0.2 s at 1 kHz.
pub const RAMP_CYCLES: u32 = 200;
/// Where steadyd holds the tool from the start, m (the paper's set-point simulation).
pub const SET_POINT_M: [f64; 3] = [0.01, 0.04, 0.0];

impl CycleConfig {
    /// steadyd's cycle with nothing set in steadyd.toml beyond `controller`: the nominal
    /// model, the default set-point, the default calibration not yet adopted (id 0: the
    /// plant's comes with its first sample), nothing pinned, the general profile's stale
    /// timeout, the ramp, the rated safety limits and the default command limits.
    pub fn steadyd(controller: ControllerConfig, lockstep: bool) -> Self {
        Self {
            controller,
            model: PhantomModel::default(),
            reference: StandardReference::SetPoint(SetPoint(Vector3::from(SET_POINT_M))),
            calibration: Calibration::default(),
            calibration_id: 0,
            pinned_calibration_id: None,
            stale_timeout_ns: STALE_TIMEOUT_NS,
            ramp_cycles: RAMP_CYCLES,
            safety: SafetyLimits::default(),
            limits: CommandLimits::default(),
            lockstep,
        }
    }
}
