//! The Git-impedance controller: one pure step per control period, measurement in, torque
//! out. It composes the velocity filter, the reference and start-up interpolation (12),
//! the pHRI switch of Fig. 1, the impedance law (7)/(9) and the Git update (32).

use crate::error::ControlError;
use crate::gains::ImpedanceGains;
use crate::git::{GitConfig, GitLearner};
use crate::impedance::{ImpedanceLaw, SingularityGuard};
use crate::reference::{RefSample, Reference, SetPoint, StandardReference};
use crate::startup::{StartupInterpolation, StartupVelocity};
use crate::velocity::{VelocityEstimation, VelocityEstimator, VelocityInput};
use nalgebra::Vector3;
use steady_model::PhantomModel;
use steady_model::validate::{non_negative, positive};

/// Everything fixed at construction; gains and learning can also change at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    pub period_s: f64,
    pub gains: ImpedanceGains,
    pub git: GitConfig,
    /// t1 of the start-up interpolation (12); 0 switches it off.
    pub startup_s: f64,
    /// The desired velocity during (12): the paper's scaled one, or the interpolation's own.
    pub startup_velocity: StartupVelocity,
    /// How joint velocity is estimated from the angles when the plant gives none.
    pub velocity: VelocityEstimation,
    /// One encoder count per joint, rad: the estimators' bands are counts. The control
    /// cycle sets it from its calibration.
    pub encoder_resolution_rad: Vector3<f64>,
    pub singularity: SingularityGuard,
}

impl ControllerConfig {
    /// Table I's simulation column at the given period: Km = 38.44 I, Dm = 12.40 I,
    /// gamma = 1, eta = 0.001 every 1 ms sample; t1 = 2 s.
    pub fn table_i_simulation(period_s: f64) -> Result<Self, ControlError> {
        let config = Self {
            period_s,
            gains: ImpedanceGains::table_i_simulation(),
            git: GitConfig::table_i(period_s)?,
            startup_s: 2.0,
            startup_velocity: StartupVelocity::Scaled,
            velocity: VelocityEstimation::default(),
            encoder_resolution_rad: steady_model::Calibration::default().encoder_resolution_rad(),
            singularity: SingularityGuard::default(),
        };
        config.validate()?;
        Ok(config)
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        positive("period_s", self.period_s)?;
        ImpedanceGains::new(
            *self.gains.stiffness_n_per_m(),
            *self.gains.damping_n_s_per_m(),
        )?;
        GitConfig::new(self.git.gamma(), self.git.eta(), self.git.t_it_s())?
            .with_bound_n(self.git.bound_n())?;
        GitLearner::new(self.git, self.period_s)?;
        non_negative("startup_s", self.startup_s)?;
        self.velocity
            .validate(self.period_s, &self.encoder_resolution_rad)?;
        self.singularity.validate()
    }
}

/// One sample from the encoders. `qd_rad_per_s` = None means "estimate it from q" (the
/// hardware path); Some bypasses the filter (an ideal simulation with exact velocity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub q_rad: Vector3<f64>,
    pub qd_rad_per_s: Option<Vector3<f64>>,
    /// Periods since the previous measurement: 1, or more when samples were missed (a
    /// free-running plant's clock slipping past the loop's). The velocity estimate uses
    /// the real interval; learning and the reference advance one step per measurement.
    pub sample_periods: u32,
    /// The torque the motors held since the previous measurement (what was sent, after
    /// the DAC): the model-based velocity observer predicts the motion from it.
    pub tau_applied_nm: Vector3<f64>,
}

impl Measurement {
    /// Angles taken one period after the previous ones; velocity estimated from them.
    pub fn angles(q_rad: Vector3<f64>) -> Self {
        Self {
            q_rad,
            qd_rad_per_s: None,
            sample_periods: 1,
            tau_applied_nm: Vector3::zeros(),
        }
    }
}

/// What happened in one step, besides the torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepFlags {
    pub startup_active: bool,
    pub phri_enabled: bool,
    pub holding: bool,
    pub learning_enabled: bool,
    /// The Git law closed an iteration this step and u changed.
    pub learned_this_step: bool,
    pub jacobian_damped: bool,
    /// The measurement held a NaN or infinity: zero torque, no state change.
    pub invalid_measurement: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    pub tau_nm: Vector3<f64>,
    pub x_m: Vector3<f64>,
    /// The desired motion actually used (after start-up interpolation and pHRI).
    pub desired: RefSample,
    /// x_d - x.
    pub error_m: Vector3<f64>,
    /// u after this step's update.
    pub learned_force_n: Vector3<f64>,
    pub qd_rad_per_s: Vector3<f64>,
    /// J qd: the end effector's velocity.
    pub xdot_m_per_s: Vector3<f64>,
    /// The law's Cartesian force, D(xd_d - xd) + gamma K e + u (for the force limit).
    pub cartesian_force_n: Vector3<f64>,
    pub singularity_measure: f64,
    pub flags: StepFlags,
}

