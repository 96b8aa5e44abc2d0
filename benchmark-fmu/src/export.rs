//! The benchmark plant packed as an FMI 3.0 co-simulation FMU (`testbench export-fmu`): the
//! modelDescription.xml is written from the model's own metadata (the `FmuModel` derive) with
//! units declared (a `Float64Type` per quantity, SI base units), and the shared library cargo
//! built goes to `binaries/x86_64-linux/benchmark_fmu.so`.

use crate::{BenchmarkPlant, UNITS};
use anyhow::{Context, bail};
use fmi::schema::fmi3::{
    BaseUnit, DefaultExperiment, Float64Type, Fmi3CoSimulation, Fmi3ModelDescription, Fmi3Unit, TypeDefinition,
    TypeDefinitions, UnitDefinitions, Variable,
};
use fmi::schema::traits::FmiModelDescription;
use fmi_export::fmi3::Model;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Model identifier: the FMU's binary is `binaries/<platform>/<identifier>.so`.
pub const MODEL_IDENTIFIER: &str = "benchmark_fmu";

/// SI base-unit exponents of each unit the model uses, and a quantity name for its type.
fn unit_definition(unit: &str) -> anyhow::Result<(Fmi3Unit, &'static str)> {
    let base = |kg, m, s, rad| BaseUnit {
        kg: (kg != 0).then_some(kg),
        m: (m != 0).then_some(m),
        s: (s != 0).then_some(s),
        rad: (rad != 0).then_some(rad),
        ..Default::default()
    };
    let (b, quantity) = match unit {
        "m" => (base(0, 1, 0, 0), "Position"),
        "m/s" => (base(0, 1, -1, 0), "Velocity"),
        "N" => (base(1, 1, -2, 0), "Force"),
        "kg" => (base(1, 0, 0, 0), "Mass"),
        "N/m" => (base(1, 0, -2, 0), "Stiffness"),
        "rad/s" => (base(0, 0, -1, 1), "AngularVelocity"),
        "N.s" => (base(1, 1, -1, 0), "Impulse"),
        "s" => (base(0, 0, 1, 0), "Time"),
        other => bail!("no unit definition for {other}"),
    };
    Ok((
        Fmi3Unit {
            name: unit.to_string(),
            base_unit: Some(b),
            ..Default::default()
        },
        quantity,
    ))
}

/// The modelDescription of the benchmark plant: the model's own metadata (the `FmuModel`
/// derive) with every variable's unit declared.
pub fn model_description() -> anyhow::Result<Fmi3ModelDescription> {
    let mut metadata = crate::model_metadata();
    let mut units: Vec<Fmi3Unit> = Vec::new();
    let mut types: Vec<TypeDefinition> = Vec::new();
    for variable in &mut metadata.model_variables.variables {
        let Variable::Float64(v) = variable else { continue };
        let unit = if v.name == "time" {
            "s"
        } else {
            UNITS
                .iter()
                .find(|(name, _)| *name == v.name)
                .map(|(_, unit)| *unit)
                .with_context(|| format!("variable {} has no unit in benchmark_fmu::UNITS", v.name))?
        };
        let (definition, quantity) = unit_definition(unit)?;
        if !types
            .iter()
            .any(|t| matches!(t, TypeDefinition::Float64(f) if f.name == quantity))
        {
            types.push(TypeDefinition::Float64(Float64Type {
                name: quantity.to_string(),
                quantity: Some(quantity.to_string()),
                unit: Some(unit.to_string()),
                ..Default::default()
            }));
            units.push(definition);
        }
        v.declared_type = Some(quantity.to_string());
    }
    Ok(Fmi3ModelDescription {
        fmi_version: "3.0".to_string(),
        model_name: "AccBenchmarkPlant".to_string(),
        instantiation_token: BenchmarkPlant::INSTANTIATION_TOKEN.to_string(),
        description: Some(
            "ACC robust control benchmark plant: two masses, one spring, actuator lag and saturation \
             (the testbench's plant_rt::Plant, exact zero-order-hold steps)"
                .to_string(),
        ),
        version: Some(env!("CARGO_PKG_VERSION").to_string()),
        license: Some(env!("CARGO_PKG_LICENSE").to_string()),
        generation_tool: Some("acc-hil testbench export-benchmark-fmu (fmi-export 0.3)".to_string()),
        variable_naming_convention: Some("flat".to_string()),
        co_simulation: Some(Fmi3CoSimulation {
            model_identifier: MODEL_IDENTIFIER.to_string(),
            can_handle_variable_communication_step_size: Some(true),
            can_get_and_set_fmu_state: Some(false),
            can_serialize_fmu_state: Some(false),
            has_event_mode: Some(false),
            ..Default::default()
        }),
        unit_definitions: Some(UnitDefinitions { units }),
        type_definitions: Some(TypeDefinitions {
            type_definitions: types,
        }),
        default_experiment: Some(DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(40.0),
            step_size: Some(0.001),
            ..Default::default()
        }),
        model_variables: metadata.model_variables,
        model_structure: metadata.model_structure,
        ..Default::default()
    })
}

/// The FMU's shared library cargo built beside `exe` (`target/<profile>/` or its `deps/`).
pub fn library_beside(exe: &Path) -> anyhow::Result<PathBuf> {
    let dir = exe.parent().context("the executable has no folder")?;
    let name = format!("lib{MODEL_IDENTIFIER}.so");
    let candidates = [
        dir.join(&name),
        dir.join("deps").join(&name),
        dir.join("..").join(&name),
    ];
    candidates.iter().find(|p| p.is_file()).cloned().with_context(|| {
        format!(
            "{}: the FMU's shared library is not built (expected {name} beside it; `cargo build` builds it)",
            dir.display()
        )
    })
}

/// Writes the FMU: `modelDescription.xml` and `library` as `binaries/x86_64-linux/`.
pub fn write_fmu(out: &Path, library: &Path) -> anyhow::Result<()> {
    let xml = model_description()?
        .serialize()
        .context("cannot write the modelDescription")?;
    let xml = format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{xml}\n");
    let binary = std::fs::read(library).with_context(|| {
        format!(
            "{}: cannot read the FMU's shared library (build it with `cargo build -p benchmark-fmu`)",
            library.display()
        )
    })?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("{}: cannot create the folder", parent.display()))?;
    }
    let file = std::fs::File::create(out).with_context(|| format!("{}: cannot create the FMU", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(xml.as_bytes())?;
    zip.start_file(format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so"), options)?;
    zip.write_all(&binary)?;
    zip.finish()?;
    Ok(())
}
