//! The scenario schema. Every field has a unit in its name; defaults are the values of
//! `controller.md` (sections 3-8), so a scenario file states only what makes it different.
//! `scenarios/reference.toml` is the commented reference of every field.

use crate::pipeline::Pipeline;
use serde::{Deserialize, Serialize};

/// One complete, self-contained run definition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in reports and output paths.
    pub name: String,
    /// One line saying what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Simulated time [s].
    pub duration_s: f64,
    /// Seed of every random stream (sensor noise, initial network weights).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Initial trimmed flight condition.
    pub flight: Flight,
    /// Flight-model variant of the plant (the controller's nominal model uses the same).
    #[serde(default)]
    pub model: ModelVariant,
    /// Base rate and controller period.
    #[serde(default)]
    pub rates: Rates,
    /// Piecewise-constant commands of alpha, beta and phi.
    pub manoeuvre: Manoeuvre,
    /// Control-surface damage events (plant only; the controller is never told).
    #[serde(default)]
    pub damage: Vec<DamageEvent>,
    /// Errors of the controller's nominal aerodynamic model.
    #[serde(default)]
    pub model_error: ModelError,
    /// The NN backstepping controller.
    #[serde(default)]
    pub controller: ControllerSettings,
    /// Measurement noise model.
    #[serde(default)]
    pub sensor: SensorSettings,
    /// Actuator dynamics and transport delay.
    #[serde(default)]
    pub actuator: ActuatorSettings,
    /// Where the plant state counts as diverged.
    #[serde(default)]
    pub envelope: Envelope,
    /// Reporting constants.
    #[serde(default)]
    pub report: ReportSettings,
    /// How `hil run` runs the process set.
    #[serde(default)]
    pub pipeline: Pipeline,
}

fn default_seed() -> u64 {
    1
}

/// Initial condition: straight-and-level trim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flight {
    /// True airspeed [ft/s].
    pub vt_ft_s: f64,
    /// Altitude [ft].
    pub altitude_ft: f64,
    /// Centre of gravity, fraction of the mean chord.
    #[serde(default = "default_xcg")]
    pub xcg: f64,
}

fn default_xcg() -> f64 {
    0.35
}

/// Which inertia constants the model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Inertia {
    /// Rounded c1..c9 of the published listing.
    #[default]
    Rounded,
    /// Exact expressions from the inertia moments.
    Exact,
}

/// Flight-model variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelVariant {
    /// Inertia constants.
    #[serde(default)]
    pub inertia: Inertia,
    /// Correct the two known damping-table typos (default false: as printed).
    #[serde(default)]
    pub corrected_damping: bool,
}

/// Base rate of the frame chain and the controller period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Plant base rate [Hz]: one frame per period, RK4 with this step.
    #[serde(default = "default_base_rate")]
    pub base_rate_hz: f64,
    /// Controller period T [s]; a whole number of base frames.
    #[serde(default = "default_controller_period")]
    pub controller_period_s: f64,
}

fn default_base_rate() -> f64 {
    1000.0
}
fn default_controller_period() -> f64 {
    0.01
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            base_rate_hz: default_base_rate(),
            controller_period_s: default_controller_period(),
        }
    }
}

/// One step of a piecewise-constant command: from `at_s` on, the channel is `deg` (or its
/// trim value when `trim = true`). Before the first step every channel holds its trim value
/// (alpha at trim, beta and phi zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandStep {
    /// Time the step takes effect [s].
    pub at_s: f64,
    /// Commanded value [deg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deg: Option<f64>,
    /// Command the trim value instead of a number.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub trim: bool,
}

/// Commands of the three tracked channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Manoeuvre {
    /// Angle-of-attack steps.
    #[serde(default)]
    pub alpha: Vec<CommandStep>,
    /// Sideslip steps.
    #[serde(default)]
    pub beta: Vec<CommandStep>,
    /// Bank-angle steps.
    #[serde(default)]
    pub phi: Vec<CommandStep>,
}

/// From `at_s` on, the listed surfaces keep this fraction of their effectiveness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamageEvent {
    /// Time of the damage [s].
    pub at_s: f64,
    /// Elevator effectiveness (1 = intact); unchanged when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevator: Option<f64>,
    /// Aileron effectiveness; unchanged when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aileron: Option<f64>,
    /// Rudder effectiveness; unchanged when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rudder: Option<f64>,
}

