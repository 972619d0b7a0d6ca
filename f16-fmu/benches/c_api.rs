//! The F-16 FMU's step cost through its C API, as an importer drives it: a 15 s case1
//! plant-only simulation (one `fmi2SetReal` of the four commands, one `fmi2DoStep` of one
//! base period and one `fmi2GetReal` of the 13 states per frame, the commands of a
//! `hil sim` run), against `hil sim`'s closed loop of the same 15 s and the plant and
//! actuator libraries called directly, all measured in this run. Prints medians and the
//! real-time factors.

use benchkit::{median, quantile};
use f16_fmu::*;
use std::ffi::{CString, c_uint};
use std::time::Instant;

fn main() {
    let mut s = scenario::builtin("case1").expect("case1");
    s.duration_s = 15.0;
    let runs = 15;
    let dt = s.base_period_s();
    let mut commands = Vec::new();
    sim::simulate(&s, |r| {
        commands.push(r.command.as_array());
        Ok(())
    })
    .expect("hil sim case1");

    let dir = std::env::temp_dir().join(format!("f16-fmu-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let toml = s.to_toml();
    let guid = fmu::guid(&toml);
    std::fs::write(dir.join(fmu::SCENARIO_FILE), &toml).expect("write scenario");
    std::fs::write(dir.join(fmu::GUID_FILE), &guid).expect("write guid");
    let uri = CString::new(format!("file://{}", dir.display())).expect("uri");
    let guid = CString::new(guid).expect("guid");
    let inputs: [c_uint; 4] = [0, 1, 2, 3];
    let states: Vec<c_uint> = (fmu::VR_STATE..fmu::VR_STATE + 13).collect();

    let (mut sim_s, mut fmu_s, mut lib_s) = (Vec::new(), Vec::new(), Vec::new());
    let mut check = (0.0, 0.0);
    for _ in 0..runs {
        let t = Instant::now();
        sim::simulate(&s, |_| Ok(())).expect("sim");
        sim_s.push(t.elapsed().as_secs_f64());

        let t = Instant::now();
        // SAFETY: NUL-terminated strings, arrays of the lengths passed.
        let vt = unsafe {
            let c = fmi2Instantiate(
                c"f16".as_ptr(),
                1,
                guid.as_ptr(),
                uri.as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(!c.is_null(), "instantiate");
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
            fmi2EnterInitializationMode(c);
            fmi2ExitInitializationMode(c);
            let mut x = [0.0; 13];
            for (k, u) in commands.iter().enumerate() {
                fmi2SetReal(c, inputs.as_ptr(), 4, u.as_ptr());
                assert_eq!(fmi2DoStep(c, k as f64 * dt, dt, 1), 0);
                fmi2GetReal(c, states.as_ptr(), 13, x.as_mut_ptr());
            }
            fmi2FreeInstance(c);
            x[0]
        };
        fmu_s.push(t.elapsed().as_secs_f64());

        let t = Instant::now();
        let mut plant = plant_proc::Plant::new(&s).expect("plant");
        let mut act = actuator_proc::Actuator::new(&s, &plant.trim().control);
        for u in &commands {
            let p = act.step(&f16_model::Control::from_array(*u));
            plant.step(&p).expect("plant step");
        }
        lib_s.push(t.elapsed().as_secs_f64());
        check = (vt, plant.state()[0]);
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        check.0, check.1,
        "the C API and the libraries end at the same state"
    );
    let row = |name: &str, v: &mut Vec<f64>, base: f64| {
        let m = median(v);
        println!(
            "  {name:<38} {:8.2} ms (p90 {:8.2})  {:6.0}x real time  {:5.2}x hil sim's time",
            m * 1e3,
            quantile(v, 0.9) * 1e3,
            s.duration_s / m,
            m / base
        );
    };
    let base = median(&mut sim_s.clone());
    println!(
        "case1, {} s simulated at {} Hz, median of {runs} runs each:",
        s.duration_s, s.rates.base_rate_hz
    );
    row("hil sim (closed loop, the baseline)", &mut sim_s, base);
    row("FMU through its C API (plant only)", &mut fmu_s, base);
    row("plant + actuator libraries directly", &mut lib_s, base);
}
