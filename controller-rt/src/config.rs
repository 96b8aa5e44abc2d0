//! Serde types of the `[controller]` section. Unknown fields are refused.

use lti::Discretization;
use plant_rt::TwoMassSpring;
use serde::{Deserialize, Serialize};

/// `[controller]`, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig {
    /// A SISO compensator `T(s)` from the measured output: `u = sign * T(s) * (y - r)`.
    TransferFunction(TransferFunctionConfig),
    /// `u = -(kp e + ki * integral(e) + kd * de/dt)`, `e = y - r`, derivative filtered.
    Pid(PidConfig),
    /// `u = -K (x - x_ref)` with `x` measured or estimated.
    StateFeedback(StateFeedbackConfig),
    /// The paper's Qualitative Robust Control: a fuzzy spring process model feeding a Sugeno
    /// rule base of stability and tracking behaviors, on measured or estimated states.
    Qrc(Box<QrcConfig>),
}

impl ControllerConfig {
    /// The `kind` of the section, as written in the config (`transfer_function`, `pid`,
    /// `state_feedback`, `qrc`).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::TransferFunction(_) => "transfer_function",
            Self::Pid(_) => "pid",
            Self::StateFeedback(_) => "state_feedback",
            Self::Qrc(_) => "qrc",
        }
    }
}

/// Sign between the compensator and the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackSign {
    /// `u = +T(s) (y - r)`: the transfer function already contains the feedback sign.
    Plus,
    /// `u = -T(s) (y - r)`: classic negative feedback.
    Minus,
}

impl FeedbackSign {
    /// +1 or -1.
    pub fn factor(self) -> f64 {
        match self {
            Self::Plus => 1.0,
            Self::Minus => -1.0,
        }
    }
}

/// `kind = "transfer_function"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferFunctionConfig {
    /// Paper equation or source, shown in reports.
    #[serde(default)]
    pub source: Option<String>,
    /// `u = sign * T(s) * (y - r)`.
    pub sign: FeedbackSign,
    /// How the continuous `T(s)` is discretized at the controller period.
    #[serde(default)]
    pub discretization: Discretization,
    /// Command limit applied by the controller itself, newtons.
    #[serde(default)]
    pub output_limit_n: Option<f64>,
    /// `T(s)` in one of three forms.
    pub transfer_function: TransferFunctionSpec,
}

/// `T(s)` as coefficients, as factors, or as zeros/poles/gain. Exactly one form is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TransferFunctionSpec {
    /// Numerator coefficients in descending powers of s.
    pub numerator: Option<Vec<f64>>,
    /// Denominator coefficients in descending powers of s.
    pub denominator: Option<Vec<f64>>,
    /// Gain multiplying the factor or zero/pole form.
    pub gain: Option<f64>,
    /// Numerator factors, each a polynomial in descending powers: `(s - 0.8)` is `[1, -0.8]`.
    pub numerator_factors: Option<Vec<Vec<f64>>>,
    /// Denominator factors: `(s^2 + 3.84 s + 10.24)` is `[1, 3.84, 10.24]`.
    pub denominator_factors: Option<Vec<Vec<f64>>>,
    /// Zeros as `[re, im]`; a complex zero brings its conjugate.
    pub zeros: Option<Vec<[f64; 2]>>,
    /// Poles as `[re, im]`; a complex pole brings its conjugate.
    pub poles: Option<Vec<[f64; 2]>>,
}

/// `kind = "pid"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidConfig {
    /// Proportional gain, N/m.
    pub kp: f64,
    /// Integral gain, N/(m s).
    pub ki: f64,
    /// Derivative gain, N s/m.
    pub kd: f64,
    /// Time constant of the derivative filter `kd s / (tf s + 1)`, seconds (> 0 if kd != 0).
    pub derivative_filter_s: f64,
    /// Discretization of the PID transfer function.
    #[serde(default)]
    pub discretization: Discretization,
    /// Command limit, newtons.
    #[serde(default)]
    pub output_limit_n: Option<f64>,
}

/// A state of the benchmark plant, for naming gain orderings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantState {
    /// Position of m1.
    X1,
    /// Position of m2.
    X2,
    /// Velocity of m1.
    X1Dot,
    /// Velocity of m2.
    X2Dot,
}

