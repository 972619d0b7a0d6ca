//! The control law of `controller.md` sections 3-6, one call per controller step.

use crate::filter::CommandFilter;
use crate::network::Network;
use crate::nominal::{Affine, NominalModel};
use f16_model::{CONTROL_LIMITS, Control, RAD_TO_DEG, StateVector, idx};
use nalgebra::{Matrix3, Vector3};
use scenario::seeding::{Rng, Stream};
use scenario::{Channel, NnMode, Scenario};

/// What one controller step produced, for the surfaces and for the record.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Commanded throttle (held at trim), elevator, aileron and rudder [deg], saturated.
    pub command: Control,
    /// Filtered references x1d(k) `[alpha, beta, phi]` [rad].
    pub reference_rad: [f64; 3],
    /// Virtual control x2d(k) `[p, q, r]` [rad/s].
    pub virtual_rates_rad_s: [f64; 3],
    /// Network outputs `W1^T h1`, the slow-subsystem correction [rad].
    pub nn1_output: [f64; 3],
    /// Network outputs `W2^T h2`, the fast-subsystem correction [rad/s].
    pub nn2_output: [f64; 3],
    /// Prediction errors eps1(k) [rad] used in this step's update (0 when none).
    pub eps1: [f64; 3],
    /// Prediction errors eps2(k) [rad/s] used in this step's update (0 when none).
    pub eps2: [f64; 3],
    /// Frobenius norms `[W1, V1, W2, V2]` after this step's updates.
    pub nn_norms: [f64; 4],
    /// Condition numbers of G1 and G2.
    pub condition: [f64; 2],
    /// G1 or G2 was too ill-conditioned (or the law gave a non-finite command): the last
    /// command was held.
    pub held: bool,
    /// Which of `[elevator, aileron, rudder]` the saturation clipped.
    pub saturated: [bool; 3],
}

/// Stored from step k-1 for the updates at step k.
#[derive(Debug, Clone, Copy)]
struct Memory {
    /// `F1 + G1 x2 + W1^T h1` of step k-1.
    pred1: Vector3<f64>,
    /// `F2 + G2 u - x2d + W2^T h2` of step k-1 (u as sent).
    pred2: Vector3<f64>,
}

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// The initial trim failed.
    #[error("initial trim: {0}")]
    Trim(#[from] f16_model::TrimError),
}

/// The NN-augmented discrete backstepping controller of one run.
#[derive(Debug, Clone)]
pub struct Controller {
    nominal: NominalModel,
    period_s: f64,
    k1: Vector3<f64>,
    k2: Vector3<f64>,
    kc: f64,
    condition_limit: f64,
    limits_rad: [(f64, f64); 3],
    throttle: f64,
    trim_alpha_deg: f64,
    manoeuvre: Scenario,
    filters: [CommandFilter; 3],
    /// x1d(k), x1d(k+1), x1d(k+2).
    refs: [Vector3<f64>; 3],
    nn: bool,
    nn1: Network,
    nn2: Network,
    memory: Option<Memory>,
    last_u: Vector3<f64>,
    step: u64,
}

