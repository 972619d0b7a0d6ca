//! The actuator-aware laws (beyond the seed): command-filtered backstepping and the same
//! slow loop with an incremental (INDI) fast loop. README, "Laws for real actuators".
//!
//! What changes against the seed's law, and why:
//! - Gains are bandwidths (`K = exp(-w T)`), the fast loop's below the actuators', so the
//!   loop does not ask a 20 rad/s surface for a 22 rad/s response.
//! - The virtual rates pass through a magnitude- and rate-limited filter, and the fast
//!   loop tracks the filter's output and its next value (known exactly, so network 2 no
//!   longer has to absorb the virtual control's change).
//! - The surface command moves at most at the `[actuator]` rate limits.
//! - The networks learn the prediction error of the transition from the surface
//!   positions of the controller's copy of the actuators, not from the commands: the lag
//!   and the limits are not model error, so the networks do not learn what the actuators
//!   could not do (the role compensated errors play in Farrell et al.'s law, whose
//!   adaptation is driven by tracking errors; here it is driven by prediction errors).
//! - Each network's contribution passes through a low-pass of stated bandwidth.
//! - INDI estimates each surface's effectiveness online from its own filters' increments
//!   and divides by the estimate over `loop_gain` (< 1, for delay margin): damage no longer
//!   halves the fast loop's bandwidth.

use crate::estimator::Effectiveness;
use crate::law::{ActuatorModel, Controller, Memory, cond, input1, input2};
use f16_model::{StateVector, idx};
use nalgebra::{Matrix3, Vector2, Vector3};
use scenario::{ActuatorAware, Adaptation, EstimatorKind, IndiFilter, Law, Scenario};

/// A rate- and magnitude-limited first-order filter per axis.
#[derive(Debug, Clone, Copy)]
struct LimitedFilter {
    /// Fraction of the gap closed per step per axis, `1 - exp(-w T)`.
    gain: Vector3<f64>,
    limit: Vector3<f64>,
    /// Largest change per step.
    step_limit: Vector3<f64>,
    output: Vector3<f64>,
}

impl LimitedFilter {
    fn advance(&mut self, input: &Vector3<f64>) -> Vector3<f64> {
        for i in 0..3 {
            let target = input[i].clamp(-self.limit[i], self.limit[i]);
            let step = (self.gain[i] * (target - self.output[i]))
                .clamp(-self.step_limit[i], self.step_limit[i]);
            self.output[i] += step;
        }
        self.output
    }
}

/// `wn^2 / (s^2 + 2 zeta wn s + wn^2)` with its derivative, exact for a held input.
#[derive(Debug, Clone, Copy)]
struct SecondOrder {
    phi: nalgebra::Matrix2<f64>,
    gamma: Vector2<f64>,
    state: [Vector2<f64>; 3],
}

impl SecondOrder {
    fn new(f: &IndiFilter, period_s: f64, initial: &Vector3<f64>) -> Self {
        let (wn, z) = (f.wn_rad_s, f.zeta);
        #[rustfmt::skip]
        let m = Matrix3::new(
            0.0, 1.0, 0.0,
            -wn * wn, -2.0 * z * wn, wn * wn,
            0.0, 0.0, 0.0,
        ) * period_s;
        let e = m.exp();
        Self {
            phi: e.fixed_view::<2, 2>(0, 0).into_owned(),
            gamma: e.fixed_view::<2, 1>(0, 2).into_owned(),
            state: [0, 1, 2].map(|i| Vector2::new(initial[i], 0.0)),
        }
    }

    /// Filtered value and its derivative after one more sample.
    fn advance(&mut self, input: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        for i in 0..3 {
            self.state[i] = self.phi * self.state[i] + self.gamma * input[i];
        }
        (
            Vector3::from_fn(|i, _| self.state[i][0]),
            Vector3::from_fn(|i, _| self.state[i][1]),
        )
    }
}

/// `(1 + tau_lead s) / (1 + tau_lag s)` with `tau_lead = gain tau_lag`, as `gain d + (1 -
/// gain) m` with `m` the input low-passed by `tau_lag`: against the actuators' lag, with a
/// high-frequency gain of `gain`.
#[derive(Debug, Clone, Copy)]
struct LeadLag {
    gain: f64,
    /// `1 - exp(-T / tau_lag)`.
    beta: f64,
    lagged: f64,
}

