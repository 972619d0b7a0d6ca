//! A co-simulation FMU (FMI 2.0) in the controller's place, hosted natively: the FMU is
//! unpacked, its model description read, its binary loaded with the system's dynamic
//! loader, and its variables matched to the controller convention (`docs/wire.md`, "A
//! controller FMU"), renamed by a mapping file where its names differ. On each controller
//! frame k the host sets the inputs of frame k (the measurement and the scenario's
//! reference), calls `fmi2DoStep(t_k, T)` and reads the four commands.
//!
//! Plain library, no IPC: `hil sim` and the controller process use the same
//! [`FmuController`]. A step allocates nothing on the host's side (the values go through
//! arrays sized at load); what the FMU itself does inside `fmi2DoStep` is its own.

mod description;

pub use description::{Causality, DescriptionError, ModelDescription, Variable};

use f16_model::{CONTROL_LIMITS, Control, StateVector, idx};
use frame::ControlOutput;
use scenario::Scenario;
use std::collections::BTreeMap;
use std::ffi::{CString, c_char, c_int, c_uint, c_void};
use std::path::{Path, PathBuf};

/// The measurement inputs of the convention and the state each is.
pub const MEASURED: [(&str, usize); 10] = [
    ("vt_ft_s", idx::VT_FT_S),
    ("alpha_rad", idx::ALPHA_RAD),
    ("beta_rad", idx::BETA_RAD),
    ("phi_rad", idx::PHI_RAD),
    ("theta_rad", idx::THETA_RAD),
    ("psi_rad", idx::PSI_RAD),
    ("p_rad_s", idx::P_RAD_S),
    ("q_rad_s", idx::Q_RAD_S),
    ("r_rad_s", idx::R_RAD_S),
    ("altitude_ft", idx::ALTITUDE_FT),
];

/// The reference inputs: the scenario's commanded `[alpha, beta, phi]` at t_k (steps).
pub const REFERENCE: [&str; 3] = ["alpha_ref_rad", "beta_ref_rad", "phi_ref_rad"];

/// The outputs, in [`Control`] order; `throttle` may be absent (the trim's is held).
pub const COMMANDS: [&str; 4] = ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"];

/// Parameters the host sets when the FMU declares them: the trim commands.
pub const TRIM: [&str; 4] = [
    "throttle_trim",
    "elevator_trim_deg",
    "aileron_trim_deg",
    "rudder_trim_deg",
];

/// Every name of the convention (what a mapping file may rename).
pub fn convention_names() -> impl Iterator<Item = &'static str> {
    MEASURED
        .iter()
        .map(|(n, _)| *n)
        .chain(REFERENCE)
        .chain(COMMANDS)
        .chain(TRIM)
}

/// A mapping file: the convention's names to the FMU's, for an FMU whose names differ.
///
/// ```toml
/// [names]
/// alpha_rad = "AoA"        # convention name = the FMU's variable
/// elevator_deg = "de_cmd"
/// ```
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mapping {
    /// Convention name -> the FMU's variable name.
    #[serde(default)]
    pub names: BTreeMap<String, String>,
}

impl Mapping {
    /// Read and check a mapping file: every key must be a convention name.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let bad = |message: String| LoadError::Mapping {
            file: path.into(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let m: Mapping = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
        for k in m.names.keys() {
            if !convention_names().any(|n| n == k) {
                return Err(bad(format!(
                    "names.{k}: not a name of the convention (one of {})",
                    convention_names().collect::<Vec<_>>().join(", ")
                )));
            }
        }
        Ok(m)
    }

    fn fmu_name<'a>(&'a self, convention: &'a str) -> &'a str {
        self.names
            .get(convention)
            .map(String::as_str)
            .unwrap_or(convention)
    }
}

