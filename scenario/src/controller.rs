//! The `[controller]` section: the law of `controller.md` (gains, command filters, the two
//! networks and their update laws, the delay compensation and its fast-subsystem
//! estimator). Defaults are `controller.md`'s unless the README says a measurement
//! replaced them.

use serde::{Deserialize, Serialize};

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
    /// Concurrent learning (beyond the seed): stored (input, target) points whose error
    /// the output layer keeps correcting at every update, so the network fits a spread of
    /// states, not only the last one; 0 = off, up to 1000.
    pub memory_points: usize,
    /// Weight of the stored points' correction relative to the current error's, [0, 10].
    pub memory_gain: f64,
    /// A new point is stored when its scaled input is at least this far (Euclidean) from
    /// every stored one; the oldest is replaced when the memory is full. [0, 100].
    pub memory_min_distance: f64,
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
            memory_points: 0,
            memory_gain: 1.0,
            memory_min_distance: 0.05,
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
    memory_points: Option<usize>,
    memory_gain: Option<f64>,
    memory_min_distance: Option<f64>,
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
            memory_points: self.memory_points.unwrap_or(d.memory_points),
            memory_gain: self.memory_gain.unwrap_or(d.memory_gain),
            memory_min_distance: self.memory_min_distance.unwrap_or(d.memory_min_distance),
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
    /// The null model the networks are measured against: each network replaced by one
    /// adaptive bias per output (one hidden unit with V = 0, so a constant 0.5, and W
    /// learning with `offset_w` = 0.01: it corrects about the last step's prediction
    /// error). Everything else as `controller.nn1` / `nn2` say.
    Bias,
}

impl NnMode {
    /// Its name in a scenario file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            NnMode::On => "on",
            NnMode::Off => "off",
            NnMode::Frozen => "frozen",
            NnMode::Bias => "bias",
        }
    }
}

impl NetworkSettings {
    /// These settings as the one-unit adaptive bias of [`NnMode::Bias`].
    pub fn as_bias(&self) -> Self {
        Self {
            neurons: 1,
            init_v_range: 0.0,
            init_w_range: 0.0,
            offset_w: 0.01,
            ..self.clone()
        }
    }
}

/// Which law computes the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// The seed's discrete backstepping (`controller.md`), bit for bit: `k1`, `k2`, the
    /// networks' `output_lowpass`, no model of the actuators.
    #[default]
    ShinKim,
    /// Command-filtered backstepping (beyond the seed): the virtual rates and the surface
    /// commands pass through magnitude- and rate-limited filters, the gains are bandwidths
    /// chosen below the actuators', and the networks learn against the controller's copy of
    /// the actuators (`controller.actuator_aware`).
    CommandFiltered,
    /// The same slow loop with an incremental (INDI) fast loop: the angular acceleration
    /// from the filtered measured rates and the surface positions of the controller's
    /// actuator copy, filtered alike, replace the model's F2; network 2 is not used.
    Indi,
    /// Not a law of this project: a co-simulation FMU (FMI 2.0) hosted in the controller's
    /// place, `controller.fmu` (docs/wire.md, "A controller FMU"). The settings of the
    /// built-in laws do not apply to it.
    Fmu,
}

/// A controller FMU (`controller.law = "fmu"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuSettings {
    /// The `.fmu` file.
    pub path: std::path::PathBuf,
    /// A mapping file for an FMU whose variable names differ from the convention's
    /// (`[names] alpha_rad = "AoA"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mapping: Option<std::path::PathBuf>,
    /// Shared libraries to load, with their symbols global, before the FMU's binary: for
    /// an FMU that expects its host to provide them (pythonfmu's need libpython, as they
    /// assume a Python process).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub preload: Vec<std::path::PathBuf>,
}

impl Law {
    /// Its name in a scenario file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Law::ShinKim => "shin_kim",
            Law::CommandFiltered => "command_filtered",
            Law::Indi => "indi",
            Law::Fmu => "fmu",
        }
    }
}

