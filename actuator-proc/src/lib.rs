//! The actuator model, per surface: a transport delay of whole base frames, then first-
//! or second-order dynamics with position and rate limits, discretised exactly (zero-order
//! hold over the base frame): `wn / (s + wn)` (the F-16's, Stevens & Lewis) or
//! `wn^2 / (s^2 + 2 zeta wn s + wn^2)` (the seed's). With dynamics off the surfaces follow
//! the delayed, position-limited command at once. Throttle passes through the delay line
//! only.
//!
//! Frame semantics: `step` returns the positions for frame k, i.e. at t_k, then advances
//! the internal state to t_{k+1} with the command that reaches the actuator in frame k. A
//! surface with dynamics cannot jump, so its frame-k position never depends on the frame-k
//! command; a pass-through surface does.
#![warn(missing_docs)]

#[cfg(feature = "process")]
pub mod process;

use f16_model::{CONTROL_LIMITS, Control};
use scenario::{ActuatorOrder, Scenario, SurfaceDynamics};

/// One surface's exact discrete dynamics with limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    order: ActuatorOrder,
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    /// Position [deg].
    pub position_deg: f64,
    /// Rate [deg/s]: the state of a second-order surface; the last step's mean rate of a
    /// first-order one.
    pub rate_deg_s: f64,
    rate_limit: f64,
    input_gain: f64,
    dt_s: f64,
    min: f64,
    max: f64,
}

impl Surface {
    /// A surface at rest at `position_deg`, with step `dt_s`.
    pub fn new(d: &SurfaceDynamics, limits: (f64, f64), dt_s: f64, position_deg: f64) -> Self {
        let (phi, gamma) = match d.kind {
            ActuatorOrder::SecondOrder => discretise(d.wn_rad_s, d.zeta, dt_s),
            ActuatorOrder::FirstOrder => {
                // x(k+1) = e x(k) + (1 - e) u: exact for u held over the step.
                let e = (-d.wn_rad_s * dt_s).exp();
                ([[e, 0.0], [0.0, 0.0]], [1.0 - e, 0.0])
            }
        };
        Self {
            order: d.kind,
            phi,
            gamma,
            position_deg,
            rate_deg_s: 0.0,
            rate_limit: d.rate_limit_deg_s.unwrap_or(f64::INFINITY),
            input_gain: d.input_gain,
            dt_s,
            min: limits.0,
            max: limits.1,
        }
    }

    /// The rate limit [deg/s] (infinite: none).
    pub fn rate_limit_deg_s(&self) -> f64 {
        self.rate_limit
    }

