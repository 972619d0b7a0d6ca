//! The plant: the F-16 integrated with RK4 at the base rate, with the scenario's damage
//! schedule and envelope. The model is a plain library, no IPC: the process binary, the
//! in-process reference simulation and the tests all step the same [`Plant`]. The process
//! loop (the timing master of the chain) is the `process` feature, on by default; with
//! `default-features = false` this crate builds without iceoryx2.
#![warn(missing_docs)]

#[cfg(feature = "process")]
pub mod process;

use f16_model::{AeroAdjust, Control, F16, RAD_TO_DEG, StateVector, idx};
use scenario::Scenario;

/// Why the plant stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The initial trim failed.
    #[error("initial trim: {0}")]
    Trim(f16_model::TrimError),
    /// The state left the valid envelope or became non-finite.
    #[error("diverged at t = {t_s:.3} s: {reason}")]
    Diverged {
        /// Simulation time of the first state outside the envelope [s].
        t_s: f64,
        /// Which quantity, and its value.
        reason: String,
    },
    /// The surface positions given to a step are not finite.
    #[error("non-finite surface positions at frame {frame}: {control:?}")]
    BadInput {
        /// Frame index.
        frame: u64,
        /// The offending input.
        control: Control,
    },
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for PlantError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

/// The plant of one run.
#[derive(Debug, Clone)]
pub struct Plant {
    model: F16,
    scenario: Scenario,
    dt_s: f64,
    frame: u64,
    x: StateVector,
    trim: f16_model::Trim,
}

impl Plant {
    /// The plant at the scenario's initial trim, frame 0.
    pub fn new(scenario: &Scenario) -> Result<Self, PlantError> {
        let trim = scenario.trim()?;
        Ok(Self {
            model: F16::new(scenario.model_options()),
            scenario: scenario.clone(),
            dt_s: scenario.base_period_s(),
            frame: 0,
            x: trim.state,
            trim,
        })
    }

    /// The state x(t_k) of the current frame.
    pub fn state(&self) -> &StateVector {
        &self.x
    }

    /// The current frame index k.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Simulation time of the current frame [s].
    pub fn time_s(&self) -> f64 {
        self.frame as f64 * self.dt_s
    }

    /// The initial trim.
    pub fn trim(&self) -> &f16_model::Trim {
        &self.trim
    }

    /// The true aircraft at the current frame: surfaces at their damaged effectiveness.
    pub fn aero_adjust(&self) -> AeroAdjust {
        AeroAdjust {
            effectiveness: self.scenario.effectiveness_at(self.time_s()),
            ..AeroAdjust::TRUE_AIRCRAFT
        }
    }

    /// The flight model.
    pub fn model(&self) -> &F16 {
        &self.model
    }

    /// Integrate from t_k to t_{k+1} with the surface positions held over the frame
    /// (zero-order hold), then check the envelope. Damage effective at t_k applies to the
    /// whole frame.
    pub fn step(&mut self, u: &Control) -> Result<(), PlantError> {
        if !u.as_array().iter().all(|v| v.is_finite()) {
            return Err(PlantError::BadInput {
                frame: self.frame,
                control: *u,
            });
        }
        let adj = self.aero_adjust();
        self.x = self.model.rk4_step(&self.x, u, &adj, self.dt_s);
        self.frame += 1;
        self.check_envelope()
    }

    fn check_envelope(&self) -> Result<(), PlantError> {
        let e = &self.scenario.envelope;
        let x = &self.x;
        let t_s = self.time_s();
        let fail = |reason: String| Err(PlantError::Diverged { t_s, reason });
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return fail(format!("{} is {}", f16_model::STATE_NAMES[i], x[i]));
        }
        let vt = x[idx::VT_FT_S];
        if vt < e.vt_min_ft_s || vt > e.vt_max_ft_s {
            return fail(format!(
                "vt = {vt:.1} ft/s outside [{}, {}]",
                e.vt_min_ft_s, e.vt_max_ft_s
            ));
        }
        let a = x[idx::ALPHA_RAD] * RAD_TO_DEG;
        if a < e.alpha_min_deg || a > e.alpha_max_deg {
            return fail(format!(
                "alpha = {a:.2} deg outside [{}, {}]",
                e.alpha_min_deg, e.alpha_max_deg
            ));
        }
        let b = x[idx::BETA_RAD] * RAD_TO_DEG;
        if b.abs() > e.beta_max_abs_deg {
            return fail(format!(
                "|beta| = {:.2} deg above {}",
                b.abs(),
                e.beta_max_abs_deg
            ));
        }
        let h = x[idx::ALTITUDE_FT];
        if h < e.altitude_min_ft {
            return fail(format!("altitude = {h:.0} ft below {}", e.altitude_min_ft));
        }
        Ok(())
    }
}

/// Step 5 of the frame: integrate frame k with the positions held; the output is
/// x(t_{k+1}).
impl frame::Stage for Plant {
    type Input = Control;
    type Output = StateVector;
    type Error = PlantError;
    fn step(&mut self, _frame: u64, positions: &Control) -> Result<StateVector, PlantError> {
        Plant::step(self, positions)?;
        Ok(self.x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case1() -> Scenario {
        scenario::builtin("case1").unwrap()
    }

    #[test]
    fn trimmed_plant_holds_its_condition() {
        let mut p = Plant::new(&case1()).unwrap();
        let x0 = *p.state();
        let u = p.trim().control;
        for _ in 0..1000 {
            p.step(&u).unwrap();
        }
        assert_eq!(p.frame(), 1000);
        assert!((p.state()[idx::VT_FT_S] - x0[idx::VT_FT_S]).abs() < 0.05);
        assert!((p.state()[idx::ALPHA_RAD] - x0[idx::ALPHA_RAD]).abs() < 1e-4);
    }

    #[test]
    fn damage_applies_from_its_time() {
        let s = case1();
        let mut p = Plant::new(&s).unwrap();
        assert_eq!(p.aero_adjust().effectiveness, [1.0; 3]);
        let u = p.trim().control;
        while p.time_s() < 5.0 - 1e-9 {
            p.step(&u).unwrap();
        }
        assert_eq!(p.frame(), 5000);
        assert_eq!(p.aero_adjust().effectiveness, [0.5, 0.5, 0.7]);
    }

    #[test]
    fn leaving_the_envelope_is_reported_with_time() {
        let mut p = Plant::new(&case1()).unwrap();
        // Full nose-up elevator pitches the aircraft out of the alpha envelope.
        let u = Control {
            elevator_deg: -25.0,
            ..p.trim().control
        };
        let err = loop {
            if let Err(e) = p.step(&u) {
                break e;
            }
            assert!(p.time_s() < 30.0, "never left the envelope");
        };
        let PlantError::Diverged { t_s, reason } = err else {
            panic!("{err}")
        };
        assert!(t_s > 0.0 && !reason.is_empty(), "{t_s} {reason}");
        let nan = Control {
            elevator_deg: f64::NAN,
            ..u
        };
        assert!(matches!(
            Plant::new(&case1()).unwrap().step(&nan),
            Err(PlantError::BadInput { .. })
        ));
    }
}
