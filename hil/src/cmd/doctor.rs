//! `hil doctor`: the pre-flight report (see [`crate::doctor`]).

use crate::args::DoctorArgs;
use crate::doctor::{Check, MachineFacts, TimerResult, Verdict, checks, timer_check, timer_test};
use crate::error::CliError;
use crate::prepare::resolve_scenario;
use serde::Serialize;
use std::process::ExitCode;

#[derive(Serialize)]
struct Report {
    machine: MachineFacts,
    timer: Option<TimerResult>,
    checks: Vec<Check>,
}

/// `hil doctor`: exit 0 unless a check fails (then 1).
pub fn doctor(a: &DoctorArgs) -> Result<ExitCode, CliError> {
    let s = resolve_scenario(&a.scenario, None, &Default::default())?;
    let rate = a.rate_hz.unwrap_or(s.rates.base_rate_hz);
    if !(rate.is_finite() && (1.0..=100_000.0).contains(&rate)) {
        return Err(CliError::usage(format!(
            "--rate-hz {rate}: allowed 1 to 100000"
        )));
    }
    if !(a.seconds.is_finite() && (0.0..=3600.0).contains(&a.seconds)) {
        return Err(CliError::usage(format!(
            "--seconds {}: allowed 0 to 3600",
            a.seconds
        )));
    }
    runtime::signals::install();
    let machine = crate::doctor::machine_facts();
    let mut list = checks(&machine, &s, &a.ipc_base);
    if !a.json {
        for c in &list {
            print_check(c);
        }
        if a.seconds > 0.0 {
            println!(
                "timer test: {} s at {rate} Hz with the plant's settings ...",
                a.seconds
            );
        }
    }
    let timer = (a.seconds > 0.0).then(|| timer_test(&s, a.seconds, rate));
    if let Some(t) = &timer {
        let c = timer_check(t);
        if !a.json {
            for w in &t.warnings {
                println!("         ({w})");
            }
            print_check(&c);
        }
        list.push(c);
    }
    let failed = list.iter().any(|c| c.verdict == Verdict::Fail);
    if a.json {
        let r = Report {
            machine,
            timer,
            checks: list,
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&r).map_err(CliError::failed)?
        );
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn print_check(c: &Check) {
    let v = match c.verdict {
        Verdict::Ok => "ok  ",
        Verdict::Warn => "warn",
        Verdict::Fail => "FAIL",
    };
    println!("{v}  {:<22} {}", c.name, c.value);
    if !c.advice.is_empty() {
        println!("      {:<22} -> {}", "", c.advice);
    }
}
