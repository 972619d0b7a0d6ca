//! Campaigns: many in-process simulations of one base scenario over grid and random
//! axes, in parallel on every core, streamed to `runs.csv` in index order; shards of a
//! campaign on a cluster merge into the same file row for row. No IPC: each run is
//! `sim::simulate`, the reference `hil sim` runs.
#![warn(missing_docs)]

pub mod margins;
mod plan;
pub mod rule;
mod spec;
pub mod table;

pub use plan::{Campaign, PlanError, RunPlan};
pub use rule::{Rule, RuleError};
pub use spec::{CampaignSpec, GridAxis, MAX_RUNS, RandomAxis, SpecError, Target};
pub use table::{Row, TableError};

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Run `index` of `c` to its end: the row `runs.csv` keeps.
pub fn run_one(c: &Campaign, rule: &Rule, index: u64) -> Row {
    let metrics = &c.spec.metrics;
    let mut row = Row {
        index,
        seed: 0,
        params: Vec::new(),
        status: String::new(),
        pass: false,
        digest: String::new(),
        metrics: vec![None; metrics.len()],
    };
    let plan = match c.plan(index) {
        Ok(p) => p,
        Err(e) => {
            row.status = format!("invalid: {e}");
            return row;
        }
    };
    row.seed = plan.seed;
    row.params = plan.params.iter().map(table::cell).collect();
    let s = match c.scenario(&plan) {
        Ok(s) => s,
        Err(e) => {
            row.status = format!("invalid: {e}");
            return row;
        }
    };
    match sim::simulate(&s, |_| Ok(())) {
        Ok(o) => {
            row.status = if o.diverged.is_some() {
                "diverged".into()
            } else {
                "completed".into()
            };
            row.digest = o.flight.trajectory_digest.clone();
            row.metrics = metrics.iter().map(|m| rule::metric(&o, m)).collect();
            row.pass = rule.passes(|m| rule::metric(&o, m));
        }
        Err(e) => row.status = format!("error: {e}"),
    }
    row
}

/// How to run a campaign.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Options {
    /// Worker threads.
    pub jobs: usize,
    /// `(i, n)`: only the runs whose index is `i` modulo `n`.
    pub shard: Option<(u64, u64)>,
    /// Continue a campaign already in the directory.
    pub resume: bool,
}

/// Where a campaign is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Rows in `runs.csv` (earlier invocations included).
    pub done: u64,
    /// Rows this shard will have when complete.
    pub total: u64,
    /// Rows this invocation ran.
    pub ran: u64,
    /// Of them, passed.
    pub passed: u64,
    /// Seconds since this invocation started.
    pub elapsed_s: f64,
}

/// One of the worst runs in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorstRun {
    /// Its index (`hil sweep CAMPAIGN --only INDEX` replays it).
    pub index: u64,
    /// The ranking metric's value (absent: the run has none, e.g. it did not start).
    pub value: Option<f64>,
    /// Its status.
    pub status: String,
    /// Its axis values by column.
    pub params: Vec<(String, String)>,
}

/// A shard of a campaign: `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, 0-based.
    pub index: u64,
    /// How many shards.
    pub count: u64,
}

/// `DIR/summary.json` of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSummary {
    /// The campaign's name.
    pub name: String,
    /// The campaign file it was run from.
    pub campaign_file: String,
    /// The shard, when this directory holds one.
    pub shard: Option<Shard>,
    /// Rows the directory holds when complete.
    pub planned: u64,
    /// Rows it holds.
    pub rows: u64,
    /// Every planned row is there.
    pub complete: bool,
    /// Rows that passed the rule.
    pub passed: u64,
    /// `passed / rows`.
    pub pass_rate: f64,
    /// The pass rule.
    pub pass_rule: String,
    /// Rows by status (`completed`, `diverged`, `invalid: ...` counted as `invalid`).
    pub statuses: std::collections::BTreeMap<String, u64>,
    /// The metric worst runs are ranked by.
    pub worst_by: String,
    /// The ten runs with the largest value of `worst_by` (runs without it first).
    pub worst: Vec<WorstRun>,
    /// Worker threads of the last invocation.
    pub jobs: usize,
    /// Rows the last invocation ran.
    pub ran: u64,
    /// Its wall time [s].
    pub wall_time_s: f64,
    /// Its throughput [runs/s].
    pub runs_per_s: f64,
}

