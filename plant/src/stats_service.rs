//! The plant's stats thread: takes the loop's cycle records from a wait-free queue and
//! answers `{prefix}/plant/stats`, so the loop itself never scans a histogram or writes a
//! file. Its only errors are iceoryx2's, which the thread returns as they are.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_ipc::IpcError;
use steady_ipc::ServiceNames;
use steady_ipc::services;
use steady_ipc::timing::{CycleRecord, LoopStatsCollector, answer};

/// Ten seconds of records at 1 kHz: the thread drains them every millisecond.
pub const QUEUE_RECORDS: usize = 10_000;

/// `loop_core`: the core the plant loop is pinned to, which this thread keeps off;
/// `hdr_dir`: where a stats request's histogram log is written. The error is the OS's
/// refusal to start the thread.
pub fn spawn(
    names: &ServiceNames,
    mut records: rtrb::Consumer<CycleRecord>,
    stop: Arc<AtomicBool>,
    loop_core: Option<usize>,
    hdr_dir: steady_ipc::files::OutputDir,
) -> std::io::Result<std::thread::JoinHandle<Result<(), IpcError>>> {
    let service_name = names.plant_stats.clone();
    std::thread::Builder::new()
        .name("steady-plant-stats".into())
        .spawn(move || {
            if let Some(core) = loop_core {
                steady_rt::keep_off_core(core);
            }
            let node = services::node("steady-plant-stats")?;
            let server = services::server(&services::loop_stats(&node, &service_name)?)?;
            services::share_now();
            let mut stats = LoopStatsCollector::default();
            while !stop.load(Ordering::Relaxed) {
                while let Ok(r) = records.pop() {
                    stats.record(&r);
                }
                // A client's error drops its request, never the service.
                while let Ok(Some(request)) = server.receive() {
                    let r = *request.payload();
                    let _ =
                        request.send_copy(answer(&mut stats, &r, "steady-plant loop", &hdr_dir));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            Ok(())
        })
}
