//! The campaign file: a base scenario, fixed overrides, grid and random axes, seeds,
//! metrics and a pass rule. Parsed with unknown fields rejected and validated once.

use crate::rule::{self, Rule};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A campaign file, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// Name, for titles and the default output directory.
    pub name: String,
    /// What it asks.
    #[serde(default)]
    pub description: String,
    /// The scenario every run starts from: a built-in name or a path (relative to the
    /// campaign file).
    pub base: String,
    /// Campaign seed: run seeds and random draws derive from it and the run's index.
    #[serde(default = "one")]
    pub seed: u64,
    /// Runs per parameter point, each with its own scenario seed (sensor noise, initial
    /// weights).
    #[serde(default = "one")]
    pub seeds: u64,
    /// Random draws per grid point (needed when there are `[[random]]` axes).
    #[serde(default)]
    pub draws: u64,
    /// Overrides applied to every run before the axes (`"controller.nn" = "off"`).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// Grid axes: every combination of their values.
    #[serde(default)]
    pub grid: Vec<GridAxis>,
    /// Random axes: `draws` draws of each, shared by every grid point and seed (common
    /// random numbers, so grid points compare on the same draws).
    #[serde(default)]
    pub random: Vec<RandomAxis>,
    /// The metrics each row keeps (see `hil sweep --help` for the names).
    #[serde(default = "default_metrics")]
    pub metrics: Vec<String>,
    /// When a run passes, e.g. `alpha.rms_post_deg <= 0.3 and not diverged`.
    #[serde(default = "default_pass")]
    pub pass: String,
    /// The metric the worst runs are ranked by (largest first); default: the first
    /// metric of the pass rule.
    #[serde(default)]
    pub worst: Option<String>,
}

fn one() -> u64 {
    1
}

fn default_metrics() -> Vec<String> {
    [
        "alpha.rms_post_deg",
        "beta.max_deg",
        "phi.rms_post_deg",
        "elevator.saturated_fraction",
        "aileron.saturated_fraction",
        "rudder.saturated_fraction",
        "diverged",
    ]
    .map(String::from)
    .to_vec()
}

fn default_pass() -> String {
    "not diverged".into()
}

/// Where an axis writes its value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// One scenario field (`actuator.delay_s`, `damage[0].elevator`).
    #[serde(default)]
    pub path: Option<String>,
    /// Several fields that take the same value (or the same factor with `scale`).
    #[serde(default)]
    pub paths: Vec<String>,
    /// The value multiplies the base scenario's value of each field (a model-error
    /// scale) instead of replacing it.
    #[serde(default)]
    pub scale: bool,
    /// Column name in `runs.csv` (default: the path, or the first path with `*`).
    #[serde(default)]
    pub name: Option<String>,
}

impl Target {
    /// Every field this axis writes.
    pub fn fields(&self) -> Vec<String> {
        self.path.iter().chain(&self.paths).cloned().collect()
    }

    /// Its column name.
    pub fn column(&self) -> String {
        if let Some(n) = &self.name {
            return n.clone();
        }
        let f = self.fields();
        let first = f.first().cloned().unwrap_or_default();
        let name = if f.len() > 1 {
            format!("{first}*")
        } else {
            first
        };
        if self.scale {
            format!("{name}:scale")
        } else {
            name
        }
    }
}

/// A grid axis: a list of values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridAxis {
    /// Where it goes.
    #[serde(flatten)]
    pub target: Target,
    /// Its values, in order (numbers, booleans or strings such as `"on"`).
    pub values: Vec<toml::Value>,
}

/// A random axis: one distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomAxis {
    /// Where it goes.
    #[serde(flatten)]
    pub target: Target,
    /// `[lo, hi]`: uniform on the interval.
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    /// `[mean, sd]`: normal.
    #[serde(default)]
    pub normal: Option<[f64; 2]>,
    /// Values to pick from with equal probability.
    #[serde(default)]
    pub choice: Option<Vec<toml::Value>>,
}

/// Why a campaign file cannot be used. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// Unreadable.
    #[error("{}: cannot read the file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not TOML, an unknown field or a wrong type.
    #[error("{}: {}{message}", file.display(), if path.is_empty() || path == "." { String::new() } else { format!("field `{path}`: ") })]
    Parse {
        /// The file.
        file: PathBuf,
        /// Dotted path of the field.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A field out of range or inconsistent.
    #[error("{}: field `{field}`: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The field.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The base scenario, an override or an axis value does not make a valid scenario.
    #[error("{}: {what}: {error}", file.display())]
    Scenario {
        /// The campaign file.
        file: PathBuf,
        /// Which part of the campaign (`base`, `set`, `grid[1] value 0.0`).
        what: String,
        /// The scenario's own error (field and range).
        error: Box<scenario::ScenarioError>,
    },
}

/// The most runs one campaign may plan (a typo in `draws` should not plan a billion).
pub const MAX_RUNS: u64 = 10_000_000;

impl CampaignSpec {
    /// Parse `text` (read from `file`) and validate the fields that need no scenario.
    pub fn parse(text: &str, file: &Path) -> Result<Self, SpecError> {
        let de = toml::Deserializer::parse(text).map_err(|e| SpecError::Parse {
            file: file.into(),
            path: String::new(),
            message: e.message().to_owned(),
        })?;
        let spec: CampaignSpec =
            serde_path_to_error::deserialize(de).map_err(|e| SpecError::Parse {
                file: file.into(),
                path: e.path().to_string(),
                message: e.into_inner().message().to_owned(),
            })?;
        spec.check(file)?;
        Ok(spec)
    }

