//! The control law of `controller.md` sections 3-6, one call per controller step.

use crate::estimator::Effectiveness;
use crate::filter::CommandFilter;
use crate::network::Network;
use crate::nominal::{Affine, NominalModel};
use f16_model::{CONTROL_LIMITS, Control, RAD_TO_DEG, StateVector, idx};
use nalgebra::{Matrix3, Vector3};
use scenario::seeding::{Rng, Stream};
use scenario::{Channel, InputRange, Law, NnMode, Scenario};

pub use frame::ControlOutput;

/// Stored from step k-1 for the updates at step k.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Memory {
    /// `F1 + G1 x2 + W1^T h1` of step k-1.
    pub(crate) pred1: Vector3<f64>,
    /// `F2 + G2 u - x2d + W2^T h2` of step k-1 (u as sent).
    pub(crate) pred2: Vector3<f64>,
}

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// The initial trim failed.
    #[error("initial trim: {0}")]
    Trim(f16_model::TrimError),
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for ControllerError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

/// The NN-augmented discrete backstepping controller of one run.
#[derive(Debug, Clone)]
pub struct Controller {
    pub(crate) nominal: NominalModel,
    pub(crate) period_s: f64,
    k1: Vector3<f64>,
    k2: Vector3<f64>,
    kc: f64,
    pub(crate) condition_limit: f64,
    pub(crate) limits_rad: [(f64, f64); 3],
    throttle: f64,
    trim_alpha_deg: f64,
    manoeuvre: Scenario,
    filters: [CommandFilter; 3],
    /// x1d(k), x1d(k+1), ..., x1d(k+d+2), with d the compensated delay in steps.
    pub(crate) refs: Vec<Vector3<f64>>,
    /// Compensated transport delay [controller steps] (0: the seed's law).
    delay_steps: usize,
    /// Commands sent and not yet applied, oldest first: u(k-d) .. u(k-1).
    in_flight: Vec<Vector3<f64>>,
    /// The controller's copy of the actuators, when the compensation includes them.
    actuator: Option<ActuatorModel>,
    /// The fast subsystem's effectiveness, estimated online (delay compensation).
    estimator: Option<Effectiveness>,
    /// Use the estimate in the law's G2 and F2 too.
    estimator_in_law: bool,
    /// The networks run (on or frozen).
    pub(crate) nn: bool,
    /// The networks learn (on, not frozen).
    pub(crate) learn: bool,
    pub(crate) nn1: Network,
    pub(crate) nn2: Network,
    pub(crate) memory: Option<Memory>,
    pub(crate) last_u: Vector3<f64>,
    pub(crate) step: u64,
    /// The actuator-aware laws' state (`None`: the seed's law).
    pub(crate) aware: Option<crate::aware::Aware>,
    /// The networks' instruments as the next step will report them, read ahead by
    /// [`Controller::prepare`] (`None`: the step reads them itself).
    prepared: Option<Readings>,
}

/// The networks' instruments as a step reports them: the networks as the step began
/// (after the previous step's updates and forward passes). Reading them takes about
/// 40% of a 100-unit step (two passes over each layer and its initial draw), none of
/// which the command needs, so the real-time controller reads them before the
/// measurement arrives ([`Controller::prepare`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Readings {
    nn_norms: [f64; 4],
    hidden_sd_units: [f64; 2],
    hidden_sd_steps: [f64; 2],
    weight_change: [f64; 4],
}

impl Readings {
    fn write(&self, out: &mut ControlOutput) {
        out.nn_norms = self.nn_norms;
        out.hidden_sd_units = self.hidden_sd_units;
        out.hidden_sd_steps = self.hidden_sd_steps;
        out.weight_change = self.weight_change;
    }
}

/// Network 1's input scaling by physical ranges: `[x1 (angles); x2 (rates); x1d(k+1)
/// (angles); bias]`.
pub fn input_scale1(r: &InputRange) -> [f64; 10] {
    let (a, w) = (1.0 / r.angle_rad, 1.0 / r.rate_rad_s);
    [a, a, a, w, w, w, a, a, a, 1.0]
}

