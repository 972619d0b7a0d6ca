//! `hil bench pipeline`: what the process set costs over the in-process reference. Runs
//! `hil sim` (with and without its recorder) and lockstep `hil run` in each waiting
//! strategy alternately on the same scenario, and prints medians and the ratio to the
//! simulation measured in the same run.

use crate::args::PipelineBenchArgs;
use crate::error::CliError;
use crate::launcher::{Status, launch};
use crate::prepare::write_config;
use crate::recording::{Compression, Recording};
use crate::sim::simulate_to_csv_and;
use crate::sim_feed::SimFeed;
use benchkit::median;
use scenario::{Mode, Scenario, WaitStrategy};
use std::path::Path;
use std::process::ExitCode;

/// One row of the table.
struct Variant {
    name: &'static str,
    /// `None`: `hil sim`; else lockstep `hil run` with this wait.
    wait: Option<WaitStrategy>,
    record: bool,
    batch_wakeups: bool,
    /// The recording file compressed with LZ4 (else not at all, the default).
    lz4: bool,
    /// `pipeline.lockstep.share_core` (the default) or the chain unpinned.
    share_core: bool,
}

const VARIANTS: [Variant; 10] = [
    Variant {
        name: "hil sim, recording",
        wait: None,
        record: true,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "hil sim, recording, LZ4",
        wait: None,
        record: true,
        batch_wakeups: true,
        lz4: true,
        share_core: true,
    },
    Variant {
        name: "lockstep, events",
        wait: Some(WaitStrategy::Event),
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, events per sample",
        wait: Some(WaitStrategy::Event),
        record: false,
        batch_wakeups: false,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, spin 50 us, events",
        wait: Some(WaitStrategy::Spin),
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, polling",
        wait: Some(WaitStrategy::Poll),
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, futex",
        wait: Some(WaitStrategy::Futex),
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, futex, unpinned",
        wait: Some(WaitStrategy::Futex),
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: false,
    },
    Variant {
        name: "lockstep, futex, recording",
        wait: Some(WaitStrategy::Futex),
        record: true,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
    Variant {
        name: "lockstep, events, recording",
        wait: Some(WaitStrategy::Event),
        record: true,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    },
];

/// One timed run of a row.
struct Timed {
    /// Wall time [s]. A `hil sim` run is timed from its first frame to its last sample
    /// written (the CSV, and with recording the recorder's file and exit), without the
    /// recorder's start-up; a lockstep run from START to the last FINAL marker, as its
    /// `summary.json` reports it.
    wall_s: f64,
    /// Of that, a recorded `hil sim`'s wait for its recorder after the last frame and the
    /// CSV [s]: what recording costs beyond the frame loop.
    tail_s: Option<f64>,
    digest: String,
}

/// One timed run of `v`.
fn time_one(base: &Scenario, v: &Variant, out: &Path, ipc_base: &Path) -> Result<Timed, CliError> {
    let failed = |e: String| CliError::Failed(anyhow::anyhow!(e));
    std::fs::create_dir_all(out).map_err(|e| CliError::Failed(e.into()))?;
    let mut s = base.clone();
    s.pipeline.batch_wakeups = v.batch_wakeups;
    s.pipeline.lockstep.share_core = v.share_core;
    let recording = Recording {
        file: v.record.then(|| out.join("run.rrd")),
        compression: if v.lz4 {
            Compression::Lz4
        } else {
            Compression::Off
        },
        ..Default::default()
    };
    let Some(wait) = v.wait else {
        let cfg = write_config(&s, out)?;
        let mut feed = if v.record {
            Some(
                SimFeed::start(&s, &cfg, out, ipc_base, &recording)
                    .map_err(|e| CliError::error(e).context("starting the recorder"))?,
            )
        } else {
            None
        };
        let t = std::time::Instant::now();
        let (o, _) = simulate_to_csv_and(&s, std::io::sink(), |r| match feed.as_mut() {
            Some(f) => f.frame(r),
            None => Ok(()),
        })
        .map_err(|e| failed(e.to_string()))?;
        let frames_done = t.elapsed().as_secs_f64();
        if let Some(f) = feed {
            let (r, _) = f.finish(&o, out);
            if !r.complete || r.dropped > 0 || r.rows != o.flight.frames {
                return Err(failed(format!(
                    "the recording is incomplete: {} of {} rows, {} dropped ({})",
                    r.rows, o.flight.frames, r.dropped, r.exit
                )));
            }
        }
        let wall_s = t.elapsed().as_secs_f64();
        return Ok(Timed {
            wall_s,
            tail_s: v.record.then_some(wall_s - frames_done),
            digest: o.flight.trajectory_digest,
        });
    };
    s.pipeline.mode = Mode::Lockstep;
    s.pipeline.wait = wait;
    let cfg = write_config(&s, out)?;
    let r = launch(&s, &cfg, out, ipc_base, &recording).map_err(anyhow::Error::from)?;
    if r.status != Status::Completed {
        return Err(failed(format!(
            "benchmark run aborted: {}",
            r.reason.unwrap_or_default()
        )));
    }
    Ok(Timed {
        wall_s: r.wall_time_s,
        tail_s: None,
        digest: r.flight.trajectory_digest,
    })
}

/// `hil bench pipeline`.
pub fn pipeline(a: &PipelineBenchArgs) -> Result<ExitCode, CliError> {
    let base = scenario::builtin(&a.scenario).map_err(|e| CliError::usage(e.to_string()))?;
    if a.runs == 0 {
        return Err(CliError::usage("--runs: must be at least 1"));
    }
    let dir = std::env::temp_dir().join(format!("hil-bench-{}", std::process::id()));
    let baseline = Variant {
        name: "hil sim (one process)",
        wait: None,
        record: false,
        batch_wakeups: true,
        lz4: false,
        share_core: true,
    };
    let variants: Vec<&Variant> = VARIANTS
        .iter()
        .filter(|v| a.only.as_ref().is_none_or(|o| v.name.contains(o.as_str())))
        .collect();
    if variants.is_empty() {
        let names: Vec<&str> = VARIANTS.iter().map(|v| v.name).collect();
        return Err(CliError::usage(format!(
            "--only: no row's name contains {:?} (rows: {})",
            a.only.as_deref().unwrap_or_default(),
            names.join("; ")
        )));
    }
    let mut sim = Vec::new();
    let mut runs: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut tails: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut digests = std::collections::BTreeSet::new();
    let mut measure = || {
        for i in 0..a.runs {
            // The rows alternate, so a slow minute of the machine hits them all alike.
            let out = dir.join(format!("sim-{i}"));
            let r = time_one(&base, &baseline, &out, &a.ipc_base)?;
            sim.push(r.wall_s);
            digests.insert(r.digest);
            for (j, v) in variants.iter().enumerate() {
                let out = dir.join(format!("run-{i}-{j}"));
                let r = time_one(&base, v, &out, &a.ipc_base)?;
                runs[j].push(r.wall_s);
                tails[j].extend(r.tail_s);
                digests.insert(r.digest);
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
        Ok::<(), CliError>(())
    };
    let result = measure();
    let _ = std::fs::remove_dir_all(&dir);
    result?;
    let sim_s = median(&mut sim);
    let t = base.duration_s;
    runtime::say!(
        "hil bench pipeline: {} ({t} s simulated), median of {} runs each, same machine, same run",
        base.name,
        a.runs
    );
    runtime::say!(
        "{:<30} {:>12} {:>14} {:>14} {:>22}",
        "",
        "wall [ms]",
        "x real time",
        "x hil sim",
        "after last frame [ms]"
    );
    let row = |name: &str, m: f64, tail: Option<f64>| {
        runtime::say!(
            "{:<30} {:>12.1} {:>14.1} {:>14.2} {:>22}",
            name,
            m * 1e3,
            t / m,
            m / sim_s,
            tail.map_or_else(|| "-".into(), |s| format!("{:.1}", s * 1e3))
        );
    };
    row(baseline.name, sim_s, None);
    for ((v, mut r), mut tail) in variants.iter().zip(runs).zip(tails) {
        let tail = (!tail.is_empty()).then(|| median(&mut tail));
        row(v.name, median(&mut r), tail);
    }
    if digests.len() == 1 {
        runtime::say!("every run had the same trajectory digest");
        Ok(ExitCode::SUCCESS)
    } else {
        runtime::say!("DIGESTS DIFFER between runs: {digests:?}");
        Ok(ExitCode::from(1))
    }
}
