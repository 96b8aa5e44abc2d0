//! `[plant] kind = "fmu"`: which FMU, which of its variables are the actuator input and the
//! sensor outputs, and what to set before initialization. Unknown fields are refused.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// An FMU as the plant (docs/fmu.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuPlantConfig {
    /// The `.fmu` file, relative to the config file that names it.
    pub fmu_file: PathBuf,
    /// The FMU's input variable (causality input, real) that receives the actuator command, N.
    pub input: String,
    /// Which FMU outputs feed the sensor reading, the metrics and the recording.
    pub outputs: FmuOutputs,
    /// Start values set after instantiation, before initialization: parameters and any other
    /// variable with `initial = "exact"` or `"approx"`, by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub start_values: BTreeMap<String, f64>,
    /// The parameter that receives `[scenario].impulse_n_s` (an impulse applied at t = 0 is
    /// the FMU's to model); required when the scenario has a non-zero impulse.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impulse_parameter: Option<String>,
    /// A pythonfmu FMU: the Python interpreter whose libpython and `pythonfmu` package the
    /// FMU runs on (docs/fmu.md, "FMUs written in Python").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub python: Option<PathBuf>,
}

/// `[plant.outputs]`: FMU output variables (causality output, real) by role.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuOutputs {
    /// The measured output `y` the controller sees (plus the noise of the `x2` channel), m.
    pub y: String,
    /// The full measured state `[x1, x2, x1_dot, x2_dot]` for full-state feedback (each plus
    /// its channel's noise); without it the state is `[0, y, 0, 0]` (`y` in the `x2` slot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state: Option<[String; 4]>,
    /// The spring length `L` of the paper's metrics; without it `L` is zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring_length: Option<String>,
    /// The force acting on the plant (actuator output) of the effort metrics; without it the
    /// command held is the force.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<String>,
    /// The outputs recorded under their own names (`plant/outputs/<name>` in the recording,
    /// the `plant_outputs` stream on the wire): by default every real output of the FMU. The
    /// mapped ones above are read (and recorded) in any case. At most 32 in all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record: Option<Vec<String>>,
}

impl FmuOutputs {
    /// Every mapped output, each once, in a fixed order: y, state, L, force.
    pub fn all(&self) -> Vec<&str> {
        let mut names: Vec<&str> = vec![self.y.as_str()];
        if let Some(s) = &self.state {
            names.extend(s.iter().map(String::as_str));
        }
        names.extend(self.spring_length.as_deref());
        names.extend(self.force.as_deref());
        let mut seen = Vec::with_capacity(names.len());
        for n in names {
            if !seen.contains(&n) {
                seen.push(n);
            }
        }
        seen
    }
}
