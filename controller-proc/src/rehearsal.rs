//! The law's step kept warm for the real-time chain. The controller steps one frame in
//! ten and wakes on the nine between only to forward the command in force, so by its next
//! step the step's code, branch history and data have been pushed out by the other stages
//! and by whatever the host ran: on a KVM guest a step after 10 ms away cost 3-4x its
//! back-to-back time, and that step sits on the frame's critical path.
//!
//! A spare copy of the law, one step behind, repeats the live law's last step on the frame
//! before a controller frame, after that frame's command is out (off the critical path),
//! and then the two trade places: the step that answers the next measurement runs on code
//! and data touched a frame ago. The law is deterministic (its state and the measurement
//! decide its output), so after the repeat the spare is the live law bit for bit and the
//! commands are those of a plain run. (The controller process then has the new live law
//! read its instruments ahead, [`Controller::prepare`], rehearsed or not.) Both copies are
//! built at start-up; none of this allocates.

use crate::Controller;
use f16_model::StateVector;

/// How many live steps the spare may fall behind (frames before a controller frame lost
/// to misses) before it is given up: past this it is out of step and never traded in.
pub const MAX_BEHIND: usize = 8;

/// The spare copy and the steps it has yet to repeat.
#[derive(Debug)]
pub struct Rehearsal {
    spare: Box<Controller>,
    /// Inputs of the live law's steps the spare has not repeated, oldest first (capacity
    /// [`MAX_BEHIND`], allocated once).
    behind: Vec<StateVector>,
    /// More steps were missed than `behind` holds: the spare no longer follows.
    lost: bool,
    /// Rehearsals run (each followed by a trade).
    rehearsals: u64,
}

impl Rehearsal {
    /// A spare of `live` in its present state.
    pub fn new(live: &Controller) -> Self {
        Self {
            spare: Box::new(live.clone()),
            behind: Vec::with_capacity(MAX_BEHIND),
            lost: false,
            rehearsals: 0,
        }
    }

    /// After each step of the live law: the measurement it answered.
    pub fn stepped(&mut self, y: &StateVector) {
        if self.behind.len() < MAX_BEHIND {
            self.behind.push(*y);
        } else {
            self.lost = true;
        }
    }

    /// Off the critical path, before the live law's next step: the spare repeats the steps
    /// it has not made, in order, and takes the live law's place. `false` (nothing done)
    /// when there is no step to repeat or the spare has been given up.
    pub fn rehearse(&mut self, live: &mut Box<Controller>) -> bool {
        if self.lost || self.behind.is_empty() {
            return false;
        }
        for y in self.behind.drain(..) {
            self.spare.step(&y);
        }
        std::mem::swap(live, &mut self.spare);
        self.rehearsals += 1;
        true
    }

    /// Rehearsals run so far.
    pub fn rehearsals(&self) -> u64 {
        self.rehearsals
    }

    /// Whether the spare fell more than [`MAX_BEHIND`] steps behind and was given up.
    pub fn lost(&self) -> bool {
        self.lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::measured;

    /// The outputs of a plain run and of one rehearsed before the steps `rehearse_before`
    /// says are the same bits over 600 steps; the trades made.
    fn same_commands(s: &scenario::Scenario, rehearse_before: impl Fn(u64) -> bool) -> u64 {
        let trim = s.trim().unwrap();
        let mut plain = Controller::with_trim(s, &trim);
        let mut live = Box::new(Controller::with_trim(s, &trim));
        let mut r = Rehearsal::new(&live);
        let mut traded = 0;
        for k in 0..600 {
            if rehearse_before(k) && r.rehearse(&mut live) {
                traded += 1;
            }
            let y = measured(&trim, k);
            let a = plain.step(&y);
            let b = live.step(&y);
            r.stepped(&y);
            // Debug prints each f64 so that it reads back to the same bits.
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{} step {k}", s.name);
        }
        traded
    }

    #[test]
    fn a_rehearsed_law_commands_what_a_plain_one_does() {
        let mut laws = Vec::new();
        for law in [
            scenario::Law::ShinKim,
            scenario::Law::CommandFiltered,
            scenario::Law::Indi,
        ] {
            let mut s = scenario::builtin("case1_f16_act").unwrap();
            s.controller.law = law;
            laws.push(s);
        }
        laws.push(scenario::builtin("delay_50ms_f16_act_comp").unwrap());
        for s in &laws {
            // Before every step, as the chain does when no frame is lost.
            assert_eq!(same_commands(s, |k| k > 0), 599);
            // Some rehearsals lost to misses: the spare catches up on the next one.
            assert!(same_commands(s, |k| k % 3 == 0) > 150);
        }
    }

    #[test]
    fn a_spare_too_far_behind_is_given_up_not_traded_in() {
        let s = scenario::builtin("case1").unwrap();
        let trim = s.trim().unwrap();
        let mut live = Box::new(Controller::with_trim(&s, &trim));
        let mut r = Rehearsal::new(&live);
        for k in 0..=MAX_BEHIND as u64 {
            let y = measured(&trim, k);
            live.step(&y);
            r.stepped(&y);
        }
        assert!(r.lost());
        assert!(!r.rehearse(&mut live));
        assert_eq!(r.rehearsals(), 0);
        // And with nothing to repeat, nothing is traded.
        let mut fresh = Box::new(Controller::with_trim(&s, &trim));
        let mut r = Rehearsal::new(&fresh);
        assert!(!r.rehearse(&mut fresh));
    }
}