impl LeadLag {
    fn advance(&mut self, d: f64) -> f64 {
        self.lagged += self.beta * (d - self.lagged);
        self.gain * d + (1.0 - self.gain) * self.lagged
    }
}

/// INDI's synchronised filters: the same low-pass on the measured rates and on the
/// surface positions, so the filtered acceleration and position describe the same instant.
#[derive(Debug, Clone)]
struct Indi {
    rates: SecondOrder,
    surfaces: SecondOrder,
    /// The effectiveness estimate (`indi_estimator`).
    estimator: Option<IndiEstimator>,
}

/// INDI's effectiveness estimate and what its increments are taken from.
#[derive(Debug, Clone)]
struct IndiEstimator {
    fit: Effectiveness,
    /// `indi_estimator.loop_gain`.
    loop_gain: f64,
    /// Last step's filtered acceleration and surface positions.
    last: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl IndiEstimator {
    /// Learn from this step's increments of the synchronised filters' outputs; the
    /// effectiveness per surface after it.
    fn advance(
        &mut self,
        accel0: &Vector3<f64>,
        delta0: &Vector3<f64>,
        g2: &Matrix3<f64>,
        t: f64,
    ) -> Vector3<f64> {
        if let Some((accel_prev, delta_prev)) = self.last.replace((*accel0, *delta0)) {
            self.fit
                .observe(&((accel0 - accel_prev) * t), g2, &(delta0 - delta_prev));
        }
        self.fit.eta()
    }
}

/// The state of an actuator-aware law.
#[derive(Debug, Clone)]
pub(crate) struct Aware {
    law: Law,
    k1: Vector3<f64>,
    k2: Vector3<f64>,
    rates: LimitedFilter,
    /// Largest surface-command change per step [rad] (infinite without a rate limit).
    command_step_limit: Vector3<f64>,
    actuator: ActuatorModel,
    indi: Option<Indi>,
    /// The slow loop's angle filter (`angle_filter_rad_s`; `None`: measured angles).
    angles: Option<SecondOrder>,
    /// Commands sent and not yet at the copy, oldest first (`delay_compensation.delay_s`;
    /// allocated once).
    in_flight: Vec<Vector3<f64>>,
    /// The lead-lag per surface (`None`: no lead).
    lead: [Option<LeadLag>; 3],
    adaptation: Adaptation,
    /// Farrell's compensating signals of the slow and the fast loop (`adaptation =
    /// "compensated"`): the tracking errors the rate filter and the actuators alone leave.
    xi: [Vector3<f64>; 2],
}

impl Aware {
    pub(crate) fn new(s: &Scenario, trim: &f16_model::Trim, u0: &Vector3<f64>) -> Option<Self> {
        let c = &s.controller;
        if c.law == Law::ShinKim {
            return None;
        }
        let a: &ActuatorAware = &c.actuator_aware;
        let t = s.rates.controller_period_s;
        let x2 = Vector3::new(
            trim.state[idx::P_RAD_S],
            trim.state[idx::Q_RAD_S],
            trim.state[idx::R_RAD_S],
        );
        let f = &a.rate_filter;
        let act = &s.actuator;
        let rate_limit = |d: &scenario::SurfaceDynamics| match d.rate_limit_deg_s {
            Some(r) if act.dynamics && a.limit_command_rate => r.to_radians() * t,
            _ => f64::INFINITY,
        };
        let lead = |d: &scenario::SurfaceDynamics, u0: f64| {
            let tau_s = match d.kind {
                scenario::ActuatorOrder::FirstOrder => 1.0 / d.wn_rad_s,
                scenario::ActuatorOrder::SecondOrder => 2.0 * d.zeta / d.wn_rad_s,
            };
            let lead_s = a.actuator_lead * tau_s;
            (act.dynamics && lead_s > 0.0 && a.lead_max_gain > 1.0).then(|| LeadLag {
                gain: a.lead_max_gain,
                beta: 1.0 - (-t * a.lead_max_gain / lead_s).exp(),
                lagged: u0,
            })
        };
        let x1 = Vector3::new(
            trim.state[idx::ALPHA_RAD],
            trim.state[idx::BETA_RAD],
            trim.state[idx::PHI_RAD],
        );
        let angle_filter = IndiFilter {
            wn_rad_s: a.angle_filter_rad_s,
            zeta: 0.7,
        };
        Some(Self {
            angles: (a.angle_filter_rad_s > 0.0).then(|| SecondOrder::new(&angle_filter, t, &x1)),
            in_flight: vec![*u0; s.compensation_steps()],
            lead: [
                lead(&act.elevator, u0[0]),
                lead(&act.aileron, u0[1]),
                lead(&act.rudder, u0[2]),
            ],
            law: c.law,
            adaptation: a.adaptation,
            xi: [Vector3::zeros(); 2],
            k1: Vector3::from(a.slow_bandwidth_rad_s.map(|w| (-w * t).exp())),
            k2: Vector3::from(a.fast_bandwidth_rad_s.map(|w| (-w * t).exp())),
            rates: LimitedFilter {
                gain: Vector3::from(f.bandwidth_rad_s.map(|w| 1.0 - (-w * t).exp())),
                limit: Vector3::from(f.limit_rad_s),
                step_limit: Vector3::from(f.accel_limit_rad_s2) * t,
                output: x2,
            },
            command_step_limit: Vector3::new(
                rate_limit(&act.elevator),
                rate_limit(&act.aileron),
                rate_limit(&act.rudder),
            ),
            actuator: ActuatorModel::new(s, &trim.control),
            indi: (c.law == Law::Indi).then(|| Indi {
                rates: SecondOrder::new(&a.indi_filter, t, &x2),
                surfaces: SecondOrder::new(&a.indi_filter, t, u0),
                estimator: (a.indi_estimator.kind == EstimatorKind::Rls).then(|| IndiEstimator {
                    fit: Effectiveness::for_indi(&a.indi_estimator),
                    loop_gain: a.indi_estimator.loop_gain,
                    last: None,
                }),
            }),
        })
    }