/// Why an FMU could not be loaded as the controller.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The scenario names no FMU.
    #[error("controller.fmu.path: required with controller.law = \"fmu\"")]
    NotSet,
    /// The file could not be read or unpacked.
    #[error("{}: {message}", path.display())]
    Unpack {
        /// The FMU.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Its model description is missing or unusable.
    #[error("{}: modelDescription.xml: {source}", path.display())]
    Description {
        /// The FMU.
        path: PathBuf,
        /// Why.
        source: DescriptionError,
    },
    /// The binary for this platform is missing or does not load.
    #[error("{}: {message}", path.display())]
    Binary {
        /// The binary inside the unpacked FMU.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The mapping file is unreadable or names something that is not in the convention.
    #[error("{}: {message}", file.display())]
    Mapping {
        /// The mapping file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The FMU's variables do not fit the convention.
    #[error("{}: {message}", path.display())]
    Convention {
        /// The FMU.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// `fmi2Instantiate` returned NULL.
    #[error("{}: fmi2Instantiate returned NULL{}", path.display(), if message.is_empty() { String::new() } else { format!(": {message}") })]
    Instantiate {
        /// The FMU.
        path: PathBuf,
        /// What the FMU logged.
        message: String,
    },
    /// A call before the first step failed.
    #[error("{}: {source}", path.display())]
    Call {
        /// The FMU.
        path: PathBuf,
        /// The call and its status.
        source: CallError,
    },
}

/// An FMI call that returned an error status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{call} returned {} ({status}){}", status_name(*status), if message.is_empty() { String::new() } else { format!(": {message}") })]
pub struct CallError {
    /// The function (`fmi2DoStep`).
    pub call: &'static str,
    /// Its `fmi2Status`.
    pub status: i32,
    /// The last message the FMU logged during the call, if any.
    pub message: String,
}

/// Why a step failed: the run aborts with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// An FMI call returned an error status.
    #[error("the controller FMU at frame {frame}: {source}")]
    Call {
        /// The frame.
        frame: u64,
        /// The call and its status.
        source: CallError,
    },
    /// An output is not a command the surfaces can take.
    #[error(
        "the controller FMU at frame {frame}: output {name} = {value}: allowed range [{lo}, {hi}]"
    )]
    BadCommand {
        /// The frame.
        frame: u64,
        /// The FMU's variable.
        name: String,
        /// Its value.
        value: f64,
        /// Allowed minimum.
        lo: f64,
        /// Allowed maximum.
        hi: f64,
    },
}

fn status_name(s: i32) -> &'static str {
    match s {
        0 => "fmi2OK",
        1 => "fmi2Warning",
        2 => "fmi2Discard",
        3 => "fmi2Error",
        4 => "fmi2Fatal",
        5 => "fmi2Pending",
        _ => "an unknown status",
    }
}

type Component = *mut c_void;

#[repr(C)]
struct Callbacks {
    logger: unsafe extern "C" fn(),
    allocate: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    env: *mut c_void,
}

unsafe extern "C" {
    /// `src/logger.c`: the variadic logger (its real type is fmi2CallbackLogger; the
    /// table only stores its address).
    fn fmu_host_logger();
}

/// What the FMU logged: the last message (fixed buffer) and the worst status seen.
struct LogSink {
    text: [u8; 1024],
    len: usize,
    fresh: bool,
}

/// Called by `src/logger.c` with the formatted text.
///
/// # Safety
/// `env` is the `LogSink` of the instance, `text` NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmu_host_log(
    env: *mut c_void,
    _status: c_int,
    _category: *const c_char,
    text: *const c_char,
) {
    if env.is_null() || text.is_null() {
        return;
    }
    // SAFETY: as documented: the host's own sink, alive while the instance is.
    let sink = unsafe { &mut *(env as *mut LogSink) };
    // SAFETY: NUL-terminated by vsnprintf.
    let bytes = unsafe { std::ffi::CStr::from_ptr(text) }.to_bytes();
    let n = bytes.len().min(sink.text.len());
    sink.text[..n].copy_from_slice(&bytes[..n]);
    sink.len = n;
    sink.fresh = true;
}