    /// Advance one step with the input held (times the input gain, position-limited).
    pub fn advance(&mut self, input_deg: f64) {
        let c = (input_deg * self.input_gain).clamp(self.min, self.max);
        let (x, v) = (self.position_deg, self.rate_deg_s);
        let (mut xn, mut vn) = match self.order {
            ActuatorOrder::SecondOrder => {
                let xn = self.phi[0][0] * x + self.phi[0][1] * v + self.gamma[0] * c;
                let vn = self.phi[1][0] * x + self.phi[1][1] * v + self.gamma[1] * c;
                (xn, vn.clamp(-self.rate_limit, self.rate_limit))
            }
            ActuatorOrder::FirstOrder => {
                // The lag's step, no larger than the rate limit allows in one step.
                let most = self.rate_limit * self.dt_s;
                let step = (self.phi[0][0] * x + self.gamma[0] * c - x).clamp(-most, most);
                (x + step, step / self.dt_s)
            }
        };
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
    /// Each surface's input gain (`actuator.<surface>.input_gain`), for ideal surfaces.
    gains: [f64; 3],
    /// Each surface's own delay line after the common one (`extra_delay_s`), and its head.
    extra: [(Vec<f64>, usize); 3],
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
            gains: a.surfaces().map(|d| d.input_gain),
            extra: {
                let trim = [
                    initial.elevator_deg,
                    initial.aileron_deg,
                    initial.rudder_deg,
                ];
                let dt = scenario.base_period_s();
                let s = a.surfaces();
                std::array::from_fn(|i| {
                    let frames = (s[i].extra_delay_s / dt).round() as usize;
                    (vec![trim[i]; frames], 0)
                })
            },
        }
    }

    /// Frames of transport delay.
    pub fn delay_frames(&self) -> usize {
        self.line.len()
    }

    /// One base frame: returns the positions for this frame and advances the dynamics with
    /// the command that leaves the delay line now.
    pub fn step(&mut self, command: &Control) -> Control {
        let mut delayed = if self.line.is_empty() {
            *command
        } else {
            let out = std::mem::replace(&mut self.line[self.head], *command);
            self.head = (self.head + 1) % self.line.len();
            out
        };
        let surfaces = [
            &mut delayed.elevator_deg,
            &mut delayed.aileron_deg,
            &mut delayed.rudder_deg,
        ];
        for ((line, head), v) in self.extra.iter_mut().zip(surfaces) {
            if !line.is_empty() {
                *v = std::mem::replace(&mut line[*head], *v);
                *head = (*head + 1) % line.len();
            }
        }
        let l = CONTROL_LIMITS.range;
        let throttle = delayed.throttle.clamp(l[0].0, l[0].1);
        match &mut self.surfaces {
            None => {
                let g = self.gains;
                Control {
                    throttle,
                    elevator_deg: (g[0] * delayed.elevator_deg).clamp(l[1].0, l[1].1),
                    aileron_deg: (g[1] * delayed.aileron_deg).clamp(l[2].0, l[2].1),
                    rudder_deg: (g[2] * delayed.rudder_deg).clamp(l[3].0, l[3].1),
                }
            }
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

    fn seed() -> SurfaceDynamics {
        scenario::ActuatorPreset::Seed.surfaces()[0]
    }

    fn f16() -> [SurfaceDynamics; 3] {
        scenario::ActuatorPreset::F16.surfaces()
    }

    /// The first-order lag matches `1 - exp(-wn t)` to rounding, and its rate limit holds:
    /// a large step ramps at the limit, then follows the lag.
    #[test]
    fn first_order_step_and_rate_limit() {
        let dt = 1e-3;
        let linear = SurfaceDynamics {
            rate_limit_deg_s: None,
            ..f16()[0]
        };
        let mut s = Surface::new(&linear, (-25.0, 25.0), dt, 0.0);
        let mut worst = 0.0f64;
        for k in 1..=500 {
            s.advance(1.0);
            let exact = 1.0 - (-20.2 * k as f64 * dt).exp();
            worst = worst.max((s.position_deg - exact).abs());
        }
        assert!(worst < 1e-12, "max error {worst}");
        let mut s = Surface::new(&f16()[0], (-25.0, 25.0), dt, 0.0);
        let mut prev = 0.0;
        for k in 1..=100 {
            s.advance(20.0);
            let rate = (s.position_deg - prev) / dt;
            // 20 deg at 20.2 rad/s asks for 404 deg/s: the elevator's 60 holds it first.
            if k <= 50 {
                assert!((rate - 60.0).abs() < 1e-9, "frame {k}: {rate}");
            }
            assert!(rate <= 60.0 + 1e-9);
            assert!((s.rate_deg_s - rate).abs() < 1e-9);
            prev = s.position_deg;
        }
        assert!(s.position_deg < 20.0);
    }

    /// The input gain scales the command before the limits: 2 x 5 deg settles at 10 deg.
    #[test]
    fn the_input_gain_scales_the_command() {
        let d = SurfaceDynamics {
            input_gain: 2.0,
            ..f16()[2]
        };
        let mut s = Surface::new(&d, (-30.0, 30.0), 1e-3, 0.0);
        for _ in 0..2000 {
            s.advance(5.0);
        }
        assert!((s.position_deg - 10.0).abs() < 1e-6, "{}", s.position_deg);
    }

    fn step_response(wn: f64, zeta: f64, t: f64) -> f64 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        1.0 - (-zeta * wn * t).exp() / (1.0 - zeta * zeta).sqrt() * (wd * t + zeta.acos()).sin()
    }

    #[test]
    fn step_response_matches_the_closed_form() {
        let d = SurfaceDynamics {
            wn_rad_s: 40.0,
            zeta: 0.7,
            ..seed()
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
            rate_limit_deg_s: Some(60.0),
            ..seed()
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

    /// A surface's own delay adds to the common one, for that surface only.
    #[test]
    fn a_surface_delay_delays_that_surface_alone() {
        let mut s = scenario(0.002, false);
        s.actuator.rudder.extra_delay_s = 0.003;
        let trim = Control::from_array([0.5, -1.0, 0.0, 0.0]);
        let mut a = Actuator::new(&s, &trim);
        let cmd = Control::from_array([0.5, 3.0, 2.0, 1.0]);
        let outs: Vec<Control> = (0..7).map(|_| a.step(&cmd)).collect();
        let first = |f: fn(&Control) -> f64| outs.iter().position(|o| f(o) == f(&cmd));
        assert_eq!(first(|c| c.elevator_deg), Some(2));
        assert_eq!(first(|c| c.aileron_deg), Some(2));
        assert_eq!(first(|c| c.rudder_deg), Some(5));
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