/// The second-order low-pass INDI filters the measured rates with (and, synchronised, the
/// surface positions): `wn^2 / (s^2 + 2 zeta wn s + wn^2)`, discretised exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndiFilter {
    /// Natural frequency [rad/s], (0, 1000].
    #[serde(default = "default_indi_wn")]
    pub wn_rad_s: f64,
    /// Damping ratio, (0, 5].
    #[serde(default = "default_indi_zeta")]
    pub zeta: f64,
}

/// The limited filter the virtual rates pass through (`command_filtered` and `indi`): a
/// first-order low-pass whose output is kept within a magnitude and a rate limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateCommandFilter {
    /// Bandwidth per axis, p, q, r [rad/s], each (0, 1000]; one number gives all three
    /// (as before 2026-12-24, so older run directories still read).
    #[serde(
        default = "default_rate_filter_bandwidth",
        deserialize_with = "one_or_per_axis"
    )]
    pub bandwidth_rad_s: [f64; 3],
    /// Magnitude limit of p, q, r [rad/s], each (0, 100].
    #[serde(default = "default_rate_limit")]
    pub limit_rad_s: [f64; 3],
    /// Rate limit of p, q, r (an angular acceleration) [rad/s^2], each (0, 1000].
    #[serde(default = "default_accel_limit")]
    pub accel_limit_rad_s2: [f64; 3],
}

/// Settings of the actuator-aware laws (`law = "command_filtered"` or `"indi"`). Gains are
/// bandwidths, so that they mean the same at every controller period: a loop of bandwidth
/// `w` has the discrete error gain `exp(-w T)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorAware {
    /// Slow loop (alpha, beta, phi) error bandwidth [rad/s], each (0, 100].
    #[serde(default = "default_slow_bandwidth")]
    pub slow_bandwidth_rad_s: [f64; 3],
    /// Fast loop (p, q, r) error bandwidth [rad/s], each (0, 1000]: below the actuators'.
    #[serde(default = "default_fast_bandwidth")]
    pub fast_bandwidth_rad_s: [f64; 3],
    /// The virtual rates' filter.
    #[serde(default = "default_rate_filter")]
    pub rate_filter: RateCommandFilter,
    /// Limit the surface commands' rate to the `[actuator]` rate limits (where set), so the
    /// law never asks for a rate the surfaces do not have.
    #[serde(default = "crate::pipeline::yes")]
    pub limit_command_rate: bool,
    /// Lead on the surface command against the actuators' lag, as a fraction of their time
    /// constant (`1 / wn` of a first-order surface, `2 zeta / wn` of a second-order one),
    /// [0, 1]: `tau_lead = actuator_lead tau`. 0 = none.
    #[serde(default = "default_lead")]
    pub actuator_lead: f64,
    /// The lead's largest gain (at high frequency), [1, 100]: the lead is the lead-lag
    /// `(1 + tau_lead s) / (1 + tau_lead s / max_gain)`, so sensor noise is amplified by
    /// this much at most.
    #[serde(default = "default_lead_gain")]
    pub lead_max_gain: f64,
    /// Bandwidth of the low-pass on each network's contribution [rad/s] (network 1,
    /// network 2), each (0, 1000]: the law's adaptation bandwidth, separate from how fast
    /// the weights learn. Replaces the networks' `output_lowpass` in these laws.
    #[serde(default = "default_nn_bandwidth")]
    pub nn_bandwidth_rad_s: [f64; 2],
    /// Low-pass of the measured angles (alpha, beta, phi) the slow loop acts on [rad/s],
    /// second order with zeta 0.7, [0, 1000]; 0 = none. Angle noise otherwise reaches the
    /// surfaces through the fast loop's one-step target, divided by `T g2`. The networks
    /// still learn from the measured angles.
    #[serde(default = "default_angle_filter")]
    pub angle_filter_rad_s: f64,
    /// INDI's rate filter (`law = "indi"`).
    #[serde(default = "default_indi_filter")]
    pub indi_filter: IndiFilter,
    /// INDI's control effectiveness, estimated online (`law = "indi"`).
    #[serde(default)]
    pub indi_estimator: IndiEstimator,
    /// What the networks learn from.
    #[serde(default)]
    pub adaptation: Adaptation,
}

