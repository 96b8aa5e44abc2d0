//! `[plant]`: which plant a run steps. The benchmark's two masses (`kind = "benchmark"`, the
//! default, written without `kind`) or any co-simulation FMU (`kind = "fmu"`, docs/fmu.md),
//! and [`AnyRig`], the rig of either behind the one step protocol.

use config_file::FieldError;
use fmu_plant::{FmuPlantConfig, FmuRig};
use plant_rt::metrics::Metrics;
use plant_rt::rig::{Rig, RigError, TrueState};
use plant_rt::{MetricsConfig, NoiseConfig, PlantConfig, RunSection, Scenario, SensorReading, SimulatedRig};
use serde::{Deserialize, Serialize, Serializer};
use std::path::{Path, PathBuf};
use wire_contract::MAX_PLANT_OUTPUTS;

/// `[plant]` of a run config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "PlantSection")]
pub enum PlantModel {
    /// The ACC benchmark plant (`plant_rt::Plant`).
    Benchmark(PlantConfig),
    /// An FMU.
    Fmu(Box<FmuPlantConfig>),
}

impl PlantModel {
    /// The benchmark plant's parameters, or `None` for an FMU.
    pub fn benchmark(&self) -> Option<&PlantConfig> {
        match self {
            PlantModel::Benchmark(p) => Some(p),
            PlantModel::Fmu(_) => None,
        }
    }

    /// The benchmark plant's parameters, mutable, or `None` for an FMU.
    pub fn benchmark_mut(&mut self) -> Option<&mut PlantConfig> {
        match self {
            PlantModel::Benchmark(p) => Some(p),
            PlantModel::Fmu(_) => None,
        }
    }

    /// The benchmark plant's parameters, or an error naming `what` needs them (the
    /// commands that analyse or sweep the benchmark's k, m1, m2).
    pub fn require_benchmark(&self, what: &str) -> Result<&PlantConfig, FieldError> {
        self.benchmark().ok_or_else(|| {
            FieldError::new(
                "plant.kind",
                format!("{what} needs the benchmark plant (kind = \"benchmark\"), this config runs an FMU"),
            )
        })
    }

    /// Makes a relative `fmu_file` absolute, joined to `base` (the config file's folder).
    pub fn resolve_paths(&mut self, base: &Path) {
        if let PlantModel::Fmu(f) = self {
            f.fmu_file = base.join(&f.fmu_file);
            if let Some(p) = &f.python
                && p.components().count() > 1
                && p.is_relative()
            {
                f.python = Some(base.join(p));
            }
        }
    }

    /// Builds the rig of a run; an FMU is unpacked into a new folder under `unpack_into`.
    pub fn rig(
        &self,
        run: &RunSection,
        scenario: Scenario,
        noise: &NoiseConfig,
        metrics: MetricsConfig,
        unpack_into: &Path,
    ) -> Result<AnyRig, RigError> {
        let rig = match self {
            PlantModel::Benchmark(p) => AnyRig::Benchmark(SimulatedRig::new(run, p, scenario, noise, metrics)?),
            PlantModel::Fmu(f) => AnyRig::Fmu(Box::new(FmuRig::new(run, f, scenario, noise, metrics, unpack_into)?)),
        };
        check_output_count(rig.output_names().len())?;
        Ok(rig)
    }

    /// Checks what can be checked without running anything: the benchmark plant builds; an
    /// FMU's archive, modelDescription, variables and binary fit the config.
    pub fn check(
        &self,
        run: &RunSection,
        scenario: Scenario,
        noise: &NoiseConfig,
        metrics: MetricsConfig,
    ) -> Result<(), RigError> {
        match self {
            PlantModel::Benchmark(p) => SimulatedRig::new(run, p, scenario, noise, metrics).map(|_| ()),
            PlantModel::Fmu(f) => {
                plant_rt::MeasurementNoise::new(noise, run.plant_step_s, run.seed)?;
                let names = fmu_plant::check(f, scenario, &default_unpack_folder())?;
                check_output_count(names.len())
            }
        }
    }
}

