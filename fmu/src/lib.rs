//! The F-16 plant as an FMI 2.0 co-simulation FMU (`hil fmu export`).
//!
//! The FMU is the plant of a scenario: the F-16 with its model options and damage
//! schedule, behind the scenario's actuators (second order, rate limits, transport
//! delay), integrated with RK4 at the base rate. Inputs are the four commands, outputs the
//! 13 states in the wire contract's units and the three surface positions. Its binary is
//! the `f16-fmu` crate (`libf16_fmu.so`, generic over scenarios): it reads the scenario
//! from the FMU's `resources/scenario.toml`. This crate holds what both sides share (the
//! variable table) and writes `modelDescription.xml` and the archive.

use std::io::Write as _;
use std::path::Path;

/// The FMU's model identifier: the binary is `binaries/linux64/f16_fmu.so`.
pub const MODEL_IDENTIFIER: &str = "f16_fmu";

/// The scenario inside the FMU, relative to its resources directory.
pub const SCENARIO_FILE: &str = "scenario.toml";

/// The GUID inside the FMU (the binary checks the importer's against it).
pub const GUID_FILE: &str = "guid.txt";

/// Input or output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before each step.
    Input,
    /// Read after each step.
    Output,
}

/// One scalar variable of the FMU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Its value reference (its index in [`VARIABLES`]).
    pub vr: u32,
    /// Name (the wire contract's).
    pub name: &'static str,
    /// Input or output.
    pub causality: Causality,
    /// Unit (declared in the model description's unit definitions).
    pub unit: &'static str,
    /// What it is.
    pub description: &'static str,
}

macro_rules! var {
    ($vr:expr, $name:expr, $c:ident, $unit:expr, $d:expr) => {
        Variable {
            vr: $vr,
            name: $name,
            causality: Causality::$c,
            unit: $unit,
            description: $d,
        }
    };
}

/// Value references 0-3: the commands (inputs); 4-16: the states x(t) (outputs, model
/// order); 17-19: the surface positions applied over the last step (outputs).
pub const VARIABLES: [Variable; 20] = [
    var!(0, "throttle", Input, "1", "throttle command, 0 (idle) .. 1"),
    var!(
        1,
        "elevator_cmd_deg",
        Input,
        "deg",
        "elevator command, -25 .. 25; positive nose-down"
    ),
    var!(
        2,
        "aileron_cmd_deg",
        Input,
        "deg",
        "aileron command, -21.5 .. 21.5; positive rolls left"
    ),
    var!(
        3,
        "rudder_cmd_deg",
        Input,
        "deg",
        "rudder command, -30 .. 30; positive yaws nose-left"
    ),
    var!(4, "vt_ft_s", Output, "ft/s", "true airspeed"),
    var!(5, "alpha_rad", Output, "rad", "angle of attack"),
    var!(6, "beta_rad", Output, "rad", "sideslip"),
    var!(7, "phi_rad", Output, "rad", "bank angle"),
    var!(8, "theta_rad", Output, "rad", "pitch angle"),
    var!(9, "psi_rad", Output, "rad", "heading"),
    var!(10, "p_rad_s", Output, "rad/s", "roll rate"),
    var!(11, "q_rad_s", Output, "rad/s", "pitch rate"),
    var!(12, "r_rad_s", Output, "rad/s", "yaw rate"),
    var!(13, "north_ft", Output, "ft", "north position"),
    var!(14, "east_ft", Output, "ft", "east position"),
    var!(15, "altitude_ft", Output, "ft", "altitude"),
    var!(16, "power_pct", Output, "%", "engine power"),
    var!(
        17,
        "elevator_deg",
        Output,
        "deg",
        "elevator position over the last step"
    ),
    var!(
        18,
        "aileron_deg",
        Output,
        "deg",
        "aileron position over the last step"
    ),
    var!(
        19,
        "rudder_deg",
        Output,
        "deg",
        "rudder position over the last step"
    ),
];

/// First value reference of the parameters ([`parameters`]).
pub const VR_PARAMETERS: u32 = VARIABLES.len() as u32;

/// What a parameter of the FMU sets in its scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterKind {
    /// `flight.vt_ft_s`: the trim airspeed.
    VtFtS,
    /// `flight.altitude_ft`: the trim altitude.
    AltitudeFt,
    /// `flight.xcg`: the centre of gravity.
    Xcg,
    /// `damage[event].<surface>`: an effectiveness the scenario's damage event sets
    /// (surface 0 elevator, 1 aileron, 2 rudder).
    Damage {
        /// Index in the scenario's `damage` list.
        event: usize,
        /// 0 elevator, 1 aileron, 2 rudder.
        surface: usize,
    },
}