/// The controller. `R` is the reference type; the default enum lets a daemon switch
/// between set-point, concave square and transitions without allocating.
#[derive(Debug, Clone)]
pub struct GitImpedanceController<R: Reference = StandardReference> {
    config: ControllerConfig,
    estimated_model: PhantomModel,
    learner: GitLearner,
    velocity: VelocityEstimator,
    reference: R,
    sample: u64,
    reference_start_sample: u64,
    startup: Option<(StartupInterpolation, u64)>,
    anchor_pending: bool,
    phri_enabled: bool,
    latch_pending: bool,
    hold_m: Option<Vector3<f64>>,
}

impl<R: Reference> GitImpedanceController<R> {
    /// `estimated_model` is what the controller believes (M_hat, S_hat, G_hat); it knows
    /// no payload. The first step anchors the start-up interpolation at the measured pose.
    pub fn new(
        config: ControllerConfig,
        estimated_model: PhantomModel,
        reference: R,
    ) -> Result<Self, ControlError> {
        config.validate()?;
        Ok(Self {
            learner: GitLearner::new(config.git, config.period_s)?,
            velocity: VelocityEstimator::new(
                &config.velocity,
                config.period_s,
                &config.encoder_resolution_rad,
            )?,
            config,
            estimated_model,
            reference,
            sample: 0,
            reference_start_sample: 0,
            startup: None,
            anchor_pending: true,
            phri_enabled: false,
            latch_pending: false,
            hold_m: None,
        })
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    pub fn estimated_model(&self) -> &PhantomModel {
        &self.estimated_model
    }

    /// Time since construction, counted in control periods.
    pub fn time_s(&self) -> f64 {
        self.sample as f64 * self.config.period_s
    }

    pub fn samples(&self) -> u64 {
        self.sample
    }

    pub fn learner(&self) -> &GitLearner {
        &self.learner
    }

    /// Learning on/off, reset and loading a saved u go through here.
    pub fn learner_mut(&mut self) -> &mut GitLearner {
        &mut self.learner
    }

    pub fn learned_force_n(&self) -> &Vector3<f64> {
        self.learner.learned_force_n()
    }

    /// u_y / g: the weight the learned term holds, as a mass.
    pub fn payload_estimate_kg(&self) -> f64 {
        self.learner.learned_force_n().y / self.estimated_model.gravity_mps2()
    }

    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// Follows a new reference from its t = 0 at the next step; ends any hold.
    pub fn set_reference(&mut self, reference: R) {
        self.reference = reference;
        self.reference_start_sample = self.sample;
        self.hold_m = None;
        self.latch_pending = false;
    }

    /// Holds the pose measured at the next step (x*), ignoring the reference until
    /// [`set_reference`](Self::set_reference).
    pub fn hold(&mut self) {
        self.latch_pending = true;
    }

    pub fn hold_point_m(&self) -> Option<&Vector3<f64>> {
        self.hold_m.as_ref()
    }

    pub fn phri_enabled(&self) -> bool {
        self.phri_enabled
    }

    /// pHRI on: x_d := x every cycle, so the position terms and the learning update
    /// vanish and the user moves the tool against damping alone; u is kept. Off: the pose
    /// at the switch becomes the set-point x*. Both directions are bumpless.
    pub fn set_phri_enabled(&mut self, enabled: bool) {
        if self.phri_enabled && !enabled {
            self.latch_pending = true;
        }
        self.phri_enabled = enabled;
        self.velocity.set_interaction(enabled);
    }

    /// Restarts the start-up interpolation from the pose measured at the next step and
    /// forgets the velocity history (after a reconnect or a fault).
    pub fn re_anchor(&mut self) {
        self.anchor_pending = true;
        self.velocity.reset();
    }

    /// The velocity estimate starts again from the next reading (a new plant process: how
    /// long ago its predecessor's last reading was, the sequence does not say).
    pub fn restart_velocity(&mut self) {
        self.velocity.reset();
    }

    /// Other encoders (a calibration adopted): the velocity estimate starts again.
    pub fn set_encoder_resolution(
        &mut self,
        encoder_resolution_rad: Vector3<f64>,
    ) -> Result<(), ControlError> {
        self.velocity = VelocityEstimator::new(
            &self.config.velocity,
            self.config.period_s,
            &encoder_resolution_rad,
        )?;
        self.config.encoder_resolution_rad = encoder_resolution_rad;
        Ok(())
    }

    /// New gains from the next step on. Bumpless: no state depends on the gains.
    pub fn set_gains(&mut self, gains: ImpedanceGains) {
        self.config.gains = gains;
    }

    /// New learning parameters from the next step on; u is kept.
    pub fn set_git_config(&mut self, git: GitConfig) -> Result<(), ControlError> {
        self.learner.set_config(git, self.config.period_s)?;
        self.config.git = git;
        Ok(())
    }

    fn law(&self) -> ImpedanceLaw {
        ImpedanceLaw {
            gains: self.config.gains,
            gamma: self.config.git.gamma(),
            compensation: self.config.git.compensation(),
            guard: self.config.singularity,
        }
    }

    fn elapsed_s(&self, since_sample: u64) -> f64 {
        (self.sample - since_sample) as f64 * self.config.period_s
    }

    /// One control period.
    #[inline]
    pub fn step(&mut self, measurement: &Measurement) -> ControlOutput {
        let q = measurement.q_rad;
        let finite = q.iter().all(|v| v.is_finite())
            && measurement
                .qd_rad_per_s
                .is_none_or(|qd| qd.iter().all(|v| v.is_finite()));
        if !finite {
            return self.invalid_output();
        }
        let qd = match measurement.qd_rad_per_s {
            Some(qd) => qd,
            None => self.estimate_velocity(measurement),
        };
        let pose = self.estimated_model.pose_terms(&q);
        let x = pose.x_m;
        if self.anchor_pending {
            self.startup = Some((
                StartupInterpolation::new(x, self.config.startup_s)
                    .with_velocity(self.config.startup_velocity),
                self.sample,
            ));
            self.anchor_pending = false;
        }
        if self.latch_pending {
            self.hold_m = Some(x);
            self.latch_pending = false;
        }

        let raw = match self.hold_m {
            Some(x_star) => SetPoint(x_star).sample(0.0),
            None => self
                .reference
                .sample(self.elapsed_s(self.reference_start_sample)),
        };
        let (mut desired, startup_active) = match &self.startup {
            Some((interp, since)) => {
                let t = self.elapsed_s(*since);
                (interp.apply(t, &raw), interp.is_active(t))
            }
            None => (raw, false),
        };
        if self.phri_enabled {
            desired = RefSample::at_rest(x);
        }

        let law = self.law();
        let out = law.torque(
            &self.estimated_model,
            &pose,
            &qd,
            &desired,
            self.learner.learned_force_n(),
        );
        let error_m = desired.x_m - x;
        let learned_this_step = self
            .learner
            .observe(law.gains.stiffness_n_per_m(), &error_m);
        self.sample += 1;

        ControlOutput {
            tau_nm: out.tau_nm,
            x_m: x,
            desired,
            error_m,
            learned_force_n: *self.learner.learned_force_n(),
            qd_rad_per_s: qd,
            xdot_m_per_s: pose.jacobian * qd,
            cartesian_force_n: out.cartesian_force_n,
            singularity_measure: pose.singularity_measure,
            flags: StepFlags {
                startup_active,
                phri_enabled: self.phri_enabled,
                holding: self.hold_m.is_some(),
                learning_enabled: self.learner.is_enabled(),
                learned_this_step,
                jacobian_damped: out.jacobian_damped,
                invalid_measurement: false,
            },
        }
    }

    fn estimate_velocity(&mut self, measurement: &Measurement) -> Vector3<f64> {
        let carried_kg = self.payload_estimate_kg();
        self.velocity.update(&VelocityInput {
            q_rad: &measurement.q_rad,
            periods: measurement.sample_periods,
            tau_applied_nm: &measurement.tau_applied_nm,
            model: &self.estimated_model,
            carried_kg,
        })
    }

    fn invalid_output(&mut self) -> ControlOutput {
        self.sample += 1;
        let nan = Vector3::repeat(f64::NAN);
        ControlOutput {
            tau_nm: Vector3::zeros(),
            x_m: nan,
            desired: RefSample::at_rest(nan),
            error_m: nan,
            learned_force_n: *self.learner.learned_force_n(),
            qd_rad_per_s: self.velocity.velocity(),
            xdot_m_per_s: nan,
            cartesian_force_n: nan,
            singularity_measure: 0.0,
            flags: StepFlags {
                invalid_measurement: true,
                ..StepFlags::default()
            },
        }
    }
}