/// The error the networks' weight updates are driven by in the actuator-aware laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Adaptation {
    /// The one-step prediction error of the transition, with the surface positions of the
    /// controller's actuator copy (the seed's update, on what the surfaces did).
    #[default]
    Prediction,
    /// Farrell et al.'s compensated tracking errors `e - xi` (IEEE TAC 2009): `xi` is the
    /// tracking error the command filters and the actuators alone would leave,
    /// `xi1(k+1) = K1 xi1 + G1 (x2c - x2d)` and `xi2(k+1) = K2 xi2 + G2 (u_applied -
    /// u_desired)`, so the updates see what the model got wrong and not what the limits
    /// withheld.
    Compensated,
}

/// INDI's control effectiveness, estimated online, as Smeur, Chu & de Croon (JGCD 2016) do
/// with their adaptive INDI: per surface an effectiveness `eta` and per axis a bias `b` in
/// `T (accel0(k) - accel0(k-1)) = G2(k) (eta .* (delta0(k) - delta0(k-1))) + b`, the
/// increments of the synchronised filters' acceleration and surface positions, fitted by
/// recursive least squares with forgetting. INDI's increment then divides by `G2 diag(eta)`:
/// a damaged surface's increments are scaled up rather than left to the outer loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndiEstimator {
    /// `"rls"` (default) or `"none"` (the model's G2 as it is).
    #[serde(default = "default_indi_estimator_kind")]
    pub kind: EstimatorKind,
    /// Forgetting factor, (0.9, 1].
    #[serde(default = "default_forgetting")]
    pub forgetting: f64,
    /// Initial covariance (times the identity) of the 6 parameters, (0, 1e6].
    #[serde(default = "default_indi_p0")]
    pub initial_covariance: f64,
    /// Bound on the covariance's trace, [initial_covariance * 6, 1e9] (against wind-up).
    #[serde(default = "default_indi_pmax")]
    pub max_covariance_trace: f64,
    /// Effectiveness values the estimate is clamped to before use, `[lo, hi]` within (0, 10].
    #[serde(default = "default_indi_eta_range")]
    pub effectiveness_range: [f64; 2],
    /// The fraction of the matched increment INDI commands, (0, 1]: the law divides by
    /// `G2 diag(eta) / loop_gain`, an effectiveness over-estimated on purpose. Matched
    /// (1), the incremental loop restores the designed bandwidth on a damaged surface and
    /// loses delay margin with it (case1_act40 21 ms on the elevator); 0.6 keeps 30 ms
    /// (README, "Laws for real actuators").
    #[serde(default = "default_indi_loop_gain")]
    pub loop_gain: f64,
}

fn default_indi_loop_gain() -> f64 {
    0.6
}

// Measured (README, "Laws for real actuators", 2026-12-24): with the estimator case1_act40
// alpha 0.066 -> 0.040 deg, ideal case1 0.034 -> 0.021, delay margins >= 30 ms kept.
fn default_indi_estimator_kind() -> EstimatorKind {
    EstimatorKind::Rls
}
// The increments are small (a surface moves ~1e-3 rad per step): a loose prior lets the
// fit follow the damage within a fraction of a second (1e4: case1_act40 0.057 deg).
fn default_indi_p0() -> f64 {
    1e5
}
fn default_indi_pmax() -> f64 {
    1e6
}
fn default_indi_eta_range() -> [f64; 2] {
    [0.2, 2.0]
}

impl Default for IndiEstimator {
    fn default() -> Self {
        Self {
            kind: default_indi_estimator_kind(),
            forgetting: default_forgetting(),
            initial_covariance: default_indi_p0(),
            max_covariance_trace: default_indi_pmax(),
            effectiveness_range: default_indi_eta_range(),
            loop_gain: default_indi_loop_gain(),
        }
    }
}

