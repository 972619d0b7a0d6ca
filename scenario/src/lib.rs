//! The scenario schema every process reads, with loading and validation in one place.
//!
//! A scenario is a TOML file (`scenarios/*.toml`; `scenarios/reference.toml` documents every
//! field). [`load`] parses it with unknown fields rejected, fills the defaults of
//! `controller.md`, and validates every value once, so a bad file fails at start-up with an
//! error that names the file, the field path and the allowed range, and never mid-run.
#![warn(missing_docs)]

mod compose;
mod controller;
mod pipeline;
mod schema;
pub mod seeding;
mod validate;

pub use compose::{Override, OverrideError, PathStep, Source, resolve};
pub use controller::*;
pub use pipeline::*;
pub use schema::*;
pub use validate::FieldError;

use std::path::{Path, PathBuf};

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML, an unknown field, a wrong type or a missing field.
    #[error("{}{}: {}{message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), if path.is_empty() || path == "." { String::new() } else { format!("field `{path}`: ") })]
    Parse {
        /// The file.
        file: PathBuf,
        /// Dotted path of the field where parsing stopped (empty at the top level).
        path: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// What was wrong.
        message: String,
    },
    /// A value outside its allowed range, or inconsistent with another.
    #[error("{}: {error}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The field and what is allowed.
        error: FieldError,
    },
}

/// Read, parse and validate a scenario file.
pub fn load(file: &Path) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(file).map_err(|source| ScenarioError::Read {
        file: file.to_owned(),
        source,
    })?;
    parse(&text, file)
}

/// Parse and validate scenario text; `file` is only used in messages.
pub fn parse(text: &str, file: &Path) -> Result<Scenario, ScenarioError> {
    let perr = |path: String, line: Option<usize>, message: String| ScenarioError::Parse {
        file: file.to_owned(),
        path,
        line,
        message,
    };
    if text.trim().is_empty() {
        return Err(perr(
            String::new(),
            None,
            "the file is empty; a scenario needs at least `name`, `duration_s`, [flight] and [manoeuvre]".into(),
        ));
    }
    // A file that names a base is merged onto it first, and an actuator preset is filled
    // in (line numbers are then the file's own only for TOML syntax errors).
    if text
        .parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("base") || compose::has_preset(&t))
    {
        let d = file.display().to_string();
        let (table, chain) = compose::resolved_text(text, file, &d, 0)?;
        return compose::finish(table, &chain, &[]);
    }
    let line_of = |span: Option<std::ops::Range<usize>>| {
        span.map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
    };
    let de = toml::Deserializer::parse(text)
        .map_err(|e| perr(String::new(), line_of(e.span()), e.message().to_owned()))?;
    let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        perr(path, line_of(inner.span()), inner.message().to_owned())
    })?;
    scenario
        .validate()
        .map_err(|error| ScenarioError::Invalid {
            file: file.to_owned(),
            error,
        })?;
    Ok(scenario)
}

/// A channel of the tracked triple.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Angle of attack.
    Alpha,
    /// Sideslip.
    Beta,
    /// Bank angle.
    Phi,
}

impl Scenario {
    /// Base period [s].
    pub fn base_period_s(&self) -> f64 {
        1.0 / self.rates.base_rate_hz
    }

    /// Base frames per controller period.
    pub fn decimation(&self) -> u64 {
        (self.rates.controller_period_s * self.rates.base_rate_hz).round() as u64
    }

    /// Number of base frames in the run.
    pub fn frames(&self) -> u64 {
        (self.duration_s * self.rates.base_rate_hz).round() as u64
    }

    /// Controller periods the delay compensation predicts over (0 when it is off).
    pub fn compensation_steps(&self) -> usize {
        let dc = &self.controller.delay_compensation;
        if dc.enabled {
            (dc.delay_s / self.rates.controller_period_s).round() as usize
        } else {
            0
        }
    }

    /// Whether the built-in law estimates its surfaces' effectiveness online: the seed's
    /// delay-compensated law with its fast estimator, or INDI with its own.
    pub fn estimates_effectiveness(&self) -> bool {
        let c = &self.controller;
        match c.law {
            Law::ShinKim => {
                self.compensation_steps() > 0
                    && c.delay_compensation.fast_estimator.kind == EstimatorKind::Rls
            }
            Law::Indi => c.actuator_aware.indi_estimator.kind == EstimatorKind::Rls,
            _ => false,
        }
    }

    /// Transport delay in whole base frames.
    pub fn delay_frames(&self) -> u64 {
        (self.actuator.delay_s * self.rates.base_rate_hz).round() as u64
    }

    /// Commanded value of a channel at time `t_s` [deg], with `trim_deg` for "trim".
    pub fn command_deg(&self, channel: Channel, t_s: f64, trim_deg: f64) -> f64 {
        let steps = match channel {
            Channel::Alpha => &self.manoeuvre.alpha,
            Channel::Beta => &self.manoeuvre.beta,
            Channel::Phi => &self.manoeuvre.phi,
        };
        let mut v = trim_deg;
        for s in steps.iter().take_while(|s| s.at_s <= t_s) {
            v = s.deg.unwrap_or(trim_deg);
        }
        v
    }

    /// Effectiveness `[elevator, aileron, rudder]` at time `t_s` (damage events applied in
    /// time order; an event sets the surfaces it names).
    pub fn effectiveness_at(&self, t_s: f64) -> [f64; 3] {
        let mut eta = [1.0; 3];
        for d in self.damage.iter().filter(|d| d.at_s <= t_s) {
            for (e, f) in eta.iter_mut().zip([d.elevator, d.aileron, d.rudder]) {
                if let Some(f) = f {
                    *e = f;
                }
            }
        }
        eta
    }

