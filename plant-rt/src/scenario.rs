//! The benchmark scenarios this testbench runs.

use serde::{Deserialize, Serialize};

/// `[scenario]`: what disturbs the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Scenario {
    /// Scenario 1: a unit impulse of force on m2 at t = 0, reference 0.
    ImpulseOnM2 {
        /// Impulse, newton-seconds.
        #[serde(default = "one")]
        impulse_n_s: f64,
    },
    /// Scenario 4: a step of the reference for y at t = 0.
    ReferenceStep {
        /// Step height, metres.
        #[serde(default = "one")]
        reference_m: f64,
    },
}

fn one() -> f64 {
    1.0
}

impl Scenario {
    /// Reference for `y` at time `t_s`.
    #[inline]
    pub fn reference_m(&self, _t_s: f64) -> f64 {
        match self {
            Scenario::ImpulseOnM2 { .. } => 0.0,
            Scenario::ReferenceStep { reference_m } => *reference_m,
        }
    }

    /// Impulse on m2 at t = 0, N s.
    pub fn initial_impulse_n_s(&self) -> f64 {
        match self {
            Scenario::ImpulseOnM2 { impulse_n_s } => *impulse_n_s,
            Scenario::ReferenceStep { .. } => 0.0,
        }
    }

    /// The paper's name of the scenario.
    pub fn paper_name(&self) -> &'static str {
        match self {
            Scenario::ImpulseOnM2 { .. } => "Scenario 1 (unit impulse on m2)",
            Scenario::ReferenceStep { .. } => "Scenario 4 (unit step reference)",
        }
    }
}
