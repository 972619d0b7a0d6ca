//! What the host needs of an FMU's `modelDescription.xml` (FMI 2.0).

use std::collections::BTreeMap;

/// A variable's causality (FMI 2.0 names; `local` when absent).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the host before each step.
    Input,
    /// Read after each step.
    Output,
    /// Set before initialization ends.
    Parameter,
    /// Anything else (`local`, `independent`, `calculatedParameter`).
    Other,
}

/// One scalar variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its value reference.
    pub vr: u32,
    /// Its causality.
    pub causality: Causality,
    /// Whether it is a Real (the only type the host exchanges).
    pub real: bool,
}

/// The parts of a model description the host uses.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub fmi_version: String,
    /// `guid`, passed back to `fmi2Instantiate`.
    pub guid: String,
    /// `modelName`.
    pub model_name: String,
    /// `CoSimulation/@modelIdentifier`: the binary's name.
    pub model_identifier: String,
    /// Variables by name.
    pub variables: BTreeMap<String, Variable>,
}

/// Why a model description could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// Not well-formed XML.
    #[error("not XML: {0}")]
    Xml(String),
    /// A required element or attribute is missing or malformed.
    #[error("{0}")]
    Schema(String),
    /// Another FMI version.
    #[error("fmiVersion {0}: this host imports FMI 2.0 co-simulation FMUs")]
    Version(String),
    /// No `<CoSimulation>`: a model-exchange-only FMU.
    #[error(
        "no <CoSimulation> element: a model-exchange FMU (this host imports co-simulation FMUs; export with a solver inside)"
    )]
    NotCoSimulation,
}

impl ModelDescription {
    /// Parse `modelDescription.xml` text.
    pub fn parse(xml: &str) -> Result<Self, DescriptionError> {
        let doc =
            roxmltree::Document::parse(xml).map_err(|e| DescriptionError::Xml(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(DescriptionError::Schema(format!(
                "the root element is <{}>, not <fmiModelDescription>",
                root.tag_name().name()
            )));
        }
        let attr = |name: &str| {
            root.attribute(name).map(str::to_string).ok_or_else(|| {
                DescriptionError::Schema(format!("<fmiModelDescription> has no {name}"))
            })
        };
        let fmi_version = attr("fmiVersion")?;
        if !fmi_version.starts_with("2.") {
            return Err(DescriptionError::Version(fmi_version));
        }
        let guid = attr("guid")?;
        let model_name = root.attribute("modelName").unwrap_or("").to_string();
        let cs = root
            .children()
            .find(|n| n.has_tag_name("CoSimulation"))
            .ok_or(DescriptionError::NotCoSimulation)?;
        let model_identifier = cs
            .attribute("modelIdentifier")
            .ok_or_else(|| {
                DescriptionError::Schema("<CoSimulation> has no modelIdentifier".into())
            })?
            .to_string();
        let mut variables = BTreeMap::new();
        if let Some(mv) = root.children().find(|n| n.has_tag_name("ModelVariables")) {
            for v in mv.children().filter(|n| n.has_tag_name("ScalarVariable")) {
                let name = v.attribute("name").ok_or_else(|| {
                    DescriptionError::Schema("a <ScalarVariable> has no name".into())
                })?;
                let vr = v
                    .attribute("valueReference")
                    .and_then(|s| s.trim().parse::<u32>().ok())
                    .ok_or_else(|| {
                        DescriptionError::Schema(format!(
                            "variable {name}: no valueReference, or not an unsigned integer"
                        ))
                    })?;
                let causality = match v.attribute("causality").unwrap_or("local") {
                    "input" => Causality::Input,
                    "output" => Causality::Output,
                    "parameter" => Causality::Parameter,
                    _ => Causality::Other,
                };
                let real = v.children().any(|n| n.has_tag_name("Real"));
                variables.insert(
                    name.to_string(),
                    Variable {
                        vr,
                        causality,
                        real,
                    },
                );
            }
        }
        Ok(Self {
            fmi_version,
            guid,
            model_name,
            model_identifier,
            variables,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_description_gives_its_variables_and_a_wrong_one_says_why() {
        let md = ModelDescription::parse(
            r#"<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" guid="{g}" modelName="M">
            <CoSimulation modelIdentifier="m"/>
            <ModelVariables>
              <ScalarVariable name="alpha_rad" valueReference="3" causality="input"><Real/></ScalarVariable>
              <ScalarVariable name="mode" valueReference="1" causality="parameter"><Integer/></ScalarVariable>
              <ScalarVariable name="x" valueReference="2"><Real/></ScalarVariable>
            </ModelVariables></fmiModelDescription>"#,
        )
        .unwrap();
        assert_eq!(md.model_identifier, "m");
        assert_eq!(
            md.variables["alpha_rad"],
            Variable {
                vr: 3,
                causality: Causality::Input,
                real: true
            }
        );
        assert!(!md.variables["mode"].real);
        assert_eq!(md.variables["x"].causality, Causality::Other);
        let v3 = ModelDescription::parse(
            r#"<fmiModelDescription fmiVersion="3.0" instantiationToken="t"><CoSimulation modelIdentifier="m"/></fmiModelDescription>"#,
        );
        assert_eq!(v3, Err(DescriptionError::Version("3.0".into())));
        let me = ModelDescription::parse(
            r#"<fmiModelDescription fmiVersion="2.0" guid="g"><ModelExchange modelIdentifier="m"/></fmiModelDescription>"#,
        );
        assert_eq!(me, Err(DescriptionError::NotCoSimulation));
        assert!(matches!(
            ModelDescription::parse("<a"),
            Err(DescriptionError::Xml(_))
        ));
    }
}
