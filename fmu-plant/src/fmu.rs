//! An FMU file unpacked, described and instantiated for co-simulation, FMI 2.0 or 3.0 behind
//! one small interface: real values in and out by value reference, and `doStep`.

use crate::FmuError;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::traits::{FmiImport, FmiInstance};
use std::io::Read;
use std::path::Path;

/// The FMI major version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// What a variable is for (the modelDescription's `causality`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before initialization.
    Parameter,
    /// Computed from parameters.
    CalculatedParameter,
    /// Set by the importer at every step.
    Input,
    /// Computed by the FMU.
    Output,
    /// Internal.
    Local,
    /// Time.
    Independent,
    /// Anything else (FMI 3.0 structural parameters).
    Other,
}

impl Causality {
    /// The modelDescription's spelling.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
            Causality::Other => "structuralParameter",
        }
    }
}

/// One variable of the modelDescription.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// Its causality.
    pub causality: Causality,
    /// True for a real (FMI 2.0 `Real`, FMI 3.0 `Float64`) scalar.
    pub is_real: bool,
}

/// The parts of a modelDescription the plant needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// FMI 2.0 or 3.0.
    pub version: FmiVersion,
    /// `modelName`.
    pub model_name: String,
    /// `generationTool`, if given.
    pub generation_tool: Option<String>,
    /// True if the FMU has a co-simulation interface.
    pub co_simulation: bool,
    /// Every variable.
    pub variables: Vec<Variable>,
}

impl Description {
    /// The variable named `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The real variable `name` with one of `causalities`; `field` names the config field in
    /// the error.
    pub fn real(&self, field: &str, name: &str, causalities: &[Causality]) -> Result<u32, FmuError> {
        let v = self
            .variable(name)
            .ok_or_else(|| FmuError::new(field, format!("the FMU {:?} has no variable {name:?}", self.model_name)))?;
        if !v.is_real {
            return Err(FmuError::new(
                field,
                format!("expected a real (Float64) variable, {name:?} is not"),
            ));
        }
        if !causalities.contains(&v.causality) {
            let expected: Vec<&str> = causalities.iter().map(|c| c.name()).collect();
            return Err(FmuError::new(
                field,
                format!(
                    "expected a variable of causality {}, {name:?} has causality {}",
                    expected.join(" or "),
                    v.causality.name()
                ),
            ));
        }
        Ok(v.value_reference)
    }
}

/// An FMU file unpacked into a folder of its own (removed when this is dropped).
pub struct Unpacked {
    description: Description,
    import: Import,
}

enum Import {
    V2(Fmi2Import),
    V3(Fmi3Import),
}

fn fmi2_causality(c: &fmi::fmi2::schema::Causality) -> Causality {
    use fmi::fmi2::schema::Causality as C;
    match c {
        C::Parameter => Causality::Parameter,
        C::CalculatedParameter => Causality::CalculatedParameter,
        C::Input => Causality::Input,
        C::Output => Causality::Output,
        C::Local => Causality::Local,
        C::Independent => Causality::Independent,
    }
}

fn fmi3_causality(c: fmi::fmi3::schema::Causality) -> Causality {
    use fmi::fmi3::schema::Causality as C;
    match c {
        C::Parameter => Causality::Parameter,
        C::CalculatedParameter => Causality::CalculatedParameter,
        C::Input => Causality::Input,
        C::Output => Causality::Output,
        C::Local => Causality::Local,
        C::Independent => Causality::Independent,
        _ => Causality::Other,
    }
}

const FIELD: &str = "plant.fmu_file";