/// Fractional errors of the controller's nominal model (+0.2 means 20 % too large).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelError {
    /// Basic X force coefficient.
    #[serde(default)]
    pub cx: f64,
    /// Basic side force coefficient.
    #[serde(default)]
    pub cy: f64,
    /// Basic Z force coefficient.
    #[serde(default)]
    pub cz: f64,
    /// Basic rolling moment coefficient.
    #[serde(default)]
    pub cl: f64,
    /// Basic pitching moment coefficient.
    #[serde(default)]
    pub cm: f64,
    /// Basic yawing moment coefficient.
    #[serde(default)]
    pub cn: f64,
    /// All rate-damping derivatives.
    #[serde(default)]
    pub damping: f64,
    /// All control derivatives.
    #[serde(default)]
    pub control: f64,
}

/// Third-order command filter `wn^2 wa / ((s + wa)(s^2 + 2 zeta wn s + wn^2))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSettings {
    /// Natural frequency [rad/s].
    pub wn_rad_s: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Real pole [rad/s].
    pub wa_rad_s: f64,
}

/// Filters of the three channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Filters {
    /// Alpha filter.
    #[serde(default = "slow_filter")]
    pub alpha: FilterSettings,
    /// Beta filter.
    #[serde(default = "slow_filter")]
    pub beta: FilterSettings,
    /// Phi filter.
    #[serde(default = "phi_filter")]
    pub phi: FilterSettings,
}

fn slow_filter() -> FilterSettings {
    FilterSettings {
        wn_rad_s: 3.0,
        zeta: 0.9,
        wa_rad_s: 6.0,
    }
}
fn phi_filter() -> FilterSettings {
    FilterSettings {
        wn_rad_s: 4.0,
        zeta: 0.9,
        wa_rad_s: 8.0,
    }
}

impl Default for Filters {
    fn default() -> Self {
        Self {
            alpha: slow_filter(),
            beta: slow_filter(),
            phi: phi_filter(),
        }
    }
}

/// One two-layer network and its update law.
///
/// The defaults come from measurement (README, "What the networks do"), not from the
/// seed: inputs normalised by physical ranges, a random-feature first layer (V uniform in
/// [-1, 1]) with W starting at 0, and network 1 smoothed by a low-pass on its output. The
/// seed's values (inputs unscaled, every weight uniform in +-1e-4, no low-pass) are the
/// scenario `case1_spec_defaults`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSettings {
    /// Hidden sigmoid units.
    pub neurons: usize,
    /// Per-input scaling of the network input; empty: by `controller.input_range`
    /// (angles divided by `angle_rad`, rates by `rate_rad_s`, the bias by 1).
    pub input_scale: Vec<f64>,
    /// Output-layer gain g_w, in (0, 2).
    pub gain_w: f64,
    /// Output-layer normalisation offset c_w.
    pub offset_w: f64,
    /// Output-layer leakage r_w.
    pub leakage_w: f64,
    /// Hidden-layer gain g_v, in (0, 2).
    pub gain_v: f64,
    /// Hidden-layer normalisation offset c_v.
    pub offset_v: f64,
    /// Hidden-layer leakage r_v.
    pub leakage_v: f64,
    /// Initial V (input -> hidden) uniform in [-init_v_range, init_v_range].
    pub init_v_range: f64,
    /// Initial W (hidden -> output) uniform in [-init_w_range, init_w_range] (0: W = 0).
    pub init_w_range: f64,
    /// First-order low-pass on the output the law uses, `y += a (raw - y)` per step, a in
    /// (0, 1]; 1 = none. The network still learns from its raw output.
    pub output_lowpass: f64,
    /// Optional bound on |W|_F (projection); 0 = none.
    pub max_norm_w: f64,
    /// Optional bound on |V|_F (projection); 0 = none.
    pub max_norm_v: f64,
    /// No update while |eps| is below this; 0 = off. Units of the prediction error (rad or rad/s).
    pub dead_zone: f64,
}

impl NetworkSettings {
    /// Network 2's defaults (and the base of network 1's).
    pub fn network2() -> Self {
        Self {
            neurons: 100,
            input_scale: Vec::new(),
            gain_w: 0.5,
            offset_w: 1.0,
            leakage_w: 1e-4,
            gain_v: 0.5,
            offset_v: 1.0,
            // No leakage on the random-feature layer: V learns next to nothing (its step
            // scales with W eps), so leakage would only erase the features (1e-4 per step
            // took 45 % of V in 60 s of case1).
            leakage_v: 0.0,
            init_v_range: 1.0,
            init_w_range: 0.0,
            output_lowpass: 1.0,
            max_norm_w: 0.0,
            max_norm_v: 0.0,
            dead_zone: 0.0,
        }
    }