struct Api {
    instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const Callbacks,
        c_int,
        c_int,
    ) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> c_int,
    enter_init: unsafe extern "C" fn(Component) -> c_int,
    exit_init: unsafe extern "C" fn(Component) -> c_int,
    terminate: unsafe extern "C" fn(Component) -> c_int,
    set_real: unsafe extern "C" fn(Component, *const c_uint, usize, *const f64) -> c_int,
    get_real: unsafe extern "C" fn(Component, *const c_uint, usize, *mut f64) -> c_int,
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> c_int,
}

/// Where an input's value comes from.
#[derive(Debug, Clone, Copy)]
enum Source {
    State(usize),
    Reference(usize),
}

/// A controller FMU, loaded and initialized, ready for its first step.
pub struct FmuController {
    api: Api,
    component: Component,
    sink: Box<LogSink>,
    _callbacks: Box<Callbacks>,
    inputs_vr: Vec<c_uint>,
    inputs: Vec<(Source, f64)>,
    values: Vec<f64>,
    outputs_vr: Vec<c_uint>,
    /// Index in [`Control`] order of each output, and its FMU name (for messages).
    outputs: Vec<(usize, String)>,
    read: Vec<f64>,
    trim: Control,
    reference: reference::Reference,
    base_period_s: f64,
    period_s: f64,
    name: String,
    dir: PathBuf,
    // Last: the library is unloaded after the instance is freed (fields drop in order,
    // after Drop::drop).
    _lib: libloading::Library,
    _preloaded: Vec<libloading::os::unix::Library>,
}

// SAFETY: the instance is used from one thread at a time (FMI 2.0 allows calls from any
// thread if not concurrent); `&mut self` serializes every call.
unsafe impl Send for FmuController {}