impl PlantState {
    /// Index in `[x1, x2, x1_dot, x2_dot]`.
    pub fn index(self) -> usize {
        match self {
            Self::X1 => 0,
            Self::X2 => 1,
            Self::X1Dot => 2,
            Self::X2Dot => 3,
        }
    }
}

/// The default ordering `[x1, x2, x1_dot, x2_dot]`.
pub const STATE_ORDER: [PlantState; 4] = [PlantState::X1, PlantState::X2, PlantState::X1Dot, PlantState::X2Dot];

/// `kind = "state_feedback"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateFeedbackConfig {
    /// The gain `K`.
    pub gain: GainConfig,
    /// Where the state comes from.
    pub estimator: EstimatorConfig,
    /// The model the designs and the estimator use (the nominal plant by default).
    #[serde(default = "nominal_model")]
    pub model: TwoMassSpring,
    /// Command limit, newtons; an estimator sees the limited command.
    #[serde(default)]
    pub output_limit_n: Option<f64>,
}

fn nominal_model() -> TwoMassSpring {
    TwoMassSpring::NOMINAL
}

/// `[controller.gain]`: a printed gain or LQR weights (exactly one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GainConfig {
    /// A gain as printed, in the order `printed_state_order`.
    pub printed: Option<[f64; 4]>,
    /// Which state each printed element multiplies (default `[x1, x2, x1_dot, x2_dot]`).
    pub printed_state_order: Option<[PlantState; 4]>,
    /// LQR weights for a computed gain.
    pub lqr: Option<LqrWeights>,
}

/// Whether a Riccati design is continuous or discrete.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DesignDomain {
    /// Continuous-time Riccati (Matlab `lqr`, `lqe`).
    #[default]
    Continuous,
    /// Discrete-time Riccati at the controller period (Matlab `dlqr`).
    Discrete,
}

/// `[controller.gain.lqr]`: `J = integral(x'Qx + u'Ru)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    /// State weight Q (4x4, rows), order `[x1, x2, x1_dot, x2_dot]`.
    pub q: [[f64; 4]; 4],
    /// Control weight R.
    pub r: f64,
    /// Continuous or discrete design.
    #[serde(default)]
    pub domain: DesignDomain,
}

/// `[controller.estimator]`, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EstimatorConfig {
    /// Use the measured (noisy) states directly: full-state feedback.
    MeasuredState,
    /// A Kalman filter on the model from the measured output.
    Kalman(KalmanConfig),
    /// The Proportional Fading-Integral Kalman filter of eq. (10).
    PfiKalman(PfiKalmanConfig),
}

impl EstimatorConfig {
    /// The Kalman part and the PFI part of an estimator, if it has them.
    pub fn filter(&self) -> Option<(KalmanConfig, Option<PfiConfig>)> {
        match self {
            Self::MeasuredState => None,
            Self::Kalman(k) => Some((k.clone(), None)),
            Self::PfiKalman(p) => Some((
                KalmanConfig {
                    printed_gain: p.printed_gain,
                    design: p.design.clone(),
                    discretization: p.discretization,
                },
                Some(PfiConfig {
                    integral_distribution_b_i: p.integral_distribution_b_i,
                    integral_gain_k_i: p.integral_gain_k_i,
                    fading_gain_k_f: p.fading_gain_k_f,
                }),
            )),
        }
    }
}

/// `kind = "pfi_kalman"`: a Kalman filter plus the fading integral of eq. (10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PfiKalmanConfig {
    /// A gain `L` as printed (order `[x1, x2, x1_dot, x2_dot]`).
    pub printed_gain: Option<[f64; 4]>,
    /// Noise intensities for a computed gain.
    pub design: Option<KalmanDesign>,
    /// Discretization of the continuous filter.
    #[serde(default)]
    pub discretization: Discretization,
    /// `B_I`: where the integral state enters `xhat'` (paper: `[0, 0, -1, 1]`).
    pub integral_distribution_b_i: [f64; 4],
    /// `K_I`: gain of the output error into the integral, 1/s (paper: -20).
    pub integral_gain_k_i: f64,
    /// `K_F`: fading of the integral, 1/s (< 0 fades; not given in the paper).
    pub fading_gain_k_f: f64,
}

