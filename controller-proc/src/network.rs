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
    /// The initial draws, for the weight change the instruments report.
    v0: DMatrix<f64>,
    w0: OMatrix<f64, Dyn, U3>,
    /// Their Frobenius norms, computed once.
    v0_norm: f64,
    w0_norm: f64,
    scale: DVector<f64>,
    /// The output the law uses, low-passed (`output_lowpass`).
    smoothed: Option<Vector3<f64>>,
    /// Per hidden unit, Welford's running mean and sum of squared deviations over the
    /// forward passes at the measured state.
    unit_mean: DVector<f64>,
    unit_m2: DVector<f64>,
    passes: u64,
    /// Spread of the hidden layer across its units at the last counted forward pass.
    sd_units: f64,
    /// The last forward pass's activations are not yet counted into the instruments:
    /// counting waits for [`Network::instruments`] or the next pass, off the law's path.
    uncounted: bool,
    /// Scaled input of the last forward pass.
    z: DVector<f64>,
    /// Hidden activations of the last forward pass.
    h: DVector<f64>,
    /// Scratch for the back-propagated hidden-layer error.
    s: DVector<f64>,
    /// Scratch input and activations of [`Network::predict`].
    pz: DVector<f64>,
    ph: DVector<f64>,
    /// Concurrent learning's stored points: scaled inputs (one column each) and targets.
    memory: Memory,
    p: NetworkSettings,
}

/// The stored points of concurrent learning (`memory_points`), allocated once.
#[derive(Debug, Clone)]
struct Memory {
    z: DMatrix<f64>,
    target: Vec<Vector3<f64>>,
    used: usize,
    next: usize,
    /// Hidden activations at a stored point (scratch).
    h: DVector<f64>,
}

impl Memory {
    fn new(inputs: usize, points: usize, neurons: usize) -> Self {
        Self {
            z: DMatrix::zeros(inputs, points),
            target: vec![Vector3::zeros(); points],
            used: 0,
            next: 0,
            h: DVector::zeros(if points > 0 { neurons } else { 0 }),
        }
    }

    /// Store `(z, target)` if `z` is at least `min_distance` from every stored input,
    /// replacing the oldest when full.
    fn offer(&mut self, z: &DVector<f64>, target: Vector3<f64>, min_distance: f64) {
        let cap = self.target.len();
        if cap == 0 {
            return;
        }
        let min_sq = min_distance * min_distance;
        let novel = (0..self.used).all(|j| {
            let d: f64 = self
                .z
                .column(j)
                .iter()
                .zip(z.iter())
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            d >= min_sq
        });
        if !novel {
            return;
        }
        self.z.set_column(self.next, z);
        self.target[self.next] = target;
        self.next = (self.next + 1) % cap;
        self.used = (self.used + 1).min(cap);
    }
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
    /// A network with `inputs` inputs (bias included): V drawn uniform in
    /// `[-init_v_range, init_v_range]` from `rng` column by column, then W in
    /// `[-init_w_range, init_w_range]`. Inputs scaled by `input_scale`, or by
    /// `default_scale` when that is empty.
    pub fn new(p: &NetworkSettings, default_scale: &[f64], rng: &mut Rng) -> Self {
        let inputs = default_scale.len();
        let n = p.neurons;
        let (rv, rw) = (p.init_v_range, p.init_w_range);
        let v = DMatrix::from_fn(inputs, n, |_, _| rng.uniform_in(-rv, rv));
        let w = OMatrix::<f64, Dyn, U3>::from_fn(n, |_, _| rng.uniform_in(-rw, rw));
        let scale = if p.input_scale.is_empty() {
            DVector::from_column_slice(default_scale)
        } else {
            DVector::from_column_slice(&p.input_scale)
        };
        Self {
            v0_norm: sum_sq(v.as_slice()).sqrt(),
            w0_norm: sum_sq(w.as_slice()).sqrt(),
            v0: v.clone(),
            w0: w.clone(),
            v,
            w,
            scale,
            smoothed: None,
            unit_mean: DVector::zeros(n),
            unit_m2: DVector::zeros(n),
            passes: 0,
            sd_units: 0.0,
            uncounted: false,
            z: DVector::zeros(inputs),
            h: DVector::zeros(n),
            s: DVector::zeros(n),
            pz: DVector::zeros(inputs),
            ph: DVector::zeros(n),
            memory: Memory::new(inputs, p.memory_points, n),
            p: p.clone(),
        }
    }

