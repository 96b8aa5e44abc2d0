//! The plant side of the testbench: the ACC Robust Control Benchmark.
//!
//! Two masses `m1`, `m2` joined by a spring `k`; the control force `u` acts on `m1`, the
//! disturbance `w` on `m2`, and the sensor measures `y = x2` (non-collocated). State
//! `[x1, x2, x1_dot, x2_dot]` in metres and metres per second, force in newtons.
//!
//! - [`model`]: the continuous equations (1)-(3) of the paper.
//! - [`plant`]: the fixed-step, exactly discretized plant with optional actuator lag and
//!   saturation. No IPC, no clock: the processes wrap it.
//! - [`noise`]: seeded, sample-and-hold Gaussian measurement noise.
//! - [`scenario`]: the benchmark's Scenario 1 (impulse on m2) and Scenario 4 (unit step).
//! - [`metrics`]: the paper's settling, peak and effort metrics, accumulated online.
//! - [`rig`]: the simulated rig: plant, noise, scenario and metrics behind the step
//!   protocol shared by the in-process loop and the plant-rt process.
//! - [`config`]: the serde types of the `[run]`, `[plant]`, `[scenario]`, `[noise]` and
//!   `[metrics]` sections.
#![warn(missing_docs)]

pub mod config;
pub mod metrics;
pub mod model;
pub mod noise;
pub mod plant;
pub mod rig;
pub mod scenario;

pub use config::{ActuatorConfig, MetricsConfig, NoiseConfig, PlantConfig, RunSection};
pub use model::TwoMassSpring;
pub use noise::MeasurementNoise;
pub use plant::{PLANT_STATES, Plant};
pub use rig::{Rig, SimulatedRig};
pub use scenario::Scenario;

/// One sensor sample, as the controller sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorReading {
    /// Sample index (controller steps since start).
    pub step: u64,
    /// Simulated time of the sample in seconds.
    pub time_s: f64,
    /// Measured position of m2 (`y = x2` plus noise), metres.
    pub y_m: f64,
    /// Measured full state `[x1, x2, x1_dot, x2_dot]` plus noise, for full-state feedback.
    pub state_measured: [f64; 4],
    /// Reference for `y`, metres (0 in Scenario 1).
    pub reference_m: f64,
}
