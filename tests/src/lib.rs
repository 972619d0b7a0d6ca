//! Helpers for the integration tests: find the built binaries, run `hil`, read what a run
//! wrote, and look for what a run left in shared memory.
//!
//! The binaries are the ones `cargo build --release` built (scripts/test.sh runs it before
//! `cargo test --release`, so a test never starts a stale one).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

/// Directory of the built binaries (this test executable lives in its `deps/`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile directory");
    for b in [
        "hil",
        "plant-proc",
        "sensor-proc",
        "controller-proc",
        "actuator-proc",
        "link-proc",
    ] {
        assert!(
            dir.join(b).is_file(),
            "{b} not built in {}: run `cargo build --release` (or scripts/test.sh)",
            dir.display()
        );
    }
    dir.to_owned()
}

/// The `hil` command.
pub fn hil() -> Command {
    Command::new(bin_dir().join("hil"))
}

/// Run `hil` with arguments and wait.
pub fn run_hil(args: &[&str]) -> Output {
    hil().args(args).output().expect("run hil")
}

/// A scratch directory removed on drop, with its own iceoryx2 base.
pub struct Scratch {
    /// The directory.
    pub path: PathBuf,
    /// The iceoryx2 base: short, whatever the tag (iceoryx2's socket paths limit a base
    /// to 34 characters, 31 for a controller host's domain).
    ipc: PathBuf,
}

impl Scratch {
    /// A fresh directory named after `tag`.
    pub fn new(tag: &str) -> Self {
        let path = std::env::temp_dir().join(format!("hil-it-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).expect("scratch dir");
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let ipc = PathBuf::from(format!("/tmp/hil-i{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&ipc);
        Self { path, ipc }
    }

    /// A subdirectory path (not created).
    pub fn join(&self, p: &str) -> String {
        self.path.join(p).display().to_string()
    }

    /// The iceoryx2 base directory for runs of this test.
    pub fn ipc_base(&self) -> String {
        self.ipc.display().to_string()
    }
}

impl Drop for Scratch {
    /// A failing test keeps its run directories (the evidence of a rare race) and says
    /// where; its shared-memory files go either way.
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failed test's runs in {}", self.path.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.path);
        }
        let _ = std::fs::remove_dir_all(&self.ipc);
    }
}

pub use hil::launcher::Status;
pub use hil::summary::{RunMode, RunSummary, SimSummary, Verdict};
pub use runtime::Process;

/// `summary.json` of a `hil run` directory, as the launcher's own type.
pub fn summary(dir: &str) -> RunSummary {
    hil::summary::read(&Path::new(dir).join("summary.json")).unwrap_or_else(|e| panic!("{e}"))
}

/// Why the run in `dir` did not pass, from its `summary.json`: what a failed assertion
/// on a run's exit status should print (the launcher's stdout is not kept by the tests).
pub fn why_failed(dir: &str) -> String {
    let path = Path::new(dir).join("summary.json");
    match hil::summary::read::<RunSummary>(&path) {
        Ok(v) => format!(
            "status {:?} ({}), frames {}, verdict {:?} ({} misses, budget {}), file errors {:?}, warnings {:?}, processes {:?}",
            v.status,
            v.reason.as_deref().unwrap_or("-"),
            v.frames,
            v.deadline.verdict,
            v.deadline.misses,
            v.deadline.budget,
            v.file_errors,
            v.warnings,
            v.processes
                .iter()
                .map(|(p, i)| (p, i.exit.clone()))
                .collect::<Vec<_>>()
        ),
        Err(e) => format!("{}: {e}", path.display()),
    }
}

/// `summary.json` of a `hil sim` directory, as its own type.
pub fn sim_summary(dir: &str) -> SimSummary {
    hil::summary::read(&Path::new(dir).join("summary.json")).unwrap_or_else(|e| panic!("{e}"))
}

/// Files of run `run_id` (its 16 hex digits, `r` before them for a controller host's) in
/// /dev/shm.
pub fn shm_files(run_id: impl std::fmt::Display) -> Vec<String> {
    let prefix = format!("hil{run_id}_");
    std::fs::read_dir("/dev/shm")
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Pid of the running `<name>` process whose command line mentions `marker`.
pub fn find_process(name: &str, marker: &str) -> Option<i32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let parts: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|s| String::from_utf8_lossy(s).into_owned())
            .collect();
        let is_it = parts
            .first()
            .is_some_and(|p| p.ends_with(&format!("/{name}")));
        if is_it && parts.iter().any(|p| p.contains(marker)) {
            return Some(pid);
        }
    }
    None
}

