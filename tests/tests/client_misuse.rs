//! Issue 28, hazard 2: a client that sends requests and drops them unread must not end
//! the daemon's services. The service thread holds a command until its cycle answers; a
//! client with `max_active_requests_per_client` of them held and one more sent made
//! `server.receive()` fail (iceoryx2 `ExceedsMaxBorrows`), and the thread returned on it:
//! status, telemetry and every later command went unanswered while the loop drove on.

use std::time::Duration;
use steady_ipc::iceoryx2::prelude::PortFactory;
use steady_ipc::services;
use steady_ipc::*;
use steady_tests::Rig;

#[test]
fn a_client_dropping_held_requests_leaves_the_command_service_answering() {
    let rig = Rig::start(
        "misuse-held",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let plant = rig.plant.as_ref().unwrap();
    // A stopped lockstep plant stops the cycles: the daemon holds every command it takes.
    plant.signal(libc::SIGSTOP);
    let node = services::node("misuse-client").unwrap();
    let factory = services::daemon_command(&node, &rig.names).unwrap();
    let client = factory.client_builder().create().unwrap();
    let limit = factory.static_config().max_active_requests_per_client();
    for round in 0..3 {
        let sent: Vec<_> = (0..=limit)
            .filter_map(|_| client.send_copy(Request::Hold.encode()).ok())
            .collect();
        assert!(!sent.is_empty(), "round {round}: no request could be sent");
        std::thread::sleep(Duration::from_millis(20));
        drop(sent);
    }
    drop(client);
    plant.signal(libc::SIGCONT);
    // Another client is answered: the service thread lives.
    let s = rig.wait_until(Duration::from_secs(10), |s| s.cycle > 0);
    assert_eq!(s.result, result_code::OK, "{}", s.reason.text());
    let hold = rig.clients.request(&Request::Hold).expect("hold answered");
    assert_eq!(hold.result, result_code::OK, "{}", hold.reason.text());
    let stats = rig.clients.stats(false, None).expect("stats answered");
    assert!(stats.wake_latency.count > 0);
}