    /// Network 1's defaults: network 2's, with its output smoothed (angle noise would
    /// otherwise reach the virtual control multiplied by (T g1)^-1, ~100).
    pub fn network1() -> Self {
        Self {
            output_lowpass: 0.1,
            ..Self::network2()
        }
    }

    /// The seed's values (`controller.md` section 6): inputs unscaled, every weight uniform
    /// in +-1e-4, no smoothing.
    pub fn spec() -> Self {
        Self {
            input_scale: Vec::new(),
            leakage_v: 1e-4,
            init_v_range: 1e-4,
            init_w_range: 1e-4,
            output_lowpass: 1.0,
            ..Self::network2()
        }
    }
}

/// A network section as written: every field optional, filled from the network's own
/// defaults (network 1's differ from network 2's).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialNetwork {
    neurons: Option<usize>,
    input_scale: Option<Vec<f64>>,
    gain_w: Option<f64>,
    offset_w: Option<f64>,
    leakage_w: Option<f64>,
    gain_v: Option<f64>,
    offset_v: Option<f64>,
    leakage_v: Option<f64>,
    init_v_range: Option<f64>,
    init_w_range: Option<f64>,
    output_lowpass: Option<f64>,
    max_norm_w: Option<f64>,
    max_norm_v: Option<f64>,
    dead_zone: Option<f64>,
}

impl PartialNetwork {
    fn over(self, d: NetworkSettings) -> NetworkSettings {
        NetworkSettings {
            neurons: self.neurons.unwrap_or(d.neurons),
            input_scale: self.input_scale.unwrap_or(d.input_scale),
            gain_w: self.gain_w.unwrap_or(d.gain_w),
            offset_w: self.offset_w.unwrap_or(d.offset_w),
            leakage_w: self.leakage_w.unwrap_or(d.leakage_w),
            gain_v: self.gain_v.unwrap_or(d.gain_v),
            offset_v: self.offset_v.unwrap_or(d.offset_v),
            leakage_v: self.leakage_v.unwrap_or(d.leakage_v),
            init_v_range: self.init_v_range.unwrap_or(d.init_v_range),
            init_w_range: self.init_w_range.unwrap_or(d.init_w_range),
            output_lowpass: self.output_lowpass.unwrap_or(d.output_lowpass),
            max_norm_w: self.max_norm_w.unwrap_or(d.max_norm_w),
            max_norm_v: self.max_norm_v.unwrap_or(d.max_norm_v),
            dead_zone: self.dead_zone.unwrap_or(d.dead_zone),
        }
    }
}

fn network1_settings<'de, D: serde::Deserializer<'de>>(d: D) -> Result<NetworkSettings, D::Error> {
    Ok(PartialNetwork::deserialize(d)?.over(NetworkSettings::network1()))
}

fn network2_settings<'de, D: serde::Deserializer<'de>>(d: D) -> Result<NetworkSettings, D::Error> {
    Ok(PartialNetwork::deserialize(d)?.over(NetworkSettings::network2()))
}

/// Physical ranges the networks' inputs are normalised by when a network gives no
/// `input_scale`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputRange {
    /// Angles (alpha, beta, phi and their references) are divided by this [rad].
    #[serde(default = "default_angle_range")]
    pub angle_rad: f64,
    /// Rates (p, q, r and the virtual control) are divided by this [rad/s].
    #[serde(default = "default_rate_range")]
    pub rate_rad_s: f64,
}

fn default_angle_range() -> f64 {
    0.5
}
fn default_rate_range() -> f64 {
    1.0
}

impl Default for InputRange {
    fn default() -> Self {
        Self {
            angle_rad: default_angle_range(),
            rate_rad_s: default_rate_range(),
        }
    }
}

/// What the controller does with the throttle (not a controlled channel in the seed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ThrottleMode {
    /// Held at the initial trim (the seed).
    #[default]
    Trim,
    /// Full throttle (maximum afterburner) from the start, so long high-alpha holds keep
    /// their speed.
    Max,
}

