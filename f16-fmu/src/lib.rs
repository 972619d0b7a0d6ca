//! The binary of the F-16 FMU: the FMI 2.0 co-simulation C functions over the plant and
//! actuator libraries (`plant-proc`, `actuator-proc`, without IPC). One `doStep` of h is
//! h / dt base frames, each the chain's steps 4 and 5 (`pipeline.md`): the actuators
//! advance with the command in force, then the plant integrates with their positions, so
//! the states after step k are `hil sim`'s x(t_{k+1}) for the same commands.
//!
//! The scenario comes from the FMU's `resources/scenario.toml`; `hil fmu export` writes it.
//! Every error is logged through the importer's logger and returned as `fmi2Error`; no
//! call panics across the boundary (a panic is caught and reported as `fmi2Fatal`).

use actuator_proc::Actuator;
use f16_model::Control;
use fmu::{Causality, Parameter, VARIABLES, VR_PARAMETERS, VR_STATE, VR_SURFACES};
use plant_proc::Plant;
use scenario::Scenario;
use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};

/// `fmi2Status`.
pub type Fmi2Status = c_int;
const OK: Fmi2Status = 0;
const WARNING: Fmi2Status = 1;
const ERROR: Fmi2Status = 3;
const FATAL: Fmi2Status = 4;

/// `fmi2CallbackLogger`: variadic, as the standard declares it.
pub type Logger = Option<
    unsafe extern "C" fn(*mut c_void, *const c_char, Fmi2Status, *const c_char, *const c_char, ...),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct Callbacks {
    /// The importer's logger.
    pub logger: Logger,
    /// Unused: this FMU allocates with Rust's allocator (`canNotUseMemoryManagementFunctions`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Unused, as above.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Unused: `doStep` is synchronous.
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// Passed back to the logger.
    pub component_environment: *mut c_void,
}

/// One instance.
pub struct Instance {
    name: CString,
    logger: Logger,
    env: *mut c_void,
    scenario: Scenario,
    params: Vec<Parameter>,
    /// After fmi2ExitInitializationMode: parameters are fixed.
    initialized: bool,
    plant: Plant,
    actuator: Actuator,
    command: Control,
    positions: Control,
    dt_s: f64,
    t_s: f64,
    failed: bool,
}

impl Instance {
    fn log(&self, status: Fmi2Status, msg: &str) {
        if let Some(f) = self.logger {
            let m = log_text(msg);
            // SAFETY: the importer's logger, called with its own environment and
            // NUL-terminated strings; the message is the format, with no arguments.
            unsafe {
                f(
                    self.env,
                    self.name.as_ptr(),
                    status,
                    category(status).as_ptr(),
                    m.as_ptr(),
                )
            };
        }
    }

    fn fail(&mut self, msg: &str) -> Fmi2Status {
        self.log(ERROR, msg);
        ERROR
    }

    /// Set parameter `p` to `v`: the scenario with it must validate and trim; the plant
    /// and actuators restart from the new trim (the inputs too).
    fn set_parameter(&mut self, p: usize, v: f64) -> Result<(), String> {
        if self.initialized {
            return Err(format!(
                "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                self.params[p].name
            ));
        }
        let mut s = self.scenario.clone();
        self.params[p].kind.set(&mut s, v);
        s.validate().map_err(|e| e.to_string())?;
        let plant = Plant::new(&s).map_err(|e| format!("{} = {v}: {e}", self.params[p].name))?;
        self.scenario = s;
        self.install(plant);
        Ok(())
    }

    fn install(&mut self, plant: Plant) {
        let trim = plant.trim().control;
        self.actuator = Actuator::new(&self.scenario, &trim);
        self.command = trim;
        self.positions = trim;
        self.plant = plant;
        self.t_s = 0.0;
        self.failed = false;
    }

    fn reset(&mut self) -> Result<(), String> {
        let plant = Plant::new(&self.scenario).map_err(|e| e.to_string())?;
        self.install(plant);
        self.initialized = false;
        Ok(())
    }