/// The PFI part of a filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PfiConfig {
    /// `B_I`.
    pub integral_distribution_b_i: [f64; 4],
    /// `K_I`, 1/s.
    pub integral_gain_k_i: f64,
    /// `K_F`, 1/s.
    pub fading_gain_k_f: f64,
}

/// `kind = "qrc"`: the fuzzy controller of section IV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QrcConfig {
    /// Which design this is (e.g. "QRC A"), shown in reports.
    #[serde(default)]
    pub name: Option<String>,
    /// The Mamdani spring process model (Table 1), a rule-base file relative to the run
    /// config's folder: the engine's TOML, a MATLAB `.fis` or a fuzzylite `.fll` (by extension).
    pub spring_model_file: std::path::PathBuf,
    /// The Sugeno behavior rule base (Table 4 with eq. (11)-(13)), a rule-base file (`.toml`,
    /// `.fis` or `.fll`) relative to the run config's folder.
    pub behaviors_file: std::path::PathBuf,
    /// Where the state comes from: measured (full-state feedback), Kalman or PFI Kalman.
    pub estimator: EstimatorConfig,
    /// The model the estimator uses (the nominal plant by default).
    #[serde(default = "nominal_model")]
    pub model: TwoMassSpring,
    /// Command limit, newtons; the estimator sees the limited command.
    #[serde(default)]
    pub output_limit_n: Option<f64>,
    /// The spring model, loaded from `spring_model_file` when the run config is loaded.
    #[serde(default, skip_deserializing)]
    pub spring_model: Option<crate::fuzzy::FuzzySystemConfig>,
    /// The behaviors, loaded from `behaviors_file` when the run config is loaded.
    #[serde(default, skip_deserializing)]
    pub behaviors: Option<crate::fuzzy::FuzzySystemConfig>,
}

impl QrcConfig {
    /// Loads the two fuzzy system files relative to `base` and checks that each compiles.
    /// An error's field is the run config's field that names the file
    /// (`controller.behaviors_file`), its message the rule base's own one-line error:
    /// `<rule-base file>: <field inside it>: <what was expected>`, e.g.
    /// `configs/qrc/behaviors_a.toml: rules[3]: unknown term ...`.
    pub fn load_rule_bases(&mut self, base: &std::path::Path) -> Result<(), crate::ControllerError> {
        use crate::fuzzy::{FuzzyLoadError, FuzzySystem, FuzzySystemConfig};
        let load = |field: &str, file: &std::path::Path| -> Result<FuzzySystemConfig, crate::ControllerError> {
            let path = base.join(file);
            let in_file = |e: FuzzyLoadError| crate::ControllerError::new(field, e.to_string());
            // .toml, .fis or .fll by the extension (a .fis/.fll file exported from the TOML
            // imports back to the same config: docs/fuzzy-engine.md, "Interchange")
            let config = crate::fuzzy::exchange::load(&path, &Default::default())
                .map_err(in_file)?
                .config;
            // Compiled here so that an unknown term or unordered points are named in the rule
            // base's file; the controller compiles it again when it is built.
            FuzzySystem::from_config(&config, "")
                .map_err(|e| in_file(FuzzyLoadError::new(path.display().to_string(), e.field, e.message)))?;
            Ok(config)
        };
        self.spring_model = Some(load("controller.spring_model_file", &self.spring_model_file)?);
        self.behaviors = Some(load("controller.behaviors_file", &self.behaviors_file)?);
        Ok(())
    }
}

/// `kind = "kalman"`: `xhat' = A xhat + B u + L (y - C xhat)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanConfig {
    /// A gain `L` as printed (order `[x1, x2, x1_dot, x2_dot]`).
    pub printed_gain: Option<[f64; 4]>,
    /// Noise intensities for a computed gain.
    pub design: Option<KalmanDesign>,
    /// Discretization of the continuous filter.
    #[serde(default)]
    pub discretization: Discretization,
}

/// Noise description for the Kalman design: process noise `[u_noise, w_noise]` entering
/// through the control and the disturbance channels, and measurement noise on `y`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanDesign {
    /// Process noise intensity Q (2x2) of `[noise on the control channel, noise on w]`.
    pub process_noise_q: [[f64; 2]; 2],
    /// Measurement noise intensity V of `y`.
    pub measurement_noise_v: f64,
}