fn cond(m: &Matrix3<f64>) -> f64 {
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
        let u0 = Vector3::new(
            trim.control.elevator_deg,
            trim.control.aileron_deg,
            trim.control.rudder_deg,
        ) / RAD_TO_DEG;
        Self {
            nominal: NominalModel::new(scenario, trim.control.throttle),
            period_s: t,
            k1: Vector3::from(c.k1),
            k2: Vector3::from(c.k2),
            kc: c.kc,
            condition_limit: c.condition_limit,
            limits_rad: [1, 2, 3].map(|i| (l[i].0 / RAD_TO_DEG, l[i].1 / RAD_TO_DEG)),
            throttle: trim.control.throttle,
            trim_alpha_deg: x0[idx::ALPHA_RAD] * RAD_TO_DEG,
            manoeuvre: scenario.clone(),
            filters,
            refs: [Vector3::zeros(); 3],
            nn: c.nn == NnMode::On,
            nn1: Network::new(&c.nn1, 10, &mut r1),
            nn2: Network::new(&c.nn2, 16, &mut r2),
            memory: None,
            last_u: u0,
            step: 0,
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

    /// Advance the filters so that x1d(k), x1d(k+1), x1d(k+2) are known (zero-order hold of
    /// the command over each period: x1d(k+2) uses the command at (k+1) T).
    fn advance_references(&mut self, k: u64) {
        let t = self.period_s;
        let next = |filters: &mut [CommandFilter; 3], c: Vector3<f64>| {
            Vector3::new(
                filters[0].advance(c[0]),
                filters[1].advance(c[1]),
                filters[2].advance(c[2]),
            )
        };
        if k == 0 {
            let y0 = Vector3::new(
                self.filters[0].output(),
                self.filters[1].output(),
                self.filters[2].output(),
            );
            let c0 = self.command_rad(0.0);
            let y1 = next(&mut self.filters, c0);
            let c1 = self.command_rad(t);
            let y2 = next(&mut self.filters, c1);
            self.refs = [y0, y1, y2];
        } else {
            let c = self.command_rad((k + 1) as f64 * t);
            let y = next(&mut self.filters, c);
            self.refs = [self.refs[1], self.refs[2], y];
        }
    }

    /// One controller step on measurement `y` of step k (k counts controller steps).
    pub fn step(&mut self, y: &StateVector) -> ControlOutput {
        let k = self.step;
        self.step += 1;
        self.advance_references(k);
        let x1 = Vector3::new(y[idx::ALPHA_RAD], y[idx::BETA_RAD], y[idx::PHI_RAD]);
        let x2 = Vector3::new(y[idx::P_RAD_S], y[idx::Q_RAD_S], y[idx::R_RAD_S]);
        let [xd0, xd1, xd2] = self.refs;
        let mut out = ControlOutput {
            reference_rad: xd0.into(),
            ..ControlOutput::default()
        };

        let Affine { f1, g1, f2, g2 } = self.nominal.affine(y, self.period_s);
        out.condition = [cond(&g1), cond(&g2)];
        let inverses = if out.condition.iter().all(|c| *c <= self.condition_limit) {
            g1.try_inverse().zip(g2.try_inverse())
        } else {
            None
        };
        let finite_input = y.iter().all(|v| v.is_finite());
        let Some((g1_inv, g2_inv)) = inverses.filter(|_| finite_input) else {
            return self.hold(out);
        };

        // Step 3: network 1 learns from the transition it predicted at k-1.
        if self.nn
            && let Some(m) = &self.memory
        {
            let eps1 = x1 - m.pred1;
            self.nn1.update(&eps1);
            out.eps1 = eps1.into();
        }
        // Step 4: virtual control.
        let o1 = if self.nn {
            let z1 = [
                x1[0], x1[1], x1[2], x2[0], x2[1], x2[2], xd1[0], xd1[1], xd1[2], 1.0,
            ];
            self.nn1.forward(&z1)
        } else {
            Vector3::zeros()
        };
        let e1 = x1 - xd0;
        let x2d = g1_inv * (xd1 - f1 - o1 + self.k1.component_mul(&e1));
        let e2 = x2 - x2d;
        // Step 5: network 2 learns (needs e2(k)).
        if self.nn
            && let Some(m) = &self.memory
        {
            let eps2 = e2 - m.pred2;
            self.nn2.update(&eps2);
            out.eps2 = eps2.into();
        }
        // Step 6: actual control.
        let o2 = if self.nn {
            #[rustfmt::skip]
            let z2 = [
                x1[0], x1[1], x1[2], x2[0], x2[1], x2[2], x2d[0], x2d[1], x2d[2],
                xd1[0], xd1[1], xd1[2], xd2[0], xd2[1], xd2[2], 1.0,
            ];
            self.nn2.forward(&z2)
        } else {
            Vector3::zeros()
        };
        let nu = -self.kc * (g1.transpose() * self.k1.component_mul(&e1));
        let u = g2_inv * (x2d - f2 - o2 + self.k2.component_mul(&e2) + nu);
        if !u.iter().all(|v| v.is_finite()) {
            return self.hold(out);
        }
        let mut u_sat = u;
        for i in 0..3 {
            let (lo, hi) = self.limits_rad[i];
            u_sat[i] = u[i].clamp(lo, hi);
            out.saturated[i] = u_sat[i] != u[i];
        }
        self.memory = Some(Memory {
            pred1: f1 + g1 * x2 + o1,
            pred2: f2 + g2 * u_sat - x2d + o2,
        });
        self.last_u = u_sat;
        out.command = self.command(&u_sat);
        out.virtual_rates_rad_s = x2d.into();
        out.nn1_output = o1.into();
        out.nn2_output = o2.into();
        out.nn_norms = self.norms();
        out
    }

    /// Fail safe: keep the last command, skip the next update (its prediction is unknown).
    fn hold(&mut self, mut out: ControlOutput) -> ControlOutput {
        self.memory = None;
        out.held = true;
        out.command = self.command(&self.last_u);
        out.nn_norms = self.norms();
        out
    }

    fn command(&self, u_rad: &Vector3<f64>) -> Control {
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
