//! The run configuration: one TOML file per experiment, unknown fields refused.

use crate::plant_model::{AnyRig, PlantModel};
use config_file::FieldError;
use controller_rt::ControllerConfig;
use plant_rt::{MetricsConfig, NoiseConfig, RunSection, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole run: what is simulated, how fast, how long, and how it is judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// `[run]`: rates, duration, seed.
    pub run: RunSection,
    /// `[plant]`: the benchmark's masses, spring and actuator, or an FMU.
    pub plant: PlantModel,
    /// `[scenario]`: impulse on m2 or reference step.
    pub scenario: Scenario,
    /// `[noise]`: measurement noise.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// `[metrics]`: bands and horizons of the paper's metrics.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// `[controller]`: the controller under test.
    pub controller: ControllerConfig,
    /// `[realtime]`: how plant-rt and controller-rt run the loop (unused in-process).
    #[serde(default)]
    pub realtime: crate::RealtimeConfig,
    /// `[[faults]]`: faults `testbench run` injects (docs/faults.md; unused in-process).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<crate::faults::FaultSpec>,
    /// `[supervision]`: processes `testbench run` restarts when they die (unused in-process).
    #[serde(default)]
    pub supervision: crate::faults::SupervisionConfig,
    /// `[bridge]`: the controller on another host, joined by the Zenoh bridge
    /// (docs/cross-host.md; absent: one host).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bridge: Option<crate::bridge_config::BridgeConfig>,
}

/// A config that cannot be used: one line naming the file, the field and what was expected
/// (the shared loader's error, [`config_file::ConfigFileError`]).
pub type ConfigError = config_file::ConfigFileError;

impl RunConfig {
    /// Reads, parses and validates a config file, its `extends` resolved
    /// ([`config_file::resolve`], docs/configs.md).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::from_resolved(&config_file::resolve(path)?)
    }

    /// Parses and validates config text; `file` names it in errors and is the path its
    /// `extends` entries are relative to. A QRC controller's rule bases are loaded relative to
    /// `file`'s folder; their errors name the run config's field and then the rule base's
    /// file, field and what was expected.
    pub fn parse(text: &str, file: &str) -> Result<Self, ConfigError> {
        Self::from_resolved(&config_file::resolve_str(text, file)?)
    }

    /// The config of a resolved document, validated. An error a base's value causes names
    /// the base and its line after the field ([`config_file::Resolved::error`]).
    fn from_resolved(doc: &config_file::Resolved) -> Result<Self, ConfigError> {
        let mut config: RunConfig = doc.deserialize()?;
        let base = Path::new(doc.file()).parent().unwrap_or(Path::new("."));
        if let ControllerConfig::Qrc(q) = &mut config.controller {
            q.load_rule_bases(base).map_err(|e| doc.error(&e.field, e.message))?;
        }
        config.plant.resolve_paths(base);
        if let Some(b) = &mut config.bridge {
            b.resolve_paths(base);
        }
        config.validate().map_err(|e| doc.error(&e.field, e.message))?;
        Ok(config)
    }

    /// Checks the values serde cannot: ranges, multiples, and that every part builds.
    pub fn validate(&self) -> Result<(), FieldError> {
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FieldError::new(field, format!("expected a finite number > 0, got {v}")))
            }
        };
        crate::plant_loop::config::check_run_limits(&self.run)?;
        self.run
            .steps_per_control()
            .map_err(|m| FieldError::new("run.controller_period_s", m))?;
        positive("metrics.y_band_m", self.metrics.y_band_m)?;
        positive("metrics.spring_band_m", self.metrics.spring_band_m)?;
        positive("metrics.horizon_s", self.metrics.horizon_s)?;
        positive("metrics.effort_window_s", self.metrics.effort_window_s)?;
        positive("metrics.divergence_limit", self.metrics.divergence_limit)?;
        match self.scenario {
            Scenario::ImpulseOnM2 { impulse_n_s } if !impulse_n_s.is_finite() => {
                return Err(FieldError::new("scenario.impulse_n_s", "expected a finite number"));
            }
            Scenario::ReferenceStep { reference_m } if !reference_m.is_finite() => {
                return Err(FieldError::new("scenario.reference_m", "expected a finite number"));
            }
            _ => {}
        }
        self.realtime.validate(self.run.controller_period_s)?;
        let total_steps = (self.run.duration_s / self.run.controller_period_s).round() as u64;
        for (i, f) in self.faults.iter().enumerate() {
            f.validate(i, total_steps)?;
        }
        self.supervision.validate()?;
        if let Some(b) = &self.bridge {
            b.validate()?;
        }
        self.plant.check(&self.run, self.scenario, &self.noise, self.metrics)?;
        controller_rt::Controller::from_config(&self.controller, self.run.controller_period_s).map(|_| ())
    }

    /// A fresh rig of this config: the plant, noise, scenario and metrics of one run.
    /// An FMU plant is unpacked into a new folder under `$TMPDIR/acc-hil-fmu`.
    pub fn rig(&self) -> Result<AnyRig, plant_rt::rig::RigError> {
        self.rig_in(&crate::plant_model::default_unpack_folder())
    }

    /// [`Self::rig`] with an FMU plant unpacked into a new folder under `unpack_into` (the
    /// run folder).
    pub fn rig_in(&self, unpack_into: &Path) -> Result<AnyRig, plant_rt::rig::RigError> {
        self.plant
            .rig(&self.run, self.scenario, &self.noise, self.metrics, unpack_into)
    }

    /// A display name: `[run].name` or the scenario and controller kind.
    pub fn display_name(&self) -> String {
        self.run
            .name
            .clone()
            .unwrap_or_else(|| self.scenario.paper_name().to_string())
    }
}
