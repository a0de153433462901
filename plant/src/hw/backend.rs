//! The hardware plant: a board's counters and analog outputs behind the same Backend as
//! the simulation. The board's counts, unwrapped and counted from the home pose, go out
//! as they are, in the arm's calibration (`HwCalibration::calibration`, published in
//! PlantInfo); DAC codes in that calibration become volts on the board's channels. Every
//! error path and the end of the process leave 0 V out.

use super::board::{Board, BoardError, BoardWatchdog};
use super::calibration::{CalibrationError, HwCalibration, count_delta};
use crate::backend::{Backend, BackendError, RequestError};
use nalgebra::Vector3;
use steady_ipc::{PlantRequest, plant_request};
use steady_model::{Calibration, PhantomModel};
use thiserror::Error;

/// Why the hardware backend could not start.
#[derive(Debug, Error)]
pub enum HwStartError {
    #[error(transparent)]
    Wiring(#[from] CalibrationError),
    #[error(transparent)]
    Board(#[from] BoardError),
}

pub struct HwBackend<B: Board> {
    board: B,
    wiring: HwCalibration,
    /// The arm's, from the wiring: what the published counts and the daemon's codes mean.
    calibration: Calibration,
    model: PhantomModel,
    last_raw: [i32; 3],
    /// The board's counts since the home pose, unwrapped: what the plant publishes.
    counts_since_home: [i64; 3],
    /// A write that failed, reported by the next `poll`.
    write_error: Option<BoardError>,
    board_watchdog: BoardWatchdog,
}

impl<B: Board> HwBackend<B> {
    /// Checks the wiring before the board is touched, then starts the board's watchdog;
    /// with `home`, the arm is at its reset pose and the counters are zeroed there.
    pub fn new(mut board: B, wiring: HwCalibration, home: bool) -> Result<Self, HwStartError> {
        wiring.validate()?;
        let calibration = wiring.calibration().map_err(CalibrationError::from)?;
        let (enc, dac) = (wiring.encoder_channels(), wiring.dac_channels());
        board.write_analog(&dac, &[0.0; 3])?;
        if home {
            board.set_encoder_counts(&enc, &[0; 3])?;
        }
        let last_raw = board.read_encoders(&enc)?;
        let board_watchdog = board.start_watchdog(&dac, wiring.board.watchdog_s)?;
        Ok(Self {
            board,
            calibration,
            model: PhantomModel::default(),
            last_raw,
            // Without --home the counters are taken to have been zeroed at home before; a
            // raw counter just below that zero reads as a small negative count.
            counts_since_home: last_raw.map(|r| count_delta(0, r, wiring.board.encoder_bits)),
            write_error: None,
            board_watchdog,
            wiring,
        })
    }

    /// Whether the board itself zeroes the outputs if this process stops reloading it.
    pub fn board_watchdog(&self) -> &BoardWatchdog {
        &self.board_watchdog
    }

    fn read_raw(&mut self) -> Result<[i32; 3], BoardError> {
        self.board.read_encoders(&self.wiring.encoder_channels())
    }

    /// Counts since home from the board's raw counters.
    fn unwrap(&mut self, raw: [i32; 3]) {
        let bits = self.wiring.board.encoder_bits;
        for ((total, last), now) in self
            .counts_since_home
            .iter_mut()
            .zip(&self.last_raw)
            .zip(&raw)
        {
            *total += count_delta(*last, *now, bits);
        }
        self.last_raw = raw;
    }
}

impl<B: Board> Backend for HwBackend<B> {
    fn is_simulated(&self) -> bool {
        false
    }

    fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    fn read_counts(&self) -> [i64; 3] {
        self.counts_since_home
    }

    fn write_dac(&mut self, codes: &[i32; 3]) {
        // Full scale is output_limit_v: a code at full scale is the board's clip, and the
        // runner flags it (DAC_SATURATED).
        let volts = self.wiring.volts_from_codes(&self.calibration, codes);
        if let Err(e) = self.board.write_analog(&self.wiring.dac_channels(), &volts) {
            self.board.shut_down(&self.wiring.dac_channels());
            self.write_error.get_or_insert(e);
        }
    }

    /// Reads, then reloads: the reload says whether the watchdog expired at any time
    /// since the last one, the read included, so counts of an arm the board had let go
    /// (outputs at 0 V) are never published as those of a driven one.
    fn poll(&mut self) -> Result<(), BackendError> {
        let result = match self.write_error.take() {
            Some(e) => Err(e),
            None => {
                let raw = self.read_raw();
                self.board
                    .reload_watchdog()
                    .and(raw)
                    .map(|raw| self.unwrap(raw))
            }
        };
        result.map_err(|e| {
            self.board.shut_down(&self.wiring.dac_channels());
            e.into()
        })
    }

    fn advance(&mut self, _dt_s: f64) -> Result<(), BackendError> {
        Ok(()) // the arm moves by itself
    }

    fn event(&mut self, request: &PlantRequest) -> Result<(), RequestError> {
        match request.kind {
            plant_request::STATUS => Ok(()),
            _ => Err(RequestError::Hardware),
        }
    }

    /// Unknown on hardware (NaN): the weight is what steadyd learns.
    fn payload_kg(&self) -> f64 {
        f64::NAN
    }

    /// The published counts read through the published calibration, as steadyd reads them.
    fn q_rad(&self) -> Vector3<f64> {
        self.calibration.angle_from_counts(&self.counts_since_home)
    }

    fn x_m(&self) -> Vector3<f64> {
        self.model.forward_kinematics(&self.q_rad())
    }
}

impl<B: Board> Drop for HwBackend<B> {
    fn drop(&mut self) {
        self.board.shut_down(&self.wiring.dac_channels());
    }
}

#[cfg(test)]
mod tests {
    use super::super::calibration::JointWiring;
    use super::*;

    /// A board whose counters read raw 24-bit values and which records what is written.
    struct Recorder {
        raw: [i32; 3],
        volts: Vec<[f64; 3]>,
        shut_down: std::rc::Rc<std::cell::Cell<bool>>,
    }

    impl Board for Recorder {
        fn read_encoders(&mut self, _: &[u32; 3]) -> Result<[i32; 3], BoardError> {
            Ok(self.raw)
        }
        fn write_analog(&mut self, _: &[u32; 3], v: &[f64; 3]) -> Result<(), BoardError> {
            self.volts.push(*v);
            Ok(())
        }
        fn set_encoder_counts(&mut self, _: &[u32; 3], c: &[i32; 3]) -> Result<(), BoardError> {
            self.raw = *c;
            Ok(())
        }
        fn start_watchdog(&mut self, _: &[u32; 3], _: f64) -> Result<BoardWatchdog, BoardError> {
            Ok(BoardWatchdog::Armed)
        }
        fn reload_watchdog(&mut self) -> Result<(), BoardError> {
            Ok(())
        }
        fn shut_down(&mut self, _: &[u32; 3]) {
            self.shut_down.set(true);
        }
    }

    #[test]
    fn counts_just_below_zero_read_as_small_negative_counts_without_home() {
        let board = Recorder {
            raw: [(1 << 24) - 10, 0, 20],
            volts: Vec::new(),
            shut_down: Default::default(),
        };
        let wiring = HwCalibration::reference_phantom();
        let per_rev = 4096.0 * 13.3;
        let b = HwBackend::new(board, wiring, false).unwrap();
        assert_eq!(b.read_counts(), [-10, 0, 20]);
        // The centre of count -10's interval.
        assert!((b.q_rad().x + 9.5 * std::f64::consts::TAU / per_rev).abs() < 1e-12);
        // The first write is the 0 V of the start.
        assert_eq!(b.board.volts, vec![[0.0; 3]]);
    }

    #[test]
    fn the_board_counts_go_out_as_they_are_and_outputs_are_zeroed_on_drop() {
        let shut_down = std::rc::Rc::new(std::cell::Cell::new(false));
        let board = Recorder {
            raw: [0; 3],
            volts: Vec::new(),
            shut_down: shut_down.clone(),
        };
        let mut b = HwBackend::new(board, HwCalibration::reference_phantom(), true).unwrap();
        b.board.raw = [1000, -2000 & 0xff_ffff, 3000];
        b.poll().unwrap();
        assert_eq!(
            b.read_counts(),
            [1000, -2000, 3000],
            "no second quantisation"
        );
        assert_eq!(
            b.q_rad(),
            b.calibration().angle_from_counts(&b.read_counts())
        );
        // Joint 2 counts backwards (direction -1): -2000 counts is a positive angle.
        assert!(b.q_rad().y > 0.0);
        b.write_dac(&[1000, 0, 0]);
        assert!(b.board.volts.last().unwrap()[0] > 0.0);
        assert!(!shut_down.get());
        drop(b);
        assert!(
            shut_down.get(),
            "dropping the backend must zero the outputs"
        );
    }

    /// A board whose watchdog expired while the plant was not running: its counters show
    /// the arm fallen, and its reload says expired.
    struct Expired {
        raw: [i32; 3],
        expired: bool,
    }

    impl Board for Expired {
        fn read_encoders(&mut self, _: &[u32; 3]) -> Result<[i32; 3], BoardError> {
            Ok(self.raw)
        }
        fn write_analog(&mut self, _: &[u32; 3], _: &[f64; 3]) -> Result<(), BoardError> {
            Ok(())
        }
        fn set_encoder_counts(&mut self, _: &[u32; 3], c: &[i32; 3]) -> Result<(), BoardError> {
            self.raw = *c;
            Ok(())
        }
        fn start_watchdog(&mut self, _: &[u32; 3], _: f64) -> Result<BoardWatchdog, BoardError> {
            Ok(BoardWatchdog::Armed)
        }
        fn reload_watchdog(&mut self) -> Result<(), BoardError> {
            match self.expired {
                true => Err(BoardError::WatchdogExpired { timeout_s: 0.05 }),
                false => Ok(()),
            }
        }
        fn shut_down(&mut self, _: &[u32; 3]) {}
    }

    #[test]
    fn counts_read_across_a_board_watchdog_expiry_are_never_taken() {
        let board = Expired {
            raw: [0; 3],
            expired: false,
        };
        let mut b = HwBackend::new(board, HwCalibration::reference_phantom(), true).unwrap();
        b.board.raw = [10, 20, 30];
        b.poll().unwrap();
        assert_eq!(b.read_counts(), [10, 20, 30]);
        // The stall: the board let the arm go and it fell; the read comes before the
        // reload that says so.
        b.board.raw = [10, 2000, 30];
        b.board.expired = true;
        let err = b.poll().unwrap_err();
        assert!(err.to_string().contains("watchdog expired"), "{err}");
        assert_eq!(
            b.read_counts(),
            [10, 20, 30],
            "the fallen counts are not published"
        );
    }

    #[test]
    fn a_wiring_that_cannot_be_a_calibration_never_touches_the_board() {
        let board = Recorder {
            raw: [0; 3],
            volts: Vec::new(),
            shut_down: Default::default(),
        };
        let mut wiring = HwCalibration::reference_phantom();
        wiring.joint[1].amplifier_v_per_a = 1.0;
        let err = HwBackend::new(board, wiring, true).err().unwrap();
        assert!(matches!(err, HwStartError::Wiring(_)), "{err}");
        assert!(
            err.to_string().contains("joint 2: amplifier_v_per_a = 1"),
            "{err}"
        );
    }

    /// A board on a PHANTOM whose joints sit at known true angles: incremental 24-bit
    /// counters that read raw (0 to 2^24 - 1) and count floor(direction * (q - q at the
    /// last reset) / resolution) from their reset value, on the wiring's channels; analog
    /// outputs recorded by channel.
    struct Arm {
        wiring: HwCalibration,
        q: [f64; 3],
        /// Per joint: q and the count set at the last reset.
        reset: [(f64, i64); 3],
        volts: [f64; 8],
    }

    impl Arm {
        fn joint_of(&self, channel: u32, f: fn(&JointWiring) -> u32) -> usize {
            self.wiring
                .joint
                .iter()
                .position(|j| f(j) == channel)
                .unwrap()
        }

        fn count(&self, joint: usize) -> i64 {
            let j = &self.wiring.joint[joint];
            let per_rad = j.counts_per_joint_rev() / std::f64::consts::TAU;
            let (q0, c0) = self.reset[joint];
            (j.encoder_direction as f64 * (self.q[joint] - q0) * per_rad).floor() as i64 + c0
        }

        /// The joint torques the outputs make through the amplifiers and motors.
        fn torque(&self) -> [f64; 3] {
            std::array::from_fn(|i| {
                let j = &self.wiring.joint[i];
                j.dac_direction as f64 * self.volts[j.dac_channel as usize] / j.amplifier_v_per_a
                    * j.torque_constant_nm_per_a
                    * j.capstan_ratio
            })
        }
    }

    impl Board for Arm {
        fn read_encoders(&mut self, channels: &[u32; 3]) -> Result<[i32; 3], BoardError> {
            Ok(channels.map(|c| {
                let joint = self.joint_of(c, |j| j.encoder_channel);
                self.count(joint).rem_euclid(1 << 24) as i32
            }))
        }
        fn write_analog(&mut self, channels: &[u32; 3], v: &[f64; 3]) -> Result<(), BoardError> {
            for (c, v) in channels.iter().zip(v) {
                self.volts[*c as usize] = v.clamp(-10.0, 10.0);
            }
            Ok(())
        }
        fn set_encoder_counts(
            &mut self,
            channels: &[u32; 3],
            c: &[i32; 3],
        ) -> Result<(), BoardError> {
            for (channel, count) in channels.iter().zip(c) {
                let joint = self.joint_of(*channel, |j| j.encoder_channel);
                self.reset[joint] = (self.q[joint], *count as i64);
            }
            Ok(())
        }
        fn start_watchdog(&mut self, _: &[u32; 3], _: f64) -> Result<BoardWatchdog, BoardError> {
            Ok(BoardWatchdog::Armed)
        }
        fn reload_watchdog(&mut self) -> Result<(), BoardError> {
            Ok(())
        }
        fn shut_down(&mut self, _: &[u32; 3]) {
            self.volts = [0.0; 8];
        }
    }

    /// Nothing like the reference arm: other channels, counts per turn, capstans,
    /// directions (the DAC's against the encoder's on two joints), amplifier, torque
    /// constants, output limit, DAC width and a home pose off zero.
    fn odd_wiring() -> HwCalibration {
        let joint = |encoder_channel,
                     encoder_direction,
                     counts_per_motor_rev,
                     capstan_ratio,
                     dac_channel,
                     dac_direction,
                     torque_constant_nm_per_a,
                     home_rad| JointWiring {
            encoder_channel,
            encoder_direction,
            counts_per_motor_rev,
            capstan_ratio,
            dac_channel,
            dac_direction,
            amplifier_v_per_a: 2.5,
            torque_constant_nm_per_a,
            home_rad,
        };
        let wiring = HwCalibration {
            board: super::super::calibration::BoardLimits {
                encoder_bits: 24,
                output_limit_v: 7.5,
                watchdog_s: 0.05,
                dac_bits: 14,
            },
            joint: [
                joint(5, -1, 2000.0, 9.7, 3, 1, 0.031, 0.3),
                joint(1, 1, 1024.0, 12.25, 6, 1, 0.0187, -0.2),
                joint(7, -1, 4096.0, 10.5, 0, 1, 0.0254, 0.75),
            ],
        };
        wiring.validate().unwrap();
        wiring
    }

    #[test]
    fn a_non_default_wiring_publishes_counts_its_calibration_reads_as_the_true_angle() {
        let wiring = odd_wiring();
        let home = wiring.joint.map(|j| j.home_rad);
        let arm = Arm {
            wiring: wiring.clone(),
            q: home,
            // Counters left anywhere by a previous run: --home resets them.
            reset: [(0.0, 123_456), (0.0, -7), (0.0, 16_000_000)],
            volts: [0.0; 8],
        };
        let mut b = HwBackend::new(arm, wiring.clone(), true).unwrap();
        let cal = *b.calibration();
        assert_eq!(cal, wiring.calibration().unwrap());
        assert_ne!(cal, Calibration::default());
        let res = cal.encoder_resolution_rad();
        // Each joint swept over +-1.2 rad around home and back, through the counters' wrap
        // below zero, in steps that are no multiple of a count.
        let mut worst = [0.0f64; 3];
        for k in -2400..=2400 {
            let s = (k as f64 * 0.000_5).sin() * 2.4;
            b.board.q = std::array::from_fn(|i| home[i] + s * [0.5, -0.45, 0.4][i]);
            b.poll().unwrap();
            let q = cal.angle_from_counts(&b.read_counts());
            for i in 0..3 {
                let err = (q[i] - b.board.q[i]).abs() / res[i];
                worst[i] = worst[i].max(err);
                assert!(
                    err <= 1.0,
                    "joint {}: true {} rad, read {} rad: {err} counts off",
                    i + 1,
                    b.board.q[i],
                    q[i]
                );
            }
            assert_eq!(
                b.q_rad(),
                q,
                "PlantStatus reads the published counts the same way"
            );
        }
        assert!(
            worst.iter().all(|w| *w > 0.4),
            "the sweep saw whole counts: {worst:?}"
        );

        // Codes of this calibration become the torque it says they are, whatever the two
        // directions, on the wiring's own channels.
        let want = Vector3::new(0.15, -0.08, 0.11);
        let codes = cal.dac_from_torque(&want);
        assert_eq!(codes.saturated, [false; 3]);
        b.write_dac(&codes.codes);
        let got = b.board.torque();
        let dac_res = cal.dac_resolution_nm();
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() <= 0.5 * dac_res[i] + 1e-15,
                "joint {}: {} N m for {} N m",
                i + 1,
                got[i],
                want[i]
            );
        }
        // Full scale is the output limit, exactly.
        let max = cal.dac_max_code();
        b.write_dac(&[max, -max, max]);
        let v = b.board.volts;
        assert_eq!([v[3].abs(), v[6].abs(), v[0].abs()], [7.5; 3]);
    }
}
