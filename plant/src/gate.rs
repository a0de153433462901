//! Which DAC commands the plant applies: one writer per plant. A command is applied only
//! if it answers a sample this plant sent and comes from the daemon session the plant is
//! bound to. The plant binds to the first session whose command passes, and rebinds only
//! when the bound session can no longer be driving: after its FINAL, or once the plant's
//! watchdog has zeroed the outputs because the session fell silent. Pure: no IO, no clock.

use steady_ipc::{DacCommand, dac_flags};

/// Why a command was refused; each is counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// From a session other than the bound one, or session 0.
    OtherSession,
    /// From the bound session after its FINAL.
    AfterFinal,
    /// Its `answers_seq` is 0 or beyond the last sample sent.
    UnsentSeq,
}

/// What to do with an admitted command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admitted {
    /// Apply it (its ENABLE flag says whether the outputs are driven).
    Apply,
    /// The bound session's FINAL: zero the outputs; its session has ended.
    Final,
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct GateCounts {
    pub session_refusals: u64,
    pub unsent_seq_refusals: u64,
}

#[derive(Debug, Default)]
pub struct CommandGate {
    /// The session whose commands are applied (None: not bound yet).
    bound: Option<u64>,
    /// The bound session sent FINAL.
    ended: bool,
    pub counts: GateCounts,
}

impl CommandGate {
    /// The bound session, 0 if none.
    pub fn session_id(&self) -> u64 {
        self.bound.unwrap_or(0)
    }

    /// Decides on `c`. `last_sent_seq`: the newest sample this plant published (0: none).
    /// `silent`: the plant's watchdog has zeroed the outputs since the bound session's
    /// last applied command.
    pub fn admit(
        &mut self,
        c: &DacCommand,
        last_sent_seq: u64,
        silent: bool,
    ) -> Result<Admitted, Refusal> {
        let verdict = self.judge(c, last_sent_seq, silent);
        match verdict {
            Err(Refusal::OtherSession | Refusal::AfterFinal) => self.counts.session_refusals += 1,
            Err(Refusal::UnsentSeq) => self.counts.unsent_seq_refusals += 1,
            Ok(_) => {}
        }
        verdict
    }