    /// Number of inputs (bias included).
    pub fn inputs(&self) -> usize {
        self.z.len()
    }

    /// Forward pass; keeps `z` and `h` for the next [`Network::update`]. Its hidden
    /// activations are counted into the instruments later: by [`Network::instruments`]
    /// or, at the latest, by the next pass (each pass once, in order).
    pub fn forward(&mut self, raw: &[f64]) -> Vector3<f64> {
        debug_assert_eq!(raw.len(), self.z.len());
        self.count_hidden();
        let y = eval(&self.v, &self.w, &self.scale, raw, &mut self.z, &mut self.h);
        self.uncounted = true;
        y
    }

    fn count_hidden(&mut self) {
        if !std::mem::take(&mut self.uncounted) {
            return;
        }
        self.passes += 1;
        let n = self.passes as f64;
        let mut sum = 0.0;
        let mut sum_sq = 0.0;
        for ((h, mean), m2) in self
            .h
            .iter()
            .zip(self.unit_mean.iter_mut())
            .zip(self.unit_m2.iter_mut())
        {
            let d = h - *mean;
            *mean += d / n;
            *m2 += d * (h - *mean);
            sum += h;
            sum_sq += h * h;
        }
        let units = self.h.len().max(1) as f64;
        let mean = sum / units;
        self.sd_units = (sum_sq / units - mean * mean).max(0.0).sqrt();
    }

    /// The law's copy of an output: low-passed with coefficient `a` (1 = as it is).
    pub fn smooth(&mut self, raw: Vector3<f64>) -> Vector3<f64> {
        let a = self.p.output_lowpass;
        let y = match self.smoothed {
            Some(prev) if a < 1.0 => prev + (raw - prev) * a,
            _ => raw,
        };
        self.smoothed = Some(y);
        y
    }

    /// What the instruments say so far: the hidden layer's spread across its units at the
    /// last pass, its spread over the passes (per unit, averaged over the units), and the
    /// relative change of W and V from their initial draws, `|X - X0| / max(|X0|, |X|)`
    /// (0: unmoved, 1: as large as the weights themselves).
    pub fn instruments(&mut self) -> Instruments {
        self.count_hidden();
        let n = self.passes.max(1) as f64;
        let units = self.unit_m2.len().max(1) as f64;
        let sd_steps = self.unit_m2.iter().map(|m2| (m2 / n).sqrt()).sum::<f64>() / units;
        // (norm, relative change) of one layer in one pass.
        let layer = |x: &[f64], x0: &[f64], norm0: f64| {
            let (norm_sq, dist_sq) = norm_and_distance_sq(x, x0);
            let norm = norm_sq.sqrt();
            let m = norm0.max(norm);
            (norm, if m > 0.0 { dist_sq.sqrt() / m } else { 0.0 })
        };
        let (w_norm, w_change_rel) = layer(self.w.as_slice(), self.w0.as_slice(), self.w0_norm);
        let (v_norm, v_change_rel) = layer(self.v.as_slice(), self.v0.as_slice(), self.v0_norm);
        Instruments {
            hidden_sd_units: self.sd_units,
            hidden_sd_steps: sd_steps,
            w_change_rel,
            v_change_rel,
            w_norm,
            v_norm,
        }
    }

    /// The weights, for saving.
    pub fn weights(&self) -> LayerWeights {
        LayerWeights {
            inputs: self.v.nrows(),
            neurons: self.v.ncols(),
            input_scale: self.scale.iter().copied().collect(),
            v: self.v.iter().copied().collect(),
            w: self.w.iter().copied().collect(),
        }
    }

