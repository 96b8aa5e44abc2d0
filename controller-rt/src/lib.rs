//! The controller side of the testbench: every controller of the paper as plain library
//! code, stepped once per controller period, with no IPC or clock in it.
//!
//! - [`config`]: the serde types of the `[controller]` section.
//! - [`linear`]: transfer-function compensators (Ly, Comp1, Comp3), PID and static state
//!   feedback, realized and discretized at load.
//! - [`observer`]: observer-based state feedback (LQG): a Kalman filter on the nominal
//!   plant model and an LQR gain.
//! - [`estimator`]: the Kalman and PFI Kalman filters on the nominal plant model.
//! - [`qrc`]: the paper's Qualitative Robust Control fuzzy controller.
//! - [`design`]: LQR and Kalman gains computed with the project's Riccati solvers.
//! - [`fuzzy`]: a Mamdani/Sugeno fuzzy inference engine with linguistic rule bases in TOML.
#![warn(missing_docs)]

pub mod config;
pub mod design;
pub mod estimator;
pub mod fuzzy;
pub mod linear;
pub mod observer;
pub mod qrc;

pub use config::ControllerConfig;
use lti::DiscreteSystem;
use plant_rt::SensorReading;

/// A config error of the controller section: the field (e.g.
/// `controller.transfer_function.denominator`) and what was expected, or why the design failed.
pub type ControllerError = config_file::FieldError;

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
    /// The QRC fuzzy controller.
    Qrc(Box<qrc::QrcController>),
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
            ControllerConfig::Qrc(c) => Ok(Self::Qrc(Box::new(qrc::QrcController::new(c, period_s)?))),
            ControllerConfig::StateFeedback(c) => {
                let gain = design::state_feedback_gain(c, period_s)?;
                match c.estimator.filter() {
                    None => Ok(Self::Linear(linear::LinearController::static_state_feedback(
                        gain,
                        c.output_limit_n,
                    )?)),
                    Some((k, pfi)) => Ok(Self::Observer(observer::ObserverFeedback::new(
                        gain,
                        &k,
                        pfi.as_ref(),
                        c,
                        period_s,
                    )?)),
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
            Self::Qrc(c) => c.step(reading),
        }
    }

    /// Returns to the initial state.
    pub fn reset(&mut self) {
        match self {
            Self::Linear(c) => c.reset(),
            Self::Observer(c) => c.reset(),
            Self::Qrc(c) => c.reset(),
        }
    }

    /// The linear model for eigenvalue analysis (the optional output limit is left out);
    /// `None` for the fuzzy controller, whose stability is judged from simulation.
    pub fn linear_model(&self) -> Option<LinearModel> {
        match self {
            Self::Linear(c) => Some(c.linear_model()),
            Self::Observer(c) => Some(c.linear_model()),
            Self::Qrc(_) => None,
        }
    }

    /// What the controller did in its last step, for telemetry.
    pub fn introspection(&self) -> Introspection<'_> {
        match self {
            Self::Linear(_) => Introspection::default(),
            Self::Observer(c) => Introspection {
                estimate: Some(c.estimate()),
                ..Default::default()
            },
            Self::Qrc(c) => c.introspection(),
        }
    }
}

/// A controller's view of its last step: estimate, spring state, rule activity.
#[derive(Debug, Clone, Copy, Default)]
pub struct Introspection<'a> {
    /// State estimate used, `[x1, x2, x1_dot, x2_dot]`.
    pub estimate: Option<[f64; 4]>,
    /// The qualitative spring state `Q_L`.
    pub q_l: Option<f64>,
    /// Firing strengths of the spring-model rules, then of the behavior rules.
    pub rule_firing: &'a [f64],
}

impl Controller {
    /// Names of the rules whose firing strengths [`Controller::introspection`] reports.
    pub fn rule_names(&self) -> Vec<String> {
        match self {
            Self::Qrc(c) => c.rule_names(),
            _ => Vec::new(),
        }
    }
}
