//! Scenarios built from others: a file may name a `base` (a built-in name or a path) and
//! state only what differs, and `--set PATH=VALUE` overrides apply on top, all before the
//! one deserialisation and validation, so a bad override fails like a bad line of a file.

use crate::{BUILTIN, Scenario, ScenarioError};
use std::path::{Path, PathBuf};

/// One step of an override path: a key of a table or an index into an array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathStep {
    /// `name`
    Key(String),
    /// `[i]`
    Index(usize),
}

/// A `PATH=VALUE` override, e.g. `actuator.delay_s=0.05` or `damage[0].elevator=0.3`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The path as written.
    pub path_text: String,
    /// The path, parsed.
    pub path: Vec<PathStep>,
    /// The value: any TOML value (`0.05`, `true`, `"on"`, `[1, 2]`); a bare word that is
    /// not TOML is taken as a string (`controller.nn=off`).
    pub value: toml::Value,
}

/// Why an override does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--set {text}: {what}")]
pub struct OverrideError {
    /// The override as given.
    pub text: String,
    /// What is wrong.
    pub what: String,
}

impl Override {
    /// Parse `PATH=VALUE`.
    pub fn parse(text: &str) -> Result<Self, OverrideError> {
        let err = |what: &str| OverrideError {
            text: text.to_string(),
            what: what.to_string(),
        };
        let (path_text, value_text) = text
            .split_once('=')
            .ok_or_else(|| err("expected PATH=VALUE, e.g. actuator.delay_s=0.05"))?;
        let path_text = path_text.trim();
        let path = parse_path(path_text).map_err(|w| err(&w))?;
        Ok(Self {
            path_text: path_text.to_string(),
            path,
            value: parse_value(value_text.trim()),
        })
    }

    /// `PATH=VALUE` with the value in TOML form, as `hil sim --set` takes it back.
    pub fn to_arg(&self) -> String {
        let v = match &self.value {
            // A bare word reads back as the same string; quote only what needs it.
            toml::Value::String(s) if parse_value(s) == toml::Value::String(s.clone()) => s.clone(),
            v => v.to_string(),
        };
        format!("{}={v}", self.path_text)
    }

    /// An override of `path` with `value` (a path of the same syntax as `parse`).
    pub fn new(path: &str, value: toml::Value) -> Result<Self, OverrideError> {
        Ok(Self {
            path_text: path.to_string(),
            path: parse_path(path).map_err(|what| OverrideError {
                text: path.to_string(),
                what,
            })?,
            value,
        })
    }
}

fn parse_value(text: &str) -> toml::Value {
    // A TOML value parses as the right-hand side of a key.
    let doc = format!("v = {text}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(text.into())),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

fn parse_path(text: &str) -> Result<Vec<PathStep>, String> {
    let mut out = Vec::new();
    if text.is_empty() {
        return Err("the path is empty".into());
    }
    for part in text.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!("`{part}` is not a field name"));
        }
        out.push(PathStep::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("`{part}`: `[` without `]`"))?;
            let i: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("`{part}`: the index must be a whole number"))?;
            out.push(PathStep::Index(i));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("`{part}`: unexpected `{rest}`"));
            }
        }
    }
    Ok(out)
}

/// Where a scenario comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A built-in scenario by name.
    Builtin(String),
    /// A scenario file.
    File(PathBuf),
}

impl Source {
    /// What a `base = "..."` names: a built-in scenario, else a file path, relative to the
    /// directory of `relative_to` (the file that names it).
    pub fn named(name: &str, relative_to: &Path) -> Self {
        if BUILTIN.iter().any(|(n, _)| *n == name) {
            return Source::Builtin(name.to_string());
        }
        let p = Path::new(name);
        let dir = relative_to.parent().unwrap_or(Path::new("."));
        Source::File(if p.is_absolute() {
            p.into()
        } else {
            dir.join(p)
        })
    }

    fn describe(&self) -> String {
        match self {
            Source::Builtin(n) => format!("scenarios/{n}.toml"),
            Source::File(p) => p.display().to_string(),
        }
    }
}

/// The deepest chain of `base`s followed.
const MAX_BASE_DEPTH: usize = 8;

fn read_source(source: &Source) -> Result<(String, PathBuf), ScenarioError> {
    match source {
        Source::Builtin(name) => match BUILTIN.iter().find(|(n, _)| n == name) {
            Some((n, text)) => Ok((
                text.to_string(),
                PathBuf::from(format!("scenarios/{n}.toml")),
            )),
            None => Err(crate::unknown_builtin(name)),
        },
        Source::File(p) => std::fs::read_to_string(p)
            .map(|t| (t, p.clone()))
            .map_err(|source| ScenarioError::Read {
                file: p.clone(),
                source,
            }),
    }
}

fn to_table(text: &str, file: &Path) -> Result<toml::Table, ScenarioError> {
    text.parse::<toml::Table>()
        .map_err(|e| ScenarioError::Parse {
            file: file.to_owned(),
            path: String::new(),
            line: e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
            message: e.message().to_owned(),
        })
}

/// The table of `source` with its chain of bases merged under it.
fn resolved_table(
    source: &Source,
    depth: usize,
) -> Result<(toml::Table, Vec<String>), ScenarioError> {
    let (text, file) = read_source(source)?;
    resolved_text(&text, &file, &source.describe(), depth)
}