    /// Time of the first damage event, if any.
    pub fn first_damage_s(&self) -> Option<f64> {
        self.damage.iter().map(|d| d.at_s).reduce(f64::min)
    }

    /// Model options of the plant (and of the controller's nominal model).
    pub fn model_options(&self) -> f16_model::ModelOptions {
        f16_model::ModelOptions {
            xcg: self.flight.xcg,
            inertia: match self.model.inertia {
                Inertia::Rounded => f16_model::InertiaForm::Rounded,
                Inertia::Exact => f16_model::InertiaForm::Exact,
            },
            corrected_damping: self.model.corrected_damping,
        }
    }

    /// The initial straight-and-level trim. Deterministic: every process that calls it
    /// gets the same bits, so the processes agree on the start without exchanging it.
    pub fn trim(&self) -> Result<f16_model::Trim, f16_model::TrimError> {
        let model = f16_model::F16::new(self.model_options());
        f16_model::trim(
            &model,
            &f16_model::TrimSpec {
                vt_ft_s: self.flight.vt_ft_s,
                altitude_ft: self.flight.altitude_ft,
                turn_rate_rad_s: 0.0,
            },
        )
    }

    /// The dotted paths where `other` differs from this scenario (`controller.k1`,
    /// `damage`), leaving out the top-level sections or keys named in `skip`. Arrays
    /// compare whole. Empty when they agree.
    pub fn differences(&self, other: &Scenario, skip: &[&str]) -> Vec<String> {
        fn walk(path: &str, a: &toml::Value, b: &toml::Value, out: &mut Vec<String>) {
            match (a, b) {
                (toml::Value::Table(x), toml::Value::Table(y)) => {
                    let keys: std::collections::BTreeSet<&String> =
                        x.keys().chain(y.keys()).collect();
                    for k in keys {
                        let p = if path.is_empty() {
                            k.clone()
                        } else {
                            format!("{path}.{k}")
                        };
                        match (x.get(k), y.get(k)) {
                            (Some(u), Some(v)) => walk(&p, u, v, out),
                            _ => out.push(p),
                        }
                    }
                }
                _ if a != b => out.push(path.to_string()),
                _ => {}
            }
        }
        let (Ok(a), Ok(b)) = (toml::Value::try_from(self), toml::Value::try_from(other)) else {
            return vec!["(not comparable)".into()];
        };
        let mut out = Vec::new();
        walk("", &a, &b, &mut out);
        out.retain(|p| {
            !skip
                .iter()
                .any(|s| p == s || p.starts_with(&format!("{s}.")))
        });
        out
    }

    /// The scenario as TOML text (defaults filled in): what a run records as its config.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not serialise: {e}\n"))
    }
}

#[cfg(test)]
mod tests;

/// The scenarios shipped in `scenarios/`, embedded at build time so `--scenario NAME` works
/// from any directory: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("case1", include_str!("../../scenarios/case1.toml")),
    ("case2", include_str!("../../scenarios/case2.toml")),
    ("case3", include_str!("../../scenarios/case3.toml")),
    (
        "high_alpha_35",
        include_str!("../../scenarios/high_alpha_35.toml"),
    ),
    (
        "high_alpha_40",
        include_str!("../../scenarios/high_alpha_40.toml"),
    ),
    (
        "delay_50ms",
        include_str!("../../scenarios/delay_50ms.toml"),
    ),
    (
        "delay_100ms",
        include_str!("../../scenarios/delay_100ms.toml"),
    ),
    (
        "sensor_noise",
        include_str!("../../scenarios/sensor_noise.toml"),
    ),
    (
        "delay_50ms_comp",
        include_str!("../../scenarios/delay_50ms_comp.toml"),
    ),
    (
        "delay_100ms_comp",
        include_str!("../../scenarios/delay_100ms_comp.toml"),
    ),
    (
        "high_alpha_35_hold",
        include_str!("../../scenarios/high_alpha_35_hold.toml"),
    ),
    (
        "high_alpha_40_hold",
        include_str!("../../scenarios/high_alpha_40_hold.toml"),
    ),
    (
        "case1_spec_defaults",
        include_str!("../../scenarios/case1_spec_defaults.toml"),
    ),
    (
        "new_manoeuvre",
        include_str!("../../scenarios/new_manoeuvre.toml"),
    ),
    (
        "case1_act40",
        include_str!("../../scenarios/case1_act40.toml"),
    ),
    (
        "case1_f16_act",
        include_str!("../../scenarios/case1_f16_act.toml"),
    ),
    (
        "sensor_noise_f16_act",
        include_str!("../../scenarios/sensor_noise_f16_act.toml"),
    ),
    (
        "delay_50ms_f16_act",
        include_str!("../../scenarios/delay_50ms_f16_act.toml"),
    ),
    (
        "delay_50ms_f16_act_comp",
        include_str!("../../scenarios/delay_50ms_f16_act_comp.toml"),
    ),
];

/// A built-in scenario by name; the error lists the known names.
pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
    match BUILTIN.iter().find(|(n, _)| *n == name) {
        Some((n, text)) => parse(text, Path::new(&format!("scenarios/{n}.toml"))),
        None => Err(unknown_builtin(name)),
    }
}

/// The error for a built-in name that does not exist: it lists the known ones.
fn unknown_builtin(name: &str) -> ScenarioError {
    ScenarioError::Parse {
        file: PathBuf::from(format!("--scenario {name}")),
        path: String::new(),
        line: None,
        message: format!(
            "unknown scenario {name:?}; known: {}",
            BUILTIN
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