/// One parameter: a value of the scenario the importer may set before initialization
/// ends (`causality="parameter"`, `variability="fixed"`); the trim is recomputed from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its value reference (`VR_PARAMETERS` + its index in [`parameters`]).
    pub vr: u32,
    /// Its name: the scenario's field path (`flight.xcg`, `damage[0].elevator`).
    pub name: String,
    /// Unit.
    pub unit: &'static str,
    /// What it is, with the allowed range.
    pub description: String,
    /// What it sets.
    pub kind: ParameterKind,
}

const SURFACES: [&str; 3] = ["elevator", "aileron", "rudder"];

impl ParameterKind {
    /// Its value in `s`.
    pub fn get(self, s: &scenario::Scenario) -> f64 {
        match self {
            Self::VtFtS => s.flight.vt_ft_s,
            Self::AltitudeFt => s.flight.altitude_ft,
            Self::Xcg => s.flight.xcg,
            Self::Damage { event, surface } => {
                let d = &s.damage[event];
                [d.elevator, d.aileron, d.rudder][surface].unwrap_or(f64::NAN)
            }
        }
    }

    /// Set it in `s` (not validated: [`scenario::Scenario::validate`] is).
    pub fn set(self, s: &mut scenario::Scenario, v: f64) {
        match self {
            Self::VtFtS => s.flight.vt_ft_s = v,
            Self::AltitudeFt => s.flight.altitude_ft = v,
            Self::Xcg => s.flight.xcg = v,
            Self::Damage { event, surface } => {
                let d = &mut s.damage[event];
                *[&mut d.elevator, &mut d.aileron, &mut d.rudder][surface] = Some(v);
            }
        }
    }
}

/// The parameters of an FMU of `s`: the trim point, xcg, and every effectiveness its
/// damage events set. The binary derives the same table from the scenario it carries.
pub fn parameters(s: &scenario::Scenario) -> Vec<Parameter> {
    let mut out = vec![
        (
            "flight.vt_ft_s".to_string(),
            "ft/s",
            "trim true airspeed, (0, 3000]".to_string(),
            ParameterKind::VtFtS,
        ),
        (
            "flight.altitude_ft".into(),
            "ft",
            "trim altitude, [0, 50000]".into(),
            ParameterKind::AltitudeFt,
        ),
        (
            "flight.xcg".into(),
            "1",
            "centre of gravity, fraction of the mean chord, [0, 1]".into(),
            ParameterKind::Xcg,
        ),
    ];
    for (event, d) in s.damage.iter().enumerate() {
        for (surface, f) in [d.elevator, d.aileron, d.rudder].into_iter().enumerate() {
            if f.is_some() {
                out.push((
                    format!("damage[{event}].{}", SURFACES[surface]),
                    "1",
                    format!(
                        "{} effectiveness from {} s on (1 intact), [0, 1]",
                        SURFACES[surface], d.at_s
                    ),
                    ParameterKind::Damage { event, surface },
                ));
            }
        }
    }
    out.into_iter()
        .enumerate()
        .map(|(i, (name, unit, description, kind))| Parameter {
            vr: VR_PARAMETERS + i as u32,
            name,
            unit,
            description,
            kind,
        })
        .collect()
}

/// First value reference of the states.
pub const VR_STATE: u32 = 4;
/// First value reference of the surface positions.
pub const VR_SURFACES: u32 = 17;

