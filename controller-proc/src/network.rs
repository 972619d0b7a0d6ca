//! One single-hidden-layer sigmoid network with the normalised two-layer update of
//! `controller.md` section 6. Storage is allocated once; forward and update work in place.

use nalgebra::{DMatrix, DVector, Dyn, OMatrix, U3, Vector3};
use scenario::NetworkSettings;
use scenario::seeding::Rng;

/// `y = W^T sigmoid(V^T (S z_raw))`, with `V: n_in x N`, `W: N x 3`.
#[derive(Debug, Clone)]
pub struct Network {
    v: DMatrix<f64>,
    w: OMatrix<f64, Dyn, U3>,
    scale: DVector<f64>,
    /// Scaled input of the last forward pass.
    z: DVector<f64>,
    /// Hidden activations of the last forward pass.
    h: DVector<f64>,
    /// Scratch for the back-propagated hidden-layer error.
    s: DVector<f64>,
    /// Scratch input and activations of [`Network::predict`].
    pz: DVector<f64>,
    ph: DVector<f64>,
    p: NetworkSettings,
}

#[inline(always)]
fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// `W^T sigmoid(V^T (S raw))`, with `z` and `h` as the buffers of the scaled input and the
/// hidden activations.
fn eval(
    v: &DMatrix<f64>,
    w: &OMatrix<f64, Dyn, U3>,
    scale: &DVector<f64>,
    raw: &[f64],
    z: &mut DVector<f64>,
    h: &mut DVector<f64>,
) -> Vector3<f64> {
    for ((z, r), s) in z.iter_mut().zip(raw).zip(scale.iter()) {
        *z = r * s;
    }
    h.gemv_tr(1.0, v, z, 0.0);
    h.apply(|x| *x = sigmoid(*x));
    w.tr_mul(h)
}

impl Network {
    /// A network with `inputs` inputs (bias included) and weights drawn uniform in
    /// `[-init_range, init_range]` from `rng`, V first, column by column.
    pub fn new(p: &NetworkSettings, inputs: usize, rng: &mut Rng) -> Self {
        let n = p.neurons;
        let r = p.init_range;
        let v = DMatrix::from_fn(inputs, n, |_, _| rng.uniform_in(-r, r));
        let w = OMatrix::<f64, Dyn, U3>::from_fn(n, |_, _| rng.uniform_in(-r, r));
        let scale = if p.input_scale.is_empty() {
            DVector::from_element(inputs, 1.0)
        } else {
            DVector::from_column_slice(&p.input_scale)
        };
        Self {
            v,
            w,
            scale,
            z: DVector::zeros(inputs),
            h: DVector::zeros(n),
            s: DVector::zeros(n),
            pz: DVector::zeros(inputs),
            ph: DVector::zeros(n),
            p: p.clone(),
        }
    }

    /// Number of inputs (bias included).
    pub fn inputs(&self) -> usize {
        self.z.len()
    }

    /// Forward pass; keeps `z` and `h` for the next [`Network::update`].
    pub fn forward(&mut self, raw: &[f64]) -> Vector3<f64> {
        debug_assert_eq!(raw.len(), self.z.len());
        eval(&self.v, &self.w, &self.scale, raw, &mut self.z, &mut self.h)
    }

    /// Forward pass that leaves the training state alone (for predictions at states the
    /// network will not be updated on).
    pub fn predict(&mut self, raw: &[f64]) -> Vector3<f64> {
        debug_assert_eq!(raw.len(), self.pz.len());
        eval(
            &self.v,
            &self.w,
            &self.scale,
            raw,
            &mut self.pz,
            &mut self.ph,
        )
    }

    /// One update with the prediction error `eps` of the last forward pass. Returns whether
    /// it was applied (not inside the dead zone).
    pub fn update(&mut self, eps: &Vector3<f64>) -> bool {
        let p = &self.p;
        if p.dead_zone > 0.0 && eps.norm() < p.dead_zone {
            return false;
        }
        // s = h .* (1 - h) .* (W eps), with W before its own update.
        self.s.gemv(1.0, &self.w, eps, 0.0);
        self.s.zip_apply(&self.h, |s, h| *s *= h * (1.0 - h));
        let b = p.gain_v / (p.offset_v + self.z.norm_squared());
        self.v.ger(b, &self.z, &self.s, 1.0 - p.leakage_v);
        let a = p.gain_w / (p.offset_w + self.h.norm_squared());
        self.w.ger(a, &self.h, eps, 1.0 - p.leakage_w);
        if p.max_norm_w > 0.0 {
            let n = self.w.norm();
            if n > p.max_norm_w {
                self.w *= p.max_norm_w / n;
            }
        }
        if p.max_norm_v > 0.0 {
            let n = self.v.norm();
            if n > p.max_norm_v {
                self.v *= p.max_norm_v / n;
            }
        }
        true
    }

    /// Frobenius norm of W.
    pub fn w_norm(&self) -> f64 {
        self.w.norm()
    }

    /// Frobenius norm of V.
    pub fn v_norm(&self) -> f64 {
        self.v.norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::seeding::Stream;

    #[test]
    fn learns_a_constant_target_and_stays_bounded() {
        let p = NetworkSettings::default();
        let mut rng = Rng::new(1, Stream::Network1);
        let mut net = Network::new(&p, 4, &mut rng);
        let target = Vector3::new(0.01, -0.02, 0.005);
        let x = [0.1, -0.2, 0.3, 1.0];
        let mut err = 0.0;
        for _ in 0..200 {
            let y = net.forward(&x);
            let eps = target - y;
            err = eps.norm();
            net.update(&eps);
        }
        assert!(err < 1e-4, "residual {err}");
        assert!(net.w_norm() < 1.0 && net.v_norm() < 1.0);
    }

    #[test]
    fn dead_zone_skips_small_errors_and_norm_bound_projects() {
        let p = NetworkSettings {
            dead_zone: 0.1,
            max_norm_w: 0.01,
            ..NetworkSettings::default()
        };
        let mut rng = Rng::new(1, Stream::Network2);
        let mut net = Network::new(&p, 3, &mut rng);
        net.forward(&[1.0, 1.0, 1.0]);
        assert!(!net.update(&Vector3::new(0.01, 0.0, 0.0)));
        for _ in 0..50 {
            net.forward(&[1.0, 1.0, 1.0]);
            assert!(net.update(&Vector3::new(1.0, 1.0, 1.0)));
        }
        assert!(net.w_norm() <= 0.01 + 1e-12);
    }
}
