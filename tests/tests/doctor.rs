//! `hil doctor`: every check reported with a verdict and advice, the timer test's
//! accounting (every wake-up counted, percentiles ordered), the machine facts in
//! `summary.json`, and the comparison with `cyclictest` (skipped where it is absent).
//! Nothing here passes or fails on how late this machine's timer is.

use hil_tests::*;

fn doctor_json(args: &[&str]) -> serde_json::Value {
    let mut a = vec!["doctor", "--json"];
    a.extend_from_slice(args);
    let o = run_hil(&a);
    // Exit 1 means a check failed (e.g. no SCHED_FIFO for this user); the report is
    // still complete.
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("hil doctor --json prints JSON")
}

#[test]
fn the_report_has_every_check_and_counts_every_wake_up() {
    let v = doctor_json(&["--seconds", "1", "--rate-hz", "1000"]);
    let names: Vec<&str> = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    for want in [
        "kernel",
        "kernel.preemption",
        "cpu.count",
        "cpu.isolated",
        "cpu.governor",
        "rights.sched_fifo",
        "rights.mlockall",
        "kernel.rt_throttling",
        "cpu.idle",
        "timer_slack",
        "shm.free",
        "shm.stale_runs",
        "tools.rerun",
        "tools.python_client",
        "timer",
    ] {
        assert!(names.contains(&want), "no check {want}: {names:?}");
    }
    for c in v["checks"].as_array().unwrap() {
        let verdict = c["verdict"].as_str().unwrap();
        assert!(["ok", "warn", "fail"].contains(&verdict), "{c}");
        if verdict != "ok" {
            assert!(
                !c["advice"].as_str().unwrap().is_empty(),
                "a {verdict} says what to do: {c}"
            );
        }
    }
    let t = &v["timer"];
    assert_eq!(t["wakeups"], 1000, "every wake-up of 1 s at 1 kHz: {t}");
    let f = |k: &str| t[k].as_f64().unwrap();
    assert!(
        f("min_us") <= f("p50_us") && f("p50_us") <= f("p99_us"),
        "{t}"
    );
    assert!(
        f("p99_us") <= f("p999_us") && f("p999_us") <= f("max_us"),
        "{t}"
    );
    assert!(t["over_budget"].as_u64().unwrap() <= 1000);
    assert_eq!(
        f("budget_us"),
        450.0,
        "half of the 900 us deadline budget at 1 kHz"
    );
    assert!(!v["machine"]["kernel"].as_str().unwrap().is_empty());
    let e = run_hil(&["doctor", "--rate-hz", "0"]);
    assert_eq!(e.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&e.stderr).contains("--rate-hz 0: allowed 1 to 100000"));
}

#[test]
fn results_say_which_machine_made_them() {
    let s = Scratch::new("machine");
    let out = s.join("sim");
    let o = run_hil(&["sim", "--no-record", "--set", "duration_s=1", "--out", &out]);
    assert!(o.status.success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{out}/summary.json")).unwrap())
            .unwrap();
    let m = &v["machine"];
    for k in ["kernel", "preemption", "cpu_model", "governor", "host"] {
        assert!(m[k].is_string(), "machine.{k}: {m}");
    }
    assert!(m["cpus"].as_u64().unwrap() >= 1);
    assert!(m["fifo_allowed"].is_boolean() && m["mlock_allowed"].is_boolean());
}

/// cyclictest and the doctor's timer test back to back, same rate, priority and core:
/// both count every wake-up; the figures are printed side by side (the README quotes
/// them). Their values are the machine's and are not asserted.
#[test]
fn the_timer_test_runs_beside_cyclictest() {
    if std::process::Command::new("cyclictest")
        .arg("--help")
        .output()
        .is_err()
    {
        eprintln!(
            "skipped: cyclictest is not installed (Debian package rt-tests; scripts/test.sh installs it as root)"
        );
        return;
    }
    let _g = pipeline_lock();
    let core = "0";
    let prio = "80";
    let c = std::process::Command::new("cyclictest")
        .args([
            "-q", "-m", "-t", "1", "-p", prio, "-a", core, "-i", "1000", "-l", "3000",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&c.stdout).into_owned();
    let field = |name: &str| -> f64 {
        text.split_whitespace()
            .skip_while(|w| *w != name)
            .nth(1)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("cyclictest printed no {name}: {text}"))
    };
    let (count, min, avg, max) = (field("C:"), field("Min:"), field("Avg:"), field("Max:"));
    assert_eq!(count, 3000.0, "cyclictest counted {count}: {text}");
    assert!(min <= avg && avg <= max, "{text}");
    // The doctor with the same rate, priority and core (a scenario override).
    let v = doctor_json(&[
        "--seconds",
        "3",
        "--rate-hz",
        "1000",
        "--set",
        &format!("pipeline.realtime.cores.plant={core}"),
        "--set",
        &format!("pipeline.realtime.fifo_priority.plant={prio}"),
    ]);
    let t = &v["timer"];
    assert_eq!(t["wakeups"], 3000);
    assert_eq!(
        (t["core"].as_u64(), t["fifo_priority"].as_u64()),
        (Some(0), Some(80))
    );
    eprintln!(
        "cyclictest: min {min} avg {avg} max {max} us | hil doctor: min {:.1} mean {:.1} p50 {:.1} p99 {:.1} max {:.1} us",
        t["min_us"].as_f64().unwrap(),
        t["mean_us"].as_f64().unwrap(),
        t["p50_us"].as_f64().unwrap(),
        t["p99_us"].as_f64().unwrap(),
        t["max_us"].as_f64().unwrap()
    );
}

/// `hil bench realtime ARGS --out OUT` in `s`'s iceoryx2 base, which must succeed; its
/// `bench.json`.
fn bench_realtime(s: &Scratch, out: &str, args: &[&str]) -> String {
    let ipc = s.ipc_base();
    let mut all = vec!["bench", "realtime"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out, "--ipc-base", &ipc]);
    let o = run_hil(&all);
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read_to_string(format!("{out}/bench.json")).unwrap()
}