/// Why an FMU could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The scenario's initial condition could not be trimmed.
    #[error("initial trim: {0}")]
    Trim(f16_model::TrimError),
    /// The binary to package is missing.
    #[error("{}: the FMU's binary is missing (build it: cargo build --release -p f16-fmu)", .0.display())]
    NoBinary(std::path::PathBuf),
    /// Reading or writing a file failed.
    #[error("{what} {}: {source}", path.display())]
    Io {
        /// `reading`, `writing`.
        what: &'static str,
        /// The file.
        path: std::path::PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The archive could not be written.
    #[error("writing {}: {source}", path.display())]
    Zip {
        /// The archive.
        path: std::path::PathBuf,
        /// The zip writer's error.
        source: zip::result::ZipError,
    },
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for ExportError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The GUID of an FMU of this scenario text: a digest of it, in GUID form.
pub fn guid(scenario_toml: &str) -> String {
    use sha2::Digest as _;
    let h = sha2::Sha256::digest(scenario_toml.as_bytes());
    let x: String = h.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// `modelDescription.xml` for `scenario` (whose resolved TOML is `scenario_toml`).
pub fn model_description(
    scenario: &scenario::Scenario,
    scenario_toml: &str,
) -> Result<String, ExportError> {
    let trim = scenario.trim()?;
    let u0 = trim.control.as_array();
    let mut o = String::new();
    o.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    o.push_str(&format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\" description=\"{}\" generationTool=\"hil {}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n",
        xml_escape(&format!("F16 {}", scenario.name)),
        guid(scenario_toml),
        xml_escape(&format!(
            "The Stevens & Lewis F-16 behind the actuators of scenario {} (damage schedule included), RK4 at {} Hz; communication steps are whole base periods",
            scenario.name, scenario.rates.base_rate_hz
        )),
        env!("CARGO_PKG_VERSION"),
    ));
    o.push_str(&format!(
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" canHandleVariableCommunicationStepSize=\"true\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" needsExecutionTool=\"false\"/>\n"
    ));
    o.push_str("  <UnitDefinitions>\n");
    let params = parameters(scenario);
    let mut units: Vec<&str> = VARIABLES.iter().map(|v| v.unit).collect();
    units.extend(params.iter().map(|p| p.unit));
    units.sort_unstable();
    units.dedup();
    for u in units {
        o.push_str(&format!("    <Unit name=\"{}\"/>\n", xml_escape(u)));
    }
    o.push_str("  </UnitDefinitions>\n");
    o.push_str(&format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>\n",
        scenario.duration_s,
        scenario.base_period_s()
    ));
    o.push_str("  <ModelVariables>\n");
    for v in &VARIABLES {
        let (causality, start) = match v.causality {
            Causality::Input => ("input", format!(" start=\"{}\"", u0[v.vr as usize])),
            Causality::Output => ("output", String::new()),
        };
        o.push_str(&format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" causality=\"{causality}\" variability=\"continuous\" description=\"{}\"><Real unit=\"{}\"{start}/></ScalarVariable>\n",
            v.name,
            v.vr,
            xml_escape(v.description),
            xml_escape(v.unit)
        ));
    }
    for p in &params {
        o.push_str(&format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" causality=\"parameter\" variability=\"fixed\" initial=\"exact\" description=\"{}\"><Real unit=\"{}\" start=\"{}\"/></ScalarVariable>\n",
            xml_escape(&p.name),
            p.vr,
            xml_escape(&p.description),
            xml_escape(p.unit),
            p.kind.get(scenario)
        ));
    }
    o.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for i in &outputs {
        o.push_str(&format!("      <Unknown index=\"{i}\"/>\n"));
    }
    o.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        o.push_str(&format!("      <Unknown index=\"{i}\"/>\n"));
    }
    o.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    Ok(o)
}

/// Write the FMU of `scenario` to `out`: its model description, `binary` (the built
/// `libf16_fmu.so`) as `binaries/linux64/f16_fmu.so`, and the scenario and GUID as
/// resources. Stored entries (no compression): every importer reads them.
pub fn export(scenario: &scenario::Scenario, binary: &Path, out: &Path) -> Result<(), ExportError> {
    let toml = scenario.to_toml();
    let md = model_description(scenario, &toml)?;
    if !binary.is_file() {
        return Err(ExportError::NoBinary(binary.into()));
    }
    let so = std::fs::read(binary).map_err(|source| ExportError::Io {
        what: "reading",
        path: binary.into(),
        source,
    })?;
    let zerr = |source| ExportError::Zip {
        path: out.into(),
        source,
    };
    let file = std::fs::File::create(out).map_err(|source| ExportError::Io {
        what: "creating",
        path: out.into(),
        source,
    })?;
    let mut z = zip::ZipWriter::new(std::io::BufWriter::new(file));
    let stored =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    let id = guid(&toml);
    let entries: [(String, &[u8]); 4] = [
        ("modelDescription.xml".into(), md.as_bytes()),
        (format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), &so),
        (format!("resources/{SCENARIO_FILE}"), toml.as_bytes()),
        (format!("resources/{GUID_FILE}"), id.as_bytes()),
    ];
    for (name, bytes) in entries {
        z.start_file(name, stored).map_err(zerr)?;
        z.write_all(bytes).map_err(|source| ExportError::Io {
            what: "writing",
            path: out.into(),
            source,
        })?;
    }
    z.finish().map_err(zerr)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value references are the table's indices, and the model description lists
    /// every variable with its unit declared.
    #[test]
    fn the_model_description_lists_every_variable_with_declared_units() {
        for (i, v) in VARIABLES.iter().enumerate() {
            assert_eq!(v.vr as usize, i);
        }
        for (i, name) in f16_model::STATE_NAMES.iter().enumerate() {
            assert_eq!(VARIABLES[VR_STATE as usize + i].name, *name);
        }
        let s = scenario::builtin("case1").unwrap();
        let md = model_description(&s, &s.to_toml()).unwrap();
        for v in &VARIABLES {
            assert!(md.contains(&format!("name=\"{}\" valueReference=\"{}\"", v.name, v.vr)));
            assert!(md.contains(&format!("<Unit name=\"{}\"/>", xml_escape(v.unit))));
        }
        assert!(md.contains(&guid(&s.to_toml())));
    }
}
