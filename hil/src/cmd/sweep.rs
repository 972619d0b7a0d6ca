//! `hil sweep`: run a campaign (or one shard, or one run alone) and merge shards.

use crate::args::{MergeArgs, SweepArgs, SweepBenchArgs, SweepCommand};
use crate::error::CliError;
use campaign::{Campaign, CampaignError, CampaignSummary, Options, Progress};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

fn campaign_error(e: CampaignError) -> CliError {
    match e {
        CampaignError::Conflict(m) => CliError::usage(m),
        CampaignError::Table(t) => CliError::usage(t.to_string()),
        e => CliError::failed(e),
    }
}

/// Draws the progress line on a terminal (`\r`, at most 10 times a second), or one line
/// per tenth of the campaign elsewhere.
struct ProgressLine {
    tty: bool,
    last_s: f64,
    last_tenth: u64,
}

impl ProgressLine {
    fn show(&mut self, p: Progress) {
        let rate = p.ran as f64 / p.elapsed_s.max(1e-9);
        let left = p.total.saturating_sub(p.done);
        let eta = left as f64 / rate.max(1e-9);
        let pct = 100.0 * p.done as f64 / p.total.max(1) as f64;
        let line = format!(
            "{}/{} runs ({pct:.0} %), {rate:.1} runs/s, ETA {eta:.0} s, passed {:.1} %",
            p.done,
            p.total,
            100.0 * p.passed as f64 / p.ran.max(1) as f64
        );
        let mut err = std::io::stderr();
        if self.tty {
            if p.elapsed_s - self.last_s >= 0.1 || left == 0 {
                self.last_s = p.elapsed_s;
                let width = 30;
                let filled = (width as f64 * pct / 100.0) as usize;
                let _ = write!(
                    err,
                    "\r[{}{}] {line}   ",
                    "#".repeat(filled),
                    ".".repeat(width - filled)
                );
                let _ = err.flush();
            }
        } else {
            let tenth = p.done * 10 / p.total.max(1);
            if tenth > self.last_tenth {
                self.last_tenth = tenth;
                let _ = writeln!(err, "{line}");
            }
        }
    }
}

fn print_summary(s: &CampaignSummary, dir: &Path) {
    println!(
        "campaign {}: {} of {} rows{}; this invocation ran {} in {:.2} s ({:.1} runs/s, {} jobs)",
        s.name,
        s.rows,
        s.planned,
        if s.complete { "" } else { " (incomplete)" },
        s.ran,
        s.wall_time_s,
        s.runs_per_s,
        s.jobs
    );
    let statuses: Vec<String> = s.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!(
        "passed {} of {} ({:.1} %) by `{}`; {}",
        s.passed,
        s.rows,
        100.0 * s.pass_rate,
        s.pass_rule,
        statuses.join(", ")
    );
    for w in s.worst.iter().take(3) {
        let params: Vec<String> = w.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!(
            "worst by {}: #{} {} ({}) {}",
            s.worst_by,
            w.index,
            w.value.map_or("-".into(), |v| format!("{v:.4}")),
            w.status,
            params.join(" ")
        );
    }
    println!("wrote {}", dir.display());
}

fn load(file: &Path) -> Result<Campaign, CliError> {
    Campaign::load(file).map_err(|e| CliError::usage(e.to_string()))
}

