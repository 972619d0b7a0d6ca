//! `hil bench pipeline`: what the process set costs over the in-process reference. Runs
//! `hil sim` and lockstep `hil run` (event and poll waits) alternately on the same
//! scenario and prints medians and the ratio to the simulation measured in the same run.

use crate::args::PipelineBenchArgs;
use crate::error::CliError;
use crate::launcher::{Status, launch};
use crate::rundir::write_config;
use crate::sim::simulate_to_csv;
use benchkit::median;
use scenario::{Mode, WaitStrategy};
use std::process::ExitCode;

/// `hil bench pipeline`.
pub fn pipeline(a: &PipelineBenchArgs) -> Result<ExitCode, CliError> {
    let base = scenario::builtin(&a.scenario).map_err(|e| CliError::usage(e.to_string()))?;
    if a.runs == 0 {
        return Err(CliError::usage("--runs: must be at least 1"));
    }
    let dir = std::env::temp_dir().join(format!("hil-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Failed(e.into()))?;
    let variants = [
        ("lockstep, event wake-ups", WaitStrategy::Event, false),
        ("lockstep, events, recording", WaitStrategy::Event, true),
        ("lockstep, polling", WaitStrategy::Poll, false),
    ];
    let mut sim = Vec::new();
    let mut runs: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut digests = std::collections::BTreeSet::new();
    for i in 0..a.runs {
        let t = std::time::Instant::now();
        let (o, _) = simulate_to_csv(&base, std::io::sink())
            .map_err(|e| CliError::Failed(anyhow::anyhow!("{e}")))?;
        sim.push(t.elapsed().as_secs_f64());
        digests.insert(o.flight.trajectory_digest);
        for (j, (_, wait, record)) in variants.iter().enumerate() {
            let mut s = base.clone();
            s.pipeline.mode = Mode::Lockstep;
            s.pipeline.wait = *wait;
            let out = dir.join(format!("run-{i}-{j}"));
            std::fs::create_dir_all(&out).map_err(|e| CliError::Failed(e.into()))?;
            let cfg = write_config(&s, &out)?;
            let recording = crate::recording::Recording {
                file: record.then(|| out.join("run.rrd")),
                ..Default::default()
            };
            let r = launch(&s, &cfg, &out, &a.ipc_base, &recording).map_err(anyhow::Error::from)?;
            if r.status != Status::Completed {
                return Err(CliError::Failed(anyhow::anyhow!(
                    "benchmark run aborted: {}",
                    r.reason.unwrap_or_default()
                )));
            }
            digests.insert(r.flight.trajectory_digest);
            runs[j].push(r.wall_time_s);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let sim_s = median(&mut sim);
    let t = base.duration_s;
    runtime::say!(
        "hil bench pipeline: {} ({t} s simulated), median of {} runs each, same machine, same run",
        base.name,
        a.runs
    );
    runtime::say!(
        "{:<28} {:>12} {:>14} {:>14}",
        "",
        "wall [ms]",
        "x real time",
        "x hil sim"
    );
    runtime::say!(
        "{:<28} {:>12.1} {:>14.1} {:>14.2}",
        "hil sim (one process)",
        sim_s * 1e3,
        t / sim_s,
        1.0
    );
    for ((name, _, _), mut v) in variants.iter().zip(runs) {
        let m = median(&mut v);
        runtime::say!(
            "{:<28} {:>12.1} {:>14.1} {:>14.2}",
            name,
            m * 1e3,
            t / m,
            m / sim_s
        );
    }
    if digests.len() == 1 {
        runtime::say!("every run had the same trajectory digest");
        Ok(ExitCode::SUCCESS)
    } else {
        runtime::say!("DIGESTS DIFFER between runs: {digests:?}");
        Ok(ExitCode::from(1))
    }
}