/// Network 2's: `[x1; x2; x2d(k) (rates); x1d(k+1); x1d(k+2); bias]`.
pub fn input_scale2(r: &InputRange) -> [f64; 16] {
    let (a, w) = (1.0 / r.angle_rad, 1.0 / r.rate_rad_s);
    [a, a, a, w, w, w, w, w, w, a, a, a, a, a, a, 1.0]
}

/// Network 1's input `[x1; x2; x1d(k+1); 1]` (the layout of [`input_scale1`]).
pub(crate) fn input1(x1: &Vector3<f64>, x2: &Vector3<f64>, r1: &Vector3<f64>) -> [f64; 10] {
    [
        x1[0], x1[1], x1[2], x2[0], x2[1], x2[2], r1[0], r1[1], r1[2], 1.0,
    ]
}

/// Network 2's input `[x1; x2; x2d(k); x1d(k+1); x1d(k+2); 1]` (the layout of
/// [`input_scale2`]).
pub(crate) fn input2(
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x2d: &Vector3<f64>,
    r1: &Vector3<f64>,
    r2: &Vector3<f64>,
) -> [f64; 16] {
    #[rustfmt::skip]
    let z = [
        x1[0], x1[1], x1[2], x2[0], x2[1], x2[2], x2d[0], x2d[1], x2d[2],
        r1[0], r1[1], r1[2], r2[0], r2[1], r2[2], 1.0,
    ];
    z
}

pub(crate) fn cond(m: &Matrix3<f64>) -> f64 {
    let sv = m.singular_values();
    let (mx, mn) = (sv.max(), sv.min());
    if mn > 0.0 { mx / mn } else { f64::INFINITY }
}

impl Controller {
    /// The controller of a validated scenario, at the scenario's trim.
    pub fn new(scenario: &Scenario) -> Result<Self, ControllerError> {
        let trim = scenario.trim()?;
        Ok(Self::with_trim(scenario, &trim))
    }

    /// The controller for a scenario and its trim, with the networks started from the
    /// scenario's `load_weights` when it names a file.
    pub fn load(
        scenario: &Scenario,
        trim: &f16_model::Trim,
    ) -> Result<Self, crate::weights::WeightsError> {
        let mut c = Self::with_trim(scenario, trim);
        if let Some(path) = &scenario.controller.load_weights {
            let w = crate::weights::read(path)?;
            c.set_weights(&w)
                .map_err(|e| crate::weights::WeightsError::Format {
                    path: path.clone(),
                    detail: e.to_string(),
                })?;
        }
        Ok(c)
    }

    /// Save the networks' weights to the scenario's `save_weights`, when it names a file.
    pub fn save(&self, scenario: &Scenario) -> Result<(), crate::weights::WeightsError> {
        match &scenario.controller.save_weights {
            Some(path) => crate::weights::write(path, &self.weights(&scenario.name)),
            None => Ok(()),
        }
    }

