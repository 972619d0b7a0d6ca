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
