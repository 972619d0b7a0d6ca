//! From a run's index to its scenario: the grid point, the random draw and the seed, as
//! overrides of the base scenario, so any run can be replayed alone (`hil sweep --only`,
//! or the `hil sim --set ...` line it prints).

use crate::spec::{CampaignSpec, SpecError, Target};
use scenario::seeding::{Rng, Stream};
use scenario::{Override, PathStep, Scenario, Source};
use std::path::{Path, PathBuf};

/// A campaign ready to run: the file, its base resolved, the base's values for scaled
/// axes.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The file as written.
    pub spec: CampaignSpec,
    /// Where it was read from.
    pub file: PathBuf,
    /// The base scenario.
    pub source: Source,
    /// `set`, as overrides (sorted by path).
    pub fixed: Vec<Override>,
    /// The base scenario with `set` applied, as a TOML tree (what scaled axes multiply).
    base_tree: toml::Value,
    /// The base scenario with `set` applied.
    pub base: Scenario,
}

/// Which run of the campaign an index is.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    /// The run's index, 0 .. total.
    pub index: u64,
    /// The scenario seed of the run.
    pub seed: u64,
    /// Each axis's value, in column order (grid axes, then random axes).
    pub params: Vec<toml::Value>,
    /// The overrides of the base that make this run (`set`, the axes, then `seed`).
    pub overrides: Vec<Override>,
}

/// Every run of a campaign would write the same weights file, concurrently on a cluster,
/// and the file would hold whichever run ended last: refused before the first run.
fn refuse_saved_weights(s: &Scenario, file: &Path, field: &str) -> Result<(), SpecError> {
    match &s.controller.save_weights {
        Some(w) => Err(SpecError::Invalid {
            file: file.into(),
            field: field.into(),
            message: format!(
                "saves the networks' weights to {} in every run; a campaign cannot save \
                 weights (save them with `hil sim --save-weights` and start the campaign \
                 from them with `controller.load_weights`)",
                w.display()
            ),
        }),
        None => Ok(()),
    }
}