/// Whether the networks run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NnMode {
    /// Both networks adapt online.
    #[default]
    On,
    /// Nominal backstepping only: the baseline.
    Off,
    /// The networks are applied with fixed weights (the initial draw, or `load_weights`)
    /// and never updated.
    Frozen,
}

/// The controller of `controller.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// Networks on or off.
    #[serde(default)]
    pub nn: NnMode,
    /// Diagonal of K1 (slow error gain), each in (-1, 1).
    #[serde(default = "default_k1")]
    pub k1: [f64; 3],
    /// Diagonal of K2 (fast error gain), each in (-1, 1).
    #[serde(default = "default_k2")]
    pub k2: [f64; 3],
    /// Coupling-correction gain Kc (0 = off).
    #[serde(default)]
    pub kc: f64,
    /// Largest condition number of G1 and G2 the law divides by; beyond it the last command
    /// is held and a flag raised (default 100: see README, "High alpha").
    #[serde(default = "default_condition_limit")]
    pub condition_limit: f64,
    /// Command filters.
    #[serde(default)]
    pub filter: Filters,
    /// Physical ranges that normalise the networks' inputs (when they give no
    /// `input_scale`).
    #[serde(default)]
    pub input_range: InputRange,
    /// Network 1 (slow subsystem), 10 inputs.
    #[serde(
        default = "NetworkSettings::network1",
        deserialize_with = "network1_settings"
    )]
    pub nn1: NetworkSettings,
    /// Network 2 (fast subsystem), 16 inputs.
    #[serde(
        default = "NetworkSettings::network2",
        deserialize_with = "network2_settings"
    )]
    pub nn2: NetworkSettings,
    /// Start the networks from weights saved by an earlier run (`--save-weights`); refused
    /// when their shapes or input scaling differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_weights: Option<std::path::PathBuf>,
    /// Write the networks' final weights here at the end of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub save_weights: Option<std::path::PathBuf>,
    /// Throttle: held at trim, or full.
    #[serde(default)]
    pub throttle: ThrottleMode,
    /// Prediction over the transport delay (beyond the seed's law).
    #[serde(default)]
    pub delay_compensation: DelayCompensation,
}

impl ControllerSettings {
    /// The throttle the controller commands, given the trim's.
    pub fn throttle_for(&self, trim_throttle: f64) -> f64 {
        match self.throttle {
            ThrottleMode::Trim => trim_throttle,
            ThrottleMode::Max => f16_model::CONTROL_LIMITS.range[0].1,
        }
    }
}

/// Delay-compensated variant of the law: the state is predicted over the transport delay
/// with the nominal model, network 1's correction and the commands already in flight, and
/// the law runs on the prediction against the reference advanced by the same delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DelayCompensation {
    /// On or off (off: the seed's law, bit for bit).
    #[serde(default)]
    pub enabled: bool,
    /// The delay to predict over [s], a whole number of controller periods.
    #[serde(default)]
    pub delay_s: f64,
    /// Also pass the commands in flight through the controller's model of the actuators
    /// (`[actuator]` dynamics), so the prediction sees the surfaces' lag.
    #[serde(default)]
    pub include_actuator: bool,
    /// The online estimate of the fast subsystem's control effectiveness the prediction
    /// (and optionally the law) uses.
    #[serde(default)]
    pub fast_estimator: FastEstimator,
}

/// Which estimator of the fast subsystem the compensation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The nominal model as it is (the compensated law before the estimator, bit for bit).
    None,
    /// Recursive least squares with forgetting on the measured rate increments.
    #[default]
    Rls,
}

/// Per-surface effectiveness and per-axis bias of the fast subsystem,
/// `x2(k+1) - F2(k) = G2(k) (eta .* u(k)) + b`, fitted online by recursive least squares
/// with forgetting on the surface positions actually applied (the controller's copy of the
/// actuators when `include_actuator`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastEstimator {
    /// `"rls"` (default) or `"none"`.
    #[serde(default)]
    pub kind: EstimatorKind,
    /// Forgetting factor, (0.9, 1]: 0.995 is a memory of ~200 controller steps (2 s).
    #[serde(default = "default_forgetting")]
    pub forgetting: f64,
    /// Initial covariance (times the identity) of the 6 parameters, (0, 1e6].
    #[serde(default = "default_p0")]
    pub initial_covariance: f64,
    /// Bound on the covariance's trace, [initial_covariance * 6, 1e9]: when a surface is not
    /// excited, forgetting would let its covariance grow without limit (wind-up).
    #[serde(default = "default_pmax")]
    pub max_covariance_trace: f64,
    /// Effectiveness values the estimate is clamped to before use, `[lo, hi]` within (0, 10].
    #[serde(default = "default_eta_range")]
    pub effectiveness_range: [f64; 2],
    /// Also use the estimate in the law's G2 (and its bias in F2), not only in the prediction.
    #[serde(default)]
    pub use_in_law: bool,
}

