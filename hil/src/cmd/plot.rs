//! `hil plot`: figures of a run directory (see [`crate::plotting`]).

use crate::args::{PlotArgs, PlotFormat};
use crate::error::CliError;
use crate::plotting::{PlotError, plot_runs};
use plot::Format;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

fn formats(f: PlotFormat) -> &'static [Format] {
    match f {
        PlotFormat::Png => &[Format::Png],
        PlotFormat::Svg => &[Format::Svg],
        PlotFormat::Both => &[Format::Png, Format::Svg],
    }
}

/// Draw `dir`'s figures (with `compare` overlaid) into `out` (default `dir/figures`) and
/// say what was written. Bad or missing run files are bad input (exit 2).
pub fn draw(
    dir: &Path,
    compare: &[PathBuf],
    out: Option<&Path>,
    format: PlotFormat,
) -> Result<(), CliError> {
    let out = out.map_or_else(|| dir.join("figures"), Path::to_path_buf);
    let t0 = std::time::Instant::now();
    let w = plot_runs(dir, compare, &out, formats(format)).map_err(plot_error)?;
    for s in &w.skipped {
        println!("figure left out: {s}");
    }
    say_written("figures", w.files.len(), &out, t0);
    Ok(())
}

/// `figures: 9 files in DIR (0.35 s): open DIR/index.html`.
fn say_written(what: &str, files: usize, out: &Path, t0: std::time::Instant) {
    println!(
        "{what}: {files} files in {} ({:.2} s): open {}",
        out.display(),
        t0.elapsed().as_secs_f64(),
        out.join("index.html").display()
    );
}

fn plot_error(e: PlotError) -> CliError {
    match e {
        PlotError::Load(e) => CliError::usage(e.to_string()),
        PlotError::Map(e) => CliError::usage(e.to_string()),
        e => CliError::failed(e),
    }
}

/// A seed figure: its number, what it overlays, and the runs `(scenario, label)`.
type SeedFigureSpec = (u32, &'static str, &'static [(&'static str, &'static str)]);

/// The seed's figures: the built-in scenarios each overlays, labelled as the seed labels
/// them.
const SEED_FIGURES: [SeedFigureSpec; 4] = [
    (
        2,
        "Cases I, II and III",
        &[
            ("case1", "Case I"),
            ("case2", "Case II"),
            ("case3", "Case III"),
        ],
    ),
    (
        3,
        "the 35 and 40 deg pull-ups",
        &[("high_alpha_35", "35 deg"), ("high_alpha_40", "40 deg")],
    ),
    (
        4,
        "50 and 100 ms of delay",
        &[("delay_50ms", "50 ms"), ("delay_100ms", "100 ms")],
    ),
    (5, "sensor noise", &[("sensor_noise", "sensor noise")]),
];

/// The actuator sets each seed figure is drawn with: the scenarios' own (ideal, but the
/// seed's second order in the delay scenarios), and the F-16's preset, as `--set
/// actuator.preset=f16` gives it.
const SEED_ACTUATORS: [(&str, Option<&str>); 2] = [("scenario", None), ("f16_act", Some("f16"))];

/// What actuators a scenario flies: `ideal actuators`, `F-16 actuators (first order 20.2
/// rad/s, 60 / 80 / 120 deg/s)`.
fn actuators_of(s: &scenario::Scenario) -> String {
    let a = &s.actuator;
    if !a.dynamics {
        return "ideal actuators".into();
    }
    let e = a.elevator;
    let order = match e.kind {
        scenario::ActuatorOrder::FirstOrder => format!("first order {} rad/s", e.wn_rad_s),
        scenario::ActuatorOrder::SecondOrder => {
            format!("second order {} rad/s, zeta {}", e.wn_rad_s, e.zeta)
        }
    };
    let rates: Vec<String> = a
        .surfaces()
        .iter()
        .filter_map(|d| d.rate_limit_deg_s.map(|r| format!("{r}")))
        .collect();
    let rates = if rates.is_empty() {
        "no rate limit".into()
    } else {
        format!("{} deg/s", rates.join(" / "))
    };
    let who = match a.preset {
        Some(scenario::ActuatorPreset::F16) => "F-16 actuators",
        _ => "actuators",
    };
    format!("{who} ({order}, {rates})")
}

