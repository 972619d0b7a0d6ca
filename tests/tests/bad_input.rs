//! Bad input ends in one clear line naming the file, field and allowed range (or the
//! argument), exit code 2, and nothing started or written: broken configurations and bad
//! command lines, for `hil run` and `hil sim`.

use hil_tests::*;
use std::path::Path;

const BASE: &str = r#"name = "broken"
duration_s = 1.0
[flight]
vt_ft_s = 600.0
altitude_ft = 10000.0
[manoeuvre]
"#;

/// `(case, file text, what the one-line error must contain)`.
fn broken_configs() -> Vec<(&'static str, String, &'static str)> {
    let with = |extra: &str| format!("{BASE}{extra}\n");
    let replace = |from: &str, to: &str| BASE.replace(from, to);
    vec![
        (
            "unknown top-level field",
            format!("colour = 3\n{BASE}"),
            "unknown field `colour`",
        ),
        (
            "unknown nested field",
            with("[controller]\nk9 = 1.0"),
            "controller.k9",
        ),
        (
            "wrong type",
            replace("vt_ft_s = 600.0", "vt_ft_s = \"fast\""),
            "flight.vt_ft_s",
        ),
        (
            "missing field",
            replace("altitude_ft = 10000.0\n", ""),
            "altitude_ft",
        ),
        ("missing section", replace("[manoeuvre]\n", ""), "manoeuvre"),
        (
            "a flight condition with no trim",
            replace(
                "vt_ft_s = 600.0\naltitude_ft = 10000.0",
                "vt_ft_s = 160.0\naltitude_ft = 45000.0",
            ),
            "vt_ft_s = 160, altitude_ft = 45000: initial trim: no trim within the limits",
        ),
        (
            "negative duration",
            replace("duration_s = 1.0", "duration_s = -1.0"),
            "(0, 3600]",
        ),
        (
            "NaN",
            replace("duration_s = 1.0", "duration_s = nan"),
            "finite",
        ),
        (
            "infinity",
            replace("vt_ft_s = 600.0", "vt_ft_s = inf"),
            "flight.vt_ft_s",
        ),
        (
            "period not whole frames",
            with("[rates]\ncontroller_period_s = 0.0105"),
            "whole number of base frames",
        ),
        (
            "gain outside (-1, 1)",
            with("[controller]\nk1 = [0.9, 1.2, 0.9]"),
            "controller.k1[1]",
        ),
        (
            "gain on the open bound",
            with("[controller]\nk2 = [0.8, 0.8, 1.0]"),
            "(-1, 1)",
        ),
        (
            "zero neurons",
            with("[controller.nn1]\nneurons = 0"),
            "controller.nn1.neurons",
        ),
        (
            "negative noise",
            with("[sensor.noise_std]\nalpha_deg = -0.1"),
            "sensor.noise_std.alpha_deg",
        ),
        (
            "delay not whole frames",
            with("[actuator]\ndelay_s = 0.0505"),
            "actuator.delay_s",
        ),
        (
            "adaptation gain 2",
            with("[controller.nn2]\ngain_v = 2.0"),
            "controller.nn2.gain_v",
        ),
        (
            "damage factor above 1",
            with("[[damage]]\nat_s = 0.5\nrudder = 1.5"),
            "damage[0].rudder",
        ),
        (
            "command outside the tables",
            with("alpha = [{ at_s = 0.5, deg = 80.0 }]"),
            "[-10, 45]",
        ),
        (
            "xcg outside [0, 1]",
            replace("altitude_ft = 10000.0", "altitude_ft = 10000.0\nxcg = 2.0"),
            "flight.xcg",
        ),
        (
            "input scale length",
            with("[controller.nn1]\ninput_scale = [1.0, 2.0]"),
            "expected 10 values",
        ),
        (
            "covariance not positive definite",
            with(
                "[sensor.covariance]\nchannels = [\"alpha_deg\", \"q_deg_s\"]\nmatrix = [[1.0, 2.0], [2.0, 1.0]]",
            ),
            "positive definite",
        ),
        (
            "polling in real time",
            with("[pipeline]\nmode = \"realtime\"\nwait = \"poll\""),
            "pipeline.wait",
        ),
        (
            "FIFO priority 0",
            with("[pipeline.realtime]\nfifo_priority = { plant = 0 }"),
            "pipeline.realtime.fifo_priority.plant",
        ),
        ("empty file", String::new(), "empty"),
        (
            "not TOML",
            "this is = = not toml".to_string(),
            "broken.toml:1",
        ),
    ]
}

#[test]
fn broken_configurations_fail_at_load_with_file_field_and_range() {
    let s = Scratch::new("badcfg");
    let mut cases = broken_configs();
    cases.push((
        "file that does not exist",
        String::from("\u{0}missing"),
        "cannot read",
    ));
    cases.push((
        "unreadable file (a directory)",
        String::from("\u{0}dir"),
        "cannot read",
    ));
    assert!(cases.len() >= 20);
    for (what, text, needle) in &cases {
        let file = s.path.join("broken.toml");
        let _ = std::fs::remove_file(&file);
        let _ = std::fs::remove_dir_all(&file);
        match text.as_str() {
            "\u{0}missing" => {}
            "\u{0}dir" => std::fs::create_dir_all(&file).unwrap(),
            t => std::fs::write(&file, t).unwrap(),
        }
        for cmd in ["run", "sim"] {
            let out = s.join(&format!("out-{cmd}"));
            let o = run_hil(&[
                cmd,
                "--config",
                file.to_str().unwrap(),
                "--out",
                &out,
                "--ipc-base",
                &s.ipc_base(),
            ]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{what} ({cmd}): {err}");
            assert!(err.contains("broken.toml"), "{what}: names the file: {err}");
            assert!(err.contains(needle), "{what}: expected {needle:?} in {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
            assert!(!err.contains("panicked"), "{what}: {err}");
            assert!(
                !Path::new(&out).exists(),
                "{what}: nothing written before the config is valid"
            );
            assert!(o.stdout.is_empty(), "{what}: nothing started");
        }
    }
}

#[test]
fn bad_command_lines_are_usage_errors() {
    let s = Scratch::new("badcli");
    let out = s.join("o");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["run", "--scenario", "case9"],
            "[possible values: case1, case2, case3,",
        ),
        (
            vec!["run", "--scenario", "case1", "--config", "x.toml"],
            "cannot be used with",
        ),
        (
            vec!["run", "--record", "a.rrd", "--no-record"],
            "cannot be used with",
        ),
        (vec!["run", "--mode", "fast"], "invalid value 'fast'"),
        (
            vec!["run", "--duration", "0.0005", "--out", &out],
            "duration_s",
        ),
        (
            vec!["run", "--out", "/proc/forbidden/dir"],
            "--out: cannot create the output directory /proc/forbidden/dir",
        ),
        (vec!["sim", "--out", "/proc/forbidden/dir"], "--out"),
        (
            vec![
                "run",
                "--save-weights",
                "/nonexistent/dir/w.json",
                "--out",
                &out,
            ],
            "--save-weights (controller.save_weights) /nonexistent/dir/w.json: the directory /nonexistent/dir does not exist",
        ),
        (
            vec!["sim", "--save-weights", "/", "--out", &out],
            "--save-weights (controller.save_weights) /: is a directory",
        ),
    ];
    for (args, needle) in cases {
        let o = run_hil(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected {needle:?} in {err}"
        );
        assert!(!err.contains("panicked"));
    }
}
