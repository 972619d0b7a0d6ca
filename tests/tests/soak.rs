//! Back-to-back runs leak nothing: no shared memory, no iceoryx2 files, no file
//! descriptors, no memory growth in the process that launches them. The default test runs
//! 10 short runs; `HIL_SOAK_RUNS=50 scripts/test.sh --test soak` runs the long soak.

use hil_tests::*;

fn count_dir(p: &str) -> usize {
    std::fs::read_dir(p).map_or(0, |rd| rd.count())
}

fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches(" kB").trim().parse().ok())
        .unwrap()
}

#[test]
fn back_to_back_runs_leak_nothing() {
    let _g = pipeline_lock();
    let runs: usize = std::env::var("HIL_SOAK_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    let s = Scratch::new("soak");
    // SAFETY: set before any thread of this test reads the environment.
    unsafe { std::env::set_var("HIL_BIN_DIR", bin_dir()) };
    let base = std::path::PathBuf::from(s.ipc_base());
    let mut scenario = scenario::builtin("case3").unwrap();
    scenario.duration_s = 0.5;
    let mut fds = Vec::new();
    let mut rss = Vec::new();
    for i in 0..runs {
        let dir = s.path.join(format!("r{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let cfg = dir.join("config.toml");
        std::fs::write(&cfg, scenario.to_toml()).unwrap();
        let rec = hil::recording::Recording {
            file: (i % 2 == 0).then(|| dir.join("run.rrd")),
            ..Default::default()
        };
        let r = hil::launcher::launch(&scenario, &cfg, &dir, &base, &rec).unwrap();
        assert_eq!(r.status, Status::Completed, "run {i}: {:?}", r.reason);
        assert!(r.leftovers.is_empty(), "run {i}: {:?}", r.leftovers);
        // The run's own segments (hil<run id>_*): other runs on the machine (another
        // checkout's tests, a user's run) come and go in /dev/shm meanwhile.
        let left = shm_files(r.run_id);
        assert!(left.is_empty(), "run {i}: /dev/shm keeps {left:?}");
        // Only the base's own clean-up lock stays.
        assert!(
            count_dir(&s.ipc_base()) <= 1,
            "run {i}: iceoryx2 files left in {}",
            s.ipc_base()
        );
        fds.push(count_dir("/proc/self/fd"));
        // Freed memory a thread's malloc arena still holds is not a leak: hand it back
        // first, so the figure is what the launcher keeps alive. (A run's 16 latency
        // histograms alone are ~6 MB; which arena last held them varies run to run.)
        // SAFETY: malloc_trim only releases free pages; no pointer is invalidated.
        unsafe { libc::malloc_trim(0) };
        rss.push(rss_kib());
        std::fs::remove_dir_all(&dir).unwrap();
    }
    eprintln!("descriptors per run: {fds:?}\nresident KiB per run: {rss:?}");
    // After a warm-up run, descriptors do not grow and memory stays flat.
    let fd0 = fds[1.min(runs - 1)];
    assert!(
        fds.iter().skip(1).all(|f| *f <= fd0),
        "file descriptors grew: {fds:?}"
    );
    let (r0, r1) = (rss[1.min(runs - 1)], *rss.last().unwrap());
    assert!(
        r1 <= r0 + 2 * 1024,
        "resident memory grew {r0} -> {r1} KiB over {runs} runs: {rss:?}"
    );
}