impl Unpacked {
    /// Unpacks `file` into a new folder under `into` and parses its modelDescription. A file
    /// that is not a zip archive, has no modelDescription.xml, or one that does not parse, is
    /// refused naming the file.
    pub fn open(file: &Path, into: &Path) -> Result<Self, FmuError> {
        let shown = file.display();
        let reader = std::fs::File::open(file)
            .map_err(|e| FmuError::new(FIELD, format!("{shown}: cannot open the FMU: {e}")))?;
        let mut archive = zip::ZipArchive::new(reader)
            .map_err(|e| FmuError::new(FIELD, format!("{shown}: not an FMU (expected a zip archive): {e}")))?;
        let mut xml = String::new();
        archive
            .by_name("modelDescription.xml")
            .map_err(|_| {
                FmuError::new(
                    FIELD,
                    format!("{shown}: not an FMU (no modelDescription.xml in the archive)"),
                )
            })?
            .read_to_string(&mut xml)
            .map_err(|e| {
                FmuError::new(
                    FIELD,
                    format!("{shown}: modelDescription.xml is not readable text: {e}"),
                )
            })?;
        std::fs::create_dir_all(into).map_err(|e| {
            FmuError::new(
                FIELD,
                format!("{}: cannot create the unpack folder: {e}", into.display()),
            )
        })?;
        let dir = tempfile::Builder::new().prefix("fmu-").tempdir_in(into).map_err(|e| {
            FmuError::new(
                FIELD,
                format!("{}: cannot create the unpack folder: {e}", into.display()),
            )
        })?;
        archive
            .extract(dir.path())
            .map_err(|e| FmuError::new(FIELD, format!("{shown}: cannot unpack: {e}")))?;
        let bad_xml = |e: &dyn std::fmt::Display| FmuError::new(FIELD, format!("{shown}: modelDescription.xml: {e}"));
        let version = if xml.contains("fmiVersion=\"3.") {
            FmiVersion::V3
        } else if xml.contains("fmiVersion=\"2.") {
            FmiVersion::V2
        } else {
            return Err(bad_xml(&"expected fmiVersion 2.0 or 3.0"));
        };
        let (description, import) = match version {
            FmiVersion::V2 => {
                let import = Fmi2Import::new(dir, &xml).map_err(|e| bad_xml(&e))?;
                let md = import.model_description();
                let variables = md
                    .get_model_variables()
                    .map(|v| Variable {
                        name: v.name.clone(),
                        value_reference: v.value_reference,
                        causality: fmi2_causality(&v.causality),
                        is_real: matches!(v.elem, fmi::fmi2::schema::ScalarVariableElement::Real(_)),
                    })
                    .collect();
                let d = Description {
                    version,
                    model_name: md.model_name.clone(),
                    generation_tool: md.generation_tool.clone(),
                    co_simulation: md.co_simulation.is_some(),
                    variables,
                };
                (d, Import::V2(import))
            }
            FmiVersion::V3 => {
                let import = Fmi3Import::new(dir, &without_variable_units(&xml)).map_err(|e| bad_xml(&e))?;
                let md = import.model_description();
                let variables = md
                    .model_variables
                    .variables
                    .iter()
                    .map(|v| {
                        use fmi::schema::fmi3::AbstractVariableTrait;
                        let a: &dyn AbstractVariableTrait = match v {
                            fmi::schema::fmi3::Variable::Float64(f) => f,
                            fmi::schema::fmi3::Variable::Float32(f) => f,
                            fmi::schema::fmi3::Variable::Int8(f) => f,
                            fmi::schema::fmi3::Variable::UInt8(f) => f,
                            fmi::schema::fmi3::Variable::Int16(f) => f,
                            fmi::schema::fmi3::Variable::UInt16(f) => f,
                            fmi::schema::fmi3::Variable::Int32(f) => f,
                            fmi::schema::fmi3::Variable::UInt32(f) => f,
                            fmi::schema::fmi3::Variable::Int64(f) => f,
                            fmi::schema::fmi3::Variable::UInt64(f) => f,
                            fmi::schema::fmi3::Variable::Boolean(f) => f,
                            fmi::schema::fmi3::Variable::String(f) => f,
                            fmi::schema::fmi3::Variable::Binary(f) => f,
                            fmi::schema::fmi3::Variable::Clock(f) => f,
                        };
                        Variable {
                            name: a.name().to_string(),
                            value_reference: a.value_reference(),
                            causality: fmi3_causality(a.causality()),
                            is_real: matches!(v, fmi::schema::fmi3::Variable::Float64(_)),
                        }
                    })
                    .collect();
                let d = Description {
                    version,
                    model_name: md.model_name.clone(),
                    generation_tool: md.generation_tool.clone(),
                    co_simulation: md.co_simulation.is_some(),
                    variables,
                };
                (d, Import::V3(import))
            }
        };
        Ok(Self { description, import })
    }

    /// The modelDescription's parts the plant uses.
    pub fn description(&self) -> &Description {
        &self.description
    }

    /// The FMU's platform binary for this machine, as a path inside the archive
    /// (`binaries/<platform>/<id>.so`); refused naming the file when the archive lacks it.
    pub fn binary_in_archive(&self) -> Result<std::path::PathBuf, FmuError> {
        self.binary_paths().map(|(_, relative)| relative)
    }