/// The processes started by `hil run` share two cores: tests that run the pipeline take
/// this lock so they do not slow each other into timeouts.
pub fn pipeline_lock() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The Python with rerun-sdk 0.36.3 and hdrhistogram that `scripts/test.sh` sets up.
pub fn python() -> String {
    std::env::var("HIL_PYTHON").unwrap_or_else(|_| {
        panic!(
            "HIL_PYTHON is not set: run the tests with scripts/test.sh, which installs rerun-sdk==0.36.3 \
             and hdrhistogram into a venv and points HIL_PYTHON at it"
        )
    })
}

/// A script of the repository's `scripts/` folder.
pub fn script(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("scripts")
        .join(name)
        .display()
        .to_string()
}

/// Run `scripts/check_recording.py` on a run directory; panics with its message on failure.
pub fn check_recording(run_dir: &str, flags: &[&str]) -> serde_json::Value {
    let out = Command::new(python())
        .arg(script("check_recording.py"))
        .arg(run_dir)
        .args(flags)
        .output()
        .expect("run check_recording.py");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check_recording.py {run_dir}: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(text.trim()).expect("check_recording.py prints JSON")
}

/// Run `scripts/check_figures.py` on a figures directory (PNGs decoded with Pillow, SVGs
/// parsed as XML); panics with its message when a file does not decode.
pub fn check_figures(dir: &str) -> serde_json::Value {
    let out = Command::new(python())
        .arg(script("check_figures.py"))
        .arg(dir)
        .output()
        .expect("run check_figures.py");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check_figures.py {dir}: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(text.trim()).expect("check_figures.py prints JSON")
}

