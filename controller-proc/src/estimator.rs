//! The fast subsystem's control effectiveness, estimated online: per surface an
//! effectiveness `eta` and per axis a bias `b` in
//! `x2(k+1) - F2(k) = G2(k) (eta .* u(k)) + b`, by recursive least squares with forgetting
//! on the measured rate increments and the surface positions actually applied. The nominal
//! model believes `eta = 1`; damage (and the model's control-derivative error) makes it
//! otherwise, and the prediction over the transport delay then uses what was measured.
//! Fixed-size, allocation-free.

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};
use scenario::FastEstimator;

/// The estimator of one run.
#[derive(Debug, Clone)]
pub struct Effectiveness {
    theta: Vector6<f64>,
    p: Matrix6<f64>,
    forgetting: f64,
    max_trace: f64,
    range: [f64; 2],
    /// `(F2, G2, u)` of the last step, for the update once its outcome is measured.
    last: Option<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)>,
}

impl Effectiveness {
    /// At the nominal model (`eta = 1`, `b = 0`) with covariance `initial_covariance * I`.
    pub fn new(s: &FastEstimator) -> Self {
        Self {
            theta: Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0),
            p: Matrix6::identity() * s.initial_covariance,
            forgetting: s.forgetting,
            max_trace: s.max_covariance_trace,
            range: s.effectiveness_range,
            last: None,
        }
    }

    /// INDI's estimator (`controller.actuator_aware.indi_estimator`): the same fit on the
    /// increments.
    pub fn for_indi(s: &scenario::IndiEstimator) -> Self {
        Self::new(&FastEstimator {
            kind: s.kind,
            forgetting: s.forgetting,
            initial_covariance: s.initial_covariance,
            max_covariance_trace: s.max_covariance_trace,
            effectiveness_range: s.effectiveness_range,
            use_in_law: false,
        })
    }

    /// The rates `x2` measured at step k: learn from the step before, if it was remembered.
    pub fn learn(&mut self, x2: &Vector3<f64>) {
        if let Some((f2p, g2p, up)) = self.last.take() {
            self.observe(&(x2 - f2p), &g2p, &up);
        }
    }

    /// Remember step k's `F2`, `G2` and the positions `u` applied during it [rad], to learn
    /// from once step k+1 measures the outcome.
    pub fn remember(&mut self, f2: &Vector3<f64>, g2: &Matrix3<f64>, u: &Vector3<f64>) {
        self.last = Some((*f2, *g2, *u));
    }

    /// One observation: `y = G2 (eta .* u) + b` with `y` and `u` measured.
    pub fn observe(&mut self, y: &Vector3<f64>, g2: &Matrix3<f64>, u: &Vector3<f64>) {
        // Rows: axis i; columns: eta_j (G2_ij u_j), then the bias of axis i.
        let mut phi = Matrix3x6::zeros();
        for i in 0..3 {
            for j in 0..3 {
                phi[(i, j)] = g2[(i, j)] * u[j];
            }
            phi[(i, 3 + i)] = 1.0;
        }
        let e = y - phi * self.theta;
        let pf = self.p * phi.transpose();
        let s = Matrix3::identity() * self.forgetting + phi * pf;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k = pf * s_inv;
        let theta = self.theta + k * e;
        if !theta.iter().all(|v| v.is_finite()) {
            return;
        }
        self.theta = theta;
        let p = (self.p - k * phi * self.p) / self.forgetting;
        // Symmetric, and bounded: an unexcited channel would wind its covariance up.
        let mut p = (p + p.transpose()) * 0.5;
        let tr = p.trace();
        if tr > self.max_trace {
            p *= self.max_trace / tr;
        }
        self.p = p;
    }

    /// Effectiveness `[elevator, aileron, rudder]` relative to the nominal model, clamped to
    /// the configured range.
    pub fn eta(&self) -> Vector3<f64> {
        let [lo, hi] = self.range;
        Vector3::new(
            self.theta[0].clamp(lo, hi),
            self.theta[1].clamp(lo, hi),
            self.theta[2].clamp(lo, hi),
        )
    }

    /// Bias `[p, q, r]` per step [rad/s].
    pub fn bias(&self) -> Vector3<f64> {
        Vector3::new(self.theta[3], self.theta[4], self.theta[5])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_halved_surface_and_a_bias() {
        // A prior loose enough that the noise-free steps decide it.
        let s = FastEstimator {
            initial_covariance: 1e4,
            max_covariance_trace: 1e6,
            ..FastEstimator::default()
        };
        let mut e = Effectiveness::new(&s);
        let g2 = Matrix3::new(0.5, 0.05, 0.02, 0.01, 0.3, 0.0, 0.03, 0.02, 0.2);
        let truth = Vector3::new(0.5, 1.0, 0.7);
        let b = Vector3::new(1e-3, -2e-3, 5e-4);
        let f2 = Vector3::new(0.01, 0.0, -0.01);
        let mut x2 = Vector3::zeros();
        for k in 0..2000 {
            let t = k as f64 * 0.05;
            let u = Vector3::new(
                0.1 * t.sin(),
                0.08 * (1.3 * t).cos(),
                0.05 * (0.7 * t).sin(),
            );
            e.learn(&x2);
            e.remember(&f2, &g2, &u);
            x2 = f2 + g2 * truth.component_mul(&u) + b;
        }
        assert!((e.eta() - truth).norm() < 1e-4, "{}", e.eta());
        assert!((e.bias() - b).norm() < 1e-6, "{}", e.bias());
        assert!(e.p.trace() <= s.max_covariance_trace * (1.0 + 1e-12));
    }
}