    fn judge(
        &mut self,
        c: &DacCommand,
        last_sent_seq: u64,
        silent: bool,
    ) -> Result<Admitted, Refusal> {
        if c.session_id == 0 {
            return Err(Refusal::OtherSession);
        }
        let is_final = c.flags & dac_flags::FINAL != 0;
        match self.bound {
            Some(s) if s == c.session_id && self.ended => return Err(Refusal::AfterFinal),
            // The bound session's last word zeroes the outputs whatever it answers (a
            // daemon stopping before any sample answers 0).
            Some(s) if s == c.session_id && is_final => {
                self.ended = true;
                return Ok(Admitted::Final);
            }
            Some(s) if s != c.session_id && !(self.ended || silent) => {
                return Err(Refusal::OtherSession);
            }
            _ => {}
        }
        if c.answers_seq == 0 || c.answers_seq > last_sent_seq {
            return Err(Refusal::UnsentSeq);
        }
        // Not bound, the same session, or a new one where the old cannot be driving.
        if self.bound != Some(c.session_id) {
            self.bound = Some(c.session_id);
            self.ended = false;
        }
        if is_final {
            self.ended = true;
            return Ok(Admitted::Final);
        }
        Ok(Admitted::Apply)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use steady_ipc::PROTOCOL_VERSION;

    fn command(session_id: u64, answers_seq: u64, flags: u32) -> DacCommand {
        DacCommand {
            protocol_version: PROTOCOL_VERSION,
            flags,
            answers_seq,
            daemon_time_ns: 0,
            dac: [32767; 3],
            reserved: 0,
            session_id,
        }
    }

    const ON: u32 = dac_flags::ENABLE;
    const FINAL: u32 = dac_flags::FINAL;

    #[test]
    fn the_first_session_binds_and_every_other_is_refused_and_counted() {
        let mut g = CommandGate::default();
        assert_eq!(g.session_id(), 0);
        assert_eq!(g.admit(&command(7, 1, ON), 1, false), Ok(Admitted::Apply));
        assert_eq!(g.session_id(), 7);
        for k in 0..760 {
            assert_eq!(
                g.admit(&command(8 + k, 1, ON), 1, false),
                Err(Refusal::OtherSession)
            );
        }
        assert_eq!(
            g.admit(&command(0, 1, ON), 1, false),
            Err(Refusal::OtherSession)
        );
        assert_eq!(g.admit(&command(7, 1, ON), 1, false), Ok(Admitted::Apply));
        assert_eq!(g.session_id(), 7);
        assert_eq!(
            g.counts,
            GateCounts {
                session_refusals: 761,
                unsent_seq_refusals: 0
            }
        );
    }

    #[test]
    fn a_command_answering_a_sample_never_sent_is_refused_and_binds_nothing() {
        let mut g = CommandGate::default();
        assert_eq!(
            g.admit(&command(9, 0, ON), 5, false),
            Err(Refusal::UnsentSeq)
        );
        assert_eq!(
            g.admit(&command(9, 6, ON), 5, false),
            Err(Refusal::UnsentSeq)
        );
        assert_eq!(
            g.admit(&command(9, u64::MAX, ON), 5, false),
            Err(Refusal::UnsentSeq)
        );
        assert_eq!(g.session_id(), 0, "nothing bound");
        assert_eq!(g.admit(&command(3, 5, ON), 5, false), Ok(Admitted::Apply));
        assert_eq!(g.admit(&command(3, 4, ON), 5, false), Ok(Admitted::Apply));
        assert_eq!(
            g.admit(&command(3, 6, ON), 5, false),
            Err(Refusal::UnsentSeq)
        );
        assert_eq!(g.counts.unsent_seq_refusals, 4);
        assert_eq!(g.counts.session_refusals, 0);
    }

    #[test]
    fn final_sticks_and_a_new_session_may_bind_after_it() {
        let mut g = CommandGate::default();
        assert_eq!(g.admit(&command(4, 1, ON), 1, false), Ok(Admitted::Apply));
        // A FINAL answering nothing still ends the session (it only zeroes).
        assert_eq!(
            g.admit(&command(4, 0, FINAL), 1, false),
            Ok(Admitted::Final)
        );
        for flags in [ON, FINAL, 0] {
            assert_eq!(
                g.admit(&command(4, 1, flags), 1, false),
                Err(Refusal::AfterFinal)
            );
        }
        assert_eq!(g.counts.session_refusals, 3);
        // A new daemon after a clean stop: bound at once.
        assert_eq!(g.admit(&command(5, 1, ON), 1, false), Ok(Admitted::Apply));
        assert_eq!(g.session_id(), 5);
        assert_eq!(
            g.admit(&command(4, 1, ON), 1, false),
            Err(Refusal::OtherSession)
        );
    }

    #[test]
    fn a_silent_session_is_replaced_only_once_the_watchdog_zeroed_the_outputs() {
        let mut g = CommandGate::default();
        assert_eq!(g.admit(&command(1, 1, ON), 1, false), Ok(Admitted::Apply));
        // Within the watchdog time the bound session may still be driving.
        assert_eq!(
            g.admit(&command(2, 1, ON), 1, false),
            Err(Refusal::OtherSession)
        );
        // Silent past it, outputs zeroed: the next valid command of any session binds.
        assert_eq!(
            g.admit(&command(2, 9, ON), 1, true),
            Err(Refusal::UnsentSeq)
        );
        assert_eq!(g.session_id(), 1);
        assert_eq!(g.admit(&command(2, 1, ON), 1, true), Ok(Admitted::Apply));
        assert_eq!(g.session_id(), 2);
        assert_eq!(
            g.admit(&command(1, 1, ON), 1, false),
            Err(Refusal::OtherSession)
        );
    }
}