/// A plant's named outputs travel in one `plant_outputs` sample per step: at most
/// [`MAX_PLANT_OUTPUTS`] of them.
fn check_output_count(count: usize) -> Result<(), RigError> {
    if count > MAX_PLANT_OUTPUTS {
        return Err(RigError::new(
            "plant.outputs.record",
            format!(
                "the plant has {count} outputs to record, more than the {MAX_PLANT_OUTPUTS} a plant_outputs sample carries: expected a list of at most {MAX_PLANT_OUTPUTS} output names"
            ),
        ));
    }
    Ok(())
}

/// Where an FMU is unpacked when no run folder is given: `$TMPDIR/acc-hil-fmu`.
pub fn default_unpack_folder() -> PathBuf {
    std::env::temp_dir().join("acc-hil-fmu")
}

#[derive(Serialize)]
struct TaggedFmu<'a> {
    kind: &'static str,
    #[serde(flatten)]
    fmu: &'a FmuPlantConfig,
}

impl Serialize for PlantModel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            // Without `kind`: every benchmark config serializes as it did before FMU plants.
            PlantModel::Benchmark(p) => p.serialize(s),
            PlantModel::Fmu(f) => TaggedFmu { kind: "fmu", fmu: f }.serialize(s),
        }
    }
}

/// What `[plant]` may hold, either kind: a flat struct so that serde names the field of a
/// type error (`plant.m1_kg: invalid type`); [`PlantModel`]'s `try_from` then checks that
/// the fields fit the kind.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantSection {
    #[serde(default)]
    kind: PlantKind,
    m1_kg: Option<f64>,
    m2_kg: Option<f64>,
    k_n_per_m: Option<f64>,
    actuator: Option<plant_rt::ActuatorConfig>,
    fmu_file: Option<PathBuf>,
    input: Option<String>,
    outputs: Option<fmu_plant::FmuOutputs>,
    #[serde(default)]
    start_values: std::collections::BTreeMap<String, f64>,
    impulse_parameter: Option<String>,
    python: Option<PathBuf>,
}

#[derive(Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum PlantKind {
    #[default]
    Benchmark,
    Fmu,
}

impl TryFrom<PlantSection> for PlantModel {
    type Error = String;

    fn try_from(s: PlantSection) -> Result<Self, String> {
        let missing = |name: &str| format!("missing field `{name}`");
        match s.kind {
            PlantKind::Benchmark => {
                let fmu_only = [
                    ("fmu_file", s.fmu_file.is_some()),
                    ("input", s.input.is_some()),
                    ("outputs", s.outputs.is_some()),
                    ("start_values", !s.start_values.is_empty()),
                    ("impulse_parameter", s.impulse_parameter.is_some()),
                    ("python", s.python.is_some()),
                ];
                if let Some((name, _)) = fmu_only.iter().find(|(_, set)| *set) {
                    return Err(format!(
                        "unknown field `{name}` (an FMU plant's: expected kind = \"fmu\")"
                    ));
                }
                Ok(PlantModel::Benchmark(PlantConfig {
                    m1_kg: s.m1_kg.ok_or_else(|| missing("m1_kg"))?,
                    m2_kg: s.m2_kg.ok_or_else(|| missing("m2_kg"))?,
                    k_n_per_m: s.k_n_per_m.ok_or_else(|| missing("k_n_per_m"))?,
                    actuator: s.actuator.unwrap_or_default(),
                }))
            }
            PlantKind::Fmu => {
                let benchmark_only = [
                    ("m1_kg", s.m1_kg.is_some()),
                    ("m2_kg", s.m2_kg.is_some()),
                    ("k_n_per_m", s.k_n_per_m.is_some()),
                    ("actuator", s.actuator.is_some()),
                ];
                if let Some((name, _)) = benchmark_only.iter().find(|(_, set)| *set) {
                    return Err(format!(
                        "unknown field `{name}` (the benchmark plant's; an FMU's parameters go in [plant.start_values])"
                    ));
                }
                Ok(PlantModel::Fmu(Box::new(FmuPlantConfig {
                    fmu_file: s.fmu_file.ok_or_else(|| missing("fmu_file"))?,
                    input: s.input.ok_or_else(|| missing("input"))?,
                    outputs: s.outputs.ok_or_else(|| missing("outputs"))?,
                    start_values: s.start_values,
                    impulse_parameter: s.impulse_parameter,
                    python: s.python,
                })))
            }
        }
    }
}

