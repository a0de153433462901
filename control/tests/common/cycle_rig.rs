//! steadyd's cycle fed samples of an arm at q = 0 (counts 0) from a plant in calibration
//! 7, one period apart unless a test says otherwise.

use steady_control::ControllerConfig;
use steady_control::cycle::*;

pub const PERIOD_NS: i64 = 1_000_000;
pub const CALIBRATION_ID: u64 = 7;

/// steadyd's defaults with the simulation gains of Table I, in calibration 7.
pub fn cycle_config(lockstep: bool) -> CycleConfig {
    CycleConfig {
        calibration_id: CALIBRATION_ID,
        ..CycleConfig::steadyd(
            ControllerConfig::table_i_simulation(0.001).unwrap(),
            lockstep,
        )
    }
}

pub struct CycleRig {
    pub cycle: ControlCycle,
    pub seq: u64,
    pub now_ns: i64,
}

impl CycleRig {
    pub fn new(cfg: CycleConfig) -> Self {
        Self {
            cycle: ControlCycle::new(cfg).unwrap(),
            seq: 0,
            now_ns: 0,
        }
    }

    /// The plant's next sample: a lockstep plant's, the arm at counts 0.
    pub fn sample(&mut self) -> PlantSample {
        self.seq += 1;
        PlantSample {
            seq: self.seq,
            plant_time_ns: self.seq * PERIOD_NS as u64,
            reading: Reading::Counts([0; 3]),
            flags: PlantFlags {
                lockstep: true,
                ..PlantFlags::default()
            },
            calibration_id: CALIBRATION_ID,
            applied_command_seq: 0,
            command_latency_ns: 0,
        }
    }

    /// One cycle `dt_ns` after the last, with the plant's next sample or none.
    pub fn step_after(
        &mut self,
        dt_ns: i64,
        answered: bool,
        command: Option<Command>,
        stop: bool,
    ) -> CycleOutput {
        self.now_ns += dt_ns;
        let sample = answered.then(|| self.sample());
        self.cycle.step(&CycleInput {
            now_ns: self.now_ns,
            sample,
            command,
            stop,
        })
    }

    /// One cycle a period after the last, with this sample or none.
    pub fn step(&mut self, sample: Option<PlantSample>, command: Option<Command>) -> CycleOutput {
        self.now_ns += PERIOD_NS;
        self.cycle.step(&CycleInput {
            now_ns: self.now_ns,
            sample,
            command,
            stop: false,
        })
    }

    /// `cycles` cycles with a sample each; the last one's output.
    pub fn run(&mut self, cycles: usize) -> CycleOutput {
        let mut last = None;
        for _ in 0..cycles {
            last = Some(self.step_after(PERIOD_NS, true, None, false));
        }
        last.unwrap()
    }

    /// One cycle with a sample and the command; the cycle's reply.
    pub fn command(&mut self, command: Command) -> Option<Result<(), Refusal>> {
        self.step_after(PERIOD_NS, true, Some(command), false).reply
    }
}