fn default_forgetting() -> f64 {
    0.995
}
fn default_p0() -> f64 {
    1.0
}
fn default_pmax() -> f64 {
    100.0
}
fn default_eta_range() -> [f64; 2] {
    [0.1, 2.0]
}

impl Default for FastEstimator {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::Rls,
            forgetting: default_forgetting(),
            initial_covariance: default_p0(),
            max_covariance_trace: default_pmax(),
            effectiveness_range: default_eta_range(),
            use_in_law: false,
        }
    }
}

fn default_k1() -> [f64; 3] {
    [0.9; 3]
}
fn default_k2() -> [f64; 3] {
    [0.8; 3]
}
/// cond(G1) grows with tan theta (the Euler bank angle is singular at theta = 90 deg): 100
/// trips within ~0.6 deg of the vertical, where phi's kinematics stop meaning anything, and
/// nowhere else in the built-in scenarios (their largest is 55, high_alpha_40_hold).
fn default_condition_limit() -> f64 {
    100.0
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            nn: NnMode::On,
            k1: default_k1(),
            k2: default_k2(),
            kc: 0.0,
            condition_limit: default_condition_limit(),
            filter: Filters::default(),
            input_range: InputRange::default(),
            nn1: NetworkSettings::network1(),
            nn2: NetworkSettings::network2(),
            load_weights: None,
            save_weights: None,
            throttle: ThrottleMode::Trim,
            delay_compensation: DelayCompensation::default(),
        }
    }
}

/// Per-channel values of the measured state, in the units people quote sensor specs in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Channels {
    /// Airspeed [ft/s].
    #[serde(default)]
    pub vt_ft_s: f64,
    /// Angle of attack [deg].
    #[serde(default)]
    pub alpha_deg: f64,
    /// Sideslip [deg].
    #[serde(default)]
    pub beta_deg: f64,
    /// Roll angle [deg].
    #[serde(default)]
    pub phi_deg: f64,
    /// Pitch angle [deg].
    #[serde(default)]
    pub theta_deg: f64,
    /// Yaw angle [deg].
    #[serde(default)]
    pub psi_deg: f64,
    /// Roll rate [deg/s].
    #[serde(default)]
    pub p_deg_s: f64,
    /// Pitch rate [deg/s].
    #[serde(default)]
    pub q_deg_s: f64,
    /// Yaw rate [deg/s].
    #[serde(default)]
    pub r_deg_s: f64,
    /// North position [ft].
    #[serde(default)]
    pub north_ft: f64,
    /// East position [ft].
    #[serde(default)]
    pub east_ft: f64,
    /// Altitude [ft].
    #[serde(default)]
    pub altitude_ft: f64,
    /// Engine power [percent].
    #[serde(default)]
    pub power_pct: f64,
}

/// Channel names in state order, as in [`Channels`].
pub const CHANNEL_NAMES: [&str; 13] = [
    "vt_ft_s",
    "alpha_deg",
    "beta_deg",
    "phi_deg",
    "theta_deg",
    "psi_deg",
    "p_deg_s",
    "q_deg_s",
    "r_deg_s",
    "north_ft",
    "east_ft",
    "altitude_ft",
    "power_pct",
];

impl Channels {
    /// Values in state order (config units).
    pub fn as_array(&self) -> [f64; 13] {
        [
            self.vt_ft_s,
            self.alpha_deg,
            self.beta_deg,
            self.phi_deg,
            self.theta_deg,
            self.psi_deg,
            self.p_deg_s,
            self.q_deg_s,
            self.r_deg_s,
            self.north_ft,
            self.east_ft,
            self.altitude_ft,
            self.power_pct,
        ]
    }
}