impl std::fmt::Debug for FmuController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuController")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl FmuController {
    /// Load the FMU of `scenario`'s `controller.fmu` (its file, mapping file and preloaded
    /// libraries) and initialize it with the trim `trim`: ready for the controller step at
    /// frame 0.
    pub fn load(scenario: &Scenario, trim: &f16_model::Trim) -> Result<Self, LoadError> {
        let settings = scenario.controller.fmu.as_ref().ok_or(LoadError::NotSet)?;
        let fmu = settings.path.as_path();
        let mapping = match &settings.mapping {
            Some(m) => Mapping::load(m)?,
            None => Mapping::default(),
        };
        let mut preloaded = Vec::new();
        for p in &settings.preload {
            // SAFETY: the user's library, loaded as a dynamic loader would for the FMU.
            let lib = unsafe {
                libloading::os::unix::Library::open(
                    Some(p),
                    libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
                )
            }
            .map_err(|e| LoadError::Binary {
                path: p.clone(),
                message: format!("controller.fmu.preload: {e}"),
            })?;
            preloaded.push(lib);
        }
        let unpack = |message: String| LoadError::Unpack {
            path: fmu.into(),
            message,
        };
        let file = std::fs::File::open(fmu).map_err(|e| unpack(e.to_string()))?;
        let mut zip = zip::ZipArchive::new(file)
            .map_err(|e| unpack(format!("not an FMU (a zip archive): {e}")))?;
        remove_orphans(&std::env::temp_dir());
        let dir = unpack_dir();
        zip.extract(&dir).map_err(|e| {
            let _ = std::fs::remove_dir_all(&dir);
            unpack(format!("unpacking into {}: {e}", dir.display()))
        })?;
        let cleanup = Cleanup(Some(dir.clone()));
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml")).map_err(|e| {
            LoadError::Description {
                path: fmu.into(),
                source: DescriptionError::Schema(format!("missing or unreadable: {e}")),
            }
        })?;
        let md = ModelDescription::parse(&xml).map_err(|source| LoadError::Description {
            path: fmu.into(),
            source,
        })?;
        let plan = Plan::of(&md, &mapping).map_err(|message| LoadError::Convention {
            path: fmu.into(),
            message,
        })?;
        let so = dir
            .join("binaries/linux64")
            .join(format!("{}.so", md.model_identifier));
        if !so.is_file() {
            return Err(LoadError::Binary {
                path: so,
                message: "no binary for linux64 in the FMU (it was exported for another platform)"
                    .into(),
            });
        }
        // SAFETY: loading the FMU's binary runs its initializers; that is what importing
        // an FMU means.
        let lib = unsafe { libloading::Library::new(&so) }.map_err(|e| LoadError::Binary {
            path: so.clone(),
            message: e.to_string(),
        })?;
        let api = Api::of(&lib).map_err(|message| LoadError::Binary {
            path: so.clone(),
            message,
        })?;
        let mut sink = Box::new(LogSink {
            text: [0; 1024],
            len: 0,
            fresh: false,
        });
        let callbacks = Box::new(Callbacks {
            logger: fmu_host_logger,
            allocate: libc::calloc,
            free: libc::free,
            step_finished: None,
            env: &mut *sink as *mut LogSink as *mut c_void,
        });
        let cstr = |s: &str| {
            CString::new(s).map_err(|_| LoadError::Convention {
                path: fmu.into(),
                message: format!("{s:?} has a NUL byte"),
            })
        };
        let resources = cstr(&file_uri(&dir.join("resources")))?;
        let guid = cstr(&md.guid)?;
        let name = cstr("hil-controller")?;
        // SAFETY: NUL-terminated strings and callbacks that outlive the instance.
        let component = unsafe {
            (api.instantiate)(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        if component.is_null() {
            return Err(LoadError::Instantiate {
                path: fmu.into(),
                message: sink.take(),
            });
        }
        let mut host = Self {
            api,
            component,
            sink,
            _callbacks: callbacks,
            inputs_vr: plan.inputs.iter().map(|(vr, _)| *vr).collect(),
            values: vec![0.0; plan.inputs.len()],
            inputs: plan.inputs.iter().map(|(_, s)| (*s, 0.0)).collect(),
            outputs_vr: plan.outputs.iter().map(|(vr, _, _)| *vr).collect(),
            read: vec![0.0; plan.outputs.len()],
            outputs: plan.outputs.into_iter().map(|(_, i, n)| (i, n)).collect(),
            trim: trim.control,
            reference: reference::Reference::new(scenario, &trim.state),
            base_period_s: scenario.base_period_s(),
            period_s: scenario.rates.controller_period_s,
            name: if md.model_name.is_empty() {
                md.model_identifier.clone()
            } else {
                md.model_name.clone()
            },
            dir,
            _lib: lib,
            _preloaded: preloaded,
        };
        std::mem::forget(cleanup);
        host.initialize(&plan.trim)
            .map_err(|source| LoadError::Call {
                path: fmu.into(),
                source,
            })?;
        Ok(host)
    }

    /// The FMU's model name.
    pub fn name(&self) -> &str {
        &self.name
    }

    fn check(&mut self, call: &'static str, status: c_int) -> Result<(), CallError> {
        if status <= 1 {
            self.sink.fresh = false;
            return Ok(());
        }
        Err(CallError {
            call,
            status,
            message: self.sink.take(),
        })
    }

    fn initialize(&mut self, trim_params: &[(c_uint, usize)]) -> Result<(), CallError> {
        let c = self.component;
        // SAFETY: a live instance.
        let s = unsafe { (self.api.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0) };
        self.check("fmi2SetupExperiment", s)?;
        let u = self.trim.as_array();
        for &(vr, i) in trim_params {
            // SAFETY: one value.
            let s = unsafe { (self.api.set_real)(c, &vr, 1, &u[i]) };
            self.check("fmi2SetReal (trim parameters)", s)?;
        }
        // SAFETY: a live instance.
        let s = unsafe { (self.api.enter_init)(c) };
        self.check("fmi2EnterInitializationMode", s)?;
        // SAFETY: a live instance.
        let s = unsafe { (self.api.exit_init)(c) };
        self.check("fmi2ExitInitializationMode", s)
    }

    /// The controller step of frame `frame` on measurement `y`: the FMU's inputs set,
    /// one `fmi2DoStep(t_k, T)`, its outputs read as the command.
    pub fn step(&mut self, frame: u64, y: &StateVector) -> Result<ControlOutput, StepError> {
        let t_s = frame as f64 * self.base_period_s;
        let command_rad = self.reference.command_rad(t_s);
        let filtered = self.reference.filtered_rad();
        self.reference.advance(command_rad);
        for (v, (src, _)) in self.values.iter_mut().zip(&self.inputs) {
            *v = match *src {
                Source::State(i) => y[i],
                Source::Reference(i) => command_rad[i],
            };
        }
        let c = self.component;
        let fail = |source| StepError::Call { frame, source };
        // SAFETY: arrays of the lengths passed, a live instance.
        let s = unsafe {
            (self.api.set_real)(
                c,
                self.inputs_vr.as_ptr(),
                self.values.len(),
                self.values.as_ptr(),
            )
        };
        self.check("fmi2SetReal", s).map_err(fail)?;
        // SAFETY: a live instance.
        let s = unsafe { (self.api.do_step)(c, t_s, self.period_s, 1) };
        self.check("fmi2DoStep", s).map_err(fail)?;
        // SAFETY: as above.
        let s = unsafe {
            (self.api.get_real)(
                c,
                self.outputs_vr.as_ptr(),
                self.read.len(),
                self.read.as_mut_ptr(),
            )
        };
        self.check("fmi2GetReal", s).map_err(fail)?;
        let mut u = self.trim.as_array();
        for (v, (i, name)) in self.read.iter().zip(&self.outputs) {
            let (lo, hi) = CONTROL_LIMITS.range[*i];
            if !(lo..=hi).contains(v) {
                return Err(StepError::BadCommand {
                    frame,
                    name: name.clone(),
                    value: *v,
                    lo,
                    hi,
                });
            }
            u[*i] = *v;
        }
        Ok(ControlOutput {
            command: Control::from_array(u),
            reference_rad: filtered,
            ..ControlOutput::default()
        })
    }
}

