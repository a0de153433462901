//! A blocking client for the daemon's and the plant's command services, with a bound on
//! every wait: no daemon running is an error within the timeout, never a hang.

use crate::messages::*;
use crate::names::ServiceNames;
use crate::request::Request;
use crate::services::{self, BoxError, Ipc};
use iceoryx2::port::client::Client as IoxClient;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

pub struct Clients {
    _node: Node<Ipc>,
    daemon: IoxClient<Ipc, DaemonRequest, (), DaemonStatus, ()>,
    plant: IoxClient<Ipc, PlantRequest, (), PlantStatus, ()>,
    daemon_stats: IoxClient<Ipc, StatsRequest, (), LoopStats, ()>,
    plant_stats: IoxClient<Ipc, StatsRequest, (), LoopStats, ()>,
    timeout: Duration,
}

impl Clients {
    pub fn new(names: &ServiceNames, timeout: Duration) -> Result<Self, BoxError> {
        let node = services::node("steady-client")?;
        let daemon_service = services::daemon_command(&node, names)?;
        let plant_service = services::plant_command(&node, names)?;
        let daemon_stats_service = services::loop_stats(&node, &names.daemon_stats)?;
        let plant_stats_service = services::loop_stats(&node, &names.plant_stats)?;
        let daemon = daemon_service.client_builder().create()?;
        let plant = plant_service.client_builder().create()?;
        let daemon_stats = daemon_stats_service.client_builder().create()?;
        let plant_stats = plant_stats_service.client_builder().create()?;
        for id in [daemon.id(), plant.id(), daemon_stats.id(), plant_stats.id()] {
            crate::access::note_port(id.value());
        }
        services::share_and_nudge(|| {
            let nudge = (
                daemon_service.client_builder().create().ok()?,
                plant_service.client_builder().create().ok()?,
                daemon_stats_service.client_builder().create().ok()?,
                plant_stats_service.client_builder().create().ok()?,
            );
            for id in [nudge.0.id(), nudge.1.id(), nudge.2.id(), nudge.3.id()] {
                crate::access::note_port(id.value());
            }
            Some(nudge)
        });
        Ok(Self {
            _node: node,
            daemon,
            plant,
            daemon_stats,
            plant_stats,
            timeout,
        })
    }

    /// Sends a request to the daemon and waits for its answer: the one to this request
    /// (iceoryx2 pairs each answer with its request), never another's.
    pub fn request(&self, request: &Request) -> Result<DaemonStatus, BoxError> {
        self.daemon_raw(request.encode())
    }

    /// Sends a request exactly as given (a foreign sender's, wrong version and all).
    pub fn daemon_raw(&self, request: DaemonRequest) -> Result<DaemonStatus, BoxError> {
        let pending = self.daemon.send_copy(request)?;
        let answer = self.wait("steadyd", || Ok(pending.receive()?.map(|r| *r.payload())));
        // The daemon answers every command it took; one the client gave up on may still be
        // applied: say so rather than "timed out".
        match answer {
            Err(_) if request.kind != crate::messages::daemon_request::STATUS => Err(format!(
                "no reply from steadyd within {} ms; the command may have been applied: check status",
                self.timeout.as_millis()
            )
            .into()),
            other => other,
        }
    }

    /// Sends a request to the plant and waits for its answer.
    pub fn plant(&self, kind: u32, values: [f64; 6]) -> Result<PlantStatus, BoxError> {
        let pending = self.plant.send_copy(PlantRequest::new(kind, values))?;
        self.wait("steady-plant", || {
            Ok(pending.receive()?.map(|r| *r.payload()))
        })
    }

    /// The daemon's timing histograms; `reset` clears them after answering; `hdr_path`
    /// (absolute) asks the daemon to write them as an HdrHistogram interval log.
    pub fn stats(&self, reset: bool, hdr_path: Option<&str>) -> Result<LoopStats, BoxError> {
        let pending = self
            .daemon_stats
            .send_copy(StatsRequest::new(reset, hdr_path))?;
        self.wait("steadyd", || Ok(pending.receive()?.map(|r| *r.payload())))
    }

    /// The same for the plant's loop.
    pub fn plant_stats(&self, reset: bool, hdr_path: Option<&str>) -> Result<LoopStats, BoxError> {
        let pending = self
            .plant_stats
            .send_copy(StatsRequest::new(reset, hdr_path))?;
        self.wait("steady-plant", || {
            Ok(pending.receive()?.map(|r| *r.payload()))
        })
    }

    fn wait<T>(
        &self,
        who: &str,
        mut poll: impl FnMut() -> Result<Option<T>, BoxError>,
    ) -> Result<T, BoxError> {
        let since = Instant::now();
        loop {
            if let Some(answer) = poll()? {
                return Ok(answer);
            }
            if since.elapsed() > self.timeout {
                return Err(format!(
                    "no answer from {who} within {} ms: is it running?",
                    self.timeout.as_millis()
                )
                .into());
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}