    fn get(&self, vr: u32) -> Option<f64> {
        if vr >= VR_PARAMETERS {
            let p = self.params.get((vr - VR_PARAMETERS) as usize)?;
            return Some(p.kind.get(&self.scenario));
        }
        let v = VARIABLES.get(vr as usize)?;
        Some(match v.causality {
            Causality::Input => self.command.as_array()[vr as usize],
            Causality::Output if vr < VR_SURFACES => self.plant.state()[(vr - VR_STATE) as usize],
            Causality::Output => self.positions.as_array()[(vr - VR_SURFACES + 1) as usize],
        })
    }

    fn step(&mut self, h: f64) -> Fmi2Status {
        if self.failed {
            return self.fail("the plant left its envelope earlier: reset or free the instance");
        }
        let n = (h / self.dt_s).round();
        if !(h.is_finite() && n >= 1.0 && (n * self.dt_s - h).abs() <= 1e-9 * h.max(self.dt_s)) {
            return self.fail(&format!(
                "communication step {h} s: must be a whole number (>= 1) of the base period {} s",
                self.dt_s
            ));
        }
        for _ in 0..n as u64 {
            // Steps 4 and 5 of the frame (pipeline.md): actuators, then the plant.
            self.positions = self.actuator.step(&self.command);
            if let Err(e) = self.plant.step(&self.positions) {
                self.failed = true;
                return self.fail(&e.to_string());
            }
        }
        self.t_s = self.plant.time_s();
        OK
    }
}

/// A message as the logger's format string: `%` doubled, so that a logger that formats
/// (C's `vprintf`) and one that does not (fmpy's, in Python) both show the text.
fn log_text(msg: &str) -> CString {
    CString::new(msg.replace('\0', " ").replace('%', "%%")).unwrap_or_default()
}

fn category(status: Fmi2Status) -> &'static CStr {
    if status == WARNING {
        c"logWarning"
    } else {
        c"logError"
    }
}

/// The path of a `file:` URI (`file:///a/b`, `file:/a/b`, `file://localhost/a/b`), with
/// `%XX` escapes decoded.
fn uri_path(uri: &str) -> Option<String> {
    let rest = uri.strip_prefix("file:")?;
    let rest = rest
        .strip_prefix("//localhost")
        .or_else(|| rest.strip_prefix("//"))
        .unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Load the instance's scenario from its resources and check the GUID.
fn load(resources: &str, guid: &str) -> Result<Scenario, String> {
    let dir = uri_path(resources)
        .ok_or_else(|| format!("fmuResourceLocation {resources:?} is not a file: URI"))?;
    let dir = std::path::Path::new(&dir);
    let path = dir.join(fmu::SCENARIO_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let ours = std::fs::read_to_string(dir.join(fmu::GUID_FILE)).unwrap_or_default();
    if ours.trim() != guid {
        return Err(format!(
            "GUID {guid} is not this FMU's ({}): the model description and the binary's resources disagree",
            ours.trim()
        ));
    }
    scenario::parse(&text, &path).map_err(|e| e.to_string())
}

/// Run `f` on the instance behind `c`, a panic reported as fmi2Fatal.
fn with(c: *mut c_void, f: impl FnOnce(&mut Instance) -> Fmi2Status) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: `c` is an instance from fmi2Instantiate, not freed (the importer's duty).
    let inst = unsafe { &mut *(c as *mut Instance) };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(inst))) {
        Ok(s) => s,
        Err(_) => FATAL,
    }
}

unsafe fn cstr<'a>(p: *const c_char) -> &'a str {
    if p.is_null() {
        return "";
    }
    // SAFETY: the importer passes NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap_or("")
}

