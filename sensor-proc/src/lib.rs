//! The sensor model: `measurement = quantise(true state + bias + noise)` per channel, with
//! zero-mean white Gaussian noise of a configured standard deviation or full covariance,
//! drawn from the scenario's seeded sensor stream so a run is reproducible.
//!
//! Configuration is in the units people quote sensor specs in (deg, deg/s); the state is in
//! the model's units (rad, rad/s). Plain library, no IPC, no allocation per measurement.
#![warn(missing_docs)]

#[cfg(feature = "process")]
pub mod process;

use f16_model::{N_STATES, StateVector};
use scenario::seeding::{Rng, Stream};
use scenario::{CHANNEL_NAMES, Scenario, SensorSettings};

/// Config unit to state unit, per channel: deg -> rad for angles and rates, 1 otherwise.
fn unit_factor(channel: usize) -> f64 {
    match channel {
        1..=8 => std::f64::consts::PI / 180.0,
        _ => 1.0,
    }
}

/// The sensor of one run.
#[derive(Debug, Clone)]
pub struct Sensor {
    rng: Rng,
    /// Independent noise 1-sigma per channel, state units (0 for covariance channels).
    std: [f64; N_STATES],
    bias: [f64; N_STATES],
    quant: [f64; N_STATES],
    /// Correlated channels and the Cholesky factor of their covariance, state units.
    corr_channels: [usize; N_STATES],
    corr_n: usize,
    chol: [[f64; N_STATES]; N_STATES],
}

impl Sensor {
    /// The sensor for a validated scenario.
    pub fn new(scenario: &Scenario) -> Self {
        Self::from_settings(&scenario.sensor, scenario.seed)
    }

    /// The sensor for validated settings and a seed.
    pub fn from_settings(s: &SensorSettings, seed: u64) -> Self {
        let mut std = [0.0; N_STATES];
        let mut bias = [0.0; N_STATES];
        let mut quant = [0.0; N_STATES];
        let (n, b, q) = (
            s.noise_std.as_array(),
            s.bias.as_array(),
            s.quantization.as_array(),
        );
        for i in 0..N_STATES {
            let f = unit_factor(i);
            std[i] = n[i] * f;
            bias[i] = b[i] * f;
            quant[i] = q[i] * f;
        }
        let mut corr_channels = [0; N_STATES];
        let mut chol = [[0.0; N_STATES]; N_STATES];
        let mut corr_n = 0;
        if let Some(cov) = &s.covariance {
            corr_n = cov.channels.len();
            for (k, name) in cov.channels.iter().enumerate() {
                let i = CHANNEL_NAMES
                    .iter()
                    .position(|c| c == name)
                    .expect("validated channel name");
                corr_channels[k] = i;
                std[i] = 0.0;
            }
            let l = scenario::seeding::cholesky(&cov.matrix).expect("validated positive definite");
            for r in 0..corr_n {
                for c in 0..=r {
                    // Scale the factor into state units of the row's channel.
                    chol[r][c] = l[(r, c)] * unit_factor(corr_channels[r]);
                }
            }
        }
        Self {
            rng: Rng::new(seed, Stream::Sensor),
            std,
            bias,
            quant,
            corr_channels,
            corr_n,
            chol,
        }
    }

    /// Whether the sensor changes the state at all (no noise, bias or quantisation).
    pub fn is_ideal(&self) -> bool {
        self.corr_n == 0
            && self.std.iter().all(|v| *v == 0.0)
            && self.bias.iter().all(|v| *v == 0.0)
            && self.quant.iter().all(|v| *v == 0.0)
    }

    /// Measure the true state of one frame. Draws happen in a fixed channel order, so the
    /// same seed gives the same noise sequence.
    pub fn measure(&mut self, x: &StateVector) -> StateVector {
        let mut y = *x;
        for (i, v) in y.iter_mut().enumerate() {
            if self.std[i] > 0.0 {
                *v += self.std[i] * self.rng.gaussian();
            }
        }
        if self.corr_n > 0 {
            let mut z = [0.0; N_STATES];
            for zk in z.iter_mut().take(self.corr_n) {
                *zk = self.rng.gaussian();
            }
            for r in 0..self.corr_n {
                let noise: f64 = (0..=r).map(|c| self.chol[r][c] * z[c]).sum();
                y[self.corr_channels[r]] += noise;
            }
        }
        for (i, v) in y.iter_mut().enumerate() {
            *v += self.bias[i];
            let q = self.quant[i];
            if q > 0.0 {
                *v = (*v / q).round() * q;
            }
        }
        y
    }
}