fn default_lead() -> f64 {
    0.75
}
fn default_lead_gain() -> f64 {
    2.0
}
// 60 rad/s: measured (README, "Laws for real actuators"; before the yaw rate's filter):
// sensor_noise_f16_act alpha 0.118 -> 0.092 deg, all-loop delay margin 25 -> 33 ms; the
// noise-free cases gain too (case1_f16_act 0.079 -> 0.078, case1_act40 0.065 -> 0.061);
// its lag costs with a 50 ms delay (delay_50ms_f16_act_comp 0.198 -> 0.236).
fn default_angle_filter() -> f64 {
    60.0
}
// Bank angle at 2 rad/s and yaw rate at 6: measured (README, "Laws for real
// actuators"), beta max on case1_f16_act 2.22 -> 1.27 deg, alpha 0.088 -> 0.079, every
// margin up; at 3 / 10 the roll-out with a half-effective aileron drove the lateral loops
// into their limits.
fn default_slow_bandwidth() -> [f64; 3] {
    [3.0, 3.0, 2.0]
}
fn default_fast_bandwidth() -> [f64; 3] {
    [10.0, 10.0, 6.0]
}
// The yaw rate's at 15 rad/s: measured (README, "Laws for real actuators"): the beta
// noise reaches the rudder through the virtual yaw rate; sensor_noise_f16_act rudder 87 ->
// 57 deg/s with alpha 0.092 -> 0.093 deg, beta max lower everywhere.
fn default_rate_filter_bandwidth() -> [f64; 3] {
    [80.0, 80.0, 15.0]
}
/// A number for all three axes, or one per axis.
fn one_or_per_axis<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrThree {
        One(f64),
        Three([f64; 3]),
    }
    Ok(match OneOrThree::deserialize(d)? {
        OneOrThree::One(w) => [w; 3],
        OneOrThree::Three(w) => w,
    })
}
fn default_rate_limit() -> [f64; 3] {
    [3.0, 1.0, 1.0]
}
fn default_accel_limit() -> [f64; 3] {
    [10.0, 5.0, 5.0]
}
fn default_rate_filter() -> RateCommandFilter {
    RateCommandFilter {
        bandwidth_rad_s: default_rate_filter_bandwidth(),
        limit_rad_s: default_rate_limit(),
        accel_limit_rad_s2: default_accel_limit(),
    }
}
fn default_nn_bandwidth() -> [f64; 2] {
    [3.0, 10.0]
}
fn default_indi_wn() -> f64 {
    40.0
}
fn default_indi_zeta() -> f64 {
    0.7
}
fn default_indi_filter() -> IndiFilter {
    IndiFilter {
        wn_rad_s: default_indi_wn(),
        zeta: default_indi_zeta(),
    }
}

impl Default for ActuatorAware {
    fn default() -> Self {
        Self {
            slow_bandwidth_rad_s: default_slow_bandwidth(),
            fast_bandwidth_rad_s: default_fast_bandwidth(),
            rate_filter: default_rate_filter(),
            limit_command_rate: true,
            actuator_lead: default_lead(),
            lead_max_gain: default_lead_gain(),
            nn_bandwidth_rad_s: default_nn_bandwidth(),
            angle_filter_rad_s: default_angle_filter(),
            indi_filter: default_indi_filter(),
            indi_estimator: IndiEstimator::default(),
            adaptation: Adaptation::default(),
        }
    }
}

/// The controller of `controller.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// The law (`"shin_kim"`, the seed's, by default).
    #[serde(default)]
    pub law: Law,
    /// The actuator-aware laws' settings (ignored by `shin_kim`).
    #[serde(default)]
    pub actuator_aware: ActuatorAware,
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
    /// The controller FMU, with `law = "fmu"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fmu: Option<FmuSettings>,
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
///
/// With the actuator-aware laws only `enabled` and `delay_s` count: the commands reach the
/// controller's copy of the actuators `delay_s` later, so INDI's surface positions and the
/// networks' predictions describe the surfaces acting now.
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
            law: Law::ShinKim,
            actuator_aware: ActuatorAware::default(),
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
            fmu: None,
        }
    }
}