    /// Take saved weights (they become the new reference of the weight change). Refused
    /// when the shape or the input scaling differs from this network's.
    pub fn set_weights(&mut self, l: &LayerWeights) -> Result<(), LayerMismatch> {
        let (i, n) = (self.v.nrows(), self.v.ncols());
        if l.inputs != i || l.neurons != n {
            return Err(LayerMismatch::Shape {
                saved: (l.inputs, l.neurons),
                this: (i, n),
            });
        }
        if l.v.len() != i * n || l.w.len() != n * 3 {
            return Err(LayerMismatch::Values {
                saved: (l.v.len(), l.w.len()),
                expected: (i * n, n * 3),
            });
        }
        if l.input_scale.as_slice() != self.scale.as_slice() {
            return Err(LayerMismatch::Scaling {
                saved: l.input_scale.clone(),
                this: self.scale.iter().copied().collect(),
            });
        }
        if !l.v.iter().chain(&l.w).all(|x| x.is_finite()) {
            return Err(LayerMismatch::NonFinite);
        }
        self.v.copy_from_slice(&l.v);
        self.w.copy_from_slice(&l.w);
        self.v0.copy_from(&self.v);
        self.w0.copy_from(&self.w);
        self.v0_norm = sum_sq(self.v0.as_slice()).sqrt();
        self.w0_norm = sum_sq(self.w0.as_slice()).sqrt();
        Ok(())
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
        if !self.memory.target.is_empty() {
            // The target this step's input should have given: the output (W before its
            // update) plus the error it made.
            let target = self.w.tr_mul(&self.h) + eps;
            self.memory.offer(&self.z, target, p.memory_min_distance);
        }
        // s = h .* (1 - h) .* (W eps), with W before its own update.
        self.s.gemv(1.0, &self.w, eps, 0.0);
        self.s.zip_apply(&self.h, |s, h| *s *= h * (1.0 - h));
        let b = p.gain_v / (p.offset_v + self.z.norm_squared());
        self.v.ger(b, &self.z, &self.s, 1.0 - p.leakage_v);
        let a = p.gain_w / (p.offset_w + self.h.norm_squared());
        self.w.ger(a, &self.h, eps, 1.0 - p.leakage_w);
        self.rehearse();
        let p = &self.p;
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

    /// Concurrent learning: one normalised output-layer step towards each stored point's
    /// target, with the current weights, each weighted `memory_gain / points stored`, so
    /// the stored points together weigh at most `memory_gain` times the current one.
    fn rehearse(&mut self) {
        let m = &mut self.memory;
        if m.used == 0 || self.p.memory_gain == 0.0 {
            return;
        }
        let weight = self.p.memory_gain / m.used as f64;
        for j in 0..m.used {
            m.h.gemv_tr(1.0, &self.v, &m.z.column(j), 0.0);
            m.h.apply(|x| *x = sigmoid(*x));
            let e = m.target[j] - self.w.tr_mul(&m.h);
            let a = weight * self.p.gain_w / (self.p.offset_w + m.h.norm_squared());
            self.w.ger(a, &m.h, &e, 1.0);
        }
    }

    /// Frobenius norm of W (for the record: four partial sums, not nalgebra's order).
    pub fn w_norm(&self) -> f64 {
        sum_sq(self.w.as_slice()).sqrt()
    }

    /// Frobenius norm of V (for the record, as [`Network::w_norm`]).
    pub fn v_norm(&self) -> f64 {
        sum_sq(self.v.as_slice()).sqrt()
    }
}

/// Sum of squares in four independent partial sums: the instruments and norms run over
/// every weight on every controller step, and one serial sum was a quarter of the
/// controller's step time (measured with perf). Telemetry only: the law's own norms (the
/// weight bounds) stay nalgebra's.
fn sum_sq(x: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut chunks = x.chunks_exact(4);
    for c in &mut chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += v * v;
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|v| v * v).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `(|x|^2, |x - x0|^2)` in one pass, four partial sums each.
fn norm_and_distance_sq(x: &[f64], x0: &[f64]) -> (f64, f64) {
    let (mut n, mut d) = ([0.0; 4], [0.0; 4]);
    let (mut cx, mut c0) = (x.chunks_exact(4), x0.chunks_exact(4));
    for (a, b) in (&mut cx).zip(&mut c0) {
        for i in 0..4 {
            n[i] += a[i] * a[i];
            d[i] += (a[i] - b[i]) * (a[i] - b[i]);
        }
    }
    let (mut tn, mut td) = (0.0, 0.0);
    for (a, b) in cx.remainder().iter().zip(c0.remainder()) {
        tn += a * a;
        td += (a - b) * (a - b);
    }
    (
        (n[0] + n[1]) + (n[2] + n[3]) + tn,
        (d[0] + d[1]) + (d[2] + d[3]) + td,
    )
}

/// What [`Network::instruments`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Instruments {
    /// Standard deviation of the hidden activations across the units, last pass.
    pub hidden_sd_units: f64,
    /// Standard deviation of each unit's activation over the passes, averaged over units.
    pub hidden_sd_steps: f64,
    /// `|W - W0|_F / max(|W0|_F, |W|_F)`.
    pub w_change_rel: f64,
    /// `|V - V0|_F / max(|V0|_F, |V|_F)`.
    pub v_change_rel: f64,
    /// `|W|_F`, the same value as [`Network::w_norm`] (from the same pass).
    pub w_norm: f64,
    /// `|V|_F`, as [`Network::v_norm`].
    pub v_norm: f64,
}