    /// The controller for a scenario and an already computed trim.
    pub fn with_trim(scenario: &Scenario, trim: &f16_model::Trim) -> Self {
        let c = &scenario.controller;
        let t = scenario.rates.controller_period_s;
        let x0 = &trim.state;
        let f = &c.filter;
        let filters = [
            CommandFilter::new(&f.alpha, t, x0[idx::ALPHA_RAD]),
            CommandFilter::new(&f.beta, t, x0[idx::BETA_RAD]),
            CommandFilter::new(&f.phi, t, x0[idx::PHI_RAD]),
        ];
        let l = CONTROL_LIMITS.range;
        let mut r1 = Rng::new(scenario.seed, Stream::Network1);
        let mut r2 = Rng::new(scenario.seed, Stream::Network2);
        let mut nets = match c.nn {
            NnMode::Bias => (c.nn1.as_bias(), c.nn2.as_bias()),
            _ => (c.nn1.clone(), c.nn2.clone()),
        };
        if c.law != scenario::Law::ShinKim {
            let [w1, w2] = c.actuator_aware.nn_bandwidth_rad_s;
            nets.0.output_lowpass = crate::aware::Aware::lowpass(w1, t);
            nets.1.output_lowpass = crate::aware::Aware::lowpass(w2, t);
        }
        let u0 = Vector3::new(
            trim.control.elevator_deg,
            trim.control.aileron_deg,
            trim.control.rudder_deg,
        ) / RAD_TO_DEG;
        Self {
            nominal: NominalModel::new(scenario, c.throttle_for(trim.control.throttle)),
            period_s: t,
            k1: Vector3::from(c.k1),
            k2: Vector3::from(c.k2),
            kc: c.kc,
            condition_limit: c.condition_limit,
            limits_rad: [1, 2, 3].map(|i| (l[i].0 / RAD_TO_DEG, l[i].1 / RAD_TO_DEG)),
            throttle: c.throttle_for(trim.control.throttle),
            trim_alpha_deg: x0[idx::ALPHA_RAD] * RAD_TO_DEG,
            manoeuvre: scenario.clone(),
            filters,
            refs: vec![Vector3::zeros(); scenario.compensation_steps() + 3],
            delay_steps: scenario.compensation_steps(),
            in_flight: vec![u0; scenario.compensation_steps()],
            actuator: (scenario.compensation_steps() > 0
                && scenario.controller.delay_compensation.include_actuator)
                .then(|| ActuatorModel::new(scenario, &trim.control)),
            estimator: (c.law == Law::ShinKim && scenario.estimates_effectiveness())
                .then(|| Effectiveness::new(&c.delay_compensation.fast_estimator)),
            estimator_in_law: c.delay_compensation.fast_estimator.use_in_law,
            nn: c.nn != NnMode::Off,
            learn: matches!(c.nn, NnMode::On | NnMode::Bias),
            nn1: Network::new(&nets.0, &input_scale1(&c.input_range), &mut r1),
            nn2: Network::new(&nets.1, &input_scale2(&c.input_range), &mut r2),
            memory: None,
            last_u: u0,
            step: 0,
            aware: crate::aware::Aware::new(scenario, trim, &u0),
            prepared: None,
        }
    }

    /// The nominal model (for reports such as the AME).
    pub fn nominal(&self) -> &NominalModel {
        &self.nominal
    }

    /// Commanded `[alpha, beta, phi]` [rad] at time `t_s`.
    fn command_rad(&self, t_s: f64) -> Vector3<f64> {
        let s = &self.manoeuvre;
        Vector3::new(
            s.command_deg(Channel::Alpha, t_s, self.trim_alpha_deg),
            s.command_deg(Channel::Beta, t_s, 0.0),
            s.command_deg(Channel::Phi, t_s, 0.0),
        ) / RAD_TO_DEG
    }

    /// Advance the filters so that x1d(k) .. x1d(k+d+2) are known (zero-order hold of the
    /// command over each period: x1d(j) uses the command at (j-1) T).
    pub(crate) fn advance_references(&mut self, k: u64) {
        let t = self.period_s;
        let n = self.refs.len();
        let next = |filters: &mut [CommandFilter; 3], c: Vector3<f64>| {
            Vector3::new(
                filters[0].advance(c[0]),
                filters[1].advance(c[1]),
                filters[2].advance(c[2]),
            )
        };
        if k == 0 {
            self.refs[0] = Vector3::new(
                self.filters[0].output(),
                self.filters[1].output(),
                self.filters[2].output(),
            );
            for i in 1..n {
                let c = self.command_rad((i - 1) as f64 * t);
                self.refs[i] = next(&mut self.filters, c);
            }
        } else {
            let c = self.command_rad((k + n as u64 - 2) as f64 * t);
            let y = next(&mut self.filters, c);
            self.refs.rotate_left(1);
            self.refs[n - 1] = y;
        }
    }

