//! What fills the controller's place, in `hil sim` and in the controller process alike:
//! this crate's law, or a co-simulation FMU hosted in its place (`controller.law =
//! "fmu"`, the `fmu-host` crate).

use crate::{ControlOutput, Controller};
use f16_model::StateVector;
use scenario::Scenario;

/// The controller of a scenario.
#[derive(Debug)]
pub enum SlotController {
    /// One of this project's laws.
    Law(Box<Controller>),
    /// A controller FMU.
    Fmu(Box<fmu_host::FmuController>),
}

/// Why the scenario's controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SlotError {
    /// The law's saved network weights could not be read.
    #[error(transparent)]
    Weights(#[from] crate::weights::WeightsError),
    /// The controller FMU could not be loaded.
    #[error(transparent)]
    Fmu(#[from] fmu_host::LoadError),
}

impl SlotController {
    /// The scenario's controller at its trim: an FMU when its law is `fmu`.
    pub fn load(scenario: &Scenario, trim: &f16_model::Trim) -> Result<Self, SlotError> {
        Ok(if scenario.controller.law == scenario::Law::Fmu {
            Self::Fmu(Box::new(fmu_host::FmuController::load(scenario, trim)?))
        } else {
            Self::Law(Box::new(Controller::load(scenario, trim)?))
        })
    }

    /// After the last frame: the law saves its weights (`controller.save_weights`).
    pub fn save(&self, scenario: &Scenario) -> Result<(), crate::weights::WeightsError> {
        match self {
            Self::Law(c) => c.save(scenario),
            Self::Fmu(_) => Ok(()),
        }
    }
}

/// Step 3 of the frame, on controller frames; an FMU's step can fail (the run ends).
impl frame::Stage for SlotController {
    type Input = StateVector;
    type Output = ControlOutput;
    type Error = fmu_host::StepError;
    fn step(&mut self, frame: u64, y: &StateVector) -> Result<ControlOutput, Self::Error> {
        match self {
            Self::Law(c) => Ok(c.step(y)),
            Self::Fmu(f) => f.step(frame, y),
        }
    }
}
