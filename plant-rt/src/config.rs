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

    /// This plant (its actuator) with other physical parameters.
    pub fn with_parameters(&self, p: TwoMassSpring) -> Self {
        Self {
            m1_kg: p.m1_kg,
            m2_kg: p.m2_kg,
            k_n_per_m: p.k_n_per_m,
            actuator: self.actuator,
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

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Human-readable name, used in reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Simulated duration, seconds.
    pub duration_s: f64,
    /// Plant integration step, seconds (default 1 ms).
    #[serde(default = "default_step")]
    pub plant_step_s: f64,
    /// Controller period, seconds; a whole multiple of the plant step (default 1 ms).
    #[serde(default = "default_step")]
    pub controller_period_s: f64,
    /// Seed of the measurement noise.
    #[serde(default)]
    pub seed: u64,
}

fn default_step() -> f64 {
    0.001
}

impl RunSection {
    /// Plant steps per controller period (the period must be a whole multiple of the step).
    pub fn steps_per_control(&self) -> Result<u64, String> {
        let ratio = self.controller_period_s / self.plant_step_s;
        let n = ratio.round();
        if !ratio.is_finite() || n < 1.0 || (ratio - n).abs() > 1e-9 * ratio {
            return Err(format!(
                "expected a whole multiple of run.plant_step_s = {} s, got {} s",
                self.plant_step_s, self.controller_period_s
            ));
        }
        Ok(n as u64)
    }
}

/// `[metrics]`: defaults are the paper's section V.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// `|y - r| <= y_band_m` is settled (paper: 0.1).
    #[serde(default = "d_y_band")]
    pub y_band_m: f64,
    /// `|L| <= spring_band_m` is settled (paper: 0.05).
    #[serde(default = "d_l_band")]
    pub spring_band_m: f64,
    /// Settling later than this is reported as "> horizon" (paper: 40 s).
    #[serde(default = "d_horizon")]
    pub horizon_s: f64,
    /// Window of the effort integrals (paper: 15 s).
    #[serde(default = "d_effort")]
    pub effort_window_s: f64,
    /// A loop whose state exceeds this magnitude is diverging (unstable).
    #[serde(default = "d_divergence")]
    pub divergence_limit: f64,
}

fn d_y_band() -> f64 {
    0.1
}
fn d_l_band() -> f64 {
    0.05
}
fn d_horizon() -> f64 {
    40.0
}
fn d_effort() -> f64 {
    15.0
}
fn d_divergence() -> f64 {
    1e3
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            y_band_m: d_y_band(),
            spring_band_m: d_l_band(),
            horizon_s: d_horizon(),
            effort_window_s: d_effort(),
            divergence_limit: d_divergence(),
        }
    }
}
