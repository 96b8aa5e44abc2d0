//! The controller side of the testbench: every controller of the paper as plain library
//! code, stepped once per controller period, with no IPC or clock in it.
//!
//! - [`config`]: the serde types of the `[controller]` section.
//! - [`linear`]: transfer-function compensators (Ly, Comp1, Comp3), PID and static state
//!   feedback, realized and discretized at load.
//! - [`observer`]: observer-based state feedback (LQG): a Kalman filter on the nominal
//!   plant model and an LQR gain.
//! - [`design`]: LQR and Kalman gains computed with the project's Riccati solvers.
//! - [`process`]: the controller-rt process as library code (real-time loop over iceoryx2).
//! - [`fuzzy`]: a Mamdani/Sugeno fuzzy inference engine with linguistic rule bases in TOML.
#![warn(missing_docs)]

pub mod config;
pub mod design;
pub mod fuzzy;
pub mod linear;
pub mod observer;
pub mod process;

pub use config::ControllerConfig;
use lti::DiscreteSystem;
use plant_rt::SensorReading;

/// A config error of the controller section: the field and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ControllerError {
    /// Dotted config path, e.g. `controller.transfer_function.denominator`.
    pub field: String,
    /// What was expected, or why the design failed.
    pub message: String,
}

impl ControllerError {
    pub(crate) fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// What the controller reads from a sensor sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measurement {
    /// Only the measured output `y` (output feedback).
    Output,
    /// The measured full state `[x1, x2, x1_dot, x2_dot]` (full-state feedback).
    FullState,
}

/// A discrete linear model of a controller from its measurement (minus reference) to the
/// command, used for closed-loop eigenvalue analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// The controller as `x[n+1] = A x + B m`, `u = C x + D m`.
    pub system: DiscreteSystem,
    /// Which measurement `m` is.
    pub measurement: Measurement,
}

/// Any controller of the library.
#[derive(Debug, Clone)]
pub enum Controller {
    /// A linear time-invariant controller acting on the measurement error.
    Linear(linear::LinearController),
    /// Observer-based state feedback.
    Observer(observer::ObserverFeedback),
}

impl Controller {
    /// Builds the controller of a config for a controller period.
    pub fn from_config(config: &ControllerConfig, period_s: f64) -> Result<Self, ControllerError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(ControllerError::new(
                "run.controller_period_s",
                "expected a finite number > 0",
            ));
        }
        match config {
            ControllerConfig::TransferFunction(c) => {
                Ok(Self::Linear(linear::LinearController::transfer_function(c, period_s)?))
            }
            ControllerConfig::Pid(c) => Ok(Self::Linear(linear::LinearController::pid(c, period_s)?)),
            ControllerConfig::StateFeedback(c) => {
                let gain = design::state_feedback_gain(c, period_s)?;
                match &c.estimator {
                    config::EstimatorConfig::MeasuredState => Ok(Self::Linear(
                        linear::LinearController::static_state_feedback(gain, c.output_limit_n)?,
                    )),
                    config::EstimatorConfig::Kalman(k) => {
                        Ok(Self::Observer(observer::ObserverFeedback::new(gain, k, c, period_s)?))
                    }
                }
            }
        }
    }

    /// One controller step: the command for this sample, newtons.
    #[inline]
    pub fn step(&mut self, reading: &SensorReading) -> f64 {
        match self {
            Self::Linear(c) => c.step(reading),
            Self::Observer(c) => c.step(reading),
        }
    }

    /// Returns to the initial state.
    pub fn reset(&mut self) {
        match self {
            Self::Linear(c) => c.reset(),
            Self::Observer(c) => c.reset(),
        }
    }

    /// The linear model for eigenvalue analysis (every controller here is linear apart from
    /// its optional output limit, which the model leaves out).
    pub fn linear_model(&self) -> LinearModel {
        match self {
            Self::Linear(c) => c.linear_model(),
            Self::Observer(c) => c.linear_model(),
        }
    }
}
