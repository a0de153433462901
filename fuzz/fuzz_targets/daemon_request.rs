//! Any bytes a foreign process could put in a DaemonRequest, decoded and validated:
//! the service side must never panic, and what it accepts must carry the protocol version.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut raw = [0u8; 64];
    let n = data.len().min(64);
    raw[..n].copy_from_slice(&data[..n]);
    let request = steady_ipc::DaemonRequest::from_bytes(&raw);
    let model = steady_model::PhantomModel::default();
    if steady_daemon::request::command(&request, &model).is_ok() {
        assert_eq!(request.protocol_version, steady_ipc::PROTOCOL_VERSION);
    }
});