/// Step 2 of the frame: the measurement of x(t_k).
impl frame::Stage for Sensor {
    type Input = StateVector;
    type Output = StateVector;
    type Error = std::convert::Infallible;
    fn step(&mut self, _frame: u64, x: &StateVector) -> Result<StateVector, Self::Error> {
        Ok(self.measure(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::{Channels, Covariance};

    const X: StateVector = [
        600.0, 0.05, 0.0, 0.1, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10000.0, 20.0,
    ];

    #[test]
    fn ideal_sensor_passes_the_state_through() {
        let mut s = Sensor::from_settings(&SensorSettings::default(), 1);
        assert!(s.is_ideal());
        assert_eq!(s.measure(&X), X);
    }

    #[test]
    fn noise_has_the_configured_sigma_in_state_units() {
        let settings = SensorSettings {
            noise_std: Channels {
                alpha_deg: 0.5,
                q_deg_s: 2.0,
                ..Channels::default()
            },
            ..SensorSettings::default()
        };
        let mut s = Sensor::from_settings(&settings, 9);
        let n = 100_000;
        let (mut sa, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let y = s.measure(&X);
            sa += (y[1] - X[1]).powi(2);
            sq += (y[7] - X[7]).powi(2);
            assert_eq!(y[0], X[0]);
        }
        let sig_a = (sa / n as f64).sqrt().to_degrees();
        let sig_q = (sq / n as f64).sqrt().to_degrees();
        assert!((sig_a - 0.5).abs() < 0.01, "{sig_a}");
        assert!((sig_q - 2.0).abs() < 0.04, "{sig_q}");
    }

    #[test]
    fn same_seed_same_noise_other_seed_other_noise() {
        let settings = SensorSettings {
            noise_std: Channels {
                phi_deg: 0.1,
                ..Channels::default()
            },
            ..SensorSettings::default()
        };
        let run = |seed| {
            let mut s = Sensor::from_settings(&settings, seed);
            (0..10).map(|_| s.measure(&X)[3]).collect::<Vec<_>>()
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
    }

    #[test]
    fn bias_and_quantisation() {
        let settings = SensorSettings {
            bias: Channels {
                altitude_ft: 3.0,
                ..Channels::default()
            },
            quantization: Channels {
                altitude_ft: 10.0,
                alpha_deg: 1.0,
                ..Channels::default()
            },
            ..SensorSettings::default()
        };
        let mut s = Sensor::from_settings(&settings, 1);
        let y = s.measure(&X);
        assert_eq!(y[11], 10000.0); // 10003 rounds to 10000
        let step = 1f64.to_radians();
        assert!(((y[1] / step) - (y[1] / step).round()).abs() < 1e-9);
        assert!((y[1] - X[1]).abs() <= 0.5 * step);
    }

    #[test]
    fn covariance_gives_the_configured_correlation() {
        let settings = SensorSettings {
            covariance: Some(Covariance {
                channels: vec!["alpha_deg".into(), "q_deg_s".into()],
                matrix: vec![vec![1.0, 0.8], vec![0.8, 1.0]],
            }),
            ..SensorSettings::default()
        };
        let mut s = Sensor::from_settings(&settings, 5);
        let n = 50_000;
        let (mut saa, mut sqq, mut saq) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let y = s.measure(&X);
            let a = (y[1] - X[1]).to_degrees();
            let q = (y[7] - X[7]).to_degrees();
            saa += a * a;
            sqq += q * q;
            saq += a * q;
        }
        let rho = saq / (saa * sqq).sqrt();
        assert!((rho - 0.8).abs() < 0.02, "correlation {rho}");
        assert!((saa / n as f64 - 1.0).abs() < 0.03);
    }
}