/// A full covariance over some channels (config units squared).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Covariance {
    /// Channel names (from [`CHANNEL_NAMES`]) the rows and columns belong to.
    pub channels: Vec<String>,
    /// Symmetric positive-definite matrix, `matrix[i][j]` for channels i, j.
    pub matrix: Vec<Vec<f64>>,
}

/// Sensor model: measurement = quantise(true + bias + noise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorSettings {
    /// 1-sigma of zero-mean white noise per channel (0 = noiseless).
    #[serde(default)]
    pub noise_std: Channels,
    /// Correlated noise; replaces `noise_std` for the channels it names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<Covariance>,
    /// Constant bias per channel.
    #[serde(default)]
    pub bias: Channels,
    /// Quantisation step per channel (0 = none).
    #[serde(default)]
    pub quantization: Channels,
}

/// Second-order dynamics of one surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceDynamics {
    /// Natural frequency [rad/s].
    #[serde(default = "default_act_wn")]
    pub wn_rad_s: f64,
    /// Damping ratio.
    #[serde(default = "default_act_zeta")]
    pub zeta: f64,
    /// Rate limit [deg/s]; absent = none (the seed's linear second-order actuator).
    /// Typical F-16 values are 60 (elevator), 80 (aileron) and 120 (rudder) deg/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_limit_deg_s: Option<f64>,
}

fn default_act_wn() -> f64 {
    40.0
}
fn default_act_zeta() -> f64 {
    0.7
}
fn surface_dyn() -> SurfaceDynamics {
    SurfaceDynamics {
        wn_rad_s: default_act_wn(),
        zeta: default_act_zeta(),
        rate_limit_deg_s: None,
    }
}

/// Actuators: transport delay, then second-order dynamics with limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSettings {
    /// Second-order dynamics on (false: surfaces follow the delayed command at once).
    #[serde(default)]
    pub dynamics: bool,
    /// Transport delay [s], a whole number of base frames, applied to every surface.
    #[serde(default)]
    pub delay_s: f64,
    /// Elevator dynamics.
    #[serde(default = "surface_dyn")]
    pub elevator: SurfaceDynamics,
    /// Aileron dynamics.
    #[serde(default = "surface_dyn")]
    pub aileron: SurfaceDynamics,
    /// Rudder dynamics.
    #[serde(default = "surface_dyn")]
    pub rudder: SurfaceDynamics,
}

impl Default for ActuatorSettings {
    fn default() -> Self {
        Self {
            dynamics: false,
            delay_s: 0.0,
            elevator: surface_dyn(),
            aileron: surface_dyn(),
            rudder: surface_dyn(),
        }
    }
}

/// Valid envelope of the plant state; leaving it ends the run as diverged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// Lowest airspeed [ft/s].
    #[serde(default = "default_vt_min")]
    pub vt_min_ft_s: f64,
    /// Highest airspeed [ft/s].
    #[serde(default = "default_vt_max")]
    pub vt_max_ft_s: f64,
    /// Lowest angle of attack [deg].
    #[serde(default = "default_alpha_min")]
    pub alpha_min_deg: f64,
    /// Highest angle of attack [deg].
    #[serde(default = "default_alpha_max")]
    pub alpha_max_deg: f64,
    /// Largest |sideslip| [deg].
    #[serde(default = "default_beta_max")]
    pub beta_max_abs_deg: f64,
    /// Lowest altitude [ft].
    #[serde(default)]
    pub altitude_min_ft: f64,
}

fn default_vt_min() -> f64 {
    150.0
}
fn default_vt_max() -> f64 {
    2000.0
}
fn default_alpha_min() -> f64 {
    -20.0
}
fn default_alpha_max() -> f64 {
    60.0
}
fn default_beta_max() -> f64 {
    40.0
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            vt_min_ft_s: default_vt_min(),
            vt_max_ft_s: default_vt_max(),
            alpha_min_deg: default_alpha_min(),
            alpha_max_deg: default_alpha_max(),
            beta_max_abs_deg: default_beta_max(),
            altitude_min_ft: 0.0,
        }
    }
}

/// Reporting constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSettings {
    /// Floor of |C_true| in the AME denominator, so near-zero coefficients do not explode it.
    #[serde(default = "default_c_min")]
    pub ame_c_min: f64,
}

fn default_c_min() -> f64 {
    0.01
}

impl Default for ReportSettings {
    fn default() -> Self {
        Self {
            ame_c_min: default_c_min(),
        }
    }
}