    /// The FMU's platform binary for this machine, where it was unpacked; refused as
    /// [`Self::binary_in_archive`].
    pub fn binary(&self) -> Result<std::path::PathBuf, FmuError> {
        self.binary_paths().map(|(folder, relative)| folder.join(relative))
    }

    /// The folder the archive was unpacked into and the binary's path inside it.
    fn binary_paths(&self) -> Result<(std::path::PathBuf, std::path::PathBuf), FmuError> {
        let (relative, folder) = match &self.import {
            Import::V2(i) => {
                let id = co_simulation_id_v2(i)?;
                (i.shared_lib_path(&id), i.archive_path())
            }
            Import::V3(i) => {
                let id = co_simulation_id_v3(i)?;
                (i.shared_lib_path(&id), i.archive_path())
            }
        };
        let relative = relative.map_err(|e| FmuError::new(FIELD, format!("no FMU binary for this platform: {e}")))?;
        if !folder.join(&relative).is_file() {
            return Err(FmuError::new(
                FIELD,
                format!(
                    "the FMU has no binary for this platform (expected {} in the archive)",
                    relative.display()
                ),
            ));
        }
        Ok((folder.to_path_buf(), relative))
    }

    /// Instantiates the FMU for co-simulation.
    pub fn instantiate(&self, name: &str) -> Result<Instance, FmuError> {
        self.binary()?;
        let failed = |e: fmi::Error| FmuError::new(FIELD, format!("cannot instantiate the FMU: {e}"));
        Ok(match &self.import {
            Import::V2(i) => Instance::V2(i.instantiate_cs(name, false, false).map_err(failed)?),
            Import::V3(i) => {
                use fmi::fmi3::Fmi3Model;
                Instance::V3(
                    i.instantiate_cs(name, false, false, false, false, &[])
                        .map_err(failed)?,
                )
            }
        })
    }
}

/// Attributes of FMI 3.0 real variables that fmi-schema 0.8 does not know (and refuses):
/// units and scaling, which the loop does not use (docs/fmu.md, "What the fmi crate lacks").
const UNKNOWN_REAL_ATTRIBUTES: [&str; 6] = [
    "quantity",
    "unit",
    "displayUnit",
    "relativeQuantity",
    "unbounded",
    "nominal",
];

/// `xml` with [`UNKNOWN_REAL_ATTRIBUTES`] removed from every `<Float64`/`<Float32` element
/// (variables and type definitions alike), everything else byte for byte.
pub fn without_variable_units(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len());
    let mut rest = xml;
    loop {
        let next = ["<Float64", "<Float32"]
            .iter()
            .filter_map(|t| rest.find(t).map(|i| i + t.len()))
            .min();
        let Some(start) = next else {
            out.push_str(rest);
            return out;
        };
        out.push_str(&rest[..start]);
        rest = &rest[start..];
        // the element's attributes end at the first '>' outside a quoted value
        let mut quote = None;
        let end = rest
            .char_indices()
            .find(|&(_, c)| match quote {
                Some(q) if c == q => {
                    quote = None;
                    false
                }
                Some(_) => false,
                None if c == '"' || c == '\'' => {
                    quote = Some(c);
                    false
                }
                None => c == '>',
            })
            .map_or(rest.len(), |(i, _)| i);
        out.push_str(&strip_attributes(&rest[..end]));
        rest = &rest[end..];
    }
}

/// The attribute text of one element without [`UNKNOWN_REAL_ATTRIBUTES`].
fn strip_attributes(attrs: &str) -> String {
    let mut out = String::with_capacity(attrs.len());
    let mut rest = attrs;
    while !rest.is_empty() {
        let ws = rest.len() - rest.trim_start().len();
        let (space, tail) = rest.split_at(ws);
        let Some(eq) = tail.find('=') else {
            out.push_str(rest);
            break;
        };
        let name = tail[..eq].trim();
        let after = tail[eq + 1..].trim_start();
        let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            out.push_str(rest);
            break;
        };
        let Some(close) = after[1..].find(q) else {
            out.push_str(rest);
            break;
        };
        let consumed = tail.len() - after.len() + close + 2;
        if !UNKNOWN_REAL_ATTRIBUTES.contains(&name) {
            out.push_str(space);
            out.push_str(&tail[..consumed]);
        }
        rest = &tail[consumed..];
    }
    out
}

