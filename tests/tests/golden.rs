//! Golden scenarios: every built-in scenario's trajectory digest and key flight figures,
//! checked in (`tests/golden/scenarios.json`). A change that moves any of them, even in the
//! last bit, fails here naming the scenario and the figure; one that means to (a deliberate
//! change of behaviour, named in its commit) regenerates the file with
//! `scripts/update-golden.sh` and commits it beside the change.

use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn golden_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden/scenarios.json")
}

/// What is checked of one scenario's `hil sim`.
fn figures(name: &str) -> Value {
    let s = scenario::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    let o = hil::sim::simulate(&s, |_| Ok(())).unwrap_or_else(|e| panic!("{name}: {e}"));
    let f = &o.flight;
    let t = &f.tracking;
    let su = &f.surfaces;
    json!({
        "trajectory_digest": f.trajectory_digest,
        "frames": f.frames,
        "diverged_at_s": o.diverged.as_ref().map(|d| d.0),
        "alpha_rms_post_deg": t.alpha.rms_post_deg,
        "beta_max_deg": t.beta.max_deg,
        "phi_rms_post_deg": t.phi.rms_post_deg,
        "elevator_rms_rate_deg_s": su.elevator.rms_rate_deg_s,
        "aileron_rms_rate_deg_s": su.aileron.rms_rate_deg_s,
        "rudder_rms_rate_deg_s": su.rudder.rms_rate_deg_s,
    })
}

#[test]
fn every_built_in_scenario_flies_as_its_golden_record_says() {
    let now: BTreeMap<String, Value> = scenario::BUILTIN
        .iter()
        .map(|(name, _)| (name.to_string(), figures(name)))
        .collect();
    let path = golden_file();
    if std::env::var_os("HIL_UPDATE_GOLDEN").is_some() {
        let text = serde_json::to_string_pretty(&now).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        eprintln!("wrote {} ({} scenarios)", path.display(), now.len());
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (scripts/update-golden.sh writes it)",
            path.display()
        )
    });
    let golden: BTreeMap<String, Value> = serde_json::from_str(&text).unwrap();
    let mut differences = Vec::new();
    for (name, fig) in &now {
        let Some(g) = golden.get(name) else {
            differences.push(format!("{name}: not in the golden file (a new scenario)"));
            continue;
        };
        for (key, v) in fig.as_object().unwrap() {
            if g.get(key) != Some(v) {
                differences.push(format!(
                    "{name}.{key}: golden {}, now {v}",
                    g.get(key).unwrap_or(&Value::Null)
                ));
            }
        }
    }
    for name in golden.keys().filter(|n| !now.contains_key(*n)) {
        differences.push(format!("{name}: in the golden file, no longer built in"));
    }
    assert!(
        differences.is_empty(),
        "{} differences from {} (a deliberate change of behaviour regenerates it with \
         scripts/update-golden.sh, named in the commit):\n{}",
        differences.len(),
        path.display(),
        differences.join("\n")
    );
}
