//! Fixed-step integration of the plant: the "true" PHANTOM that a controller drives.

use crate::error::ModelError;
use crate::friction::JointFriction;
use crate::kinematics::JointTrig;
use crate::model::{ForwardTerms, PhantomModel};
use crate::validate::InvalidValue;
use nalgebra::Vector3;

/// Joint positions and velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    pub q_rad: Vector3<f64>,
    pub qd_rad_per_s: Vector3<f64>,
}

impl JointState {
    pub fn at_rest(q_rad: Vector3<f64>) -> Self {
        Self {
            q_rad,
            qd_rad_per_s: Vector3::zeros(),
        }
    }
}

/// What the plant adds beyond the rigid-body model. Default: nothing (the paper's ideal
/// simulation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantExtras {
    pub friction: Option<JointFriction>,
    /// Reflected rotor inertia per joint, added to the diagonal of M.
    pub rotor_inertia_kg_m2: Option<Vector3<f64>>,
}

/// The numerical solution failed: M(q) could not be inverted or the state left the reals.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("plant integration diverged at q = [{:.4}, {:.4}, {:.4}] rad", q_rad[0], q_rad[1], q_rad[2])]
pub struct IntegrationError {
    pub q_rad: [f64; 3],
}

/// The PHANTOM integrated with classical RK4, `substeps` steps per call to [`step`].
///
/// Joint torque and the external Cartesian force are held constant over a call (a
/// zero-order hold, as a DAC does); the force enters through J(q)^T at every stage.
///
/// [`step`]: PlantSimulator::step
#[derive(Debug, Clone)]
pub struct PlantSimulator {
    model: PhantomModel,
    extras: PlantExtras,
    state: JointState,
    substeps: u32,
    time_s: f64,
    /// Trig of the current q: the next step's base and the end effector's position.
    trig: JointTrig,
    /// Steps since `trig` was last computed exactly (see [`EXACT_TRIG_EVERY`]).
    steps_since_exact_trig: u32,
}

/// The trig of the new q is the step's base offset by the step's motion (a few ulps from
/// libm's), and exact every this many steps, so that the offsets' rounding cannot add up:
/// libm's sin_cos for the three joints was a tenth of a lab run.
pub const EXACT_TRIG_EVERY: u32 = 64;

impl PlantSimulator {
    pub fn new(
        model: PhantomModel,
        extras: PlantExtras,
        initial: JointState,
        substeps: u32,
    ) -> Result<Self, ModelError> {
        if substeps == 0 {
            return Err(InvalidValue::NotPositive {
                name: "substeps",
                value: 0.0,
            }
            .into());
        }
        if !initial
            .q_rad
            .iter()
            .chain(initial.qd_rad_per_s.iter())
            .all(|v| v.is_finite())
        {
            return Err(InvalidValue::NonFinite {
                name: "initial_state",
                value: f64::NAN,
            }
            .into());
        }
        Ok(Self {
            model,
            extras,
            state: initial,
            substeps,
            time_s: 0.0,
            trig: JointTrig::new(&initial.q_rad),
            steps_since_exact_trig: 0,
        })
    }

