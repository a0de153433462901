//! Between the wire's types and the control cycle's: the sample in, the record and the
//! status out. Field for field, nothing decided here.

use crate::sample_source::Wake;
use crate::snapshot::Snapshot;
use steady_control::cycle::{ControlCycle, Fault, PlantFlags, PlantSample, Reading, Record};
use steady_ipc::{EncoderSample, PROTOCOL_VERSION, Reason, Telemetry};

pub fn plant_sample(s: &EncoderSample) -> PlantSample {
    PlantSample {
        seq: s.seq,
        plant_time_ns: s.plant_time_ns,
        reading: Reading::Counts(s.counts),
        flags: PlantFlags::from_bits(s.status),
        calibration_id: s.calibration_id,
        applied_command_seq: s.applied_command_seq,
        command_latency_ns: s.command_latency_ns,
    }
}

/// One cycle's telemetry: the cycle's record with the loop's own timing.
pub fn telemetry(r: &Record, extra_flags: u32, wake: &Wake, compute_ns: i64) -> Telemetry {
    Telemetry {
        protocol_version: PROTOCOL_VERSION,
        mode: r.mode,
        cycle: r.cycle,
        time_ns: r.time_ns as u64,
        q_rad: r.q_rad.into(),
        x_m: r.x_m.into(),
        x_d_m: r.x_d_m.into(),
        tau_nm: r.tau_nm.into(),
        learned_force_n: r.learned_force_n.into(),
        payload_estimate_kg: r.payload_estimate_kg,
        fault_bits: r.fault_bits,
        flags: r.flags | extra_flags,
        wake_latency_ns: wake.latency_ns,
        compute_ns,
        sensor_to_actuator_ns: r.sensor_to_actuator_ns,
        period_ns: wake.period_ns,
        control_step: r.control_step,
        winding_heat: r.winding_heat.into(),
    }
}

/// The daemon's state for status requests. Percentiles are filled in by the service
/// thread from its histograms: scanning one here would cost hundreds of microseconds.
pub fn snapshot(c: &ControlCycle, flags: u32, overruns: u64, rejected: u64) -> Snapshot {
    let st = c.status();
    let controller = c.controller();
    let gains = controller.config().gains;
    let git = controller.config().git;
    let (x_m, x_d_m) = c.last_output().map_or(([0.0; 3], [0.0; 3]), |o| {
        (o.x_m.into(), o.desired.x_m.into())
    });
    Snapshot {
        protocol_version: PROTOCOL_VERSION,
        mode: st.mode as u32,
        flags,
        fault_bits: st.fault_bits,
        cycle: st.cycles,
        overruns,
        stale_samples: st.stale_cycles,
        rejected_messages: rejected,
        last_sample_cycle: st.last_sample_cycle,
        fault_cycle: st.fault_cycle,
        fault_reason: match (st.fault, st.foreign_calibration_id) {
            (Some(f), _) => Reason::from_display(&f),
            // Waiting: say why the samples are not read.
            (None, Some(plant_id)) => Reason::from_display(&Fault::Calibration {
                plant_id,
                adopted_id: c.calibration().1,
            }),
            (None, None) => Reason::default(),
        },
        plant_restarts: st.plant_restarts,
        calibration_id: c.calibration().1,
        x_m,
        x_d_m,
        set_point_m: controller
            .hold_point_m()
            .copied()
            .unwrap_or(st.set_point_m)
            .into(),
        learned_force_n: (*controller.learned_force_n()).into(),
        payload_estimate_kg: controller.payload_estimate_kg(),
        stiffness_n_per_m: gains.stiffness_n_per_m().x,
        damping_n_s_per_m: gains.damping_n_s_per_m().x,
        eta: git.eta(),
        gamma: git.gamma(),
        t_it_s: git.t_it_s(),
        winding_heat: c.heat().winding_fraction().into(),
        ..Snapshot::default()
    }
}
