//! What a frame produced: the record every consumer of a run (metrics, `trajectory.csv`,
//! the recorder) reads, whichever driver made it.

use f16_model::{Control, StateVector};

/// What one controller step produced: the command, and the law's telemetry for the record.
/// The controller slot's output: the built-in law fills every field; another controller
/// may leave the telemetry at zero.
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

/// One base frame k as the chain ran it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRecord {
    /// Frame index k.
    pub frame: u64,
    /// True state x(t_k).
    pub state: StateVector,
    /// Command in force during the frame.
    pub command: Control,
    /// Surface positions applied over the frame.
    pub surfaces: Control,
    /// The controller's output, on controller frames.
    pub controller: Option<ControlOutput>,
    /// The sensor's measurement of x(t_k), when known.
    pub measured: Option<StateVector>,
}