    /// The state d steps ahead: Euler steps of the nominal model from `y` with the commands
    /// in flight (through the actuator model when it is on) and network 1's correction of
    /// the slow subsystem. Returns it with the position applied during the current step.
    fn predict(&mut self, y: &StateVector) -> (StateVector, Vector3<f64>) {
        let mut act = self.actuator;
        let mut x = *y;
        let mut applied_now = self.in_flight[0];
        for j in 0..self.delay_steps {
            let u = match &mut act {
                Some(a) => a.advance(&self.in_flight[j]),
                None => self.in_flight[j],
            };
            if j == 0 {
                applied_now = u;
            }
            let (a, xdot) = self.nominal.affine_and_rates(&x, self.period_s);
            let x1 = Vector3::new(x[idx::ALPHA_RAD], x[idx::BETA_RAD], x[idx::PHI_RAD]);
            let x2 = Vector3::new(x[idx::P_RAD_S], x[idx::Q_RAD_S], x[idx::R_RAD_S]);
            // Network 1 models the slow subsystem's error D1 and is evaluated at the predicted
            // state. Network 2 learns D2 - (x2d(k+1) - x2d(k)), a target that mixes in the
            // virtual control's change, so it is no model of the aircraft: the fast
            // subsystem is predicted with the nominal model (tried otherwise: worse).
            let correction = if self.nn {
                let r1 = self.refs[j + 1];
                self.nn1.predict(&input1(&x1, &x2, &r1))
            } else {
                Vector3::zeros()
            };
            let x1n = a.f1 + a.g1 * x2 + correction;
            let x2n = match &self.estimator {
                Some(e) => a.f2 + a.g2 * e.eta().component_mul(&u) + e.bias(),
                None => a.f2 + a.g2 * u,
            };
            for (xi, d) in x.iter_mut().zip(xdot) {
                *xi += self.period_s * d;
            }
            x[idx::ALPHA_RAD] = x1n[0];
            x[idx::BETA_RAD] = x1n[1];
            x[idx::PHI_RAD] = x1n[2];
            x[idx::P_RAD_S] = x2n[0];
            x[idx::Q_RAD_S] = x2n[1];
            x[idx::R_RAD_S] = x2n[2];
        }
        // The controller's actuator copy moves on by one step with what reached it.
        if let Some(a) = &mut self.actuator {
            applied_now = a.advance(&self.in_flight[0]);
        }
        (x, applied_now)
    }

    /// One controller step on measurement `y` of step k (k counts controller steps). The
    /// networks' instruments in the output are those of the networks as the step began
    /// (read ahead by [`Controller::prepare`], or here).
    pub fn step(&mut self, y: &StateVector) -> ControlOutput {
        let readings = match self.prepared.take() {
            Some(r) => r,
            None => self.readings(),
        };
        let mut out = match self.aware.take() {
            Some(aw) => self.step_aware(y, aw),
            None => self.step_law(y),
        };
        readings.write(&mut out);
        out
    }

    /// Off the critical path, before the next step: read the instruments that step will
    /// report (a pure function of the state, so the step's output is the same bits with or
    /// without it). Anything that changes the networks in between discards the reading.
    pub fn prepare(&mut self) {
        if self.prepared.is_none() {
            self.prepared = Some(self.readings());
        }
    }

