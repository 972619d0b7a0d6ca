//! The reference a controller tracks, per controller step: the scenario's commanded
//! `[alpha, beta, phi]` (its `[manoeuvre]` steps, held over each period) and the output
//! of the third-order command filter of `controller.md` (the `x1d` the built-in law
//! tracks and the flight metrics measure tracking against).
//!
//! A crate of its own so that the law (`controller-proc`), the flight metrics (`report`)
//! and the launcher (an external controller's `attach.json`) compute one sequence: the
//! tracking of an external controller is measured against the same reference as the
//! built-in one's, whatever the controller reports about itself.

pub mod filter;

pub use filter::CommandFilter;

use f16_model::{RAD_TO_DEG, idx};
use scenario::{Channel, Scenario};

/// The reference at one controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// The scenario's command at the step's time `[alpha, beta, phi]` [rad] (a step
    /// function; "trim" is the trim alpha).
    pub command_rad: [f64; 3],
    /// The command filter's output at the step `[alpha, beta, phi]` [rad]: what the
    /// built-in law tracks. Step k has integrated the commands of steps 0 .. k-1 (a
    /// zero-order hold), so a command step shows in the filtered value one step later.
    pub filtered_rad: [f64; 3],
}

/// The reference of a scenario, step by step (an iterator of [`Point`], without end).
#[derive(Debug, Clone)]
pub struct Reference {
    scenario: Scenario,
    trim_alpha_deg: f64,
    period_s: f64,
    filters: [CommandFilter; 3],
    step: u64,
}

impl Reference {
    /// The reference of `scenario` from its trim state `trim_state` (13 states, model
    /// order): the filters start at rest at the trim's alpha, beta and phi.
    pub fn new(scenario: &Scenario, trim_state: &[f64; 13]) -> Self {
        let t = scenario.rates.controller_period_s;
        let f = &scenario.controller.filter;
        Self {
            scenario: scenario.clone(),
            trim_alpha_deg: trim_state[idx::ALPHA_RAD] * RAD_TO_DEG,
            period_s: t,
            filters: [
                CommandFilter::new(&f.alpha, t, trim_state[idx::ALPHA_RAD]),
                CommandFilter::new(&f.beta, t, trim_state[idx::BETA_RAD]),
                CommandFilter::new(&f.phi, t, trim_state[idx::PHI_RAD]),
            ],
            step: 0,
        }
    }

    /// The scenario's command `[alpha, beta, phi]` [rad] at time `t_s`.
    pub fn command_rad(&self, t_s: f64) -> [f64; 3] {
        let s = &self.scenario;
        [
            s.command_deg(Channel::Alpha, t_s, self.trim_alpha_deg),
            s.command_deg(Channel::Beta, t_s, 0.0),
            s.command_deg(Channel::Phi, t_s, 0.0),
        ]
        .map(|d| d / RAD_TO_DEG)
    }

    /// The filters' outputs now.
    pub fn filtered_rad(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.filters[i].output())
    }

    /// Step the filters one controller period with `command_rad` held; returns the outputs.
    pub fn advance(&mut self, command_rad: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| self.filters[i].advance(command_rad[i]))
    }

    /// The reference at every controller step of the run (frames `0, d, 2d, ..` below
    /// the scenario's frame count, d its decimation).
    pub fn of_run(scenario: &Scenario, trim_state: &[f64; 13]) -> Vec<Point> {
        let d = scenario.decimation().max(1);
        let steps = scenario.frames().div_ceil(d);
        Self::new(scenario, trim_state)
            .take(steps as usize)
            .collect()
    }
}

impl Iterator for Reference {
    type Item = Point;

    fn next(&mut self) -> Option<Point> {
        let t_s = self.step as f64 * self.period_s;
        let p = Point {
            command_rad: self.command_rad(t_s),
            filtered_rad: self.filtered_rad(),
        };
        self.advance(p.command_rad);
        self.step += 1;
        Some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case1() -> (Scenario, [f64; 13]) {
        let s = scenario::builtin("case1").expect("case1");
        let x0 = s.trim().expect("trim").state;
        (s, x0)
    }

    /// A step command shows in the filtered reference from the next step on, and the
    /// filter starts at the trim.
    #[test]
    fn the_filter_starts_at_trim_and_follows_a_step_one_step_late() {
        let (s, x0) = case1();
        let points = Reference::of_run(&s, &x0);
        assert_eq!(points.len() as u64, s.frames().div_ceil(s.decimation()));
        assert_eq!(points[0].filtered_rad[0], x0[idx::ALPHA_RAD]);
        let t = s.rates.controller_period_s;
        let first = points
            .iter()
            .position(|p| p.command_rad != points[0].command_rad)
            .expect("case1 commands something");
        assert!(first > 0);
        let changed = |k: usize| points[k].filtered_rad != points[k - 1].filtered_rad;
        assert!(
            !changed(first),
            "moved at the command's own step ({} s)",
            first as f64 * t
        );
        assert!(changed(first + 1));
    }
}