/// Why a campaign could not run or merge.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The directory or a file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// `runs.csv` is malformed.
    #[error(transparent)]
    Table(#[from] TableError),
    /// The directory holds another campaign, or a campaign without `--resume`.
    #[error("{0}")]
    Conflict(String),
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.into(),
        source,
    }
}

/// The campaign file as `DIR/campaign.toml` holds it: the spec with its base made
/// absolute, so shards and resumes compare equal wherever they were started.
pub fn canonical(c: &Campaign) -> String {
    let mut spec = c.spec.clone();
    if let scenario::Source::File(p) = &c.source {
        spec.base = std::path::absolute(p)
            .unwrap_or_else(|_| p.clone())
            .display()
            .to_string();
    }
    toml::to_string(&spec).unwrap_or_default()
}

fn in_shard(i: u64, shard: Option<(u64, u64)>) -> bool {
    shard.is_none_or(|(k, n)| i % n == k)
}

/// Run `c` into `dir` (`campaign.toml`, `runs.csv`, `summary.json`). Stops taking new
/// runs when `stop()` turns true; the runs under way finish and every finished row is
/// kept, so `--resume` continues where it stopped.
pub fn run(
    c: &Campaign,
    dir: &Path,
    opts: &Options,
    stop: &(dyn Fn() -> bool + Sync),
    progress: &mut dyn FnMut(Progress),
) -> Result<CampaignSummary, CampaignError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let spec_path = dir.join("campaign.toml");
    let runs_path = dir.join("runs.csv");
    let canon = canonical(c);
    let header = table::header(&c.columns(), &c.spec.metrics);
    let total = c.total_runs();
    let mut done = vec![false; 0];
    let exists = runs_path.exists();
    if exists && !opts.resume {
        return Err(CampaignError::Conflict(format!(
            "{}: a campaign is already there: add --resume to continue it, or give another --out",
            runs_path.display()
        )));
    }
    if exists {
        let old = std::fs::read_to_string(&spec_path).unwrap_or_default();
        if old != canon {
            return Err(CampaignError::Conflict(format!(
                "{}: --resume: the directory holds another campaign (its campaign.toml differs)",
                dir.display()
            )));
        }
        table::drop_partial_row(&runs_path)?;
        let mut r = table::Reader::open(&runs_path)?;
        if r.header != header {
            return Err(CampaignError::Conflict(format!(
                "{}: --resume: its header differs from this campaign's",
                runs_path.display()
            )));
        }
        done = vec![false; total as usize];
        while let Some(row) = r.next_row()? {
            if let Some(d) = done.get_mut(row.index as usize) {
                *d = true;
            }
        }
    } else {
        std::fs::write(&spec_path, &canon).map_err(io(&spec_path))?;
        std::fs::write(&runs_path, format!("{header}\n")).map_err(io(&runs_path))?;
    }
    let todo: Vec<u64> = (0..total)
        .filter(|i| in_shard(*i, opts.shard))
        .filter(|i| !done.get(*i as usize).copied().unwrap_or(false))
        .collect();
    let planned = (0..total).filter(|i| in_shard(*i, opts.shard)).count() as u64;
    let already = planned - todo.len() as u64;
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&runs_path)
        .map_err(io(&runs_path))?;
    let mut writer = table::OrderedWriter::new(std::io::BufWriter::new(file), todo.iter().copied());
    let rule = Rule::parse(&c.spec.pass).map_err(|e| CampaignError::Conflict(e.to_string()))?;
    let start = std::time::Instant::now();
    let cursor = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut write_error = None;
    let mut passed = 0;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel::<Row>();
        for _ in 0..opts.jobs.max(1) {
            let tx = tx.clone();
            let (todo, cursor, failed, rule) = (&todo, &cursor, &failed, &rule);
            scope.spawn(move || {
                while !stop() && !failed.load(Ordering::Relaxed) {
                    let k = cursor.fetch_add(1, Ordering::Relaxed);
                    let Some(i) = todo.get(k) else { break };
                    if tx.send(run_one(c, rule, *i)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for row in rx {
            if write_error.is_some() {
                continue;
            }
            passed += u64::from(row.pass);
            if let Err(e) = writer.push(row) {
                failed.store(true, Ordering::Relaxed);
                write_error = Some(e);
            }
            progress(Progress {
                done: already + writer.written,
                total: planned,
                ran: writer.written,
                passed,
                elapsed_s: start.elapsed().as_secs_f64(),
            });
        }
    });
    if let Some(e) = write_error {
        return Err(io(&runs_path)(e));
    }
    let wall = start.elapsed().as_secs_f64();
    let mut s = summarise(
        c,
        &runs_path,
        planned,
        opts.shard.map(|(index, count)| Shard { index, count }),
    )?;
    s.jobs = opts.jobs.max(1);
    s.ran = writer.written;
    s.wall_time_s = wall;
    s.runs_per_s = writer.written as f64 / wall.max(1e-9);
    write_summary(dir, &s)?;
    Ok(s)
}

fn write_summary(dir: &Path, s: &CampaignSummary) -> Result<(), CampaignError> {
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(s).unwrap_or_default();
    std::fs::write(&p, text + "\n").map_err(io(&p))
}

/// The summary of the rows in `runs` (streamed: memory does not grow with rows).
fn summarise(
    c: &Campaign,
    runs: &Path,
    planned: u64,
    shard: Option<Shard>,
) -> Result<CampaignSummary, CampaignError> {
    let mut r = table::Reader::open(runs)?;
    let worst_by = c.spec.worst_metric();
    let col = |n: &str| r.names.iter().position(|c| c == n);
    let (pass_col, status_col, worst_col) = (col("pass"), col("status"), col(&worst_by));
    let columns = c.columns();
    let mut s = CampaignSummary {
        name: c.spec.name.clone(),
        campaign_file: c.file.display().to_string(),
        shard,
        planned,
        rows: 0,
        complete: false,
        passed: 0,
        pass_rate: 0.0,
        pass_rule: c.spec.pass.clone(),
        statuses: Default::default(),
        worst_by: worst_by.clone(),
        worst: Vec::new(),
        jobs: 0,
        ran: 0,
        wall_time_s: 0.0,
        runs_per_s: 0.0,
    };
    while let Some(row) = r.next_row()? {
        s.rows += 1;
        let cell = |i: Option<usize>| {
            i.and_then(|i| row.cells.get(i))
                .cloned()
                .unwrap_or_default()
        };
        s.passed += u64::from(cell(pass_col) == "true");
        let status = cell(status_col);
        let key = status.split(':').next().unwrap_or_default().to_string();
        *s.statuses.entry(key).or_insert(0) += 1;
        let value = cell(worst_col).parse::<f64>().ok();
        // Runs without the figure rank worst (they did not fly); then the largest.
        let rank = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
        if s.worst.len() < 10 || s.worst.last().is_some_and(|w| rank(value) > rank(w.value)) {
            s.worst.push(WorstRun {
                index: row.index,
                value,
                status,
                params: columns
                    .iter()
                    .enumerate()
                    .map(|(k, n)| (n.clone(), row.cells.get(2 + k).cloned().unwrap_or_default()))
                    .collect(),
            });
            s.worst.sort_by(|a, b| {
                rank(b.value)
                    .total_cmp(&rank(a.value))
                    .then(a.index.cmp(&b.index))
            });
            s.worst.truncate(10);
        }
    }
    s.complete = s.rows == planned;
    s.pass_rate = s.passed as f64 / (s.rows.max(1)) as f64;
    Ok(s)
}

/// Merge shard directories into `out`: the same `campaign.toml`, every shard of the set
/// once, rows merged by index (streamed). The merged `runs.csv` equals the one a single
/// machine writes.
pub fn merge(
    c: &Campaign,
    shards: &[PathBuf],
    out: &Path,
) -> Result<CampaignSummary, CampaignError> {
    let canon = canonical(c);
    let mut seen: Vec<Shard> = Vec::new();
    let mut readers = Vec::new();
    for d in shards {
        let spec = d.join("campaign.toml");
        let text = std::fs::read_to_string(&spec).map_err(io(&spec))?;
        if text != canon {
            return Err(CampaignError::Conflict(format!(
                "{}: another campaign than {} (campaign.toml differs)",
                spec.display(),
                c.file.display()
            )));
        }
        let sp = d.join("summary.json");
        let sum: CampaignSummary =
            serde_json::from_str(&std::fs::read_to_string(&sp).map_err(io(&sp))?)
                .map_err(|e| CampaignError::Conflict(format!("{}: {e}", sp.display())))?;
        let shard = sum.shard.unwrap_or(Shard { index: 0, count: 1 });
        if !sum.complete {
            return Err(CampaignError::Conflict(format!(
                "{}: shard {}/{} is incomplete ({} of {} rows): finish it with --resume",
                d.display(),
                shard.index,
                shard.count,
                sum.rows,
                sum.planned
            )));
        }
        if seen.contains(&shard) {
            return Err(CampaignError::Conflict(format!(
                "{}: shard {}/{} given twice",
                d.display(),
                shard.index,
                shard.count
            )));
        }
        seen.push(shard);
        readers.push(table::Reader::open(&d.join("runs.csv"))?);
    }
    let count = seen.first().map_or(1, |s| s.count);
    let missing: Vec<u64> = (0..count)
        .filter(|i| !seen.iter().any(|s| s.index == *i && s.count == count))
        .collect();
    if !missing.is_empty() || seen.iter().any(|s| s.count != count) {
        return Err(CampaignError::Conflict(format!(
            "shards of {count}: missing {missing:?} (or shards of another split given)"
        )));
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let runs_path = out.join("runs.csv");
    let f = std::fs::File::create(&runs_path).map_err(io(&runs_path))?;
    let mut w = std::io::BufWriter::new(f);
    use std::io::Write as _;
    let header = readers[0].header.clone();
    writeln!(w, "{header}").map_err(io(&runs_path))?;
    let mut heads: Vec<Option<table::ReadRow>> = Vec::new();
    for r in &mut readers {
        if r.header != header {
            return Err(CampaignError::Conflict(
                "the shards' runs.csv headers differ".into(),
            ));
        }
        heads.push(r.next_row()?);
    }
    let mut last: Option<u64> = None;
    while let Some(k) = (0..heads.len())
        .filter(|k| heads[*k].is_some())
        .min_by_key(|k| heads[*k].as_ref().map_or(u64::MAX, |r| r.index))
    {
        let Some(row) = heads[k].take() else { break };
        if last.is_some_and(|l| l >= row.index) {
            return Err(CampaignError::Conflict(format!(
                "run {} appears twice or out of order",
                row.index
            )));
        }
        last = Some(row.index);
        writeln!(w, "{}", row.line).map_err(io(&runs_path))?;
        heads[k] = readers[k].next_row()?;
    }
    w.flush().map_err(io(&runs_path))?;
    let spec_path = out.join("campaign.toml");
    std::fs::write(&spec_path, &canon).map_err(io(&spec_path))?;
    let s = summarise(c, &runs_path, c.total_runs(), None)?;
    write_summary(out, &s)?;
    Ok(s)
}