    /// The seed's law (and its delay compensation).
    fn step_law(&mut self, y: &StateVector) -> ControlOutput {
        let k = self.step;
        self.step += 1;
        self.advance_references(k);
        let d = self.delay_steps;
        let x1 = Vector3::new(y[idx::ALPHA_RAD], y[idx::BETA_RAD], y[idx::PHI_RAD]);
        let x2 = Vector3::new(y[idx::P_RAD_S], y[idx::Q_RAD_S], y[idx::R_RAD_S]);
        let (xd1, xd2) = (self.refs[1], self.refs[2]);
        let mut out = ControlOutput {
            reference_rad: self.refs[0].into(),
            ..ControlOutput::default()
        };

        let Affine { f1, g1, f2, g2 } = self.nominal.affine(y, self.period_s);
        out.condition = [cond(&g1), cond(&g2)];
        if let Some(e) = &mut self.estimator
            && y.iter().all(|v| v.is_finite())
        {
            e.learn(&x2);
        }
        let finite_input = y.iter().all(|v| v.is_finite());
        if !finite_input || out.condition.iter().any(|c| *c > self.condition_limit) {
            return self.hold(out);
        }

        // Step 3: network 1 learns from the transition it predicted at k-1.
        if self.learn
            && let Some(m) = &self.memory
        {
            let eps1 = x1 - m.pred1;
            self.nn1.update(&eps1);
            out.eps1 = eps1.into();
        }
        // Network 1 at the measured state: the prediction it will be trained on.
        let o1 = if self.nn {
            self.nn1.forward(&input1(&x1, &x2, &xd1))
        } else {
            Vector3::zeros()
        };

        // The state the law acts on: measured, or predicted over the compensated delay.
        let (law_y, applied_now) = if d == 0 {
            (*y, Vector3::zeros())
        } else {
            self.predict(y)
        };
        let (lf1, lg1, lf2, lg2) = if d == 0 {
            (f1, g1, f2, g2)
        } else {
            let a = self.nominal.affine(&law_y, self.period_s);
            (a.f1, a.g1, a.f2, a.g2)
        };
        // The law's own fast model: nominal, or corrected by the estimate.
        let (lf2, lg2) = match &self.estimator {
            Some(e) if self.estimator_in_law => {
                (lf2 + e.bias(), lg2 * Matrix3::from_diagonal(&e.eta()))
            }
            _ => (lf2, lg2),
        };
        let (r0, r1, r2) = (self.refs[d], self.refs[d + 1], self.refs[d + 2]);
        let inverses = if d == 0
            || [cond(&lg1), cond(&lg2)]
                .iter()
                .all(|c| *c <= self.condition_limit)
        {
            lg1.try_inverse().zip(lg2.try_inverse())
        } else {
            None
        };
        let Some((g1_inv, g2_inv)) = inverses else {
            return self.hold(out);
        };
        let lx1 = Vector3::new(
            law_y[idx::ALPHA_RAD],
            law_y[idx::BETA_RAD],
            law_y[idx::PHI_RAD],
        );
        let lx2 = Vector3::new(
            law_y[idx::P_RAD_S],
            law_y[idx::Q_RAD_S],
            law_y[idx::R_RAD_S],
        );
        let lo1 = if d == 0 || !self.nn {
            o1
        } else {
            self.nn1.predict(&input1(&lx1, &lx2, &r1))
        };
        // The law uses the output low-passed (`output_lowpass`; 1 leaves it as it is).
        let lo1 = if self.nn { self.nn1.smooth(lo1) } else { lo1 };

        // Step 4: virtual control.
        let e1 = lx1 - r0;
        let x2d = g1_inv * (r1 - lf1 - lo1 + self.k1.component_mul(&e1));
        let e2 = lx2 - x2d;
        // Step 5: network 2 learns from the measured rates (needs x2d(k)).
        if self.learn
            && let Some(m) = &self.memory
        {
            let eps2 = (x2 - x2d) - m.pred2;
            self.nn2.update(&eps2);
            out.eps2 = eps2.into();
        }
        // Step 6: actual control.
        let o2 = if self.nn {
            self.nn2.forward(&input2(&x1, &x2, &x2d, &xd1, &xd2))
        } else {
            Vector3::zeros()
        };
        let lo2 = if d == 0 || !self.nn {
            o2
        } else {
            self.nn2.predict(&input2(&lx1, &lx2, &x2d, &r1, &r2))
        };
        let lo2 = if self.nn { self.nn2.smooth(lo2) } else { lo2 };
        let nu = -self.kc * (lg1.transpose() * self.k1.component_mul(&e1));
        let u = g2_inv * (x2d - lf2 - lo2 + self.k2.component_mul(&e2) + nu);
        if !u.iter().all(|v| v.is_finite()) {
            return self.hold(out);
        }
        let mut u_sat = u;
        for i in 0..3 {
            let (lo, hi) = self.limits_rad[i];
            u_sat[i] = u[i].clamp(lo, hi);
            out.saturated[i] = u_sat[i] != u[i];
        }
        // The networks learn causally: from the measured transition, with the command that
        // actually acts on the aircraft during this step (the one sent d steps ago).
        let applied = if d == 0 { u_sat } else { applied_now };
        let (nominal1, nominal2) = (f1 + g1 * x2, f2 + g2 * applied - x2d);
        if let Some(e) = &mut self.estimator {
            e.remember(&f2, &g2, &applied);
            out.effectiveness = e.eta().into();
        }
        let m = Memory {
            pred1: nominal1 + o1,
            pred2: nominal2 + o2,
        };
        out.nominal1 = nominal1.into();
        out.prediction1 = m.pred1.into();
        out.nominal2 = nominal2.into();
        out.prediction2 = m.pred2.into();
        self.memory = Some(m);
        if d > 0 {
            self.in_flight.rotate_left(1);
            self.in_flight[d - 1] = u_sat;
        }
        self.last_u = u_sat;
        out.command = self.command(&u_sat);
        out.virtual_rates_rad_s = x2d.into();
        out.nn1_output = lo1.into();
        out.nn2_output = lo2.into();
        out
    }

