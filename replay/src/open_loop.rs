//! Open-loop replay: the measurements a run's controller stepped on, in the order it
//! stepped, into a controller of the run's scenario; its commands against the ones the run
//! recorded. The plant does not fly: what differs is the controller's doing alone, found at
//! the step where it starts.
//!
//! The steps are `controller.csv`'s (every command the controller computed, including
//! those that reached the chain after their frame in real time); each step's input is the
//! sensor's output of its frame in `trajectory.csv` (`measured_*`).

use crate::compare::{Pair, SignalDiff, Tolerances};
use f16_model::N_STATES;
use rundir::trajectory::{Column, Trajectory};
use scenario::Scenario;

/// The signals a replay compares, as the files name them: the command vector.
pub fn signals() -> Vec<String> {
    command_columns()
        .iter()
        .map(|c| c.name().into_owned())
        .collect()
}

fn command_columns() -> [Column; 4] {
    let c = rundir::controller_log::columns();
    [c[2], c[3], c[4], c[5]]
}

/// The columns a replay reads of `trajectory.csv`.
pub fn trajectory_columns() -> Vec<Column> {
    let mut c = vec![Column::Frame, Column::ControllerStep];
    c.extend((0..N_STATES).map(Column::Measured));
    c
}

/// Why a run cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The scenario's initial condition could not be trimmed.
    #[error("initial trim: {0}")]
    Trim(f16_model::TrimError),
    /// The scenario's `load_weights` could not be read.
    #[error(transparent)]
    Weights(#[from] controller_proc::weights::WeightsError),
    /// A step whose measurement the run did not record.
    #[error(
        "frame {frame}: trajectory.csv has no measurement of the controller's step (the frame, or its measured_* values, were lost on the way to the monitor)"
    )]
    MissingInput {
        /// The step's frame.
        frame: u64,
    },
    /// No step in `controller.csv`.
    #[error("controller.csv has no step: nothing to replay")]
    NoSteps,
    /// The controller under test failed a step (an external one left, timed out, or sent
    /// a bad command).
    #[error("frame {frame}: {detail}")]
    Controller {
        /// The step's frame.
        frame: u64,
        /// What happened.
        detail: String,
    },
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for ReplayError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

/// What a replay found.
#[derive(Debug, Clone)]
pub struct Replay {
    /// Controller steps replayed.
    pub steps: u64,
    /// Of those, the ones whose command reached the chain after its frame (real time).
    pub late_steps: u64,
    /// Time of the last step replayed [s].
    pub last_t_s: f64,
    /// Per command signal, in the order of [`signals`].
    pub signals: Vec<SignalDiff>,
    /// Wall time of the controller steps alone [s].
    pub compute_s: f64,
}

fn col(t: &Trajectory, c: Column) -> &[f64] {
    t.get(c).unwrap_or(&[])
}

/// Replay the `steps` (`controller.csv`, read with its columns) on the measurements of
/// `recorded` (`trajectory.csv`, read with [`trajectory_columns`]) through the built-in
/// controller of `scenario`.
pub fn replay(
    scenario: &Scenario,
    steps: &Trajectory,
    recorded: &Trajectory,
    tolerances: &Tolerances,
) -> Result<Replay, ReplayError> {
    let trim = scenario.trim()?;
    let mut controller = controller_proc::Controller::load(scenario, &trim)?;
    replay_through(steps, recorded, tolerances, |_, _, y| {
        Ok::<_, std::convert::Infallible>(controller.step(y).command.as_array())
    })
}

/// [`replay`] through any controller: `step(frame, t_s, measured)` is one controller step,
/// its command `[throttle, elevator_deg, aileron_deg, rudder_deg]` or why it failed (an
/// external controller under test, `hil replay --controller external`).
pub fn replay_through<E: std::fmt::Display>(
    steps: &Trajectory,
    recorded: &Trajectory,
    tolerances: &Tolerances,
    mut step: impl FnMut(u64, f64, &[f64; N_STATES]) -> Result<[f64; 4], E>,
) -> Result<Replay, ReplayError> {
    // The trajectory's rows by frame (a real-time run can lack a frame the monitor lost).
    let frames = col(recorded, Column::Frame);
    let row_of: std::collections::HashMap<u64, usize> = frames
        .iter()
        .enumerate()
        .map(|(row, f)| (*f as u64, row))
        .collect();
    let on_time = col(recorded, Column::ControllerStep);
    let measured: Vec<&[f64]> = (0..N_STATES)
        .map(|i| col(recorded, Column::Measured(i)))
        .collect();
    let step_frames = col(steps, Column::Frame);
    let step_times = col(steps, Column::TimeS);
    let recorded_cmd = command_columns().map(|c| col(steps, c));
    let mut signals: Vec<SignalDiff> = signals()
        .into_iter()
        .map(|s| {
            let t = tolerances.of(&s);
            SignalDiff::new(s, t)
        })
        .collect();
    let (mut late_steps, mut last_t_s, mut compute_s) = (0u64, 0.0, 0.0);
    for (i, f) in step_frames.iter().enumerate() {
        let frame = *f as u64;
        let row = row_of
            .get(&frame)
            .copied()
            .ok_or(ReplayError::MissingInput { frame })?;
        let mut y = [0.0; N_STATES];
        for (v, m) in y.iter_mut().zip(&measured) {
            *v = m.get(row).copied().unwrap_or(f64::NAN);
        }
        if y.iter().any(|v| v.is_nan()) {
            return Err(ReplayError::MissingInput { frame });
        }
        late_steps += u64::from(on_time.get(row) != Some(&1.0));
        let t_s = step_times.get(i).copied().unwrap_or(f64::NAN);
        let t0 = std::time::Instant::now();
        let command = step(frame, t_s, &y).map_err(|e| ReplayError::Controller {
            frame,
            detail: e.to_string(),
        })?;
        compute_s += t0.elapsed().as_secs_f64();
        for ((s, rec), replayed) in signals.iter_mut().zip(&recorded_cmd).zip(command) {
            s.push(Pair {
                frame,
                t_s,
                expected: rec.get(i).copied().unwrap_or(f64::NAN),
                actual: replayed,
            });
        }
        last_t_s = t_s;
    }
    if step_frames.is_empty() {
        return Err(ReplayError::NoSteps);
    }
    Ok(Replay {
        steps: step_frames.len() as u64,
        late_steps,
        last_t_s,
        signals,
        compute_s,
    })
}
