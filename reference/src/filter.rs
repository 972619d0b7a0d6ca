//! Third-order command filter `x_d / x_c = wn^2 wa / ((s + wa)(s^2 + 2 zeta wn s + wn^2))`,
//! discretised exactly with a zero-order hold on the command.

use nalgebra::{Matrix3, Matrix4, Vector3};
use scenario::FilterSettings;

/// One channel's filter: state `[x_d, x_d', x_d'']`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandFilter {
    phi: Matrix3<f64>,
    gamma: Vector3<f64>,
    state: Vector3<f64>,
}

impl CommandFilter {
    /// A filter at rest at `initial`, stepping by `period_s`.
    pub fn new(s: &FilterSettings, period_s: f64, initial: f64) -> Self {
        let (wn, z, wa) = (s.wn_rad_s, s.zeta, s.wa_rad_s);
        // (s + wa)(s^2 + 2 z wn s + wn^2) = s^3 + a2 s^2 + a1 s + a0, unit DC gain.
        let a2 = wa + 2.0 * z * wn;
        let a1 = wn * wn + 2.0 * z * wn * wa;
        let a0 = wa * wn * wn;
        #[rustfmt::skip]
        let m = Matrix4::new(
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0,
            -a0, -a1, -a2, a0,
            0.0, 0.0, 0.0, 0.0,
        ) * period_s;
        let e = m.exp();
        Self {
            phi: e.fixed_view::<3, 3>(0, 0).into_owned(),
            gamma: e.fixed_view::<3, 1>(0, 3).into_owned(),
            state: Vector3::new(initial, 0.0, 0.0),
        }
    }

    /// Filter output now.
    pub fn output(&self) -> f64 {
        self.state[0]
    }

    /// Advance one period with the command held; returns the new output.
    pub fn advance(&mut self, command: f64) -> f64 {
        self.state = self.phi * self.state + self.gamma * command;
        self.state[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_dc_gain_and_no_overshoot_for_zeta_09() {
        let s = FilterSettings {
            wn_rad_s: 3.0,
            zeta: 0.9,
            wa_rad_s: 6.0,
        };
        let mut f = CommandFilter::new(&s, 0.01, 0.0);
        let mut peak = 0.0f64;
        for _ in 0..1000 {
            peak = peak.max(f.advance(1.0));
        }
        assert!((f.output() - 1.0).abs() < 1e-9);
        assert!(peak < 1.01, "overshoot {peak}");
    }

    #[test]
    fn matches_fine_rk4_integration() {
        let s = FilterSettings {
            wn_rad_s: 4.0,
            zeta: 0.9,
            wa_rad_s: 8.0,
        };
        let t = 0.01;
        let mut f = CommandFilter::new(&s, t, 0.0);
        // Reference: RK4 with 100 substeps per period.
        let (wn, z, wa) = (4.0f64, 0.9f64, 8.0f64);
        let (a2, a1, a0) = (wa + 2.0 * z * wn, wn * wn + 2.0 * z * wn * wa, wa * wn * wn);
        let der = |x: [f64; 3]| [x[1], x[2], -a0 * x[0] - a1 * x[1] - a2 * x[2] + a0];
        let mut x = [0.0; 3];
        let h = t / 100.0;
        for _ in 0..100 {
            f.advance(1.0);
            for _ in 0..100 {
                let k1 = der(x);
                let k2 = der(std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
                let k3 = der(std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
                let k4 = der(std::array::from_fn(|i| x[i] + h * k3[i]));
                for i in 0..3 {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            assert!((f.output() - x[0]).abs() < 1e-9);
        }
    }
}
