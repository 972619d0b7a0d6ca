//! The FMU's binary through its C functions, as an importer calls them: fed the commands
//! of a `hil sim` run, its outputs are that run's plant trajectory, bit for bit.

use f16_fmu::*;
use std::ffi::{CString, c_uint, c_void};

/// A resources directory as `hil fmu export` writes it, and its URI.
struct Resources {
    dir: std::path::PathBuf,
    uri: CString,
    guid: CString,
}

impl Resources {
    fn of(s: &scenario::Scenario, tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("f16-fmu-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let toml = s.to_toml();
        let guid = fmu::guid(&toml);
        std::fs::write(dir.join(fmu::SCENARIO_FILE), &toml).unwrap();
        std::fs::write(dir.join(fmu::GUID_FILE), &guid).unwrap();
        Self {
            uri: CString::new(format!("file://{}", dir.display())).unwrap(),
            guid: CString::new(guid).unwrap(),
            dir,
        }
    }
}

impl Drop for Resources {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn instantiate(r: &Resources, guid: &CString) -> *mut c_void {
    // SAFETY: NUL-terminated strings; no callbacks (errors are not logged).
    unsafe {
        fmi2Instantiate(
            c"f16".as_ptr(),
            1,
            guid.as_ptr(),
            r.uri.as_ptr(),
            std::ptr::null(),
            0,
            0,
        )
    }
}

fn set(c: *mut c_void, vr: &[c_uint], v: &[f64]) -> Fmi2Status {
    // SAFETY: equal lengths.
    unsafe { fmi2SetReal(c, vr.as_ptr(), vr.len(), v.as_ptr()) }
}

fn get(c: *mut c_void, vr: &[c_uint]) -> Vec<f64> {
    let mut v = vec![f64::NAN; vr.len()];
    // SAFETY: equal lengths.
    let st = unsafe { fmi2GetReal(c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
    assert_eq!(st, 0, "fmi2GetReal");
    v
}

fn start(c: *mut c_void) {
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    assert_eq!(fmi2ExitInitializationMode(c), 0);
}

const INPUTS: [c_uint; 4] = [0, 1, 2, 3];

fn states() -> Vec<c_uint> {
    (fmu::VR_STATE..fmu::VR_STATE + 13).collect()
}

/// Step the FMU with the commands of `s`'s `hil sim` run; the largest difference of a
/// state or a surface position from the run's, in units of the value (0 = bit for bit).
fn replay(s: &scenario::Scenario, c: *mut c_void) -> (usize, f64) {
    let mut records = Vec::new();
    sim::simulate(s, |r| {
        records.push(*r);
        Ok(())
    })
    .unwrap();
    let dt = s.base_period_s();
    let surfaces: Vec<c_uint> = (fmu::VR_SURFACES..fmu::VR_SURFACES + 3).collect();
    let mut worst = 0.0f64;
    for r in &records {
        let x = get(c, &states());
        for (a, b) in x.iter().zip(r.state.iter()) {
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
        let u = r.command.as_array();
        assert_eq!(set(c, &INPUTS, &u), 0);
        assert_eq!(
            fmi2DoStep(c, r.frame as f64 * dt, dt, 1),
            0,
            "frame {}",
            r.frame
        );
        let p = get(c, &surfaces);
        for (a, b) in p.iter().zip(&r.surfaces.as_array()[1..]) {
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
    }
    (records.len(), worst)
}

#[test]
fn fed_a_sim_runs_commands_the_fmu_flies_the_same_trajectory_bit_for_bit() {
    let s = scenario::builtin("case1").unwrap();
    let r = Resources::of(&s, "parity");
    let c = instantiate(&r, &r.guid);
    assert!(!c.is_null());
    start(c);
    let (frames, worst) = replay(&s, c);
    assert_eq!(frames as u64, s.frames());
    assert_eq!(worst, 0.0, "the FMU's states differ from hil sim's");
    // SAFETY: from fmi2Instantiate.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn a_parameter_set_before_initialization_is_the_scenario_with_that_value() {
    // case1 with its elevator damage event at 0.3 instead of its own value, set through
    // the FMU's parameter, against hil sim of the scenario edited the same way.
    let s = scenario::builtin("case1").unwrap();
    let params = fmu::parameters(&s);
    let p = params
        .iter()
        .find(|p| p.name.ends_with(".elevator") && p.name.starts_with("damage["))
        .expect("case1 damages the elevator");
    let r = Resources::of(&s, "param");
    let c = instantiate(&r, &r.guid);
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    assert_eq!(set(c, &[p.vr], &[0.3]), 0);
    assert_eq!(get(c, &[p.vr]), vec![0.3]);
    // Out of range: refused, the value stays.
    assert_eq!(set(c, &[p.vr], &[1.5]), 3);
    assert_eq!(get(c, &[p.vr]), vec![0.3]);
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    // Fixed after initialization.
    assert_eq!(set(c, &[p.vr], &[0.5]), 3);
    let mut edited = s.clone();
    p.kind.set(&mut edited, 0.3);
    let (_, worst) = replay(&edited, c);
    assert_eq!(worst, 0.0);
    // SAFETY: from fmi2Instantiate.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn bad_calls_are_refused_and_the_instance_goes_on() {
    let s = scenario::builtin("case1").unwrap();
    let r = Resources::of(&s, "bad");
    let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    assert!(
        instantiate(&r, &wrong).is_null(),
        "a foreign GUID is refused"
    );
    let c = instantiate(&r, &r.guid);
    start(c);
    let dt = s.base_period_s();
    assert_eq!(fmi2DoStep(c, 0.0, 1.5 * dt, 1), 3, "not whole base periods");
    assert_eq!(fmi2DoStep(c, 0.0, 0.0, 1), 3, "zero step");
    assert_eq!(set(c, &[1], &[f64::NAN]), 3, "NaN input");
    assert_eq!(set(c, &[fmu::VR_STATE], &[1.0]), 3, "an output");
    assert_eq!(set(c, &[9999], &[1.0]), 3, "no such variable");
    let mut v = [0.0];
    // SAFETY: one element.
    assert_eq!(
        unsafe { fmi2GetReal(c, [9999].as_ptr(), 1, v.as_mut_ptr()) },
        3
    );
    assert_eq!(
        fmi2DoStep(c, 0.0, 10.0 * dt, 1),
        0,
        "ten periods in one step"
    );
    let t_vt = get(c, &[fmu::VR_STATE]);
    assert!(t_vt[0] > 100.0);
    assert_eq!(fmi2Reset(c), 0);
    start(c);
    let (_, worst) = replay(&s, c);
    assert_eq!(
        worst, 0.0,
        "after fmi2Reset the run starts again at the trim"
    );
    // SAFETY: from fmi2Instantiate.
    unsafe { fmi2FreeInstance(c) };
}