/// The rig of either plant. The benchmark's rig is held inline: it is the hot path of every
/// sweep and of the real-time loop.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum AnyRig {
    /// The benchmark plant.
    Benchmark(SimulatedRig),
    /// An FMU.
    Fmu(Box<FmuRig>),
}

impl AnyRig {
    /// Index of the current controller sample.
    pub fn sample(&self) -> u64 {
        match self {
            AnyRig::Benchmark(r) => r.sample(),
            AnyRig::Fmu(r) => r.sample(),
        }
    }

    /// Plant steps integrated so far.
    pub fn plant_steps(&self) -> u64 {
        match self {
            AnyRig::Benchmark(r) => r.plant_steps(),
            AnyRig::Fmu(r) => r.plant_steps(),
        }
    }

    /// The benchmark plant, for analysis (`None` for an FMU).
    pub fn benchmark_plant(&self) -> Option<&plant_rt::Plant> {
        match self {
            AnyRig::Benchmark(r) => Some(r.plant()),
            AnyRig::Fmu(_) => None,
        }
    }
}

impl Rig for AnyRig {
    fn total_samples(&self) -> u64 {
        match self {
            AnyRig::Benchmark(r) => Rig::total_samples(r),
            AnyRig::Fmu(r) => r.total_samples(),
        }
    }
    #[inline]
    fn reading(&self) -> SensorReading {
        match self {
            AnyRig::Benchmark(r) => r.reading(),
            AnyRig::Fmu(r) => r.reading(),
        }
    }
    fn true_state(&self) -> TrueState {
        match self {
            AnyRig::Benchmark(r) => r.true_state(),
            AnyRig::Fmu(r) => r.true_state(),
        }
    }
    #[inline]
    fn advance(&mut self, command_n: f64) {
        match self {
            AnyRig::Benchmark(r) => r.advance(command_n),
            AnyRig::Fmu(r) => r.advance(command_n),
        }
    }
    fn finished(&self) -> bool {
        match self {
            AnyRig::Benchmark(r) => Rig::finished(r),
            AnyRig::Fmu(r) => r.finished(),
        }
    }
    fn diverged(&self) -> bool {
        match self {
            AnyRig::Benchmark(r) => Rig::diverged(r),
            AnyRig::Fmu(r) => r.diverged(),
        }
    }
    fn metrics(&self) -> Metrics {
        match self {
            AnyRig::Benchmark(r) => Rig::metrics(r),
            AnyRig::Fmu(r) => r.metrics(),
        }
    }
    fn fault(&self) -> Option<&str> {
        match self {
            AnyRig::Benchmark(_) => None,
            AnyRig::Fmu(r) => r.fault(),
        }
    }
    fn plant_name(&self) -> &str {
        match self {
            AnyRig::Benchmark(r) => r.plant_name(),
            AnyRig::Fmu(r) => r.plant_name(),
        }
    }
    fn output_names(&self) -> &[String] {
        match self {
            AnyRig::Benchmark(r) => r.output_names(),
            AnyRig::Fmu(r) => r.output_names(),
        }
    }
    #[inline]
    fn outputs(&self) -> &[f64] {
        match self {
            AnyRig::Benchmark(r) => r.outputs(),
            AnyRig::Fmu(r) => r.outputs(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn more_outputs_than_a_plant_outputs_sample_carries_are_refused_naming_the_field() {
        assert!(check_output_count(MAX_PLANT_OUTPUTS).is_ok());
        let e = check_output_count(MAX_PLANT_OUTPUTS + 1).expect_err("33 outputs");
        assert_eq!(e.field, "plant.outputs.record");
        assert!(
            e.message.contains("33 outputs") && e.message.contains("at most 32"),
            "{}",
            e.message
        );
    }
}
