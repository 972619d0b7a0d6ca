//! The scenario schema. Every field has a unit in its name; defaults are the values of
//! `controller.md` (sections 3-8), so a scenario file states only what makes it different.
//! `scenarios/reference.toml` is the commented reference of every field.

use crate::controller::ControllerSettings;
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

/// The order of one surface's dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorOrder {
    /// `wn^2 / (s^2 + 2 zeta wn s + wn^2)`: the seed's actuator (Sec. V.C).
    #[default]
    SecondOrder,
    /// `wn / (s + wn)`, a first-order lag with its pole at `wn_rad_s` (`zeta` unused): the
    /// F-16's actuators in Stevens & Lewis (20.2 rad/s).
    FirstOrder,
}

/// The dynamics of one surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceDynamics {
    /// First or second order.
    #[serde(default)]
    pub kind: ActuatorOrder,
    /// Natural frequency (second order) or pole (first order) [rad/s].
    #[serde(default = "default_act_wn")]
    pub wn_rad_s: f64,
    /// Damping ratio (second order only).
    #[serde(default = "default_act_zeta")]
    pub zeta: f64,
    /// Rate limit [deg/s]; absent = none (the seed's linear second-order actuator).
    /// Typical F-16 values are 60 (elevator), 80 (aileron) and 120 (rudder) deg/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_limit_deg_s: Option<f64>,
    /// A gain on the command at the actuator's input (1: none): the loop gain a gain
    /// margin is found by (`hil margins`).
    #[serde(default = "unit_gain")]
    pub input_gain: f64,
    /// Transport delay of this surface alone, after `actuator.delay_s` [s], a whole number
    /// of base frames (0: none): the delay a delay margin is found by (`hil margins`). The
    /// delay compensation does not know of it.
    #[serde(default)]
    pub extra_delay_s: f64,
}

fn default_act_wn() -> f64 {
    40.0
}
fn default_act_zeta() -> f64 {
    0.7
}
fn unit_gain() -> f64 {
    1.0
}
fn surface_dyn() -> SurfaceDynamics {
    SurfaceDynamics {
        kind: ActuatorOrder::SecondOrder,
        wn_rad_s: default_act_wn(),
        zeta: default_act_zeta(),
        rate_limit_deg_s: None,
        input_gain: unit_gain(),
        extra_delay_s: 0.0,
    }
}

/// Named actuator sets (`actuator.preset`): at load they fill in every key of `dynamics`
/// and of the three surfaces that the file, its bases and `--set` leave unset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorPreset {
    /// The F-16's own (Stevens & Lewis): first-order lags at 20.2 rad/s, rate limits 60 /
    /// 80 / 120 deg/s (elevator / aileron / rudder), the position limits of the model.
    F16,
    /// The seed's (Sec. V.C): second order, 40 rad/s, zeta 0.7, no rate limit.
    Seed,
}

impl ActuatorPreset {
    /// Its name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            ActuatorPreset::F16 => "f16",
            ActuatorPreset::Seed => "seed",
        }
    }

    /// Every preset, for messages.
    pub const ALL: [ActuatorPreset; 2] = [ActuatorPreset::F16, ActuatorPreset::Seed];

    /// Its surfaces: elevator, aileron, rudder.
    pub fn surfaces(self) -> [SurfaceDynamics; 3] {
        match self {
            ActuatorPreset::F16 => [60.0, 80.0, 120.0].map(|rate| SurfaceDynamics {
                kind: ActuatorOrder::FirstOrder,
                wn_rad_s: 20.2,
                rate_limit_deg_s: Some(rate),
                ..surface_dyn()
            }),
            ActuatorPreset::Seed => [surface_dyn(); 3],
        }
    }
}

/// Actuators: transport delay, then first- or second-order dynamics with limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSettings {
    /// The named set the surfaces came from, if any (already applied: what it filled in
    /// is in the fields below).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<ActuatorPreset>,
    /// Dynamics on (false: surfaces follow the delayed, limited command at once: ideal).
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

impl ActuatorSettings {
    /// The three surfaces: elevator, aileron, rudder.
    pub fn surfaces(&self) -> [&SurfaceDynamics; 3] {
        [&self.elevator, &self.aileron, &self.rudder]
    }
}

impl Default for ActuatorSettings {
    fn default() -> Self {
        Self {
            preset: None,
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
