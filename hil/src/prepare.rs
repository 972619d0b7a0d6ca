//! A run's directory and its scenario: resolving `--scenario` / `--config`, creating the
//! output directory, writing `config.toml` and the JSON files.

use crate::args::{NnArg, ScenarioArgs, WeightsArgs};
use crate::error::CliError;
use anyhow::Context as _;
use scenario::{NnMode, Scenario};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The `--set PATH=VALUE` options, parsed; a malformed one is a usage error naming it.
pub fn overrides(set: &[String]) -> Result<Vec<scenario::Override>, CliError> {
    set.iter()
        .map(|o| scenario::Override::parse(o))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| CliError::usage(e.to_string()))
}

/// Resolve `--scenario` / `--config` (default: the built-in `case1`), `--nn` and the
/// weights files. A weights file to load is checked here, against this scenario's
/// networks, so a wrong one is bad input before anything runs; so are a flight condition
/// with no trim and a place to save the weights in a directory that does not exist.
pub fn resolve_scenario(
    a: &ScenarioArgs,
    nn: Option<NnArg>,
    w: &WeightsArgs,
) -> Result<Scenario, CliError> {
    let source = match (&a.scenario, &a.config) {
        (Some(_), Some(_)) => {
            return Err(CliError::usage(
                "--scenario and --config are exclusive: give one",
            ));
        }
        (_, Some(file)) => scenario::Source::File(file.clone()),
        (Some(name), None) => scenario::Source::Builtin(name.clone()),
        (None, None) => scenario::Source::Builtin("case1".into()),
    };
    let overrides = overrides(&a.set)?;
    let mut s =
        scenario::resolve(&source, &overrides).map_err(|e| CliError::usage(e.to_string()))?;
    if let Some(nn) = nn {
        s.controller.nn = match nn {
            NnArg::On => NnMode::On,
            NnArg::Off => NnMode::Off,
            NnArg::Frozen => NnMode::Frozen,
            NnArg::Bias => NnMode::Bias,
        };
    }
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_owned());
    if let Some(f) = &w.load_weights {
        s.controller.load_weights = Some(absolute(f));
    }
    if let Some(f) = &w.save_weights {
        s.controller.save_weights = Some(absolute(f));
    }
    if let Some(f) = &s.controller.save_weights {
        check_save_weights(f)?;
    }
    // A flight condition the aircraft cannot trim at is bad input too: found here, before
    // an output directory or a process exists (a trim takes milliseconds).
    let trim = s.trim().map_err(|e| {
        let from = match &source {
            scenario::Source::File(f) => f.display().to_string(),
            scenario::Source::Builtin(n) => format!("scenario {n}"),
        };
        CliError::usage(format!(
            "{from}: [flight] vt_ft_s = {}, altitude_ft = {}: initial trim: {e}",
            s.flight.vt_ft_s, s.flight.altitude_ft
        ))
    })?;
    if s.controller.load_weights.is_some() {
        controller_proc::Controller::load(&s, &trim)
            .map_err(|e| CliError::usage(format!("--load-weights: {e}")))?;
    }
    Ok(s)
}

/// Where the weights will be saved at the run's end must be a file in an existing
/// directory: found out before the run, not after it.
fn check_save_weights(f: &Path) -> Result<(), CliError> {
    let dir = f
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let why = if !dir.is_dir() {
        format!("the directory {} does not exist", dir.display())
    } else if f.is_dir() {
        "is a directory".to_string()
    } else {
        return Ok(());
    };
    Err(CliError::usage(format!(
        "--save-weights (controller.save_weights) {}: {why}",
        f.display()
    )))
}

/// The output directory: `--out`, or `out/<scenario>/<what>`.
pub fn out_dir(out: Option<&Path>, s: &Scenario, what: &str) -> PathBuf {
    out.map(Path::to_owned)
        .unwrap_or_else(|| PathBuf::from("out").join(&s.name).join(what))
}

/// Create the output directory, or a usage error naming it.
pub fn prepare_out_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::usage(format!(
            "--out: cannot create the output directory {}: {e}",
            dir.display()
        ))
    })
}

/// Write the resolved scenario (defaults filled in) as `DIR/config.toml`.
pub fn write_config(s: &Scenario, dir: &Path) -> Result<PathBuf, CliError> {
    let path = dir.join("config.toml");
    runtime::files::write_replacing(&path, s.to_toml())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Pretty-print `v` as JSON to `path`.
pub fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(v).context("serialising the summary")?;
    runtime::files::write_replacing(path, text + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `--controller fmu:PATH`: the scenario's law becomes the FMU; `--fmu-mapping` and
/// `--fmu-preload` replace the scenario's own when given.
pub fn use_fmu(s: &mut Scenario, path: &std::path::Path, a: &crate::args::FmuArgs) {
    s.controller.law = scenario::Law::Fmu;
    let old = s.controller.fmu.take();
    let (mapping, preload) = old.map_or((None, Vec::new()), |f| (f.mapping, f.preload));
    s.controller.fmu = Some(scenario::FmuSettings {
        path: path.into(),
        mapping: a.fmu_mapping.clone().or(mapping),
        preload: if a.fmu_preload.is_empty() {
            preload
        } else {
            a.fmu_preload.clone()
        },
    });
}

/// `--fmu-mapping` or `--fmu-preload` without `--controller fmu:PATH`.
pub fn fmu_args_alone(a: &crate::args::FmuArgs, law: scenario::Law) -> Result<(), CliError> {
    if law != scenario::Law::Fmu && (a.fmu_mapping.is_some() || !a.fmu_preload.is_empty()) {
        return Err(CliError::usage(
            "--fmu-mapping and --fmu-preload go with --controller fmu:PATH.fmu",
        ));
    }
    Ok(())
}

/// With a controller FMU: its paths made absolute (the processes read them from the run's
/// `config.toml`), and the FMU loaded and initialized once here, so that a file that is
/// not an FMU, one whose names do not fit the convention or a bad mapping file is refused
/// before anything starts, naming it.
pub fn check_fmu(s: &mut Scenario) -> Result<(), CliError> {
    if s.controller.law != scenario::Law::Fmu {
        return Ok(());
    }
    let Some(f) = s.controller.fmu.as_mut() else {
        return Err(CliError::usage(
            "controller.fmu.path: required with controller.law = \"fmu\"",
        ));
    };
    let abs = |field: &str, p: &std::path::Path| {
        std::fs::canonicalize(p)
            .map_err(|e| CliError::usage(format!("{field} = {}: {e}", p.display())))
    };
    f.path = abs("controller.fmu.path", &f.path)?;
    if let Some(m) = &f.mapping {
        f.mapping = Some(abs("controller.fmu.mapping", m)?);
    }
    for p in f.preload.iter_mut() {
        // A bare name (libpython3.11.so.1.0) is the dynamic loader's to find.
        if p.components().count() > 1 {
            *p = abs("controller.fmu.preload", p)?;
        }
    }
    let trim = s
        .trim()
        .map_err(|e| CliError::usage(format!("initial trim: {e}")))?;
    fmu_host::FmuController::load(s, &trim)
        .map(drop)
        .map_err(|e| CliError::usage(format!("--controller fmu: {e}")))
}
