//! The actuator model, per surface: a transport delay of whole base frames, then
//! `wn^2 / (s^2 + 2 zeta wn s + wn^2)` with position and rate limits, discretised exactly
//! (zero-order hold over the base frame). With dynamics off the surfaces follow the delayed,
//! position-limited command at once. Throttle passes through the delay line only.
//!
//! Frame semantics: `step` returns the positions for frame k, i.e. at t_k, then advances
//! the internal state to t_{k+1} with the command that reaches the actuator in frame k. A
//! second-order surface cannot jump, so its frame-k position never depends on the frame-k
//! command; a pass-through surface does.
#![warn(missing_docs)]

#[cfg(feature = "process")]
pub mod process;

use f16_model::{CONTROL_LIMITS, Control};
use scenario::{Scenario, SurfaceDynamics};

/// One surface's exact discrete second-order dynamics with limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    /// Position [deg].
    pub position_deg: f64,
    /// Rate [deg/s].
    pub rate_deg_s: f64,
    rate_limit: f64,
    min: f64,
    max: f64,
}

impl Surface {
    /// A surface at rest at `position_deg`, with step `dt_s`.
    pub fn new(d: &SurfaceDynamics, limits: (f64, f64), dt_s: f64, position_deg: f64) -> Self {
        let (phi, gamma) = discretise(d.wn_rad_s, d.zeta, dt_s);
        Self {
            phi,
            gamma,
            position_deg,
            rate_deg_s: 0.0,
            rate_limit: d.rate_limit_deg_s.unwrap_or(f64::INFINITY),
            min: limits.0,
            max: limits.1,
        }
    }

    /// Advance one step with the (position-limited) input held.
    pub fn advance(&mut self, input_deg: f64) {
        let c = input_deg.clamp(self.min, self.max);
        let (x, v) = (self.position_deg, self.rate_deg_s);
        let mut xn = self.phi[0][0] * x + self.phi[0][1] * v + self.gamma[0] * c;
        let mut vn = self.phi[1][0] * x + self.phi[1][1] * v + self.gamma[1] * c;
        vn = vn.clamp(-self.rate_limit, self.rate_limit);
        if xn > self.max {
            xn = self.max;
            vn = vn.min(0.0);
        } else if xn < self.min {
            xn = self.min;
            vn = vn.max(0.0);
        }
        self.position_deg = xn;
        self.rate_deg_s = vn;
    }
}

/// Exact ZOH discretisation of `x'' = wn^2 (u - x) - 2 zeta wn x'` over `dt`: the
/// exponential of the augmented matrix `[[A, B], [0, 0]] dt` (nalgebra's Pade
/// scaling-and-squaring, the same as the command filters').
pub fn discretise(wn: f64, zeta: f64, dt: f64) -> ([[f64; 2]; 2], [f64; 2]) {
    #[rustfmt::skip]
    let m = nalgebra::Matrix3::new(
        0.0, 1.0, 0.0,
        -wn * wn, -2.0 * zeta * wn, wn * wn,
        0.0, 0.0, 0.0,
    ) * dt;
    let e = m.exp();
    (
        [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]],
        [e[(0, 2)], e[(1, 2)]],
    )
}

/// The actuators of one run.
#[derive(Debug, Clone)]
pub struct Actuator {
    /// Commands in flight; allocated once, `delay_frames` long.
    line: Vec<Control>,
    head: usize,
    surfaces: Option<[Surface; 3]>,
}

impl Actuator {
    /// Actuators at rest at `initial` (the trim), with the delay line full of it.
    pub fn new(scenario: &Scenario, initial: &Control) -> Self {
        let a = &scenario.actuator;
        let dt = scenario.base_period_s();
        let l = CONTROL_LIMITS.range;
        let surfaces = a.dynamics.then(|| {
            [
                Surface::new(&a.elevator, l[1], dt, initial.elevator_deg),
                Surface::new(&a.aileron, l[2], dt, initial.aileron_deg),
                Surface::new(&a.rudder, l[3], dt, initial.rudder_deg),
            ]
        });
        Self {
            line: vec![*initial; scenario.delay_frames() as usize],
            head: 0,
            surfaces,
        }
    }

    /// Frames of transport delay.
    pub fn delay_frames(&self) -> usize {
        self.line.len()
    }