/// `hil bench realtime`: cyclictest, the bare ring and the chain in turns (two slices each),
/// idle and under a CPU load it starts and stops, in one invocation; `bench.json` has a row of each
/// kind per load, every row counted, every miss of the chain attributed, and the load and
/// the ring's nodes are gone after. `--set` reaches every row (here: idle states left to
/// the kernel, so the chain holds no idle-latency request and bench.json says so).
/// The figures are the machine's and are not asserted.
#[test]
fn the_realtime_bench_puts_the_chain_beside_cyclictest_idle_and_loaded() {
    let _g = pipeline_lock();
    let s = Scratch::new("rtbench");
    let out = s.join("bench");
    let text = bench_realtime(
        &s,
        &out,
        &[
            "--seconds",
            "2",
            "--slices",
            "2",
            "--load",
            "none,cpu",
            "--set",
            "pipeline.realtime.cpu_idle=\"os\"",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["cpu_idle"], "os");
    // With "os" nothing keeps the cores polling, whatever the machine's cpuidle driver.
    assert_eq!(v["idle_spinners"], serde_json::json!([]));
    assert_eq!(v["set"][0], "pipeline.realtime.cpu_idle=\"os\"");
    // The built-in controller's chain wakes on the futex page, and so does the ring.
    assert_eq!(v["wait"], "futex");
    let rows = v["rows"].as_array().unwrap();
    let kinds: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["load"].as_str().unwrap().into(),
                r["kind"].as_str().unwrap().into(),
            )
        })
        .collect();
    let want = [
        ("none", "cyclictest"),
        ("none", "ring"),
        ("none", "chain"),
        ("cpu", "cyclictest"),
        ("cpu", "ring"),
        ("cpu", "chain"),
    ];
    assert_eq!(
        kinds,
        want.map(|(a, b)| (a.to_string(), b.to_string())).to_vec()
    );
    for r in rows {
        // cyclictest counts every wake-up; the chain's turnaround every frame that came
        // round (a miss can lose one: how many is the machine's, the accounting is the
        // run's own, asserted by the pipeline tests).
        // Two slices of a second each, in turns with the load's other rows: a row is both.
        assert_eq!(r["slices"], 2, "{r}");
        let n = r["samples"].as_u64().unwrap();
        if r["kind"] == "cyclictest" {
            assert_eq!(n, 2000, "{r}");
        } else {
            let runs = r["slice_runs"].as_array().unwrap();
            assert_eq!(runs.len(), 2, "{r}");
            assert_eq!(r["run"], runs[0], "{r}");
            assert_ne!(runs[0], runs[1], "{r}");
        }
        if r["kind"] == "ring" {
            let ring: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(r["run"].as_str().unwrap()).unwrap())
                    .unwrap();
            assert_eq!(ring["wait"], "futex", "{r}");
            // Every frame comes round or is a miss.
            let misses = (r["misses_per_10k"].as_f64().unwrap() * 2000.0 / 1e4).round() as u64;
            assert_eq!(n + misses, 2000, "{r}");
        } else if r["kind"] == "chain" {
            assert!(n > 0 && n <= 2000, "{r}");
        }
        let (p50, p99, max) = (
            r["p50_us"].as_f64().unwrap(),
            r["p99_us"].as_f64().unwrap(),
            r["max_us"].as_f64().unwrap(),
        );
        assert!(p50 <= p99 && p99 <= max, "{r}");
        // The histogram at 1 us holds every sample, ascending, and gives the row's p99.
        let h: Vec<(u64, u64)> = r["histogram_us"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| (b[0].as_u64().unwrap(), b[1].as_u64().unwrap()))
            .collect();
        assert_eq!(h.iter().map(|b| b.1).sum::<u64>(), n, "{r}");
        assert!(h.windows(2).all(|w| w[0].0 < w[1].0), "{r}");
        let rank = (n as f64 * 0.99).ceil() as u64;
        let mut seen = 0;
        let hist_p99 = h
            .iter()
            .find(|b| {
                seen += b.1;
                seen >= rank
            })
            .unwrap()
            .0 as f64;
        assert!(hist_p99 == p99, "p99 {hist_p99} vs {r}");
        if r["kind"] == "chain" {
            // Each stage's step time, pooled over the slices, for the work the ring skips.
            for st in ["plant", "sensor", "controller", "actuator"] {
                let (p50, p99) = (
                    r["compute_p50_us"][st].as_f64().unwrap(),
                    r["compute_p99_us"][st].as_f64().unwrap(),
                );
                assert!(p50 <= p99, "{st}: {r}");
            }
            assert!(
                r["compute_p50_us"]["controller"].as_f64().unwrap() > 0.0,
                "{r}"
            );
            assert_eq!(r["misses_attributed"], true, "{r}");
        } else {
            assert!(r.get("compute_p99_us").is_none(), "{r}");
        }
        if r["kind"] == "chain" {
            assert!(r["status"].is_string() && r["run"].is_string(), "{r}");
            assert!(r["wake_late_p99_us"].as_f64().is_some(), "{r}");
            let run = r["run"].as_str().unwrap();
            let plant: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(format!("{run}/proc/plant.json")).unwrap(),
            )
            .unwrap();
            assert!(
                plant["placement"]["cpu_dma_latency_us"].is_null(),
                "{plant}"
            );
        }
    }
    // The bench drew its histograms; `hil plot DIR` draws them again from bench.json.
    for f in [
        "histograms.png",
        "histograms.svg",
        "loads.png",
        "index.html",
    ] {
        assert!(
            std::path::Path::new(&format!("{out}/figures/{f}")).is_file(),
            "{f} not drawn"
        );
    }
    let again = s.join("again");
    let o = run_hil(&["plot", &out, "--format", "svg", "--out", &again]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["histograms.svg", "loads.svg", "index.html"] {
        assert!(
            std::path::Path::new(&format!("{again}/{f}")).is_file(),
            "hil plot: {f} not drawn"
        );
    }
    // A bench.json cut short is bad input, named.
    std::fs::write(format!("{out}/bench.json"), &text[..text.len() / 2]).unwrap();
    let o = run_hil(&["plot", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("bench.json"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let ring = std::process::Command::new("pgrep")
        .args(["-f", "bench ring-node"])
        .output()
        .unwrap();
    assert!(
        ring.stdout.is_empty(),
        "ring nodes still running: {}",
        String::from_utf8_lossy(&ring.stdout)
    );
    let left = std::process::Command::new("pgrep")
        .args(["-x", "stress-ng"])
        .output()
        .unwrap();
    assert!(
        left.stdout.is_empty(),
        "stress-ng still running: {}",
        String::from_utf8_lossy(&left.stdout)
    );
}

/// `pipeline.wait = "event"` reaches the bench's ring as it does the chain: its nodes wake
/// on iceoryx2 events (their result file says so, as bench.json does), and every frame of
/// the ring still comes round or is counted a miss. The figures are the machine's.
#[test]
fn the_realtime_bench_ring_wakes_as_the_chain_does() {
    let _g = pipeline_lock();
    let s = Scratch::new("rtbench-event");
    let out = s.join("bench");
    let text = bench_realtime(
        &s,
        &out,
        &[
            "--seconds",
            "1",
            "--slices",
            "1",
            "--load",
            "none",
            "--set",
            "pipeline.wait=\"event\"",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["wait"], "event");
    let rows = v["rows"].as_array().unwrap();
    let ring = rows.iter().find(|r| r["kind"] == "ring").unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ring["run"].as_str().unwrap()).unwrap())
            .unwrap();
    assert_eq!(file["wait"], "event", "{file}");
    let n = ring["samples"].as_u64().unwrap();
    let misses = (ring["misses_per_10k"].as_f64().unwrap() * 1000.0 / 1e4).round() as u64;
    assert_eq!(n + misses, 1000, "{ring}");
    let chain = rows.iter().find(|r| r["kind"] == "chain").unwrap();
    assert_eq!(chain["misses_attributed"], true, "{chain}");
}
