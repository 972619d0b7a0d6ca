//! The in-process reference simulation: the frame chain of `pipeline.md` ([`frame::Chain`])
//! with the same model code the processes run, and no IPC. The process set must reproduce
//! its trajectory bit for bit in lockstep.
#![warn(missing_docs)]

use actuator_proc::Actuator;
use controller_proc::{SlotController, SlotError};
use frame::{Chain, FrameRecord, Schedule};
use plant_proc::{Plant, PlantError};
use report::metrics::{FlightMetrics, FlightSummary};
use rundir::trajectory::BackgroundTrajectory;
use scenario::Scenario;
use sensor_proc::Sensor;
use std::time::Instant;

/// How a simulation ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutcome {
    /// The flight figures.
    pub flight: FlightSummary,
    /// Wall-clock time of the frame loop [s].
    pub wall_time_s: f64,
    /// Time and reason, when the run ended early: the plant left its envelope, or a
    /// controller FMU failed a call (the reason names it).
    pub diverged: Option<(f64, String)>,
    /// The state after the last frame (x(t_N), or the first state outside the envelope).
    pub final_state: f16_model::StateVector,
}

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The initial condition could not be trimmed.
    #[error(transparent)]
    Trim(#[from] f16_model::TrimError),
    /// The trajectory file could not be written.
    #[error("writing the trajectory: {0}")]
    Io(std::io::Error),
    /// The plant rejected its input.
    #[error("{0}")]
    Plant(PlantError),
    /// The controller FMU could not be loaded.
    #[error("{0}")]
    Fmu(String),
    /// The networks' weights could not be loaded or saved.
    #[error(transparent)]
    Weights(#[from] controller_proc::weights::WeightsError),
}

/// The system's error is in the message, not a source: a chain prints it once.
impl From<std::io::Error> for SimError {
    fn from(e: std::io::Error) -> Self {
        Self::Io(e)
    }
}

/// The scenario's four models in a chain at frame 0.
pub fn chain(
    scenario: &Scenario,
) -> Result<Chain<Plant, Sensor, SlotController, Actuator>, SimError> {
    let trim = scenario.trim()?;
    Ok(Chain::new(
        Plant::new(scenario).map_err(SimError::Plant)?,
        Sensor::new(scenario),
        SlotController::load(scenario, &trim).map_err(|e| match e {
            SlotError::Weights(e) => SimError::Weights(e),
            SlotError::Fmu(e) => SimError::Fmu(e.to_string()),
        })?,
        Actuator::new(scenario, &trim.control),
        Schedule::of(scenario),
        trim.state,
        trim.control,
    ))
}

/// Run a scenario to its end (or to divergence). Each frame also goes to `on_frame`, e.g. a
/// trajectory writer.
pub fn simulate(
    scenario: &Scenario,
    mut on_frame: impl FnMut(&FrameRecord) -> std::io::Result<()>,
) -> Result<SimOutcome, SimError> {
    let trim = scenario.trim()?;
    let mut chain = chain(scenario)?;
    let mut metrics = FlightMetrics::new(scenario, trim.control.throttle);
    let mut diverged = None;
    let start = Instant::now();
    while chain.frame() < scenario.frames() {
        let (record, integrated) = match chain.step() {
            Ok(r) => r,
            // The run ends here as it would on divergence: what was flown is kept.
            Err(e) => {
                diverged = Some((
                    chain.frame() as f64 * scenario.base_period_s(),
                    e.to_string(),
                ));
                break;
            }
        };
        metrics.push(&record);
        on_frame(&record)?;
        match integrated {
            Ok(()) => {}
            Err(PlantError::Diverged { t_s, reason }) => {
                diverged = Some((t_s, reason));
                break;
            }
            Err(e) => return Err(SimError::Plant(e)),
        }
    }
    let wall_time_s = start.elapsed().as_secs_f64();
    chain.controller.save(scenario)?;
    Ok(SimOutcome {
        flight: metrics.finish(),
        wall_time_s,
        diverged,
        final_state: *chain.plant.state(),
    })
}

/// Run a scenario and write `trajectory.csv` to `csv`.
pub fn simulate_to_csv<W: std::io::Write + Send + 'static>(
    scenario: &Scenario,
    csv: W,
) -> Result<(SimOutcome, W), SimError> {
    simulate_to_csv_and(scenario, csv, |_| Ok(()))
}

/// [`simulate_to_csv`], also handing every frame to `also` (e.g. a recorder).
pub fn simulate_to_csv_and<W: std::io::Write + Send + 'static>(
    scenario: &Scenario,
    csv: W,
    mut also: impl FnMut(&FrameRecord) -> std::io::Result<()>,
) -> Result<(SimOutcome, W), SimError> {
    let trim = scenario.trim()?;
    let start = Instant::now();
    // The formatting runs on a thread of its own, beside the frames.
    let mut writer = BackgroundTrajectory::new(csv, scenario.base_period_s(), trim.slow_state())?;
    let mut outcome = simulate(scenario, |r| {
        writer.push(r)?;
        also(r)
    })?;
    let csv = writer.finish()?;
    // The run is over when its trajectory is written, not when the frames are.
    outcome.wall_time_s = start.elapsed().as_secs_f64();
    Ok((outcome, csv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_scenario_gives_the_same_digest() {
        let mut s = scenario::builtin("case1").unwrap();
        s.duration_s = 2.0;
        let a = simulate(&s, |_| Ok(())).unwrap();
        let b = simulate(&s, |_| Ok(())).unwrap();
        assert_eq!(a.flight.trajectory_digest, b.flight.trajectory_digest);
        assert_eq!(a.flight.frames, 2000);
    }
}
