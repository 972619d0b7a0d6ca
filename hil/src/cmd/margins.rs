//! `hil margins`: stability margins by simulation, one loop at a time
//! ([`campaign::margins`]).

use crate::args::{CriterionArg, MarginsArgs};
use crate::error::CliError;
use crate::prepare::resolve_scenario;
use campaign::margins::{Criterion, Loop, Margins, Scan};
use std::process::ExitCode;

/// `hil margins`: exit 0 with the margins, 1 when the unperturbed run departs itself.
pub fn margins(a: &MarginsArgs) -> Result<ExitCode, CliError> {
    let s = resolve_scenario(&a.scenario, a.nn, &Default::default())?;
    let criterion = match a.criterion {
        CriterionArg::Divergence => Criterion::Divergence,
        CriterionArg::LimitCycle => Criterion::DivergenceOrLimitCycle,
        CriterionArg::Tracking => Criterion::Tracking,
    };
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let scan = scan(a, s.base_period_s() * 1e3)?;
    let t = std::time::Instant::now();
    let m = campaign::margins::margins(&s, criterion, scan, jobs).map_err(CliError::failed)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&m).map_err(CliError::failed)?
        );
    } else {
        print(&s, &m, t.elapsed().as_secs_f64());
    }
    Ok(if m.nominal_departs.is_some() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// `--scan-db` and `--scan-ms`, checked against their ranges (`frame_ms`: the base period).
fn scan(a: &MarginsArgs, frame_ms: f64) -> Result<Scan, CliError> {
    use campaign::margins::{DELAY_RANGE_S, GAIN_RANGE_DB, GAIN_RESOLUTION_DB};
    let (db, ms) = (a.scan_db, a.scan_ms);
    if !(GAIN_RESOLUTION_DB..=GAIN_RANGE_DB).contains(&db) {
        return Err(CliError::usage(format!(
            "--scan-db {db}: allowed range [{GAIN_RESOLUTION_DB}, {GAIN_RANGE_DB}] dB"
        )));
    }
    let max_ms = DELAY_RANGE_S * 1e3;
    if !(frame_ms..=max_ms).contains(&ms) {
        return Err(CliError::usage(format!(
            "--scan-ms {ms}: allowed range [{frame_ms}, {max_ms}] ms (one base frame to the delay range)"
        )));
    }
    Ok(Scan {
        gain_step_db: db,
        delay_step_ms: ms,
    })
}

fn print(s: &scenario::Scenario, m: &Margins, seconds: f64) {
    let criterion = match m.criterion {
        Criterion::Divergence => "divergence",
        Criterion::DivergenceOrLimitCycle => "divergence or a limit cycle",
        Criterion::Tracking => "divergence, a limit cycle or tracking lost",
    };
    runtime::say!(
        "hil margins {} (nn {}): a loop at a time, departure = {criterion}; scanned in {} dB and {} ms steps",
        s.name,
        s.controller.nn.name(),
        m.scan.gain_step_db,
        m.scan.delay_step_ms
    );
    if let Some(why) = &m.nominal_departs {
        runtime::say!("the unperturbed run departs ({why}): no margins");
        return;
    }
    runtime::say!(
        "{:<10} {:>14} {:>14} {:>18} {:>6}",
        "loop",
        "GM up [dB]",
        "GM down [dB]",
        "delay margin [ms]",
        "runs"
    );
    let mut runs = 0;
    for lp in Loop::ALL {
        let Some(l) = m.loops.get(&lp) else { continue };
        let cell = |v: f64, key: &str, prec: usize| {
            let at_least = if l.beyond.iter().any(|b| b == key) {
                ">= "
            } else {
                ""
            };
            format!("{at_least}{v:.prec$}")
        };
        runtime::say!(
            "{:<10} {:>14} {:>14} {:>18} {:>6}",
            lp.name(),
            cell(l.gain_margin_up_db, "gain_up", 2),
            cell(l.gain_margin_down_db, "gain_down", 2),
            cell(l.delay_margin_ms, "delay", 0),
            l.runs
        );
        runs += l.runs;
    }
    runtime::say!(
        "{runs} runs in {seconds:.1} s; beyond each margin the first departure found: --json `departures`"
    );
}
