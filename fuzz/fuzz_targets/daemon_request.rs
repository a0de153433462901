//! Any bytes a foreign process could put in a DaemonRequest, decoded and validated:
//! parse must never panic, and what it accepts must carry the protocol version.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut raw = [0u8; 56];
    let n = data.len().min(56);
    raw[..n].copy_from_slice(&data[..n]);
    let request = steady_daemon::service::request_from_bytes(&raw);
    let snapshot = steady_ipc::DaemonStatus {
        stiffness_n_per_m: 38.44,
        damping_n_s_per_m: 12.40,
        eta: 0.001,
        gamma: 1.0,
        t_it_s: 0.001,
        ..Default::default()
    };
    if steady_daemon::service::parse(&request, &snapshot).is_ok() {
        assert_eq!(request.protocol_version, steady_ipc::PROTOCOL_VERSION);
    }
});