    /// The networks' norms and instruments as they stand: with the networks on, both from
    /// one pass over each layer.
    fn readings(&mut self) -> Readings {
        if !self.nn {
            return Readings {
                nn_norms: self.norms(),
                ..Readings::default()
            };
        }
        let (a, b) = (self.nn1.instruments(), self.nn2.instruments());
        Readings {
            nn_norms: [a.w_norm, a.v_norm, b.w_norm, b.v_norm],
            hidden_sd_units: [a.hidden_sd_units, b.hidden_sd_units],
            hidden_sd_steps: [a.hidden_sd_steps, b.hidden_sd_steps],
            weight_change: [
                a.w_change_rel,
                a.v_change_rel,
                b.w_change_rel,
                b.v_change_rel,
            ],
        }
    }

    /// Both networks' weights, for saving (`--save-weights`).
    pub fn weights(&self, scenario: &str) -> crate::weights::Weights {
        crate::weights::Weights {
            format: crate::weights::FORMAT.into(),
            scenario: scenario.into(),
            nn1: self.nn1.weights(),
            nn2: self.nn2.weights(),
        }
    }

    /// Start both networks from saved weights; refused (nothing changed) when a shape or
    /// the input scaling differs.
    pub fn set_weights(
        &mut self,
        w: &crate::weights::Weights,
    ) -> Result<(), crate::weights::WeightsError> {
        let (mut n1, mut n2) = (self.nn1.clone(), self.nn2.clone());
        n1.set_weights(&w.nn1)
            .map_err(|e| crate::weights::WeightsError::Mismatch {
                network: "nn1",
                detail: e.to_string(),
            })?;
        n2.set_weights(&w.nn2)
            .map_err(|e| crate::weights::WeightsError::Mismatch {
                network: "nn2",
                detail: e.to_string(),
            })?;
        self.nn1 = n1;
        self.nn2 = n2;
        self.prepared = None;
        Ok(())
    }

    /// Fail safe: keep the last command, skip the next update (its prediction is unknown).
    pub(crate) fn hold(&mut self, mut out: ControlOutput) -> ControlOutput {
        self.memory = None;
        out.held = true;
        out.command = self.command(&self.last_u);
        out
    }

    pub(crate) fn command(&self, u_rad: &Vector3<f64>) -> Control {
        Control {
            throttle: self.throttle,
            elevator_deg: u_rad[0] * RAD_TO_DEG,
            aileron_deg: u_rad[1] * RAD_TO_DEG,
            rudder_deg: u_rad[2] * RAD_TO_DEG,
        }
    }

    fn norms(&self) -> [f64; 4] {
        [
            self.nn1.w_norm(),
            self.nn1.v_norm(),
            self.nn2.w_norm(),
            self.nn2.v_norm(),
        ]
    }
}

/// Step 3 of the frame, on controller frames: the command u(k) from the measurement y(k).
impl frame::Stage for Controller {
    type Input = StateVector;
    type Output = ControlOutput;
    type Error = std::convert::Infallible;
    fn step(&mut self, _frame: u64, y: &StateVector) -> Result<ControlOutput, Self::Error> {
        Ok(Controller::step(self, y))
    }
}