/// `hil sweep`.
pub fn sweep(a: &SweepArgs) -> Result<ExitCode, CliError> {
    if let Some(SweepCommand::Merge(m)) = &a.command {
        return merge(m);
    }
    let Some(file) = &a.campaign else {
        return Err(CliError::usage(
            "give a campaign file: hil sweep CAMPAIGN.toml",
        ));
    };
    let c = load(file)?;
    if let Some(index) = a.only {
        return only(&c, index);
    }
    let shard = a.shard.map(|s| (s.index, s.count));
    let jobs = match a.jobs {
        Some(0) => return Err(CliError::usage("--jobs 0: allowed 1 or more")),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let dir = a.out.clone().unwrap_or_else(|| {
        let mut d = PathBuf::from("out").join("campaigns").join(&c.spec.name);
        if let Some((i, n)) = shard {
            d = PathBuf::from(format!("{}-shard-{i}-of-{n}", d.display()));
        }
        d
    });
    runtime::signals::install();
    let mut line = ProgressLine {
        tty: std::io::stderr().is_terminal(),
        last_s: -1.0,
        last_tenth: 0,
    };
    let opts = Options {
        jobs,
        shard,
        resume: a.resume,
    };
    let s = campaign::run(
        &c,
        &dir,
        &opts,
        &runtime::signals::stop_requested,
        &mut |p| line.show(p),
    )
    .map_err(campaign_error)?;
    if line.tty {
        eprintln!();
    }
    print_summary(&s, &dir);
    if !s.complete {
        runtime::complain!(
            "interrupted: {} of {} rows kept; continue with: hil sweep {} --out {} --resume{}",
            s.rows,
            s.planned,
            file.display(),
            dir.display(),
            a.shard
                .map(|s| format!(" --shard {}/{}", s.index, s.count))
                .unwrap_or_default()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn only(c: &Campaign, index: u64) -> Result<ExitCode, CliError> {
    if index >= c.total_runs() {
        return Err(CliError::usage(format!(
            "--only {index}: the campaign has runs 0 to {}",
            c.total_runs() - 1
        )));
    }
    let plan = c
        .plan(index)
        .map_err(|e| CliError::usage(format!("--only {index}: {e}")))?;
    let rule = campaign::Rule::parse(&c.spec.pass).map_err(|e| CliError::usage(e.to_string()))?;
    let row = campaign::run_one(c, &rule, index);
    let header = campaign::table::header(&c.columns(), &c.spec.metrics);
    println!("{header}\n{}", row.line());
    println!("replay: {}", c.sim_command(&plan));
    println!("trajectory_digest {}", row.digest);
    Ok(ExitCode::SUCCESS)
}

fn merge(m: &MergeArgs) -> Result<ExitCode, CliError> {
    let first = m.shards[0].join("campaign.toml");
    if !first.exists() {
        return Err(CliError::usage(format!(
            "{}: missing (not a campaign directory)",
            first.display()
        )));
    }
    let c = load(&first)?;
    let s = campaign::merge(&c, &m.shards, &m.out).map_err(campaign_error)?;
    print_summary(&s, &m.out);
    Ok(ExitCode::SUCCESS)
}

/// `hil bench sweep`: the first `runs` runs of a campaign with one worker, then with
/// `jobs`, alternating, `repeat` times; medians of runs per second and their ratio.
pub fn bench(a: &SweepBenchArgs) -> Result<ExitCode, CliError> {
    let mut c = load(&a.campaign)?;
    if a.runs == 0 || a.repeat == 0 {
        return Err(CliError::usage("--runs and --repeat: at least 1"));
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // Keep the first runs: as many draws (or grid points) as asked.
    if c.spec.random.is_empty() {
        c.spec.seeds = c
            .spec
            .seeds
            .max(a.runs.div_ceil(c.spec.grid_points().max(1)));
    } else {
        c.spec.draws = a.runs.div_ceil(c.spec.grid_points() * c.spec.seeds).max(1);
    }
    let runs = a.runs.min(c.total_runs());
    let dir = std::env::temp_dir().join(format!("hil-bench-sweep-{}", std::process::id()));
    let mut rate = [Vec::new(), Vec::new()];
    for r in 0..a.repeat {
        for (k, j) in [1, jobs].iter().enumerate() {
            let d = dir.join(format!("{r}-{k}"));
            let _ = std::fs::remove_dir_all(&d);
            let opts = Options {
                jobs: *j,
                shard: None,
                resume: false,
            };
            // Grid campaigns may plan more than `runs`: stop taking runs after that many.
            let done = std::sync::atomic::AtomicU64::new(0);
            let stop = || done.load(std::sync::atomic::Ordering::Relaxed) >= runs;
            let t = std::time::Instant::now();
            let s = campaign::run(&c, &d, &opts, &stop, &mut |p| {
                done.store(p.ran, std::sync::atomic::Ordering::Relaxed)
            })
            .map_err(campaign_error)?;
            rate[k].push(s.ran as f64 / t.elapsed().as_secs_f64());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (one, many) = (med(&mut rate[0]), med(&mut rate[1]));
    println!(
        "campaign {} ({} runs of {} s each, median of {}):",
        c.spec.name, runs, c.base.duration_s, a.repeat
    );
    println!("  --jobs 1        {one:8.1} runs/s (baseline)");
    println!("  --jobs {jobs:<8} {many:8.1} runs/s  {:.2}x", many / one);
    Ok(ExitCode::SUCCESS)
}