fn lookup<'a>(v: &'a toml::Value, path: &[PathStep]) -> Option<&'a toml::Value> {
    let mut at = v;
    for step in path {
        at = match (step, at) {
            (PathStep::Key(k), toml::Value::Table(t)) => t.get(k)?,
            (PathStep::Index(i), toml::Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(at)
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl Campaign {
    /// Read a campaign file, resolve its base and check every grid value makes a valid
    /// scenario (a bad axis is found before the first run, not at run 4711).
    pub fn load(file: &Path) -> Result<Self, SpecError> {
        let spec = CampaignSpec::load(file)?;
        Self::new(spec, file)
    }

    /// A campaign from a parsed spec read from `file` (relative bases resolve against it).
    pub fn new(spec: CampaignSpec, file: &Path) -> Result<Self, SpecError> {
        let scen = |what: String, error| SpecError::Scenario {
            file: file.into(),
            what,
            error: Box::new(error),
        };
        let source = Source::named(&spec.base, file);
        let mut fixed = Vec::new();
        for (path, value) in &spec.set {
            fixed.push(
                Override::new(path, value.clone()).map_err(|e| SpecError::Invalid {
                    file: file.into(),
                    field: format!("set.\"{path}\""),
                    message: e.what,
                })?,
            );
        }
        let base =
            scenario::resolve(&source, &fixed).map_err(|e| scen("base and set".into(), e))?;
        refuse_saved_weights(&base, file, "controller.save_weights")?;
        let base_tree = toml::Value::try_from(&base).map_err(|e| SpecError::Invalid {
            file: file.into(),
            field: "base".into(),
            message: e.to_string(),
        })?;
        let c = Self {
            spec,
            file: file.into(),
            source,
            fixed,
            base_tree,
            base,
        };
        // Scaled axes need a number at every field they scale.
        for t in c.targets() {
            if t.scale {
                for f in t.fields() {
                    let p = Override::new(&f, toml::Value::Integer(0)).map_err(|e| {
                        SpecError::Invalid {
                            file: file.into(),
                            field: f.clone(),
                            message: e.what,
                        }
                    })?;
                    if lookup(&c.base_tree, &p.path).and_then(as_f64).is_none() {
                        return Err(SpecError::Invalid {
                            file: file.into(),
                            field: f,
                            message: "`scale = true` needs a number there in the base scenario"
                                .into(),
                        });
                    }
                }
            }
        }
        for (i, g) in c.spec.grid.iter().enumerate() {
            for v in &g.values {
                let o = c
                    .axis_overrides(&g.target, v)
                    .map_err(|m| SpecError::Invalid {
                        file: file.into(),
                        field: format!("grid[{i}]"),
                        message: m,
                    })?;
                let all: Vec<Override> = c.fixed.iter().cloned().chain(o).collect();
                let s = scenario::resolve(&c.source, &all)
                    .map_err(|e| scen(format!("grid[{i}] value {v}"), e))?;
                refuse_saved_weights(&s, file, &format!("grid[{i}]"))?;
            }
        }
        Ok(c)
    }

    fn targets(&self) -> impl Iterator<Item = &Target> {
        self.spec
            .grid
            .iter()
            .map(|g| &g.target)
            .chain(self.spec.random.iter().map(|r| &r.target))
    }

    /// The axis columns of `runs.csv`, in order.
    pub fn columns(&self) -> Vec<String> {
        self.targets().map(Target::column).collect()
    }

    /// Every run.
    pub fn total_runs(&self) -> u64 {
        self.spec.total_runs()
    }

    fn axis_overrides(&self, t: &Target, v: &toml::Value) -> Result<Vec<Override>, String> {
        t.fields()
            .iter()
            .map(|f| {
                let mut o = Override::new(f, v.clone()).map_err(|e| e.what)?;
                if t.scale {
                    let factor =
                        as_f64(v).ok_or_else(|| format!("{v}: a scale must be a number"))?;
                    let base = lookup(&self.base_tree, &o.path)
                        .and_then(as_f64)
                        .ok_or_else(|| format!("{f}: no number to scale in the base"))?;
                    o.value = toml::Value::Float(base * factor);
                }
                Ok(o)
            })
            .collect()
    }

    /// The run at `index` (< [`Campaign::total_runs`]).
    pub fn plan(&self, index: u64) -> Result<RunPlan, PlanError> {
        self.plan_inner(index)
            .map_err(|what| PlanError { index, what })
    }

    fn plan_inner(&self, index: u64) -> Result<RunPlan, String> {
        let s = &self.spec;
        let draws = s.draws.max(1);
        let seed_i = index % s.seeds;
        let rest = index / s.seeds;
        let draw = rest % draws;
        let mut point = rest / draws;
        // Mixed radix over the grid, the last axis fastest.
        let mut grid_idx = vec![0usize; s.grid.len()];
        for (k, g) in s.grid.iter().enumerate().rev() {
            let n = g.values.len() as u64;
            grid_idx[k] = (point % n) as usize;
            point /= n;
        }
        let mut params = Vec::new();
        let mut overrides = self.fixed.clone();
        for (g, i) in s.grid.iter().zip(&grid_idx) {
            let v = g.values[*i].clone();
            overrides.extend(self.axis_overrides(&g.target, &v)?);
            params.push(v);
        }
        // One stream per draw: every grid point and seed sees the same draw.
        let mut rng = Rng::new(s.seed.wrapping_add(draw), Stream::Campaign);
        for r in &s.random {
            let v = if let Some([lo, hi]) = r.uniform {
                toml::Value::Float(rng.uniform_in(lo, hi))
            } else if let Some([m, sd]) = r.normal {
                toml::Value::Float(m + sd * rng.gaussian())
            } else {
                let c = r.choice.as_deref().unwrap_or_default();
                let k = ((rng.uniform() * c.len() as f64) as usize).min(c.len().saturating_sub(1));
                c.get(k).cloned().unwrap_or(toml::Value::Integer(0))
            };
            overrides.extend(self.axis_overrides(&r.target, &v)?);
            params.push(v);
        }
        // TOML integers are signed 64-bit: keep seeds in range.
        let seed = s.seed.wrapping_add(draw * s.seeds + seed_i) & (i64::MAX as u64);
        overrides
            .push(Override::new("seed", toml::Value::Integer(seed as i64)).map_err(|e| e.what)?);
        Ok(RunPlan {
            index,
            seed,
            params,
            overrides,
        })
    }

    /// The scenario of a planned run.
    pub fn scenario(&self, plan: &RunPlan) -> Result<Scenario, scenario::ScenarioError> {
        scenario::resolve(&self.source, &plan.overrides)
    }

    /// The `hil sim` command line that flies run `plan` alone.
    pub fn sim_command(&self, plan: &RunPlan) -> String {
        let mut cmd = match &self.source {
            Source::Builtin(n) => format!("hil sim --scenario {n}"),
            Source::File(p) => format!("hil sim --config {}", quote(&p.display().to_string())),
        };
        for o in &plan.overrides {
            cmd.push_str(" --set ");
            cmd.push_str(&quote(&o.to_arg()));
        }
        cmd
    }
}

/// Quote for a POSIX shell when needed.
fn quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "_-.=/:+,".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Why a run of a campaign cannot be planned: an axis value its field cannot take (a
/// scale of a field that is not a number in the base, a value the override syntax
/// refuses). `runs.csv` records it as the run's `invalid: ...` status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}")]
pub struct PlanError {
    /// The run.
    pub index: u64,
    /// What is wrong, naming the field.
    pub what: String,
}