    /// Send command `u` [rad]: the copy advances one period with the command that reaches
    /// it now; returns its mean position over the period [rad].
    fn send(&mut self, u: &Vector3<f64>) -> Vector3<f64> {
        let arriving = match self.in_flight.first().copied() {
            Some(oldest) => {
                self.in_flight.rotate_left(1);
                if let Some(last) = self.in_flight.last_mut() {
                    *last = *u;
                }
                oldest
            }
            None => *u,
        };
        self.actuator.advance(&arriving)
    }

    /// The networks' output low-pass per step for a bandwidth [rad/s].
    pub(crate) fn lowpass(w_rad_s: f64, period_s: f64) -> f64 {
        1.0 - (-w_rad_s * period_s).exp()
    }
}

impl Controller {
    /// One step of an actuator-aware law (`aware` is `Some`).
    pub(crate) fn step_aware(&mut self, y: &StateVector, mut aw: Aware) -> frame::ControlOutput {
        let k = self.step;
        self.step += 1;
        self.advance_references(k);
        let t = self.period_s;
        let x1 = Vector3::new(y[idx::ALPHA_RAD], y[idx::BETA_RAD], y[idx::PHI_RAD]);
        let x2 = Vector3::new(y[idx::P_RAD_S], y[idx::Q_RAD_S], y[idx::R_RAD_S]);
        let (xd0, xd1, xd2) = (self.refs[0], self.refs[1], self.refs[2]);
        let mut out = frame::ControlOutput {
            reference_rad: xd0.into(),
            ..frame::ControlOutput::default()
        };
        // The surfaces' positions now, in the controller's copy.
        let delta_now = aw.actuator.position();
        // INDI's filters see every sample, held or not.
        let indi = aw.indi.as_mut().map(|f| {
            let (_, accel) = f.rates.advance(&x2);
            let (delta0, _) = f.surfaces.advance(&delta_now);
            (accel, delta0)
        });
        let crate::nominal::Affine { f1, g1, f2, mut g2 } = self.nominal.affine(y, t);
        // INDI's effectiveness: learn from this step's increments, then scale G2's columns
        // (the command is an increment through G2's inverse; the predictions use it too).
        if let (Some(f), Some((accel0, delta0))) = (aw.indi.as_mut(), indi)
            && let Some(e) = &mut f.estimator
        {
            let eta = e.advance(&accel0, &delta0, &g2, t);
            out.effectiveness = eta.into();
            for j in 0..3 {
                g2.column_mut(j).scale_mut(eta[j] / e.loop_gain);
            }
        }
        out.condition = [cond(&g1), cond(&g2)];
        let finite = y.iter().all(|v| v.is_finite());
        let inverses = (finite && out.condition.iter().all(|c| *c <= self.condition_limit))
            .then(|| g1.try_inverse().zip(g2.try_inverse()))
            .flatten();
        let Some((g1_inv, g2_inv)) = inverses else {
            let u = self.last_u;
            aw.send(&u);
            self.aware = Some(aw);
            return self.hold(out);
        };

        // F1 = x1 + T f1: the filtered angles replace the measured ones in both.
        let (lx1, lf1) = match &mut aw.angles {
            Some(f) => {
                let (x1f, _) = f.advance(&x1);
                (x1f, f1 - x1 + x1f)
            }
            None => (x1, f1),
        };
        let e1 = lx1 - xd0;
        // The fast loop's target now: the rate filter's output.
        let x2c = aw.rates.output;
        if self.learn
            && let Some(m) = &self.memory
        {
            let (eps1, eps2) = match aw.adaptation {
                Adaptation::Prediction => (x1 - m.pred1, x2 - m.pred2),
                // e(k+1) - xi(k+1).
                Adaptation::Compensated => (e1 - aw.xi[0], x2 - x2c - aw.xi[1]),
            };
            self.nn1.update(&eps1);
            out.eps1 = eps1.into();
            if aw.law == Law::CommandFiltered {
                self.nn2.update(&eps2);
                out.eps2 = eps2.into();
            }
        }
        let o1 = if self.nn {
            self.nn1.forward(&input1(&x1, &x2, &xd1))
        } else {
            Vector3::zeros()
        };
        let lo1 = if self.nn { self.nn1.smooth(o1) } else { o1 };

        // Slow loop: the raw virtual rates, then their limited filter.
        let x2d = g1_inv * (xd1 - lf1 - lo1 + aw.k1.component_mul(&e1));
        let x2c_next = aw.rates.advance(&x2d);
        let e2 = x2 - x2c;
        let wanted = x2c_next + aw.k2.component_mul(&e2);

        let (o2, lo2, desired) = match indi {
            // x2(k+1) = x2 + T (accel0 + g2 (delta - delta0)): needs no F2.
            Some((accel0, delta0)) => {
                let d = delta0 + g2_inv * (wanted - x2 - t * accel0);
                (Vector3::zeros(), Vector3::zeros(), d)
            }
            None => {
                let o2 = if self.nn {
                    self.nn2.forward(&input2(&x1, &x2, &x2c, &xd1, &xd2))
                } else {
                    Vector3::zeros()
                };
                let lo2 = if self.nn { self.nn2.smooth(o2) } else { o2 };
                (o2, lo2, g2_inv * (wanted - f2 - lo2))
            }
        };
        if !desired.iter().all(|v| v.is_finite()) {
            let u = self.last_u;
            aw.send(&u);
            self.aware = Some(aw);
            return self.hold(out);
        }
        let unled = desired;
        let desired = Vector3::from_fn(|i, _| match &mut aw.lead[i] {
            Some(l) => l.advance(desired[i]),
            None => desired[i],
        });
        // The surface command: within the surfaces' rate and position limits.
        let mut u = self.last_u;
        for i in 0..3 {
            let step =
                (desired[i] - u[i]).clamp(-aw.command_step_limit[i], aw.command_step_limit[i]);
            let (lo, hi) = self.limits_rad[i];
            u[i] = (u[i] + step).clamp(lo, hi);
            out.saturated[i] = u[i] <= lo || u[i] >= hi;
        }
        // Where the copy says the surfaces will be over this step: what the aircraft gets.
        let applied = aw.send(&u);
        if aw.adaptation == Adaptation::Compensated {
            aw.xi[0] = aw.k1.component_mul(&aw.xi[0]) + g1 * (x2c - x2d);
            aw.xi[1] = aw.k2.component_mul(&aw.xi[1]) + g2 * (applied - unled);
        }
        let nominal1 = f1 + g1 * x2;
        let nominal2 = f2 + g2 * applied;
        let m = Memory {
            pred1: nominal1 + o1,
            pred2: nominal2 + o2,
        };
        out.nominal1 = nominal1.into();
        out.prediction1 = m.pred1.into();
        out.nominal2 = nominal2.into();
        out.prediction2 = m.pred2.into();
        self.memory = Some(m);
        self.last_u = u;
        self.aware = Some(aw);
        out.command = self.command(&u);
        out.virtual_rates_rad_s = x2c.into();
        out.nn1_output = lo1.into();
        out.nn2_output = lo2.into();
        out
    }
}
