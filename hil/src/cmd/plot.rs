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
    let w = plot_runs(dir, compare, &out, formats(format)).map_err(|e| match e {
        PlotError::Load(e) => CliError::usage(e.to_string()),
        e => CliError::failed(e),
    })?;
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

/// `hil plot`.
pub fn plot(a: &PlotArgs) -> Result<ExitCode, CliError> {
    draw(&a.run_dir, &a.compare, a.out.as_deref(), a.format)?;
    Ok(ExitCode::SUCCESS)
}