/// `fmi2GetTypesPlatform`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: co-simulation only; NULL (with the reason logged) on failure.
///
/// # Safety
/// Arguments as the FMI 2.0 standard says.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resources: *const c_char,
    functions: *const Callbacks,
    _visible: c_int,
    _logging_on: c_int,
) -> *mut c_void {
    let r = std::panic::catch_unwind(|| {
        // SAFETY: as the standard says.
        let (name, guid, res) = unsafe { (cstr(instance_name), cstr(guid), cstr(resources)) };
        // SAFETY: functions is NULL or the importer's callbacks.
        let (logger, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        let say = |msg: &str| {
            if let Some(f) = logger {
                let m = log_text(msg);
                let n = CString::new(name).unwrap_or_default();
                // SAFETY: as in Instance::log.
                unsafe { f(env, n.as_ptr(), ERROR, c"logError".as_ptr(), m.as_ptr()) };
            }
        };
        if fmu_type != 1 {
            say("this FMU is co-simulation only (fmi2CoSimulation)");
            return std::ptr::null_mut();
        }
        let scenario = match load(res, guid) {
            Ok(s) => s,
            Err(e) => {
                say(&e);
                return std::ptr::null_mut();
            }
        };
        let plant = match Plant::new(&scenario) {
            Ok(p) => p,
            Err(e) => {
                say(&e.to_string());
                return std::ptr::null_mut();
            }
        };
        let trim = plant.trim().control;
        let inst = Instance {
            name: CString::new(name).unwrap_or_default(),
            logger,
            env,
            actuator: Actuator::new(&scenario, &trim),
            dt_s: scenario.base_period_s(),
            params: fmu::parameters(&scenario),
            initialized: false,
            scenario,
            plant,
            command: trim,
            positions: trim,
            t_s: 0.0,
            failed: false,
        };
        Box::into_raw(Box::new(inst)) as *mut c_void
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` from fmi2Instantiate, not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: created by Box::into_raw in fmi2Instantiate.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    }
}

/// `fmi2SetDebugLogging`: accepted; errors are always logged.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetDebugLogging(
    _c: *mut c_void,
    _on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Fmi2Status {
    OK
}

/// `fmi2SetupExperiment`: the start time must be 0 (the scenario's damage schedule and
/// trim start there); a stop time is accepted.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Fmi2Status {
    with(c, |i| {
        if start_time != 0.0 {
            return i.fail(&format!("start time {start_time} s: this FMU starts at 0"));
        }
        OK
    })
}

/// `fmi2EnterInitializationMode`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, |_| OK)
}

/// `fmi2ExitInitializationMode`: the parameters are fixed from here on.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, |i| {
        i.initialized = true;
        OK
    })
}

/// `fmi2Terminate`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2Terminate(c: *mut c_void) -> Fmi2Status {
    with(c, |_| OK)
}

/// `fmi2Reset`: back to the trim at t = 0.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2Reset(c: *mut c_void) -> Fmi2Status {
    with(c, |i| match i.reset() {
        Ok(()) => OK,
        Err(e) => i.fail(&e),
    })
}

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut f64,
) -> Fmi2Status {
    with(c, |i| {
        for j in 0..n {
            // SAFETY: as documented above.
            let r = unsafe { *vr.add(j) };
            match i.get(r) {
                // SAFETY: as documented above.
                Some(v) => unsafe { *value.add(j) = v },
                None => return i.fail(&format!("no Real variable with value reference {r}")),
            }
        }
        OK
    })
}

/// `fmi2SetReal`: inputs, and parameters before initialization ends (a parameter the
/// scenario's validation or the trim refuses is logged naming it and its range, and left
/// as it was; a parameter set retrims, the inputs back at the new trim). A non-finite
/// input is refused naming it.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const f64,
) -> Fmi2Status {
    with(c, |i| {
        let mut u = i.command.as_array();
        for j in 0..n {
            // SAFETY: as documented above.
            let (r, v) = unsafe { (*vr.add(j), *value.add(j)) };
            if r >= VR_PARAMETERS && ((r - VR_PARAMETERS) as usize) < i.params.len() {
                if let Err(e) = i.set_parameter((r - VR_PARAMETERS) as usize, v) {
                    return i.fail(&e);
                }
                u = i.command.as_array();
                continue;
            }
            match VARIABLES.get(r as usize) {
                Some(var) if var.causality == Causality::Input => {
                    if !v.is_finite() {
                        return i.fail(&format!("{} = {v}: must be finite", var.name));
                    }
                    u[r as usize] = v;
                }
                Some(var) => {
                    return i.fail(&format!("{} is an output: it cannot be set", var.name));
                }
                None => return i.fail(&format!("no Real variable with value reference {r}")),
            }
        }
        i.command = Control::from_array(u);
        OK
    })
}

/// `fmi2DoStep`: whole base periods from the current time.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2DoStep(c: *mut c_void, current: f64, h: f64, _no_prior: c_int) -> Fmi2Status {
    with(c, |i| {
        if (current - i.t_s).abs() > 1e-9 * current.abs().max(1.0) {
            i.log(
                WARNING,
                &format!("doStep at {current} s while the plant is at {} s", i.t_s),
            );
        }
        i.step(h)
    })
}

/// `fmi2CancelStep`: nothing runs asynchronously.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2CancelStep(c: *mut c_void) -> Fmi2Status {
    with(c, |i| i.fail("fmi2CancelStep: doStep is synchronous"))
}

macro_rules! unsupported {
    ($($name:ident ( $($arg:ident : $t:ty),* );)*) => {
        $(
            /// Not supported (the model description does not declare the capability):
            /// logged, `fmi2Error`.
            #[unsafe(no_mangle)]
            pub extern "C" fn $name(c: *mut c_void, $($arg: $t),*) -> Fmi2Status {
                $(let _ = $arg;)*
                with(c, |i| i.fail(concat!(stringify!($name), " is not supported by this FMU")))
            }
        )*
    };
}

unsupported! {
    fmi2GetInteger(vr: *const c_uint, n: usize, v: *mut c_int);
    fmi2GetBoolean(vr: *const c_uint, n: usize, v: *mut c_int);
    fmi2GetString(vr: *const c_uint, n: usize, v: *mut *const c_char);
    fmi2SetInteger(vr: *const c_uint, n: usize, v: *const c_int);
    fmi2SetBoolean(vr: *const c_uint, n: usize, v: *const c_int);
    fmi2SetString(vr: *const c_uint, n: usize, v: *const *const c_char);
    fmi2GetFMUstate(s: *mut *mut c_void);
    fmi2SetFMUstate(s: *mut c_void);
    fmi2FreeFMUstate(s: *mut *mut c_void);
    fmi2SerializedFMUstateSize(s: *mut c_void, size: *mut usize);
    fmi2SerializeFMUstate(s: *mut c_void, bytes: *mut c_char, size: usize);
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, s: *mut *mut c_void);
    fmi2GetDirectionalDerivative(u: *const c_uint, nu: usize, z: *const c_uint, nz: usize, dv: *const f64, dz: *mut f64);
    fmi2SetRealInputDerivatives(vr: *const c_uint, n: usize, order: *const c_int, v: *const f64);
    fmi2GetRealOutputDerivatives(vr: *const c_uint, n: usize, order: *const c_int, v: *mut f64);
    fmi2GetStatus(kind: c_int, v: *mut c_int);
    fmi2GetRealStatus(kind: c_int, v: *mut f64);
    fmi2GetIntegerStatus(kind: c_int, v: *mut c_int);
    fmi2GetBooleanStatus(kind: c_int, v: *mut c_int);
    fmi2GetStringStatus(kind: c_int, v: *mut *const c_char);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_of_every_spelling_give_the_path() {
        assert_eq!(
            uri_path("file:///tmp/a%20b/res").as_deref(),
            Some("/tmp/a b/res")
        );
        assert_eq!(uri_path("file:/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(
            uri_path("file://localhost/tmp/x/").as_deref(),
            Some("/tmp/x/")
        );
        assert_eq!(uri_path("http://x"), None);
    }
}
