//! The torque's fade when the loop stops driving the arm: a fault's over the configured
//! ramp, a stop's over `STOP_RAMP_S` (or the fault's, if that is shorter). The arm is
//! never let go with a jump.

/// A scale on the torque: 1 while driving, falling to 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ramp {
    level: f64,
    fault_step: f64,
    stop_step: f64,
}

impl Ramp {
    /// A fault fades out over `fault_cycles`, a stop over `stop_cycles` or the fault's
    /// if fewer. Both are at least one cycle.
    pub fn new(fault_cycles: u32, stop_cycles: u64) -> Self {
        let fault_step = 1.0 / fault_cycles.max(1) as f64;
        Self {
            level: 1.0,
            fault_step,
            stop_step: fault_step.max(1.0 / stop_cycles.max(1) as f64),
        }
    }

    pub fn full(&mut self) {
        self.level = 1.0;
    }

    /// One cycle less of torque, at the stop's rate while `stopping`.
    pub fn fade(&mut self, stopping: bool) {
        let step = if stopping {
            self.stop_step
        } else {
            self.fault_step
        };
        self.level = (self.level - step).max(0.0);
        // n steps of 1/n may leave a rounding residue: that is zero.
        if self.level < 1e-9 {
            self.level = 0.0;
        }
    }

    pub fn level(&self) -> f64 {
        self.level
    }

    /// Faded out: nothing left to send.
    pub fn is_out(&self) -> bool {
        self.level <= 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 200 fault cycles fade to exactly zero at the 200th, not a residue later; a stop's
    /// 50 at the 50th; a stop never fades slower than a fault.
    #[test]
    fn each_ramp_ends_at_zero_on_its_last_cycle() {
        for (stopping, cycles) in [(false, 200), (true, 50)] {
            let mut r = Ramp::new(200, 50);
            for k in 1..cycles {
                r.fade(stopping);
                assert!(!r.is_out(), "out after {k} of {cycles}");
            }
            r.fade(stopping);
            assert_eq!(r.level(), 0.0);
        }
        let mut short_fault = Ramp::new(20, 50);
        for _ in 0..20 {
            short_fault.fade(true);
        }
        assert!(short_fault.is_out());
        let mut r = Ramp::new(200, 50);
        r.fade(false);
        r.full();
        assert_eq!(r.level(), 1.0);
    }
}