/// `hil sim ARGS` into `s/<tag>` with the scratch's iceoryx2 base, which must succeed; the
/// output directory.
pub fn sim_in(s: &Scratch, tag: &str, args: &[&str]) -> String {
    let out = s.join(tag);
    let base = s.ipc_base();
    let mut all = vec!["sim"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", &out, "--ipc-base", &base]);
    let o = run_hil(&all);
    assert!(
        o.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// The trajectory digest `hil sim` gives for a built-in scenario (no recording).
pub fn sim_digest(s: &Scratch, scenario: &str) -> String {
    let out = sim_in(
        s,
        &format!("sim-{scenario}"),
        &["--scenario", scenario, "--no-record"],
    );
    sim_summary(&out).trajectory_digest
}

/// A run left nothing behind: no leftover files reported, nothing in /dev/shm.
pub fn assert_clean(run: &RunSummary) {
    assert!(run.leftover_files.is_empty(), "{:?}", run.leftover_files);
    let shm = shm_files(run.run_id);
    assert!(shm.is_empty(), "{shm:?}");
}

/// Start `hil` with `args` in the background (stdout discarded).
pub fn spawn_hil(args: &[&str]) -> std::process::Child {
    hil()
        .args(args)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("start hil")
}

/// Wait until `hil` (`run`) has started the process `binary` of the run writing to `out`;
/// its pid. Panics if `hil` ends first.
pub fn wait_for_process(run: &mut std::process::Child, binary: &str, out: &str) -> i32 {
    loop {
        if let Some(p) = find_process(binary, out) {
            return p;
        }
        assert!(
            run.try_wait().expect("poll hil").is_none(),
            "hil ended before {binary} started"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Wait for `hil` to end, at most `limit`; its status and how long it took.
pub fn wait_exit(
    h: &mut std::process::Child,
    limit: std::time::Duration,
) -> (std::process::ExitStatus, std::time::Duration) {
    let t = std::time::Instant::now();
    loop {
        if let Some(st) = h.try_wait().expect("poll hil") {
            return (st, t.elapsed());
        }
        assert!(t.elapsed() < limit, "hil still running after {limit:?}");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// A 0.5 s lockstep case1 run without a recording into `s/<tag>`, which must succeed; its
/// summary.
pub fn short_lockstep_run(s: &Scratch, tag: &str) -> RunSummary {
    let out = s.join(tag);
    let o = run_hil(&[
        "run",
        "--duration",
        "0.5",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(
        o.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    summary(&out)
}

/// A short run after a failure starts and completes cleanly.
pub fn next_run_is_clean(s: &Scratch, tag: &str) {
    let out = s.join(tag);
    let o = run_hil(&[
        "run",
        "--scenario",
        "case3",
        "--duration",
        "1",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(
        o.status.success(),
        "{tag}: the next run did not start cleanly: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_clean(&summary(&out));
}

/// Every deadline miss of a real-time run is counted once and explained by a cause. Tests
/// that need a real-time run to finish give it an explicit miss budget and assert this
/// accounting, never that the machine was quiet enough for zero misses.
pub fn assert_misses_explained(run: &RunSummary) {
    let causes: u64 = run.deadline.causes.values().sum();
    assert_eq!(
        causes, run.deadline.misses,
        "every miss explained: {:?}",
        run.deadline.causes
    );
}

/// Every measurement of a run adds up: each has an accounting row whose measured samples
/// plus its explained missing ones make the samples expected, with nothing unexplained.
/// `expected` names measurements and the samples the test knows they must expect (one per
/// frame, per controller frame). A late frame can change what is measured, never the sum:
/// tests assert this, not an exact count.
pub fn assert_accounted(run: &RunSummary, expected: &[(&str, u64)]) {
    for name in run.latency_ns.keys() {
        assert!(
            run.accounting.contains_key(name),
            "{name} is measured but not accounted for: {:?}",
            run.accounting.keys()
        );
    }
    // What the accounting was made from, for a failure to be read without the run.
    let context = || {
        let reports: Vec<String> = run
            .processes
            .iter()
            .map(|(p, i)| {
                let frames = i.report.as_ref().map(|r| r.frames);
                let exit = i
                    .exit
                    .as_ref()
                    .map(|e| (e.exit_code, e.signal.clone(), e.stopped_by_launcher));
                format!("{p}: report frames {frames:?}, exit {exit:?}")
            })
            .collect();
        format!(
            "status {:?} ({:?}), frames {}, monitor frames seen {} dropped {}, samples {:?}, {}",
            run.status,
            run.reason,
            run.frames,
            run.monitor.frames_seen,
            run.monitor.frames_dropped,
            run.monitor.samples_per_topic,
            reports.join("; ")
        )
    };
    for (name, a) in &run.accounting {
        let missing: u64 = a.missing.values().sum();
        assert!(
            a.unexplained == 0 && a.measured + missing == a.expected,
            "{name}: {a:?}; {}",
            context()
        );
        assert_eq!(a.measured, latency_count(run, name), "{name}");
    }
    for (name, n) in expected {
        let a = run
            .accounting
            .get(*name)
            .unwrap_or_else(|| panic!("{name} has no accounting: {:?}", run.accounting.keys()));
        assert_eq!(a.expected, *n, "{name}: {a:?}");
    }
}

/// A run's misses of one cause.
pub fn misses_by(run: &RunSummary, cause: hil::summary::MissCause) -> u64 {
    run.deadline.causes.get(&cause).copied().unwrap_or(0)
}

/// A run's latency count of one measurement (0 when it has none).
pub fn latency_count(run: &RunSummary, measurement: &str) -> u64 {
    run.latency_ns.get(measurement).map_or(0, |p| p.count)
}

/// The report a process of the run left.
pub fn report(run: &RunSummary, p: Process) -> &runtime::Report {
    run.processes[&p]
        .report
        .as_ref()
        .unwrap_or_else(|| panic!("{p} wrote no report"))
}

/// Busy loops at the default policy, one per core, for as long as the value lives.
pub struct Load(Vec<std::process::Child>);

impl Load {
    /// One busy loop on every core.
    pub fn every_core() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        Load(
            (0..cores)
                .map(|_| {
                    Command::new("sh")
                        .args(["-c", "while :; do :; done"])
                        .spawn()
                        .expect("start a busy loop")
                })
                .collect(),
        )
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Wait until the run writing to `out` is flying: the launcher has rebuilt its first frames
/// and `trajectory.csv` has data (it is written as frames arrive). Panics if `hil` ends first.
pub fn wait_until_flying(run: &mut std::process::Child, out: &str) {
    let csv = Path::new(out).join("trajectory.csv");
    loop {
        if std::fs::metadata(&csv).is_ok_and(|m| m.len() > 0) {
            return;
        }
        assert!(
            run.try_wait().expect("poll hil").is_none(),
            "hil ended before its first frames"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}