    /// One base frame: returns the positions for this frame and advances the dynamics with
    /// the command that leaves the delay line now.
    pub fn step(&mut self, command: &Control) -> Control {
        let delayed = if self.line.is_empty() {
            *command
        } else {
            let out = std::mem::replace(&mut self.line[self.head], *command);
            self.head = (self.head + 1) % self.line.len();
            out
        };
        let l = CONTROL_LIMITS.range;
        let throttle = delayed.throttle.clamp(l[0].0, l[0].1);
        match &mut self.surfaces {
            None => Control {
                throttle,
                elevator_deg: delayed.elevator_deg.clamp(l[1].0, l[1].1),
                aileron_deg: delayed.aileron_deg.clamp(l[2].0, l[2].1),
                rudder_deg: delayed.rudder_deg.clamp(l[3].0, l[3].1),
            },
            Some([e, a, r]) => {
                let out = Control {
                    throttle,
                    elevator_deg: e.position_deg,
                    aileron_deg: a.position_deg,
                    rudder_deg: r.position_deg,
                };
                e.advance(delayed.elevator_deg);
                a.advance(delayed.aileron_deg);
                r.advance(delayed.rudder_deg);
                out
            }
        }
    }
}

/// Step 4 of the frame: the positions for frame k from the command in force.
impl frame::Stage for Actuator {
    type Input = Control;
    type Output = Control;
    type Error = std::convert::Infallible;
    fn step(&mut self, _frame: u64, command: &Control) -> Result<Control, Self::Error> {
        Ok(Actuator::step(self, command))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step_response(wn: f64, zeta: f64, t: f64) -> f64 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        1.0 - (-zeta * wn * t).exp() / (1.0 - zeta * zeta).sqrt() * (wd * t + zeta.acos()).sin()
    }

    #[test]
    fn step_response_matches_the_closed_form() {
        let d = SurfaceDynamics {
            wn_rad_s: 40.0,
            zeta: 0.7,
            rate_limit_deg_s: None,
        };
        let dt = 1e-3;
        let mut s = Surface::new(&d, (-25.0, 25.0), dt, 0.0);
        let mut worst = 0.0f64;
        for k in 1..=500 {
            s.advance(1.0);
            let exact = step_response(40.0, 0.7, k as f64 * dt);
            worst = worst.max((s.position_deg - exact).abs());
        }
        assert!(worst < 1e-3, "max error {worst}");
        // Exact discretisation: far better than the required 1e-3.
        assert!(worst < 1e-10, "max error {worst}");
    }

    #[test]
    fn rate_and_position_limits_hold() {
        let d = SurfaceDynamics {
            wn_rad_s: 40.0,
            zeta: 0.7,
            rate_limit_deg_s: Some(60.0),
        };
        let dt = 1e-3;
        let mut s = Surface::new(&d, (-25.0, 25.0), dt, 0.0);
        let mut prev = 0.0;
        for _ in 0..2000 {
            s.advance(100.0); // beyond the position limit
            assert!(s.rate_deg_s.abs() <= 60.0 + 1e-9);
            assert!((s.position_deg - prev) / dt <= 60.0 * 1.5);
            assert!(s.position_deg <= 25.0);
            prev = s.position_deg;
        }
        assert!((s.position_deg - 25.0).abs() < 1e-6);
    }

    fn scenario(delay_s: f64, dynamics: bool) -> Scenario {
        let mut s = scenario::builtin("case1").unwrap();
        s.actuator.delay_s = delay_s;
        s.actuator.dynamics = dynamics;
        s
    }

    #[test]
    fn transport_delay_is_whole_frames() {
        let s = scenario(0.005, false);
        let trim = Control::from_array([0.5, -1.0, 0.0, 0.0]);
        let mut a = Actuator::new(&s, &trim);
        assert_eq!(a.delay_frames(), 5);
        let cmd = Control::from_array([0.5, 3.0, 2.0, 1.0]);
        let outs: Vec<Control> = (0..8).map(|_| a.step(&cmd)).collect();
        for o in &outs[..5] {
            assert_eq!(*o, trim);
        }
        for o in &outs[5..] {
            assert_eq!(*o, cmd);
        }
    }

    #[test]
    fn pass_through_without_delay_is_the_limited_command() {
        let s = scenario(0.0, false);
        let mut a = Actuator::new(&s, &Control::default());
        let cmd = Control::from_array([0.5, 30.0, -2.0, 1.0]);
        let out = a.step(&cmd);
        assert_eq!(out.elevator_deg, 25.0);
        assert_eq!(out.aileron_deg, -2.0);
    }

    #[test]
    fn second_order_position_lags_the_command_by_a_frame() {
        let s = scenario(0.0, true);
        let mut a = Actuator::new(&s, &Control::default());
        let cmd = Control::from_array([0.5, 5.0, 0.0, 0.0]);
        assert_eq!(a.step(&cmd).elevator_deg, 0.0);
        let second = a.step(&cmd).elevator_deg;
        assert!(second > 0.0 && second < 0.1, "{second}");
    }
}