/// Why saved weights do not fit a network.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayerMismatch {
    /// Another number of inputs or neurons.
    #[error("shape {} inputs x {} neurons, this network has {} x {}", saved.0, saved.1, this.0, this.1)]
    Shape {
        /// `(inputs, neurons)` saved.
        saved: (usize, usize),
        /// `(inputs, neurons)` of this network.
        this: (usize, usize),
    },
    /// As many values as the shape needs, not.
    #[error("{} V and {} W values, expected {} and {}", saved.0, saved.1, expected.0, expected.1)]
    Values {
        /// `(V, W)` values saved.
        saved: (usize, usize),
        /// `(V, W)` values the shape needs.
        expected: (usize, usize),
    },
    /// The inputs were scaled otherwise when the weights were learnt.
    #[error("input scaling {saved:?}, this network scales its inputs by {this:?}")]
    Scaling {
        /// The saved scaling.
        saved: Vec<f64>,
        /// This network's.
        this: Vec<f64>,
    },
    /// A weight is NaN or infinite.
    #[error("non-finite weights")]
    NonFinite,
}

/// One network's weights as saved: column-major V (inputs x neurons) and W (neurons x 3),
/// with the input scaling they were learned under.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerWeights {
    /// Inputs, the bias included.
    pub inputs: usize,
    /// Hidden units.
    pub neurons: usize,
    /// The factors the inputs were scaled by.
    pub input_scale: Vec<f64>,
    /// V, column-major.
    pub v: Vec<f64>,
    /// W, column-major.
    pub w: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::seeding::Stream;

    #[test]
    fn learns_a_constant_target_and_stays_bounded() {
        let p = NetworkSettings::spec();
        let mut rng = Rng::new(1, Stream::Network1);
        let mut net = Network::new(&p, &[1.0; 4], &mut rng);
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
    fn stored_points_keep_what_an_earlier_region_taught() {
        // Learn target A at input A, then target B at input B; then ask for A again. The
        // sigmoid features of A and B overlap, so plain updates at B undo much of A;
        // concurrent learning keeps correcting A from its stored point.
        let (za, zb) = ([0.8, -0.5, 0.3, 1.0], [-0.6, 0.7, -0.2, 1.0]);
        let (ya, yb) = (
            Vector3::new(0.02, -0.01, 0.005),
            Vector3::new(-0.015, 0.02, -0.01),
        );
        let error_at_a_after_b = |memory_points: usize| {
            let p = NetworkSettings {
                memory_points,
                ..NetworkSettings::network2()
            };
            let mut net = Network::new(&p, &[1.0; 4], &mut Rng::new(3, Stream::Network2));
            for (z, y) in [(za, ya), (zb, yb)] {
                for _ in 0..300 {
                    let out = net.forward(&z);
                    net.update(&(y - out));
                }
            }
            (ya - net.predict(&za)).norm()
        };
        let (plain, with_memory) = (error_at_a_after_b(0), error_at_a_after_b(8));
        assert!(
            plain > 0.5 * ya.norm(),
            "plain updates forgot little: {plain}"
        );
        assert!(
            with_memory < 0.1 * plain,
            "memory {with_memory} vs plain {plain}"
        );
    }

    #[test]
    fn dead_zone_skips_small_errors_and_norm_bound_projects() {
        let p = NetworkSettings {
            dead_zone: 0.1,
            max_norm_w: 0.01,
            ..NetworkSettings::spec()
        };
        let mut rng = Rng::new(1, Stream::Network2);
        let mut net = Network::new(&p, &[1.0; 3], &mut rng);
        net.forward(&[1.0, 1.0, 1.0]);
        assert!(!net.update(&Vector3::new(0.01, 0.0, 0.0)));
        for _ in 0..50 {
            net.forward(&[1.0, 1.0, 1.0]);
            assert!(net.update(&Vector3::new(1.0, 1.0, 1.0)));
        }
        assert!(net.w_norm() <= 0.01 + 1e-12);
    }
}
