//! What the RT thread publishes about itself, by value through lock-free queues.

use steady_ipc::Telemetry;

/// The daemon's state, as of one cycle.
#[derive(Debug, Clone, Copy, Default)]
pub struct Snapshot {
    pub mode: u32,
    pub flags: u32,
    pub fault_bits: u32,
    pub cycle: u64,
    pub overruns: u64,
    pub stale_samples: u64,
    pub rejected_messages: u64,
    pub last_sample_cycle: u64,
    pub fault_cycle: u64,
    pub x_m: [f64; 3],
    pub x_d_m: [f64; 3],
    pub set_point_m: [f64; 3],
    pub learned_force_n: [f64; 3],
    pub payload_estimate_kg: f64,
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
    pub eta: f64,
    pub gamma: f64,
    pub t_it_s: f64,
    pub wake_latency_ns: [i64; 4],
    pub compute_ns: [i64; 4],
}

/// Everything the RT thread sends out.
#[derive(Debug, Clone, Copy)]
pub enum Outbound {
    Telemetry(Telemetry),
    Snapshot(Snapshot),
    Reply(crate::command::Reply),
}