    /// Read and parse a campaign file.
    pub fn load(file: &Path) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(file).map_err(|source| SpecError::Read {
            file: file.into(),
            source,
        })?;
        Self::parse(&text, file)
    }

    fn check(&self, file: &Path) -> Result<(), SpecError> {
        let invalid = |field: String, message: String| SpecError::Invalid {
            file: file.into(),
            field,
            message,
        };
        if self.seeds == 0 {
            return Err(invalid("seeds".into(), "0: allowed 1 or more".into()));
        }
        if !self.random.is_empty() && self.draws == 0 {
            return Err(invalid(
                "draws".into(),
                "0 with random axes: give the number of draws (1 or more)".into(),
            ));
        }
        if self.random.is_empty() && self.draws > 1 {
            return Err(invalid(
                "draws".into(),
                format!("{}, but there is no [[random]] axis to draw", self.draws),
            ));
        }
        for (i, g) in self.grid.iter().enumerate() {
            check_target(&g.target, &format!("grid[{i}]")).map_err(|(f, m)| invalid(f, m))?;
            if g.values.is_empty() {
                return Err(invalid(
                    format!("grid[{i}].values"),
                    "empty: give one or more".into(),
                ));
            }
        }
        for (i, r) in self.random.iter().enumerate() {
            let at = format!("random[{i}]");
            check_target(&r.target, &at).map_err(|(f, m)| invalid(f, m))?;
            let given = [r.uniform.is_some(), r.normal.is_some(), r.choice.is_some()];
            if given.iter().filter(|g| **g).count() != 1 {
                return Err(invalid(
                    at,
                    "give exactly one of `uniform = [lo, hi]`, `normal = [mean, sd]`, `choice = [...]`".into(),
                ));
            }
            if let Some([lo, hi]) = r.uniform
                && !(lo.is_finite() && hi.is_finite() && lo <= hi)
            {
                return Err(invalid(
                    format!("{at}.uniform"),
                    format!("[{lo}, {hi}]: needs finite lo <= hi"),
                ));
            }
            if let Some([m, sd]) = r.normal
                && !(m.is_finite() && sd.is_finite() && sd >= 0.0)
            {
                return Err(invalid(
                    format!("{at}.normal"),
                    format!("[{m}, {sd}]: needs a finite mean and sd >= 0"),
                ));
            }
            if r.choice.as_ref().is_some_and(Vec::is_empty) {
                return Err(invalid(
                    format!("{at}.choice"),
                    "empty: give one or more".into(),
                ));
            }
        }
        let mut columns: Vec<String> = Vec::new();
        for t in self
            .grid
            .iter()
            .map(|g| &g.target)
            .chain(self.random.iter().map(|r| &r.target))
        {
            let c = t.column();
            if columns.contains(&c) {
                return Err(invalid(
                    "grid/random".into(),
                    format!("two axes write the column `{c}`: name one (`name = ...`)"),
                ));
            }
            columns.push(c);
        }
        for (i, m) in self.metrics.iter().enumerate() {
            if !rule::is_metric(m) {
                return Err(invalid(
                    format!("metrics[{i}]"),
                    format!("unknown metric `{m}`; known: {}", rule::METRICS.join(", ")),
                ));
            }
        }
        Rule::parse(&self.pass).map_err(|e| invalid("pass".into(), e.to_string()))?;
        if let Some(w) = &self.worst
            && !rule::is_metric(w)
        {
            return Err(invalid("worst".into(), format!("unknown metric `{w}`")));
        }
        let total = self.total_runs();
        if total == 0 || total > MAX_RUNS {
            return Err(invalid(
                "grid/draws/seeds".into(),
                format!("{total} runs planned: allowed 1 to {MAX_RUNS}"),
            ));
        }
        Ok(())
    }

    /// Grid points (the product of the grid axes' lengths; 1 without grid axes).
    pub fn grid_points(&self) -> u64 {
        self.grid
            .iter()
            .map(|g| g.values.len() as u64)
            .try_fold(1u64, |a, n| a.checked_mul(n))
            .unwrap_or(u64::MAX)
    }

    /// Every run of the campaign.
    pub fn total_runs(&self) -> u64 {
        self.grid_points()
            .checked_mul(self.draws.max(1))
            .and_then(|n| n.checked_mul(self.seeds))
            .unwrap_or(u64::MAX)
    }

    /// The metric worst runs are ranked by.
    pub fn worst_metric(&self) -> String {
        self.worst.clone().unwrap_or_else(|| {
            Rule::parse(&self.pass)
                .ok()
                .and_then(|r| r.metrics().into_iter().find(|m| m != "diverged"))
                .or_else(|| self.metrics.first().cloned())
                .unwrap_or_else(|| "alpha.rms_post_deg".into())
        })
    }
}

fn check_target(t: &Target, at: &str) -> Result<(), (String, String)> {
    let f = t.fields();
    if f.is_empty() {
        return Err((at.into(), "give `path = \"...\"` or `paths = [...]`".into()));
    }
    for p in &f {
        scenario::Override::new(p, toml::Value::Integer(0))
            .map_err(|e| (format!("{at}.path"), e.what))?;
        if p.trim() == "controller.save_weights" {
            return Err((
                format!("{at}.path"),
                "a campaign cannot save weights (the runs that share a value, one per \
                 seed, draw and other axis, would overwrite each other's file; save them \
                 with `hil sim --save-weights`)"
                    .into(),
            ));
        }
    }
    Ok(())
}