/// The controller's copy of the actuators (delay compensation with `include_actuator`):
/// the same surfaces (order, bandwidth, limits), stepped at the base rate through a
/// controller period. Not their input gain: that is a perturbation the law does not know
/// of (a gain margin is found with it).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ActuatorModel {
    surfaces: [actuator_proc::Surface; 3],
    substeps: u64,
    dynamics: bool,
    /// Without dynamics: the last command (the surfaces are where it put them).
    held: Vector3<f64>,
}

impl ActuatorModel {
    pub(crate) fn new(s: &Scenario, trim: &Control) -> Self {
        let a = &s.actuator;
        let l = CONTROL_LIMITS.range;
        let dt = s.base_period_s();
        let nominal = |d: &scenario::SurfaceDynamics| scenario::SurfaceDynamics {
            input_gain: 1.0,
            ..*d
        };
        Self {
            surfaces: [
                actuator_proc::Surface::new(&nominal(&a.elevator), l[1], dt, trim.elevator_deg),
                actuator_proc::Surface::new(&nominal(&a.aileron), l[2], dt, trim.aileron_deg),
                actuator_proc::Surface::new(&nominal(&a.rudder), l[3], dt, trim.rudder_deg),
            ],
            substeps: s.decimation(),
            dynamics: a.dynamics,
            held: Vector3::new(trim.elevator_deg, trim.aileron_deg, trim.rudder_deg) / RAD_TO_DEG,
        }
    }

    /// The surfaces' positions now [rad].
    pub(crate) fn position(&self) -> Vector3<f64> {
        if !self.dynamics {
            return self.held;
        }
        Vector3::from_fn(|i, _| self.surfaces[i].position_deg / RAD_TO_DEG)
    }

    /// One controller period with command `u` [rad]: the mean position over it [rad].
    pub(crate) fn advance(&mut self, u: &Vector3<f64>) -> Vector3<f64> {
        if !self.dynamics {
            self.held = *u;
            return *u;
        }
        let mut sum = Vector3::zeros();
        for _ in 0..self.substeps {
            for i in 0..3 {
                sum[i] += self.surfaces[i].position_deg;
                self.surfaces[i].advance(u[i] * RAD_TO_DEG);
            }
        }
        sum / (self.substeps as f64 * RAD_TO_DEG)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::measured;

    /// A step reports the networks as it began: what they read after the step before,
    /// whether read ahead or not; and they move, so reading after the step would differ.
    #[test]
    fn a_step_reports_the_networks_as_it_began() {
        let s = scenario::builtin("case1").unwrap();
        let trim = s.trim().unwrap();
        let mut ahead = Controller::with_trim(&s, &trim);
        let mut inline = Controller::with_trim(&s, &trim);
        for k in 0..50 {
            let y = measured(&trim, k);
            let before = inline.readings();
            ahead.prepare();
            let (a, b) = (ahead.step(&y), inline.step(&y));
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "step {k}");
            assert_eq!(b.nn_norms, before.nn_norms, "step {k}");
            assert_eq!(b.weight_change, before.weight_change, "step {k}");
            assert_eq!(b.hidden_sd_steps, before.hidden_sd_steps, "step {k}");
            if k > 2 {
                assert_ne!(inline.readings().nn_norms, before.nn_norms, "step {k}");
            }
        }
    }

    /// Weights taken after a read-ahead are what the next step reports, not the reading.
    #[test]
    fn a_reading_ahead_is_dropped_when_the_weights_change() {
        let s = scenario::builtin("case1").unwrap();
        let trim = s.trim().unwrap();
        let mut w = Controller::with_trim(&s, &trim).weights("case1");
        w.nn1.v.iter_mut().for_each(|v| *v *= 2.0);
        let mut prepared = Controller::with_trim(&s, &trim);
        prepared.prepare();
        prepared.set_weights(&w).unwrap();
        let mut plain = Controller::with_trim(&s, &trim);
        plain.set_weights(&w).unwrap();
        let y = measured(&trim, 0);
        let (a, b) = (prepared.step(&y), plain.step(&y));
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
}