    pub fn state(&self) -> &JointState {
        &self.state
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn model(&self) -> &PhantomModel {
        &self.model
    }

    /// Attach or detach the payload the plant really carries.
    pub fn set_payload_kg(&mut self, payload_kg: f64) -> Result<(), ModelError> {
        self.model.set_payload_kg(payload_kg)
    }

    pub fn end_effector_m(&self) -> Vector3<f64> {
        self.model.kinematics().position(&self.trig)
    }

    /// J(q) qd: the end effector's velocity, from the trig the plant already holds.
    pub fn end_effector_velocity_m_per_s(&self) -> Vector3<f64> {
        self.model.kinematics().jacobian(&self.trig) * self.state.qd_rad_per_s
    }

    /// Total mechanical energy (kinetic, rotor included, plus potential), J.
    pub fn energy_j(&self) -> f64 {
        let s = &self.state;
        let mut kinetic = self.model.kinetic_energy(&s.q_rad, &s.qd_rad_per_s);
        if let Some(rotor) = self.extras.rotor_inertia_kg_m2 {
            kinetic += 0.5 * s.qd_rad_per_s.component_mul(&s.qd_rad_per_s).dot(&rotor);
        }
        kinetic + self.model.potential_energy(&s.q_rad)
    }

    /// Joint acceleration for the given state and inputs.
    #[inline]
    pub fn acceleration(
        &self,
        q: &Vector3<f64>,
        qd: &Vector3<f64>,
        tau_nm: &Vector3<f64>,
        force_ext_n: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        self.acceleration_at(&JointTrig::new(q), qd, tau_nm, force_ext_n)
    }

    #[inline]
    fn acceleration_at(
        &self,
        trig: &JointTrig,
        qd: &Vector3<f64>,
        tau_nm: &Vector3<f64>,
        force_ext_n: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        let ForwardTerms { mut mass, bias } = self.model.forward_dynamics_terms_at(trig, qd);
        if let Some(rotor) = self.extras.rotor_inertia_kg_m2 {
            mass.add_diagonal(&rotor);
        }
        let mut rhs = tau_nm - bias;
        if *force_ext_n != Vector3::zeros() {
            rhs += self.model.kinematics().jacobian(trig).transpose() * force_ext_n;
        }
        if let Some(friction) = &self.extras.friction {
            rhs -= friction.torque(qd);
        }
        mass.solve(&rhs)
    }

    /// Advances the plant by `dt_s` under joint torque `tau_nm` and an external force at
    /// the end effector `force_ext_n` (a hand, a disturbance), both held over the step.
    pub fn step(
        &mut self,
        dt_s: f64,
        tau_nm: &Vector3<f64>,
        force_ext_n: &Vector3<f64>,
    ) -> Result<(), IntegrationError> {
        let h = dt_s / self.substeps as f64;
        let fail = |q: &Vector3<f64>| IntegrationError {
            q_rad: [q.x, q.y, q.z],
        };
        let start = self.state.q_rad;
        let (mut q, mut v) = (start, self.state.qd_rad_per_s);
        // Every stage's trig is an offset from the step's base.
        let base = self.trig;
        let at = |q: &Vector3<f64>| base.offset_by(&(q - start));
        for substep in 0..self.substeps {
            // The first stage of the first sub-step is at the base: its offset by zero,
            // skipped.
            let trig1 = if substep == 0 { base } else { at(&q) };
            let a1 = self
                .acceleration_at(&trig1, &v, tau_nm, force_ext_n)
                .ok_or(fail(&q))?;
            let (q2, v2) = (q + v * (0.5 * h), v + a1 * (0.5 * h));
            let a2 = self
                .acceleration_at(&at(&q2), &v2, tau_nm, force_ext_n)
                .ok_or(fail(&q))?;
            let (q3, v3) = (q + v2 * (0.5 * h), v + a2 * (0.5 * h));
            let a3 = self
                .acceleration_at(&at(&q3), &v3, tau_nm, force_ext_n)
                .ok_or(fail(&q))?;
            let (q4, v4) = (q + v3 * h, v + a3 * h);
            let a4 = self
                .acceleration_at(&at(&q4), &v4, tau_nm, force_ext_n)
                .ok_or(fail(&q))?;
            q += (v + 2.0 * v2 + 2.0 * v3 + v4) * (h / 6.0);
            v += (a1 + 2.0 * a2 + 2.0 * a3 + a4) * (h / 6.0);
            if !q.iter().chain(v.iter()).all(|x| x.is_finite()) {
                return Err(fail(&q));
            }
        }
        self.state = JointState {
            q_rad: q,
            qd_rad_per_s: v,
        };
        self.steps_since_exact_trig += 1;
        self.trig = if self.steps_since_exact_trig >= EXACT_TRIG_EVERY {
            self.steps_since_exact_trig = 0;
            JointTrig::new(&q)
        } else {
            at(&q)
        };
        self.time_s += dt_s;
        Ok(())
    }
}
