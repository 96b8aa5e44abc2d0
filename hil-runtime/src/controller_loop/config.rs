//! The config sections controller-rt owns: `[run]` (the controller period), `[controller]`
//! and `[realtime]`. Every other section is ignored; the launcher validates the whole file.

use crate::RealtimeConfig;
use crate::plant_loop::config::{ConfigFileError, FieldError, load_sections};
use controller_rt::{Controller, ControllerConfig};
use plant_rt::RunSection;
use serde::Deserialize;
use std::path::Path;

/// What controller-rt reads of a run config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ControllerProcessConfig {
    /// `[run]`: the controller period (the rest is the plant's).
    pub run: RunSection,
    /// `[controller]`: the controller under test.
    pub controller: ControllerConfig,
    /// `[realtime]`.
    #[serde(default)]
    pub realtime: RealtimeConfig,
}

impl ControllerProcessConfig {
    /// Reads and validates the controller's sections of a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigFileError> {
        let mut c: Self = load_sections(path)?;
        // A QRC controller's rule bases are files named relative to the config file.
        if let ControllerConfig::Qrc(q) = &mut c.controller {
            let base = path.parent().unwrap_or(Path::new("."));
            q.load_rule_bases(base).map_err(|e| ConfigFileError {
                file: path.display().to_string(),
                field: e.field,
                message: e.message,
            })?;
        }
        c.validate().map_err(|e| e.in_file(path.display().to_string()))?;
        Ok(c)
    }

    /// Checks `[realtime]` against the period and that the controller builds.
    pub fn validate(&self) -> Result<(), FieldError> {
        crate::plant_loop::config::check_run_limits(&self.run)?;
        self.realtime.validate(self.run.controller_period_s)?;
        self.controller().map(|_| ())
    }

    /// A fresh controller of this config.
    pub fn controller(&self) -> Result<Controller, controller_rt::ControllerError> {
        Controller::from_config(&self.controller, self.run.controller_period_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant_loop::config::parse_sections;

    #[test]
    fn plant_sections_are_ignored_and_the_controller_is_built() {
        let text = r#"
[run]
duration_s = 1.0
[plant]
anything = "the controller does not read"
[controller]
kind = "pid"
kp = 1.0
ki = 0.0
kd = 0.5
derivative_filter_s = 0.01
"#;
        let c: ControllerProcessConfig = parse_sections(text, "t.toml").expect("parses");
        c.validate().expect("valid");
        let bad = text.replace("kp = 1.0", "kp = 1.0\nkq = 2.0");
        assert!(parse_sections::<ControllerProcessConfig>(&bad, "t.toml").is_err());
    }
}