impl LogSink {
    /// The message logged since the last successful call (empty when none).
    fn take(&mut self) -> String {
        if !self.fresh {
            return String::new();
        }
        self.fresh = false;
        String::from_utf8_lossy(&self.text[..self.len]).into_owned()
    }
}

impl Drop for FmuController {
    fn drop(&mut self) {
        // SAFETY: a live instance, freed once.
        unsafe {
            (self.api.terminate)(self.component);
            (self.api.free_instance)(self.component);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Frame k's controller step as a stage of the chain.
impl frame::Stage for FmuController {
    type Input = StateVector;
    type Output = ControlOutput;
    type Error = StepError;
    fn step(&mut self, frame: u64, y: &StateVector) -> Result<ControlOutput, StepError> {
        FmuController::step(self, frame, y)
    }
}

/// The variables the host exchanges, as value references.
struct Plan {
    inputs: Vec<(c_uint, Source)>,
    /// (vr, index in Control order, FMU name).
    outputs: Vec<(c_uint, usize, String)>,
    /// (vr, index in Control order) of the trim parameters the FMU declares.
    trim: Vec<(c_uint, usize)>,
}

impl Plan {
    fn of(md: &ModelDescription, mapping: &Mapping) -> Result<Self, String> {
        let mut fed: BTreeMap<&str, Source> = BTreeMap::new();
        for (name, i) in MEASURED {
            fed.insert(mapping.fmu_name(name), Source::State(i));
        }
        for (i, name) in REFERENCE.iter().enumerate() {
            fed.insert(mapping.fmu_name(name), Source::Reference(i));
        }
        let mut inputs = Vec::new();
        for (name, v) in &md.variables {
            if v.causality != Causality::Input {
                continue;
            }
            let src = fed.get(name.as_str()).ok_or_else(|| {
                format!(
                    "input {name} is not one the host feeds ({}); name it in a mapping file (--fmu-mapping)",
                    MEASURED
                        .iter()
                        .map(|(n, _)| *n)
                        .chain(REFERENCE)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            if !v.real {
                return Err(format!("input {name} is not a Real"));
            }
            inputs.push((v.vr, *src));
        }
        if !inputs.iter().any(|(_, s)| matches!(s, Source::State(_))) {
            return Err("no input takes the measurement (vt_ft_s, alpha_rad, ... altitude_ft): not a controller of this convention".into());
        }
        let mut outputs = Vec::new();
        for (i, conv) in COMMANDS.iter().enumerate() {
            let name = mapping.fmu_name(conv);
            match md.variables.get(name) {
                Some(v) if v.causality == Causality::Output && v.real => {
                    outputs.push((v.vr, i, name.to_string()))
                }
                Some(_) => return Err(format!("{name} is not a Real output")),
                None if i == 0 => {} // throttle: the trim's is held
                None => {
                    return Err(format!(
                        "no output {name} (the commands are throttle, elevator_deg, aileron_deg, rudder_deg; throttle may be left out)"
                    ));
                }
            }
        }
        let trim = TRIM
            .iter()
            .enumerate()
            .filter_map(|(i, conv)| {
                let v = md.variables.get(mapping.fmu_name(conv))?;
                (v.causality == Causality::Parameter && v.real).then_some((v.vr, i))
            })
            .collect();
        Ok(Self {
            inputs,
            outputs,
            trim,
        })
    }
}

impl Api {
    fn of(lib: &libloading::Library) -> Result<Self, String> {
        fn sym<T: Copy>(lib: &libloading::Library, name: &str) -> Result<T, String> {
            // SAFETY: the FMI 2.0 signature of `name` is T (the standard's header).
            unsafe { lib.get::<T>(name.as_bytes()) }
                .map(|s| *s)
                .map_err(|e| format!("{name}: {e} (not an FMI 2.0 binary?)"))
        }
        Ok(Self {
            instantiate: sym(lib, "fmi2Instantiate")?,
            free_instance: sym(lib, "fmi2FreeInstance")?,
            setup_experiment: sym(lib, "fmi2SetupExperiment")?,
            enter_init: sym(lib, "fmi2EnterInitializationMode")?,
            exit_init: sym(lib, "fmi2ExitInitializationMode")?,
            terminate: sym(lib, "fmi2Terminate")?,
            set_real: sym(lib, "fmi2SetReal")?,
            get_real: sym(lib, "fmi2GetReal")?,
            do_step: sym(lib, "fmi2DoStep")?,
        })
    }
}

/// Removes an unpacked FMU unless forgotten.
struct Cleanup(Option<PathBuf>);

impl Drop for Cleanup {
    fn drop(&mut self) {
        if let Some(d) = self.0.take() {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

const UNPACK_PREFIX: &str = "hil-fmu-";

fn unpack_dir() -> PathBuf {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("{UNPACK_PREFIX}{}-{n}", std::process::id()))
}

/// Remove the unpacked FMUs in `tmp` of processes that no longer run: a host killed by
/// SIGKILL cannot remove its own (its `Cleanup` never drops). A directory whose process
/// still exists (or a pid reused since) is left. Returns how many were removed.
fn remove_orphans(tmp: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(tmp) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(UNPACK_PREFIX))
            .and_then(|rest| rest.split_once('-'))
            .and_then(|(pid, n)| n.parse::<u32>().ok().and(pid.parse::<u32>().ok()))
        else {
            continue;
        };
        if pid != std::process::id()
            && !Path::new("/proc").join(pid.to_string()).exists()
            && std::fs::remove_dir_all(e.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// A `file://` URI of an absolute path, with the characters a URI cannot hold escaped.
fn file_uri(p: &Path) -> String {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An unpacked FMU of a process that is gone is removed; one of a live process, this
    /// one's, and anything not named like one are left.
    #[test]
    fn orphaned_unpack_dirs_of_dead_processes_are_removed() {
        let tmp = std::env::temp_dir().join(format!("hil-fmu-orphans-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        // A pid above the kernel's pid_max is never a live process.
        let dead = tmp.join(format!("{UNPACK_PREFIX}4294967294-0"));
        let live = tmp.join(format!("{UNPACK_PREFIX}1-0"));
        let own = tmp.join(format!("{UNPACK_PREFIX}{}-3", std::process::id()));
        let other = tmp.join(format!("{UNPACK_PREFIX}notapid-0"));
        for d in [&dead, &live, &own, &other] {
            std::fs::create_dir_all(d.join("binaries")).unwrap();
        }
        assert_eq!(remove_orphans(&tmp), 1);
        assert!(!dead.exists());
        assert!(live.exists() && own.exists() && other.exists());
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    fn md(vars: &str) -> ModelDescription {
        ModelDescription::parse(&format!(
            r#"<fmiModelDescription fmiVersion="2.0" guid="g"><CoSimulation modelIdentifier="m"/><ModelVariables>{vars}</ModelVariables></fmiModelDescription>"#
        ))
        .unwrap()
    }

    fn var(name: &str, vr: u32, causality: &str) -> String {
        format!(
            r#"<ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}"><Real/></ScalarVariable>"#
        )
    }

    #[test]
    fn the_convention_is_matched_by_name_or_through_the_mapping() {
        let surfaces = var("elevator_deg", 10, "output")
            + &var("aileron_deg", 11, "output")
            + &var("rudder_deg", 12, "output");
        let ok = md(&(var("alpha_rad", 1, "input")
            + &var("alpha_ref_rad", 2, "input")
            + &surfaces
            + &var("elevator_trim_deg", 20, "parameter")));
        let p = Plan::of(&ok, &Mapping::default()).unwrap();
        assert_eq!(p.inputs.len(), 2);
        assert_eq!(
            p.outputs.iter().map(|o| o.1).collect::<Vec<_>>(),
            vec![1, 2, 3]
        );
        assert_eq!(p.trim, vec![(20, 1)]);
        let foreign = md(&(var("AoA", 1, "input") + &surfaces));
        let e = Plan::of(&foreign, &Mapping::default()).err().unwrap();
        assert!(e.contains("input AoA is not one the host feeds"), "{e}");
        let m = Mapping {
            names: [("alpha_rad".to_string(), "AoA".to_string())].into(),
        };
        assert!(Plan::of(&foreign, &m).is_ok());
        let no_rudder = md(&(var("alpha_rad", 1, "input")
            + &var("elevator_deg", 10, "output")
            + &var("aileron_deg", 11, "output")));
        let e = Plan::of(&no_rudder, &Mapping::default()).err().unwrap();
        assert!(e.contains("no output rudder_deg"), "{e}");
    }

    #[test]
    fn a_mapping_file_naming_something_outside_the_convention_is_refused() {
        let d = std::env::temp_dir().join(format!("fmu-host-map-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("map.toml");
        std::fs::write(&f, "[names]\nalpha = \"AoA\"\n").unwrap();
        let e = Mapping::load(&f).unwrap_err().to_string();
        assert!(
            e.contains("map.toml") && e.contains("names.alpha") && e.contains("alpha_rad"),
            "{e}"
        );
        std::fs::write(&f, "[nams]\n").unwrap();
        assert!(Mapping::load(&f).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn file_uris_escape_what_a_uri_cannot_hold() {
        assert_eq!(file_uri(Path::new("/tmp/a b/r")), "file:///tmp/a%20b/r");
    }
}
