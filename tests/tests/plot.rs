//! `hil plot`: every figure of a `hil sim` and a `hil run` directory, read back with
//! decoders independent of the Rust side (Pillow for PNG, Python's XML parser for SVG);
//! bad run directories refused with the file named; an aborted run plots up to where it
//! stopped.

use hil_tests::*;
use std::process::{Command, Stdio};
use std::time::Duration;

fn names(v: &serde_json::Value) -> Vec<String> {
    let mut n: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    n.sort();
    n
}

/// A PNG of `w` x `h` pixels with more than a few colours (drawn, not blank).
fn assert_png(v: &serde_json::Value, file: &str, w: u64, h: u64) {
    let f = &v[file];
    assert_eq!(f["format"], "PNG", "{file}: {f}");
    assert_eq!(
        (f["width"].as_u64(), f["height"].as_u64()),
        (Some(w), Some(h)),
        "{file}"
    );
    assert!(f["colours"].as_u64().unwrap() > 50, "{file}: {f}");
}

/// The SVG's text, trimmed.
fn svg_text(v: &serde_json::Value, file: &str) -> Vec<String> {
    assert_eq!(v[file]["root"], "svg", "{file}: {}", v[file]);
    v[file]["texts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().trim().to_string())
        .collect()
}

fn short_config(s: &Scratch, name: &str, duration_s: f64) -> String {
    let mut sc = scenario::builtin("case1").unwrap();
    sc.duration_s = duration_s;
    let path = s.path.join(format!("{name}.toml"));
    std::fs::write(&path, sc.to_toml()).unwrap();
    path.display().to_string()
}

/// `hil sim --plot --compare-baseline`: tracking, surfaces and networks, each as PNG and
/// SVG, the baseline overlaid and named; no latency figure (sim is not timed).
#[test]
fn sim_figures_decode_and_name_every_run() {
    let s = Scratch::new("plot-sim");
    let cfg = short_config(&s, "short", 6.0);
    let out = s.join("sim");
    let o = run_hil(&[
        "sim",
        "--config",
        &cfg,
        "--no-record",
        "--compare-baseline",
        "--plot",
        "--out",
        &out,
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("figure left out: latency"), "{stdout}");
    let v = check_figures(&format!("{out}/figures"));
    assert_eq!(
        names(&v),
        [
            "index.html",
            "nn.png",
            "nn.svg",
            "surfaces.png",
            "surfaces.svg",
            "tracking.png",
            "tracking.svg"
        ]
    );
    // Three panels of 280 px under a 40 px title.
    for f in ["tracking.png", "surfaces.png", "nn.png"] {
        assert_png(&v, f, 1200, 880);
    }
    // Both runs drawn: the first palette colour and the second.
    assert_eq!(v["tracking.png"]["palette"]["blue"], true);
    assert_eq!(v["tracking.png"]["palette"]["orange"], true);
    let text = svg_text(&v, "tracking.svg");
    for want in [
        format!("{out} (Shin & Kim, networks on)"),
        format!("{out}/baseline (Shin & Kim, networks off)"),
        "alpha [deg]".to_string(),
        "time [s]".to_string(),
        "command".to_string(),
        "filtered reference".to_string(),
    ] {
        assert!(
            text.contains(&want),
            "tracking.svg lacks {want:?}: {text:?}"
        );
    }
    assert!(
        text.iter().any(|t| t.starts_with("damage: elevator 50%")),
        "{text:?}"
    );
    let surfaces = svg_text(&v, "surfaces.svg");
    assert!(
        surfaces.contains(&"limit -25 / +25 deg".to_string()),
        "{surfaces:?}"
    );
    assert!(svg_text(&v, "nn.svg").contains(&"|V1|".to_string()));
    assert_eq!(v["index.html"]["inlined_png"], 3);
    assert_eq!(v["index.html"]["external_refs"], 0);
}

/// `hil run` in lockstep and `hil plot` with one format: the latency figure has its two
/// distributions and the p99 timeline, and no miss timeline (lockstep has no deadline).
#[test]
fn run_figures_include_latency() {
    let _g = pipeline_lock();
    let s = Scratch::new("plot-run");
    let out = s.join("lockstep");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--duration",
        "4",
        "--no-record",
        "--out",
        &out,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let figs = s.join("figs");
    let o = run_hil(&["plot", &out, "--out", &figs, "--format", "svg"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = check_figures(&figs);
    assert_eq!(
        names(&v),
        [
            "index.html",
            "latency.svg",
            "nn.svg",
            "surfaces.svg",
            "tracking.svg"
        ]
    );
    assert_eq!(v["latency.svg"]["height"], "940");
    let text = svg_text(&v, "latency.svg");
    for want in [
        "turnaround",
        "compute_controller",
        "p99 per second",
        "99%",
        "latency [us]",
    ] {
        assert!(
            text.contains(&want.to_string()),
            "latency.svg lacks {want:?}"
        );
    }
    assert!(!text.iter().any(|t| t.starts_with("deadline misses")));
    assert_eq!(v["index.html"]["inlined_svg"], 4);
}

/// A real-time run killed mid-flight: `hil plot` draws it up to where it stopped, says it
/// was aborted, and has the deadline-miss timeline.
#[test]
fn an_aborted_run_plots_up_to_where_it_stopped() {
    let _g = pipeline_lock();
    let s = Scratch::new("plot-abort");
    let out = s.join("rt");
    let mut h = hil()
        .args([
            "run",
            "--scenario",
            "case1",
            "--mode",
            "realtime",
            "--duration",
            "20",
            "--no-record",
            "--out",
            &out,
            "--ipc-base",
            &s.ipc_base(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = wait_for_process(&mut h, "sensor-proc", &out);
    wait_until_flying(&mut h, &out);
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: signalling a process of our own run by pid.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let (st, _) = wait_exit(&mut h, Duration::from_secs(10));
    assert!(!st.success());
    let run = summary(&out);
    assert_eq!(run.status, Status::Aborted);
    assert!(run.frames > 0 && run.frames < 20_000, "{}", run.frames);
    let o = run_hil(&["plot", &out, "--format", "png"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = check_figures(&format!("{out}/figures"));
    // Two distributions, the p99 timeline and the misses timeline.
    assert_png(&v, "latency.png", 1200, 1240);
    assert_png(&v, "tracking.png", 1200, 880);
    let o = run_hil(&["plot", &out, "--format", "svg", "--out", &s.join("svg")]);
    assert!(o.status.success());
    let v = check_figures(&s.join("svg"));
    let text = svg_text(&v, "tracking.svg");
    assert!(
        text.iter().any(|t| t.contains("aborted at")),
        "the title says the run stopped: {text:?}"
    );
    let latency = svg_text(&v, "latency.svg");
    assert!(
        latency.iter().any(|t| t.starts_with("deadline misses of")),
        "{latency:?}"
    );
}

fn copy_dir(from: &str, to: &str) {
    let o = Command::new("cp").args(["-r", from, to]).output().unwrap();
    assert!(o.status.success());
}

/// Exit 2 and one line naming the file (never a panic) for each way a run directory can
/// be broken.
#[test]
fn a_broken_run_directory_is_named() {
    let _g = pipeline_lock();
    let s = Scratch::new("plot-bad");
    let good = s.join("good");
    let o = run_hil(&[
        "run",
        "--scenario",
        "case1",
        "--duration",
        "2",
        "--no-record",
        "--out",
        &good,
        "--ipc-base",
        &s.ipc_base(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        run_hil(&["plot", &good, "--format", "png"])
            .status
            .success()
    );
    let cut = |file: &str, keep: &dyn Fn(&str) -> String| {
        let text = std::fs::read_to_string(file).unwrap();
        std::fs::write(file, keep(&text)).unwrap();
    };
    type Break = Box<dyn Fn(&str)>;
    let cases: Vec<(&str, Break, &str)> = vec![
        (
            "no-summary",
            Box::new(|d: &str| std::fs::remove_file(format!("{d}/summary.json")).unwrap()),
            "summary.json: missing",
        ),
        (
            "cut-summary",
            Box::new(move |d: &str| {
                // At a line's end, so the cut falls between values (mid-number the
                // parser says "invalid number" instead, by where the half falls).
                cut(&format!("{d}/summary.json"), &|t| {
                    let half = &t[..t.len() / 2];
                    half[..half.rfind('\n').unwrap_or(half.len())].to_string()
                })
            }),
            "summary.json: EOF while parsing",
        ),
        (
            "cut-csv-mid-line",
            Box::new(move |d: &str| {
                cut(&format!("{d}/trajectory.csv"), &|t| {
                    t[..t.len() - 30].to_string()
                })
            }),
            "trajectory.csv: line 2001: the last row has no line end",
        ),
        (
            "cut-csv-at-line",
            Box::new(move |d: &str| {
                cut(&format!("{d}/trajectory.csv"), &|t| {
                    let lines: Vec<&str> = t.lines().take(1001).collect();
                    lines.join("\n") + "\n"
                })
            }),
            "trajectory.csv: line 1002: 1000 rows, summary.json says the run made 2000 frames",
        ),
        (
            "no-config",
            Box::new(|d: &str| std::fs::remove_file(format!("{d}/config.toml")).unwrap()),
            "config.toml: missing",
        ),
        (
            "no-log",
            Box::new(|d: &str| {
                std::fs::remove_file(format!("{d}/latency/turnaround.hlog")).unwrap()
            }),
            "latency/turnaround.hlog: missing",
        ),
        (
            "cut-log",
            Box::new(move |d: &str| {
                cut(&format!("{d}/latency/turnaround.hlog"), &|t| {
                    t[..t.len() - 40].to_string()
                })
            }),
            "latency/turnaround.hlog: line",
        ),
    ];
    for (name, break_it, want) in cases {
        let d = s.join(name);
        copy_dir(&good, &d);
        break_it(&d);
        let o = run_hil(&["plot", &d]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(want), "{name}: wanted {want:?} in {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
    }
    let o = run_hil(&["plot", &s.join("nowhere")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere/config.toml: missing"));
}

/// `hil plot --seed DIR`: the seed's Fig. 2 to 5, each (a) tracking and (b) surfaces, with
/// the scenarios' own and with the F-16's actuators, from runs it simulates itself: they
/// are the runs `hil sim` gives (same digests, delay_50ms with the preset that of the
/// built-in delay_50ms_f16_act under the seed's law), and every figure decodes with the seed's labels.
#[test]
fn the_seed_figures_are_drawn_from_the_runs_they_name() {
    let s = Scratch::new("plot-seed");
    let dir = s.join("seed");
    let o = run_hil(&["plot", "--seed", &dir, "--format", "both"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let runs = std::path::Path::new(&dir).join("runs");
    let case1 = sim_summary(&runs.join("case1").display().to_string());
    assert_eq!(case1.trajectory_digest, sim_digest(&s, "case1"));
    let f16 = runs.join("case1_f16_act").display().to_string();
    let config = std::fs::read_to_string(format!("{f16}/config.toml")).unwrap();
    let sc = scenario::parse(&config, std::path::Path::new("config.toml")).unwrap();
    assert!(sc.actuator.dynamics, "{config}");
    assert_eq!(sc.actuator.surfaces()[0].rate_limit_deg_s, Some(60.0));
    assert_ne!(sim_summary(&f16).trajectory_digest, case1.trajectory_digest);
    let d50 = runs.join("delay_50ms_f16_act").display().to_string();
    // It diverges (hil sim exits 1): the digest is of the frames up to there.
    let own = s.join("d50");
    // The seed's figures fly the seed's law; the built-in scenario's own law is INDI.
    run_hil(&[
        "sim",
        "--scenario",
        "delay_50ms_f16_act",
        "--set",
        "controller.law=\"shin_kim\"",
        "--no-record",
        "--out",
        &own,
    ]);
    let (seeded, built_in) = (sim_summary(&d50), sim_summary(&own));
    assert!(built_in.diverged);
    assert_eq!(seeded.trajectory_digest, built_in.trajectory_digest);
    let figures = std::path::Path::new(&dir).join("figures");
    let v = check_figures(&figures.display().to_string());
    let mut want = Vec::new();
    for fig in ["fig2", "fig3", "fig4", "fig5"] {
        for part in ["a", "b"] {
            for variant in ["scenario", "f16_act"] {
                for ext in ["png", "svg"] {
                    want.push(format!("{fig}{part}_{variant}.{ext}"));
                }
            }
        }
    }
    want.push("index.html".into());
    want.sort();
    assert_eq!(names(&v), want);
    assert_eq!(v["index.html"]["inlined_png"], 16, "{}", v["index.html"]);
    let legend = svg_text(&v, "fig2a_scenario.svg");
    for label in ["Case I", "Case II", "Case III"] {
        assert!(
            legend.iter().any(|t| t.starts_with(&format!("{label} ("))),
            "{label}: {legend:?}"
        );
    }
    assert!(
        svg_text(&v, "fig4b_f16_act.svg")
            .iter()
            .any(|t| t == "Fig. 4b, 50 and 100 ms of delay: the surfaces; F-16 actuators (first order 20.2 rad/s, 60 / 80 / 120 deg/s)"),
        "{:?}",
        svg_text(&v, "fig4b_f16_act.svg")
    );
}