/// `hil plot --seed DIR`: simulate what the seed's figures need into `DIR/runs/<scenario>`
/// (`<scenario>_f16_act` with the F-16's actuators) and draw them into `DIR/figures`.
fn seed(a: &PlotArgs) -> Result<ExitCode, CliError> {
    let t0 = std::time::Instant::now();
    let runs_dir = a.run_dir.join("runs");
    let mut figs = Vec::new();
    for (number, what, members) in SEED_FIGURES {
        for (variant, preset) in SEED_ACTUATORS {
            let mut runs = Vec::new();
            let mut actuators = String::new();
            for (scenario_name, label) in members {
                let overrides = match preset {
                    Some(p) => vec![
                        scenario::Override::new("actuator.preset", p.into())
                            .map_err(|e| CliError::failed(e.to_string()))?,
                    ],
                    None => Vec::new(),
                };
                let mut s = scenario::resolve(
                    &scenario::Source::Builtin((*scenario_name).into()),
                    &overrides,
                )
                .map_err(|e| CliError::failed(e.to_string()))?;
                if preset.is_some() {
                    s.name = format!("{scenario_name}_{variant}");
                }
                actuators = actuators_of(&s);
                let dir = runs_dir.join(&s.name);
                let v = crate::cmd::sim::simulate_into(&s, &dir)?;
                let t = &v.flight.tracking;
                let cycles: Vec<&str> = [
                    ("elevator", v.flight.surfaces.elevator),
                    ("aileron", v.flight.surfaces.aileron),
                    ("rudder", v.flight.surfaces.rudder),
                ]
                .iter()
                .filter(|(_, u)| u.oscillation.limit_cycle)
                .map(|(n, _)| *n)
                .collect();
                println!(
                    "{:<26} alpha rms after damage {} deg, phi {} deg{}{}",
                    s.name,
                    fmt3(t.alpha.rms_post_deg),
                    fmt3(t.phi.rms_post_deg),
                    v.diverged_at_s
                        .map(|t| format!(", DIVERGED at {t:.2} s"))
                        .unwrap_or_default(),
                    if cycles.is_empty() {
                        String::new()
                    } else {
                        format!(", limit cycle: {}", cycles.join(", "))
                    }
                );
                let mut r = crate::plotting::RunData::load(&dir).map_err(plot_error_of)?;
                r.label = (*label).to_string();
                runs.push(r);
            }
            figs.push(crate::plotting::SeedFigure {
                number,
                what,
                variant,
                actuators,
                runs,
            });
        }
    }
    let out = a.out.clone().unwrap_or_else(|| a.run_dir.join("figures"));
    let w = crate::plotting::plot_seed(&figs, &out, formats(a.format)).map_err(plot_error)?;
    say_written("seed figures (with the runs)", w.files.len(), &out, t0);
    Ok(ExitCode::SUCCESS)
}

fn fmt3(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}

fn plot_error_of(e: crate::plotting::LoadError) -> CliError {
    plot_error(PlotError::Load(e))
}

/// `hil plot`: a run directory, or a campaign directory (`campaign.toml` and `runs.csv`).
pub fn plot(a: &PlotArgs) -> Result<ExitCode, CliError> {
    if a.seed {
        return seed(a);
    }
    if a.run_dir.join("campaign.toml").exists() {
        if !a.compare.is_empty() {
            return Err(CliError::usage(
                "--compare: for run directories, not campaigns",
            ));
        }
        let out = a.out.clone().unwrap_or_else(|| a.run_dir.join("figures"));
        let choice = crate::plotting::campaign::MapChoice {
            x: a.x.clone(),
            y: a.y.clone(),
            facet: a.facet.clone(),
            metric: a.metric.clone(),
            bins: a.bins,
        };
        let t0 = std::time::Instant::now();
        let files =
            crate::plotting::campaign::plot_campaign(&a.run_dir, &out, formats(a.format), &choice)
                .map_err(plot_error)?;
        say_written("maps", files.len(), &out, t0);
        return Ok(ExitCode::SUCCESS);
    }
    if crate::plotting::bench::is_bench_dir(&a.run_dir) {
        if !a.compare.is_empty() {
            return Err(CliError::usage(
                "--compare: for run directories, not a bench's",
            ));
        }
        draw_bench(&a.run_dir, a.out.as_deref(), a.format)?;
        return Ok(ExitCode::SUCCESS);
    }
    draw(&a.run_dir, &a.compare, a.out.as_deref(), a.format)?;
    Ok(ExitCode::SUCCESS)
}

/// Draw a `hil bench realtime` directory's histograms into `out` (default `dir/figures`).
pub fn draw_bench(dir: &Path, out: Option<&Path>, format: PlotFormat) -> Result<(), CliError> {
    let out = out.map_or_else(|| dir.join("figures"), Path::to_path_buf);
    let t0 = std::time::Instant::now();
    let w = crate::plotting::bench::plot_bench(dir, &out, formats(format)).map_err(plot_error)?;
    say_written("bench figures", w.files.len(), &out, t0);
    Ok(())
}
