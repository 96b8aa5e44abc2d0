//! Serde types of the plant-side config sections. Unknown fields are refused.

use crate::model::TwoMassSpring;
use serde::{Deserialize, Serialize};

/// `[plant]`: physical parameters and actuator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Mass of the actuated body, kg.
    pub m1_kg: f64,
    /// Mass of the sensed body, kg.
    pub m2_kg: f64,
    /// Spring constant, N/m.
    pub k_n_per_m: f64,
    /// Actuator between the command and the force on m1.
    #[serde(default)]
    pub actuator: ActuatorConfig,
}

impl PlantConfig {
    /// The physical parameters.
    pub fn parameters(&self) -> TwoMassSpring {
        TwoMassSpring {
            m1_kg: self.m1_kg,
            m2_kg: self.m2_kg,
            k_n_per_m: self.k_n_per_m,
        }
    }
}

/// `[plant.actuator]`: an ideal actuator when both fields are absent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// First-order lag `w / (s + w)` between command and force, rad/s (the paper's 40).
    pub lag_bandwidth_rad_s: Option<f64>,
    /// Command limit `|u| <= saturation_n`, newtons (1 in Scenario 4).
    pub saturation_n: Option<f64>,
}

/// `[noise]`: zero-mean Gaussian measurement noise, held for `period_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Whether noise is added at all.
    pub enabled: bool,
    /// Standard deviation, in the unit of each measured signal (m, m/s).
    #[serde(default = "default_noise_std")]
    pub std: f64,
    /// A new value every `period_s` seconds (sample and hold).
    #[serde(default = "default_noise_period")]
    pub period_s: f64,
}

fn default_noise_std() -> f64 {
    0.02
}

fn default_noise_period() -> f64 {
    0.01
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            std: default_noise_std(),
            period_s: default_noise_period(),
        }
    }
}
