//! Every message's layout as the compiler laid it out: its iceoryx2 type name, size,
//! alignment and each field's offset and size. docs/ipc.md's tables are checked against
//! it (tests/layout.rs), and so are clients in other languages (`cargo run --example
//! layouts` prints it as JSON; the Python package's tests read that).

use crate::messages::*;
use iceoryx2::prelude::ZeroCopySend;
use std::mem::{align_of, offset_of, size_of};

/// One message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeLayout {
    /// The Rust name, as docs/ipc.md's headings give it.
    pub name: &'static str,
    /// The name iceoryx2 matches services by (`steady::Name`).
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    /// (field, offset, size), in declaration order.
    pub fields: Vec<(&'static str, usize, usize)>,
}

impl TypeLayout {
    /// JSON, with no dependency: names are plain identifiers.
    pub fn to_json(&self) -> String {
        let fields: Vec<String> = self
            .fields
            .iter()
            .map(|(f, o, s)| format!("{{\"name\":\"{f}\",\"offset\":{o},\"size\":{s}}}"))
            .collect();
        format!(
            "{{\"name\":\"{}\",\"type_name\":\"{}\",\"size\":{},\"align\":{},\"fields\":[{}]}}",
            self.name,
            self.type_name,
            self.size,
            self.align,
            fields.join(",")
        )
    }
}

fn type_name_of<T: ZeroCopySend>() -> &'static str {
    // SAFETY: reading the name the derive wrote; nothing is implemented or transmuted here.
    unsafe { <T as ZeroCopySend>::type_name() }
}

fn size_of_field<T, F>(_: impl Fn(&T) -> &F) -> usize {
    size_of::<F>()
}

macro_rules! layout {
    ($t:ty { $($f:ident),* $(,)? }) => {
        TypeLayout {
            name: stringify!($t),
            type_name: type_name_of::<$t>(),
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$( (stringify!($f), offset_of!($t, $f), size_of_field(|x: &$t| &x.$f)) ),*],
        }
    };
}

/// Every message type steady's services carry.
pub fn layouts() -> Vec<TypeLayout> {
    vec![
        layout!(EncoderSample {
            protocol_version,
            status,
            seq,
            applied_command_seq,
            plant_time_ns,
            counts,
            publish_time_ns,
            command_latency_ns,
            calibration_id
        }),
        layout!(DacCommand {
            protocol_version,
            flags,
            answers_seq,
            daemon_time_ns,
            dac,
            reserved,
            session_id
        }),
        layout!(Telemetry {
            protocol_version,
            mode,
            cycle,
            time_ns,
            q_rad,
            x_m,
            x_d_m,
            tau_nm,
            learned_force_n,
            payload_estimate_kg,
            fault_bits,
            flags,
            wake_latency_ns,
            compute_ns,
            sensor_to_actuator_ns,
            period_ns,
            control_step,
            winding_heat
        }),
        layout!(DaemonRequest {
            protocol_version,
            kind,
            given,
            reserved,
            values
        }),
        layout!(DaemonStatus {
            protocol_version,
            result,
            reason,
            mode,
            flags,
            fault_bits,
            plant_restarts,
            cycle,
            overruns,
            stale_samples,
            rejected_messages,
            last_sample_cycle,
            fault_cycle,
            x_m,
            x_d_m,
            set_point_m,
            learned_force_n,
            payload_estimate_kg,
            stiffness_n_per_m,
            damping_n_s_per_m,
            eta,
            gamma,
            t_it_s,
            wake_latency_ns,
            compute_ns,
            fault_reason,
            calibration_id,
            winding_heat
        }),
        layout!(PlantRequest {
            protocol_version,
            kind,
            values
        }),
        layout!(PlantStatus {
            protocol_version,
            result,
            reason,
            backend,
            clock,
            plant_time_ns,
            samples,
            commands,
            watchdog_trips,
            rejected_messages,
            payload_kg,
            q_rad,
            x_m,
            session_id,
            session_refusals,
            unsent_seq_refusals
        }),
        layout!(PlantInfo {
            protocol_version,
            backend,
            clock,
            dac_bits,
            period_ns,
            calibration_id,
            counts_per_motor_rev,
            capstan_ratio,
            direction,
            reserved,
            zero_offset_counts,
            torque_constant_nm_per_a,
            dac_full_scale_v,
            amplifier_a_per_v
        }),
        layout!(StatsRequest {
            protocol_version,
            reset,
            hdr_path
        }),
        layout!(Percentiles {
            count,
            p50,
            p90,
            p99,
            p999,
            p9999,
            max
        }),
        layout!(LoopStats {
            protocol_version,
            result,
            reason,
            cycles,
            overruns,
            stale_cycles,
            dropped_records,
            wake_latency,
            compute,
            sensor_to_actuator,
            period,
            step,
            rt_system_allocations,
            rt_pool_allocations
        }),
    ]
}
