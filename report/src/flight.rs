//! The flight figures as `summary.json` holds them: tracking, surface use, AME, the
//! networks' and the estimator's figures. Plain serde types; [`crate::metrics`] computes
//! them.

use serde::{Deserialize, Serialize};

/// RMS and peak tracking error of one channel [deg].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// RMS error before the first damage (whole run if there is none).
    pub rms_pre_deg: Option<f64>,
    /// RMS error from the first damage on (null without damage).
    pub rms_post_deg: Option<f64>,
    /// Largest |error| over the run.
    pub max_deg: f64,
}

/// Tracking of the three channels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingSet {
    /// Angle of attack.
    pub alpha: Tracking,
    /// Sideslip.
    pub beta: Tracking,
    /// Bank angle.
    pub phi: Tracking,
}

/// Use of one surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceUse {
    /// Largest |position| [deg].
    pub max_abs_deg: f64,
    /// RMS position [deg].
    pub rms_deg: f64,
    /// Fraction of base frames with the surface at a position limit.
    pub saturated_fraction: f64,
    /// RMS rate of the command between controller steps [deg/s]: the chatter figure.
    pub rms_rate_deg_s: f64,
    /// Fraction of base frames in which the surface moved at its rate limit (null: no
    /// rate limit in force: ideal actuators, or none configured).
    #[serde(default)]
    pub rate_limited_fraction: Option<f64>,
    /// `rms_rate_deg_s` over the surface's rate limit: the scenario's, or the F-16's (60 /
    /// 80 / 120 deg/s) where it has none in force, so an ideal run says how far its
    /// commands are from what an F-16 can follow. Above 1: asks for more than it can give.
    #[serde(default)]
    pub rms_rate_over_limit: f64,
    /// The dominant oscillation of the position ([`crate::oscillation`]).
    #[serde(default)]
    pub oscillation: crate::oscillation::Oscillation,
}

/// Use of the three surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceSet {
    /// Elevator.
    pub elevator: SurfaceUse,
    /// Aileron.
    pub aileron: SurfaceUse,
    /// Rudder.
    pub rudder: SurfaceUse,
}

/// Average aerodynamic modelling error of the slow subsystem [percent].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct AmeSlow {
    /// X force.
    pub CX: f64,
    /// Side force.
    pub CY: f64,
    /// Z force.
    pub CZ: f64,
}

/// Average aerodynamic modelling error of the fast subsystem [percent].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct AmeFast {
    /// Rolling moment.
    pub Cl: f64,
    /// Pitching moment.
    pub Cm: f64,
    /// Yawing moment.
    pub Cn: f64,
}

/// AME tables (the seed's Tables II and III).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ame {
    /// Slow subsystem.
    pub slow: AmeSlow,
    /// Fast subsystem.
    pub fast: AmeFast,
}

/// Network figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NnFigures {
    /// Whether the networks were on.
    pub enabled: bool,
    /// How they ran: on, off, frozen, or the one-unit bias (absent in older files: on).
    #[serde(default)]
    pub mode: scenario::NnMode,
    /// Largest |W1|_F over the run.
    pub w1_norm_max: f64,
    /// Largest |V1|_F.
    pub v1_norm_max: f64,
    /// Largest |W2|_F.
    pub w2_norm_max: f64,
    /// Largest |V2|_F.
    pub v2_norm_max: f64,
    /// |W1|_F, |V1|_F, |W2|_F, |V2|_F as the last controller step began (a step reports
    /// the networks it started from: its own update is not in it).
    pub norms_final: [f64; 4],
    /// Controller steps that held the last command (ill-conditioned G1/G2).
    pub held_steps: u64,
    /// What network 1 did (README, "What the networks do").
    pub nn1: NetworkFigures,
    /// What network 2 did.
    pub nn2: NetworkFigures,
}

/// The instruments of one network over a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct NetworkFigures {
    /// Each hidden unit's standard deviation over the controller steps, averaged over the
    /// units (at 0 the hidden layer is a constant: the network is an adaptive bias).
    pub hidden_sd_steps: f64,
    /// The standard deviation across the hidden units, averaged over the steps.
    pub hidden_sd_units: f64,
    /// `|W - W0|_F / max(|W0|_F, |W|_F)` at the end (0: W never moved).
    pub w_change_rel: f64,
    /// The same for V.
    pub v_change_rel: f64,
    /// How much of the true one-step model error the network's output explains:
    /// `1 - sum |D - o|^2 / sum |D - mean D|^2` over the steps, with `D` the error computed
    /// from the true state (network 1: `x1(k+1) - (F1 + G1 x2)`; network 2: its target with
    /// the true rates) and `o` the network's output. 1: all of it; 0: no better than the
    /// mean; negative: worse. None when the networks did not run.
    pub residual_r2: Option<f64>,
    /// Skill against the null predictor "this step's error is the last step's":
    /// `1 - sum |D - o|^2 / sum |D(k) - D(k-1)|^2`. Above 0 only when the network predicts
    /// the error better than repeating the last one (`residual_r2` has no such baseline:
    /// a slowly varying error gives a high R^2 to any predictor that lags it by a step).
    #[serde(default)]
    pub residual_skill: Option<f64>,
}

/// The flight part of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightSummary {
    /// Base frames simulated.
    pub frames: u64,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// SHA-256 (hex) of the little-endian f64 bytes of x(t_k) for every frame, in order.
    pub trajectory_digest: String,
    /// Tracking error = state minus filtered reference, at controller steps.
    pub tracking: TrackingSet,
    /// Surface use.
    pub surfaces: SurfaceSet,
    /// Average aerodynamic modelling error of the built-in law's nominal model (none for
    /// an external controller: the model is not its).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ame: Option<Ame>,
    /// The built-in law's networks (none for an external controller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nn: Option<NnFigures>,
    /// The control law itself.
    pub controller: ControllerFigures,
}

/// The fast-subsystem estimator at the end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct EstimatorFigures {
    /// Elevator effectiveness relative to the nominal model.
    pub elevator_effectiveness_final: f64,
    /// Aileron effectiveness relative to the nominal model.
    pub aileron_effectiveness_final: f64,
    /// Rudder effectiveness relative to the nominal model.
    pub rudder_effectiveness_final: f64,
}

/// The controller of a run, and what its law met on its way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ControllerFigures {
    /// Who filled the controller slot.
    pub kind: scenario::ControllerSlot,
    /// An external controller's own name for itself (its iceoryx2 node name), or a
    /// controller FMU's (its file name).
    pub name: Option<String>,
    /// Largest condition number of G1 = T g1 over the run (the law divides by G1; its
    /// third row grows with tan theta, singular at theta = 90 deg). The built-in law's
    /// only, as the next two.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition_max_g1: Option<f64>,
    /// Largest condition number of G2 = T g2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition_max_g2: Option<f64>,
    /// Controller steps that held the last command (`controller.condition_limit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_steps: Option<u64>,
    /// Largest pitch angle theta reached [deg] (none before the first frame).
    pub theta_max_deg: Option<f64>,
    /// The fast-subsystem estimator's final estimate (delay compensation with `kind =
    /// "rls"`; none otherwise).
    pub fast_estimator: Option<EstimatorFigures>,
}
