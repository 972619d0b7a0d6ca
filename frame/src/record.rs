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
    /// The errors eps1(k) [rad] this step's update of network 1 used (0 when none): the
    /// prediction errors, or the compensated tracking errors with `adaptation =
    /// "compensated"`.
    pub eps1: [f64; 3],
    /// The errors eps2(k) [rad/s] this step's update of network 2 used (0 when none), as
    /// `eps1`.
    pub eps2: [f64; 3],
    /// Frobenius norms `[W1, V1, W2, V2]` as this step began (after the previous step's
    /// updates). This and the three instruments below describe the networks as the step
    /// began, so the real-time controller can read them before the measurement arrives:
    /// step k reports what step k - 1's updates and forward passes left.
    pub nn_norms: [f64; 4],
    /// Condition numbers of G1 and G2.
    pub condition: [f64; 2],
    /// The nominal model's one-step prediction of the slow state, `F1 + G1 x2` [rad]: what
    /// network 1 corrects (the truth minus this is the model error it should output).
    pub nominal1: [f64; 3],
    /// Network 1's own prediction of the next slow state, `F1 + G1 x2 + W1^T h1` [rad].
    pub prediction1: [f64; 3],
    /// The nominal part of network 2's target, `F2 + G2 u - x2d(k)` [rad/s] (u as applied).
    pub nominal2: [f64; 3],
    /// Network 2's prediction of `e2(k+1)`, `F2 + G2 u - x2d(k) + W2^T h2` [rad/s].
    pub prediction2: [f64; 3],
    /// Spread of each network's hidden layer across its units at the previous step's
    /// forward pass `[nn1, nn2]` (0 at step 0).
    pub hidden_sd_units: [f64; 2],
    /// Spread of each network's hidden units over the steps before this one `[nn1, nn2]`.
    pub hidden_sd_steps: [f64; 2],
    /// Relative change of `[W1, V1, W2, V2]` from their initial draws as this step began.
    pub weight_change: [f64; 4],
    /// The fast-subsystem estimator's effectiveness `[elevator, aileron, rudder]` relative
    /// to the nominal model (0 when no estimator runs).
    pub effectiveness: [f64; 3],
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
