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
    println!(
        "figures: {} files in {} ({:.2} s): open {}",
        w.files.len(),
        out.display(),
        t0.elapsed().as_secs_f64(),
        out.join("index.html").display()
    );
    Ok(())
}

fn plot_error(e: PlotError) -> CliError {
    match e {
        PlotError::Load(e) => CliError::usage(e.to_string()),
        PlotError::Map(e) => CliError::usage(e.to_string()),
        e => CliError::failed(e),
    }
}

/// `hil plot`: a run directory, or a campaign directory (`campaign.toml` and `runs.csv`).
pub fn plot(a: &PlotArgs) -> Result<ExitCode, CliError> {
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
        println!(
            "maps: {} files in {} ({:.2} s): open {}",
            files.len(),
            out.display(),
            t0.elapsed().as_secs_f64(),
            out.join("index.html").display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    draw(&a.run_dir, &a.compare, a.out.as_deref(), a.format)?;
    Ok(ExitCode::SUCCESS)
}