/// The table of scenario text `text` (read from `file`) with its bases merged under it,
/// and the chain of sources for messages.
pub(crate) fn resolved_text(
    text: &str,
    file: &Path,
    describe: &str,
    depth: usize,
) -> Result<(toml::Table, Vec<String>), ScenarioError> {
    let mut table = to_table(text, file)?;
    let Some(base) = table.remove("base") else {
        return Ok((table, vec![describe.to_string()]));
    };
    let perr = |message: String| ScenarioError::Parse {
        file: file.to_owned(),
        path: "base".into(),
        line: None,
        message,
    };
    let toml::Value::String(name) = base else {
        return Err(perr(
            "must be a built-in scenario name or a file path".into(),
        ));
    };
    if depth >= MAX_BASE_DEPTH {
        return Err(perr(format!(
            "more than {MAX_BASE_DEPTH} bases in a chain (a cycle?)"
        )));
    }
    let base_source = Source::named(&name, file);
    let (mut merged, mut chain) = resolved_table(&base_source, depth + 1)?;
    merge(&mut merged, table);
    chain.insert(0, describe.to_string());
    Ok((merged, chain))
}

/// Whether a scenario table names an actuator preset (it is then read through
/// [`finish`], which expands it).
pub(crate) fn has_preset(table: &toml::Table) -> bool {
    table
        .get("actuator")
        .and_then(toml::Value::as_table)
        .is_some_and(|a| a.contains_key("preset"))
}

/// Fill in what `actuator.preset` names wherever the table leaves it unset: `dynamics`
/// (on), and each key of each surface (a surface's own keys win, one by one).
fn expand_preset(table: &mut toml::Table) -> Result<(), String> {
    let Some(toml::Value::Table(act)) = table.get_mut("actuator") else {
        return Ok(());
    };
    let Some(value) = act.get("preset") else {
        return Ok(());
    };
    let allowed = || {
        crate::ActuatorPreset::ALL
            .map(|p| format!("\"{}\"", p.name()))
            .join(", ")
    };
    let preset: crate::ActuatorPreset = value
        .clone()
        .try_into()
        .map_err(|_| format!("unknown preset {value}: allowed {}", allowed()))?;
    act.entry("dynamics").or_insert(toml::Value::Boolean(true));
    for (name, d) in ["elevator", "aileron", "rudder"]
        .into_iter()
        .zip(preset.surfaces())
    {
        let mut filled = toml::Table::try_from(d).map_err(|e| e.to_string())?;
        match act.remove(name) {
            Some(toml::Value::Table(own)) => merge(&mut filled, own),
            // Not a table: left for the deserialisation to name the field and type.
            Some(other) => {
                act.insert(name.to_string(), other);
                continue;
            }
            None => {}
        }
        act.insert(name.to_string(), toml::Value::Table(filled));
    }
    Ok(())
}

/// Tables merge key by key, recursively; anything else (numbers, arrays such as `damage`
/// or a manoeuvre channel) is replaced whole.
fn merge(into: &mut toml::Table, from: toml::Table) {
    for (k, v) in from {
        match (into.get_mut(&k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            (_, v) => {
                into.insert(k, v);
            }
        }
    }
}

fn apply(table: &mut toml::Table, o: &Override) -> Result<(), String> {
    let mut here = toml::Value::Table(std::mem::take(table));
    let result = set(&mut here, &o.path, o.value.clone());
    if let toml::Value::Table(t) = here {
        *table = t;
    }
    result
}

fn set(at: &mut toml::Value, path: &[PathStep], value: toml::Value) -> Result<(), String> {
    let Some((step, rest)) = path.split_first() else {
        *at = value;
        return Ok(());
    };
    match step {
        PathStep::Key(k) => {
            let toml::Value::Table(t) = at else {
                return Err(format!("`{k}`: its parent is not a table"));
            };
            let next = t
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set(next, rest, value)
        }
        PathStep::Index(i) => {
            let toml::Value::Array(a) = at else {
                return Err(format!("[{i}]: not an array"));
            };
            if *i == a.len() {
                // One past the end adds an element (a second damage event).
                a.push(toml::Value::Table(toml::Table::new()));
            }
            let len = a.len();
            let next = a
                .get_mut(*i)
                .ok_or_else(|| format!("[{i}]: the array has {len} element(s)"))?;
            set(next, rest, value)
        }
    }
}

/// Load `source`, following its `base` chain, apply `overrides` in order, then
/// deserialise and validate once. Errors name the file (and the overrides in force).
pub fn resolve(source: &Source, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    let (text, file) = read_source(source)?;
    if overrides.is_empty() {
        // The file alone: its errors carry line numbers.
        return crate::parse(&text, &file);
    }
    let (table, chain) = resolved_text(&text, &file, &source.describe(), 0)?;
    finish(table, &chain, overrides)
}

/// Apply `overrides` to a resolved table, deserialise and validate.
pub(crate) fn finish(
    mut table: toml::Table,
    chain: &[String],
    overrides: &[Override],
) -> Result<Scenario, ScenarioError> {
    let mut origin = chain.join(" on ");
    if !overrides.is_empty() {
        let sets: Vec<String> = overrides.iter().map(Override::to_arg).collect();
        origin = format!("{origin} with --set {}", sets.join(" --set "));
    }
    let file = PathBuf::from(&origin);
    for o in overrides {
        apply(&mut table, o).map_err(|message| ScenarioError::Parse {
            file: file.clone(),
            path: o.path_text.clone(),
            line: None,
            message,
        })?;
    }
    expand_preset(&mut table).map_err(|message| ScenarioError::Parse {
        file: file.clone(),
        path: "actuator.preset".into(),
        line: None,
        message,
    })?;
    let scenario: Scenario =
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            ScenarioError::Parse {
                file: file.clone(),
                path: e.path().to_string(),
                line: None,
                message: e.into_inner().message().to_owned(),
            }
        })?;
    scenario
        .validate()
        .map_err(|error| ScenarioError::Invalid { file, error })?;
    Ok(scenario)
}
