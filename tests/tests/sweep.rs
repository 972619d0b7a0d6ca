//! Overrides and campaigns: `--set`, scenario bases, `hil sweep` (rows, replay of one run,
//! shards merged row for row, resume, Ctrl-C keeping every finished row) and bad campaign
//! files named with the field.

use hil_tests::*;
use std::process::Stdio;
use std::time::Duration;

fn ok(o: &std::process::Output) -> String {
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn usage_error(o: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// A grid (2 x 2), a random axis and 2 seeds: 16 runs of 2 s.
const SMALL: &str = r#"
name = "small"
base = "case1"
seed = 5
seeds = 2
draws = 2
metrics = ["alpha.rms_post_deg", "phi.max_deg", "diverged"]
pass = "alpha.rms_post_deg <= 0.05 and not diverged"
[set]
duration_s = 6.0
[[grid]]
path = "damage[0].elevator"
values = [0.3, 0.8]
[[grid]]
path = "controller.nn"
values = ["on", "off"]
[[random]]
path = "damage[0].at_s"
uniform = [2.0, 4.0]
"#;

fn write(s: &Scratch, name: &str, text: &str) -> String {
    let p = s.path.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn rows(dir: &str) -> Vec<String> {
    std::fs::read_to_string(format!("{dir}/runs.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(String::from)
        .collect()
}

fn index_of(row: &str) -> u64 {
    row.split(',').next().unwrap().parse().unwrap()
}

/// `--set` changes the run and `config.toml` says so; a bad one is exit 2 with the field
/// and the range; a file with a base states only what differs.
#[test]
fn overrides_and_bases_resolve_before_validation() {
    let s = Scratch::new("set");
    let out = s.join("a");
    ok(&run_hil(&[
        "sim",
        "--no-record",
        "--out",
        &out,
        "--set",
        "duration_s=2",
        "--set",
        "damage[0].elevator=0.25",
        "--set",
        "controller.nn=off",
    ]));
    let cfg = scenario::load(std::path::Path::new(&format!("{out}/config.toml"))).unwrap();
    assert_eq!(cfg.duration_s, 2.0);
    assert_eq!(cfg.damage[0].elevator, Some(0.25));
    assert_eq!(cfg.controller.nn, scenario::NnMode::Off);
    assert_eq!(sim_summary(&out).frames, 2000);
    let e = usage_error(&run_hil(&[
        "sim",
        "--no-record",
        "--out",
        &out,
        "--set",
        "actuator.delay_s=5",
    ]));
    assert!(
        e.contains("actuator.delay_s") && e.contains("allowed"),
        "{e}"
    );
    let e = usage_error(&run_hil(&[
        "run",
        "--out",
        &out,
        "--set",
        "damage[0].elevatr=0.5",
    ]));
    assert!(e.contains("unknown field `elevatr`"), "{e}");
    let f = write(
        &s,
        "late.toml",
        "base = \"case1\"\nname = \"late\"\nduration_s = 2.0\n[[damage]]\nat_s = 1.0\nrudder = 0.5\n",
    );
    let out = s.join("b");
    ok(&run_hil(&[
        "sim",
        "--no-record",
        "--config",
        &f,
        "--out",
        &out,
    ]));
    let cfg = scenario::load(std::path::Path::new(&format!("{out}/config.toml"))).unwrap();
    assert_eq!(
        (cfg.name.as_str(), cfg.damage.len(), cfg.damage[0].rudder),
        ("late", 1, Some(0.5))
    );
    assert_eq!(
        cfg.model_error,
        scenario::builtin("case1").unwrap().model_error
    );
}

/// Every run once, in index order; `--only` replays one with the printed `hil sim` line
/// to the same digest; shards merge into the same file byte for byte; --resume after a
/// cut file finishes it to the same bytes.
#[test]
fn a_campaign_runs_replays_shards_and_resumes_to_the_same_rows() {
    let s = Scratch::new("sweep");
    let camp = write(&s, "small.toml", SMALL);
    let whole = s.join("whole");
    let out = ok(&run_hil(&["sweep", &camp, "--out", &whole, "--jobs", "2"]));
    assert!(out.contains("16 of 16 rows"), "{out}");
    let all = rows(&whole);
    assert_eq!(
        all.iter().map(|r| index_of(r)).collect::<Vec<_>>(),
        (0..16).collect::<Vec<_>>()
    );
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{whole}/summary.json")).unwrap())
            .unwrap();
    assert_eq!(sum["rows"], 16);
    assert_eq!(sum["complete"], true);
    let passed = all.iter().filter(|r| r.contains(",true,")).count();
    assert_eq!(sum["passed"], passed as u64);
    assert!(
        passed > 0 && passed < 16,
        "the rule separates the runs: {passed}"
    );
    // Seeds differ within a point, draws are shared across grid points.
    let cells: Vec<Vec<&str>> = all.iter().map(|r| r.split(',').collect()).collect();
    assert_ne!(cells[0][1], cells[1][1]);
    assert_eq!(
        cells[0][4], cells[4][4],
        "the same draw at another grid point"
    );

    // One run alone, and the hil sim line it prints.
    let only = ok(&run_hil(&["sweep", &camp, "--only", "13"]));
    let row13 = only.lines().nth(1).unwrap();
    assert_eq!(row13, all[13]);
    let replay = only
        .lines()
        .find_map(|l| l.strip_prefix("replay: hil "))
        .unwrap();
    let mut args: Vec<String> = shell_words(replay);
    let rout = s.join("replay");
    args.extend(["--no-record".into(), "--out".into(), rout.clone()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&run_hil(&argv));
    assert!(all[13].contains(&sim_summary(&rout).trajectory_digest));

    // Three shards, merged.
    let mut shards = Vec::new();
    for i in 0..3 {
        let d = s.join(&format!("shard{i}"));
        ok(&run_hil(&[
            "sweep",
            &camp,
            "--shard",
            &format!("{i}/3"),
            "--out",
            &d,
            "--jobs",
            "1",
        ]));
        assert!(rows(&d).iter().all(|r| index_of(r) % 3 == i));
        shards.push(d);
    }
    let merged = s.join("merged");
    let mut argv = vec!["sweep", "merge", "--out", &merged];
    argv.extend(shards.iter().map(String::as_str));
    ok(&run_hil(&argv));
    assert_eq!(
        std::fs::read(format!("{merged}/runs.csv")).unwrap(),
        std::fs::read(format!("{whole}/runs.csv")).unwrap(),
        "merged shards equal the single-machine file"
    );
    let e = usage_error(&run_hil(&[
        "sweep",
        "merge",
        "--out",
        &s.join("m2"),
        &shards[0],
        &shards[2],
    ]));
    assert!(e.contains("missing [1]"), "{e}");

    // Maps of the campaign: the metric and the pass rate, networks on and off side by
    // side, read back with Pillow and Python's XML parser.
    ok(&run_hil(&[
        "plot",
        &whole,
        "--x",
        "damage[0].at_s",
        "--bins",
        "2",
        "--facet",
        "controller.nn",
    ]));
    let v = check_figures(&format!("{whole}/figures"));
    for f in ["map.png", "pass.png"] {
        assert_eq!(v[f]["format"], "PNG", "{f}: {}", v[f]);
        assert!(v[f]["colours"].as_u64().unwrap() > 20, "{f}");
    }
    let text: Vec<String> = v["map.svg"]["texts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().trim().to_string())
        .collect();
    for want in [
        "controller.nn = on",
        "controller.nn = off",
        "damage[0].elevator",
        "damage[0].at_s (2 bins)",
        "0.3",
        "0.8",
    ] {
        assert!(
            text.contains(&want.to_string()),
            "map.svg lacks {want:?}: {text:?}"
        );
    }
    assert_eq!(v["index.html"]["inlined_png"], 2);
    let e = usage_error(&run_hil(&["plot", &whole, "--x", "nonesuch"]));
    assert!(
        e.contains("no column `nonesuch`") && e.contains("damage[0].at_s"),
        "{e}"
    );

    // A run killed mid-write: a cut last line; --resume finishes the same file.
    let text = std::fs::read_to_string(format!("{whole}/runs.csv")).unwrap();
    let cut_at = text.match_indices('\n').nth(5).unwrap().0 + 20;
    let resumed = s.join("resumed");
    std::fs::create_dir_all(&resumed).unwrap();
    std::fs::copy(
        format!("{whole}/campaign.toml"),
        format!("{resumed}/campaign.toml"),
    )
    .unwrap();
    std::fs::write(format!("{resumed}/runs.csv"), &text[..cut_at]).unwrap();
    let e = usage_error(&run_hil(&["sweep", &camp, "--out", &resumed]));
    assert!(e.contains("--resume"), "{e}");
    let out = ok(&run_hil(&["sweep", &camp, "--out", &resumed, "--resume"]));
    assert!(
        out.contains("ran 11 "),
        "five whole rows kept, eleven to go: {out}"
    );
    assert_eq!(
        std::fs::read_to_string(format!("{resumed}/runs.csv")).unwrap(),
        text
    );
}

/// Split a printed command line (single quotes only, as `hil sweep --only` quotes).
fn shell_words(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut any = false;
    for c in s.chars() {
        match c {
            '\'' => {
                quoted = !quoted;
                any = true;
            }
            ' ' if !quoted => {
                if any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            c => {
                cur.push(c);
                any = true;
            }
        }
    }
    if any {
        out.push(cur);
    }
    out
}

/// Ctrl-C: the runs under way finish, every finished row is kept in order, and --resume
/// completes the campaign to the same rows as an uninterrupted one.
#[test]
fn ctrl_c_keeps_every_finished_row() {
    let s = Scratch::new("sweep-int");
    let camp = write(&s, "mc.toml", &SMALL.replace("draws = 2", "draws = 40"));
    let dir = s.join("int");
    let mut h = hil()
        .args(["sweep", &camp, "--out", &dir, "--jobs", "2"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Let some rows land (each run is ~25 ms of 6 s flight), then interrupt.
    let csv = format!("{dir}/runs.csv");
    let t = std::time::Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 20 {
        assert!(t.elapsed() < Duration::from_secs(60), "no rows");
        std::thread::sleep(Duration::from_millis(10));
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(h.id() as i32, libc::SIGINT) };
    let (st, _) = wait_exit(&mut h, Duration::from_secs(20));
    let mut err = String::new();
    std::io::Read::read_to_string(h.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(
        err.contains("interrupted:") && err.contains("--resume"),
        "{err}"
    );
    let kept = rows(&dir);
    let n = kept.len() as u64;
    assert!((19..320).contains(&n), "{n}");
    assert_eq!(
        kept.iter().map(|r| index_of(r)).collect::<Vec<_>>(),
        (0..n).collect::<Vec<_>>()
    );
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}/summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        (sum["rows"].as_u64(), sum["complete"].as_bool()),
        (Some(n), Some(false))
    );
    ok(&run_hil(&["sweep", &camp, "--out", &dir, "--resume"]));
    let whole = s.join("whole");
    ok(&run_hil(&["sweep", &camp, "--out", &whole]));
    assert_eq!(rows(&dir), rows(&whole));
}

/// Bad campaign files: exit 2 naming the file and the field, before any run.
#[test]
fn bad_campaigns_name_the_field() {
    let s = Scratch::new("sweep-bad");
    for (name, text, want) in [
        (
            "metric",
            SMALL.replace("\"phi.max_deg\"", "\"phi.maxx\""),
            "field `metrics[1]`: unknown metric `phi.maxx`",
        ),
        (
            "grid",
            SMALL.replace("[0.3, 0.8]", "[0.3, 1.8]"),
            "grid[0] value 1.8",
        ),
        (
            "rule",
            SMALL.replace("<= 0.05 and", "<= 0.05 und"),
            "field `pass`",
        ),
        (
            "draws",
            SMALL.replace("draws = 2", "draws = 0"),
            "field `draws`",
        ),
        ("unknown", format!("{SMALL}\nbogus = 1\n"), "bogus"),
        (
            "save_weights",
            SMALL.replace(
                "[set]\n",
                "[set]\n\"controller.save_weights\" = \"w.json\"\n",
            ),
            "field `controller.save_weights`: saves the networks' weights",
        ),
        (
            "save_weights_axis",
            format!("{SMALL}[[grid]]\npath = \"controller.save_weights\"\nvalues = [\"a.json\"]\n"),
            "field `grid[2].path`: a campaign cannot save weights",
        ),
        (
            "base",
            SMALL.replace("base = \"case1\"", "base = \"nope.toml\""),
            "nope.toml",
        ),
    ] {
        let f = write(&s, &format!("{name}.toml"), &text);
        let e = usage_error(&run_hil(&["sweep", &f, "--out", &s.join(name)]));
        assert!(e.contains(&f) || name == "base", "{name}: {e}");
        assert!(e.contains(want), "{name}: wanted {want:?} in {e}");
        assert!(
            !std::path::Path::new(&s.join(name)).exists(),
            "{name}: nothing ran"
        );
    }
    let e = usage_error(&run_hil(&[
        "sweep",
        &write(&s, "ok.toml", SMALL),
        "--shard",
        "3/3",
    ]));
    assert!(e.contains("'3/3' for '--shard"), "{e}");
}