fn co_simulation_id_v2(i: &Fmi2Import) -> Result<String, FmuError> {
    i.model_description()
        .co_simulation
        .as_ref()
        .map(|cs| cs.model_identifier.clone())
        .ok_or_else(not_co_simulation)
}

fn co_simulation_id_v3(i: &Fmi3Import) -> Result<String, FmuError> {
    i.model_description()
        .co_simulation
        .as_ref()
        .map(|cs| cs.model_identifier.clone())
        .ok_or_else(not_co_simulation)
}

fn not_co_simulation() -> FmuError {
    FmuError::new(
        FIELD,
        "expected a co-simulation FMU, this one has no CoSimulation interface (model exchange only)",
    )
}

/// A co-simulation instance (held boxed by the rig: the bindings' function tables are large).
#[allow(clippy::large_enum_variant)]
pub enum Instance {
    /// FMI 2.0.
    V2(fmi::fmi2::instance::InstanceCS),
    /// FMI 3.0.
    V3(fmi::fmi3::instance::InstanceCS),
}

/// An FMI call that did not return OK or Warning.
#[derive(Debug, Clone, PartialEq)]
pub struct CallError(pub String);

fn call<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> Result<(), CallError> {
    r.map(|_| ()).map_err(|e| CallError(format!("{what} returned {e:?}")))
}

impl Instance {
    /// Sets real values by value reference.
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => {
                use fmi::fmi2::instance::Common;
                call("fmi2SetReal", i.set_real(vrs, values))
            }
            Instance::V3(i) => {
                use fmi::fmi3::GetSet;
                call("fmi3SetFloat64", i.set_float64(vrs, values))
            }
        }
    }

    /// Reads real values by value reference.
    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => {
                use fmi::fmi2::instance::Common;
                call("fmi2GetReal", i.get_real(vrs, values))
            }
            Instance::V3(i) => {
                use fmi::fmi3::GetSet;
                call("fmi3GetFloat64", i.get_float64(vrs, values))
            }
        }
    }

    /// Enters and leaves initialization mode at t = 0 (start values set before).
    pub fn initialize(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => {
                use fmi::fmi2::instance::Common;
                call("fmi2SetupExperiment", i.setup_experiment(None, 0.0, None))?;
                call("fmi2EnterInitializationMode", Common::enter_initialization_mode(i))?;
                call("fmi2ExitInitializationMode", Common::exit_initialization_mode(i))
            }
            Instance::V3(i) => {
                call(
                    "fmi3EnterInitializationMode",
                    i.enter_initialization_mode(None, 0.0, None),
                )?;
                call("fmi3ExitInitializationMode", i.exit_initialization_mode())
            }
        }
    }

    /// One communication step `[t, t + h)`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => {
                use fmi::fmi2::instance::CoSimulation;
                call("fmi2DoStep", i.do_step(t, h, true))
            }
            Instance::V3(i) => {
                use fmi::fmi3::CoSimulation;
                let (mut event, mut terminate, mut early) = (false, false, false);
                let mut last = t;
                call(
                    "fmi3DoStep",
                    i.do_step(t, h, true, &mut event, &mut terminate, &mut early, &mut last),
                )?;
                if terminate {
                    return Err(CallError(format!(
                        "fmi3DoStep asked to terminate the simulation at t = {last} s"
                    )));
                }
                Ok(())
            }
        }
    }

    /// Ends the simulation (`fmiTerminate`); the instance is freed when dropped.
    pub fn terminate(&mut self) {
        match self {
            Instance::V2(i) => {
                let _ = i.terminate();
            }
            Instance::V3(i) => {
                let _ = i.terminate();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_attributes_of_real_variables_are_removed_and_nothing_else() {
        let xml = r#"<ModelVariables><Float64 name="x" valueReference="1" unit="m" causality="output" displayUnit='mm' nominal="1e-3"/><Int32 name="n" unit="1"/><Float32 name="a>b" quantity="Q" start="2"></Float32></ModelVariables>"#;
        let got = without_variable_units(xml);
        assert_eq!(
            got,
            r#"<ModelVariables><Float64 name="x" valueReference="1" causality="output"/><Int32 name="n" unit="1"/><Float32 name="a>b" start="2"></Float32></ModelVariables>"#
        );
        assert_eq!(without_variable_units("<a/>"), "<a/>");
    }
}
