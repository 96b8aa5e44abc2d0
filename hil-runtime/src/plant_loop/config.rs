//! The config sections plant-rt owns: `[run]`, `[plant]`, `[scenario]`, `[noise]`,
//! `[metrics]` and `[realtime]`. Any other section of the file (the controller's, and those
//! of later tools) is ignored; the launcher validates the whole file before it starts
//! anything.

use crate::RealtimeConfig;
use crate::plant_model::{AnyRig, PlantModel};
use plant_rt::config::{MetricsConfig, NoiseConfig, RunSection};
use plant_rt::scenario::Scenario;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::path::Path;

pub use config_file::{ConfigFileError, FieldError};

/// Parses the sections a type declares from TOML text; other sections are ignored, unknown
/// fields inside declared sections are refused (the section types deny them). Errors name
/// `file`, the field and what was expected ([`config_file::parse_toml`]).
pub fn parse_sections<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigFileError> {
    config_file::parse_toml(text, file)
}

/// Reads a file and parses the sections of `T`.
pub fn load_sections<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigFileError> {
    config_file::load_toml(path)
}

/// Most controller steps a run may have (10^9: 11.6 days at 1 kHz).
pub const MAX_CONTROLLER_STEPS: f64 = 1e9;
/// Most plant steps per controller period.
pub const MAX_PLANT_STEPS_PER_PERIOD: f64 = 1e6;

/// Limits of `[run]` that every process checks before it starts: the controller period
/// within the duration, and counts of steps that fit in memory and time. `(field, what was
/// expected)`.
pub fn check_run_limits(run: &RunSection) -> Result<(), FieldError> {
    let finite_pos = |field: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(FieldError::new(field, format!("expected a finite number > 0, got {v}")))
        }
    };
    finite_pos("run.duration_s", run.duration_s)?;
    finite_pos("run.plant_step_s", run.plant_step_s)?;
    finite_pos("run.controller_period_s", run.controller_period_s)?;
    if run.controller_period_s > run.duration_s {
        return Err(FieldError::new(
            "run.controller_period_s",
            format!(
                "expected at most run.duration_s = {} s, got {} s",
                run.duration_s, run.controller_period_s
            ),
        ));
    }
    let steps = run.duration_s / run.controller_period_s;
    if steps > MAX_CONTROLLER_STEPS {
        return Err(FieldError::new(
            "run.duration_s",
            format!(
                "expected at most {MAX_CONTROLLER_STEPS:e} controller periods of {} s, got {steps:e}",
                run.controller_period_s
            ),
        ));
    }
    let per = run.controller_period_s / run.plant_step_s;
    if per > MAX_PLANT_STEPS_PER_PERIOD {
        return Err(FieldError::new(
            "run.plant_step_s",
            format!(
                "expected at most {MAX_PLANT_STEPS_PER_PERIOD:e} plant steps per controller period of {} s, got {per:e}",
                run.controller_period_s
            ),
        ));
    }
    Ok(())
}

/// What plant-rt reads of a run config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PlantProcessConfig {
    /// `[run]`: rates, duration, seed.
    pub run: RunSection,
    /// `[plant]`.
    pub plant: PlantModel,
    /// `[scenario]`.
    pub scenario: Scenario,
    /// `[noise]`.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// `[metrics]`.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// `[realtime]`.
    #[serde(default)]
    pub realtime: RealtimeConfig,
}

impl PlantProcessConfig {
    /// Reads and validates the plant's sections of a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigFileError> {
        let mut c: Self = load_sections(path)?;
        c.plant.resolve_paths(path.parent().unwrap_or(Path::new(".")));
        let file = path.display().to_string();
        c.validate().map_err(|e| e.in_file(file))?;
        Ok(c)
    }

    /// Checks the values: the realtime section against the period, and that the rig builds.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_run_limits(&self.run)?;
        self.realtime.validate(self.run.controller_period_s)?;
        self.plant.check(&self.run, self.scenario, &self.noise, self.metrics)
    }

    /// A fresh rig of this config; an FMU plant is unpacked into a new folder under
    /// `unpack_into`.
    pub fn rig(&self, unpack_into: &Path) -> Result<AnyRig, plant_rt::rig::RigError> {
        self.plant
            .rig(&self.run, self.scenario, &self.noise, self.metrics, unpack_into)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
[run]
duration_s = 1.0
[plant]
m1_kg = 1.0
m2_kg = 1.0
k_n_per_m = 1.0
[scenario]
kind = "impulse_on_m2"
[controller]
kind = "anything the plant does not read"
[realtime]
mode = "lockstep"
"#;

    #[test]
    fn other_sections_are_ignored_and_own_fields_checked() {
        let c: PlantProcessConfig = parse_sections(TEXT, "t.toml").expect("parses");
        assert_eq!(c.realtime.mode, crate::LoopMode::Lockstep);
        c.validate().expect("valid");
        let bad = TEXT.replace("m1_kg = 1.0", "m1_kg = 1.0\nm3_kg = 2.0");
        let e = parse_sections::<PlantProcessConfig>(&bad, "t.toml").expect_err("unknown field");
        assert!(e.field.starts_with("plant"), "{e}");
        let bad = TEXT.replace("mode = \"lockstep\"", "deadline_s = 0.5");
        let c: PlantProcessConfig = parse_sections(&bad, "t.toml").expect("parses");
        assert_eq!(
            c.validate().expect_err("deadline > period").field,
            "realtime.deadline_s"
        );
    }
}
