//! Qualitative Robust Control (paper section IV).
//!
//! Each step:
//! 1. the state estimate `xhat` (measured states, or a Kalman / PFI Kalman filter);
//! 2. the fuzzy spring process model (Mamdani, Table 1) maps the spring length
//!    `L = x2 - x1` and its rate `L_dot` to the qualitative spring state `Q_L` in [-1, 1];
//! 3. the behavior rule base (Sugeno, Table 4 with eq. (11)-(13)) maps `Q_L`, the position
//!    error of m2, its velocity and the spring length to the command.
//!
//! All rules, membership functions and constants are in the two rule-base files; nothing of
//! the paper's numbers is in this code. The signals a rule base may use are named below.

use crate::config::QrcConfig;
use crate::estimator::KalmanEstimator;
use crate::fuzzy::FuzzySystem;
use crate::{ControllerError, Introspection};
use plant_rt::SensorReading;

/// Spring model input: the estimated spring length `L = x2 - x1`, m.
pub const SPRING_LENGTH_ESTIMATE: &str = "spring_length_estimate";
/// Spring model input: the estimated spring length rate `L_dot = x2_dot - x1_dot`, m/s.
pub const DELTA_SPRING_LENGTH_ESTIMATE: &str = "delta_spring_length_estimate";

/// Behavior inputs, by name: the spring state `Q_L`, the position error of m2 `x2 - r` (m),
/// the velocity of m2 `x2_dot` (m/s), and the spring length `L` (m).
pub const BEHAVIOR_INPUTS: [&str; 4] = ["spring_state", "position_error", "velocity", "spring_length"];

const MAX_INPUTS: usize = 8;
/// Room for the firing strengths of both rule bases.
pub const MAX_FIRING: usize = 64;

/// The QRC controller.
#[derive(Debug, Clone)]
pub struct QrcController {
    spring_model: FuzzySystem,
    behaviors: FuzzySystem,
    estimator: Option<KalmanEstimator>,
    spring_inputs: [usize; 2],
    behavior_sources: [usize; MAX_INPUTS],
    behavior_input_count: usize,
    output_limit_n: Option<f64>,
    firing: [f64; MAX_FIRING],
    estimate: [f64; 4],
    q_l: f64,
}

impl QrcController {
    /// Builds the controller from a config whose rule-base files are loaded
    /// ([`QrcConfig::load_rule_bases`]).
    pub fn new(config: &QrcConfig, period_s: f64) -> Result<Self, ControllerError> {
        let spring_cfg = config.spring_model.as_ref().ok_or_else(|| {
            ControllerError::new(
                "controller.spring_model_file",
                "the rule base was not loaded (load the run config from its file)",
            )
        })?;
        let behaviors_cfg = config.behaviors.as_ref().ok_or_else(|| {
            ControllerError::new(
                "controller.behaviors_file",
                "the rule base was not loaded (load the run config from its file)",
            )
        })?;
        // A rule base that does not fit the controller: named by the run config's field, the
        // rule base's file and the field inside it, like the loader's errors.
        let spring_file = config.spring_model_file.display().to_string();
        let behaviors_file = config.behaviors_file.display().to_string();
        let in_file = |config_field: &str, file: &str, field: &str, msg: String| {
            let e = crate::fuzzy::FuzzyLoadError::new(file, field, msg);
            ControllerError::new(config_field, e.to_string())
        };
        let spring_err = |field: &str, msg: String| in_file("controller.spring_model_file", &spring_file, field, msg);
        let behaviors_err =
            |field: &str, msg: String| in_file("controller.behaviors_file", &behaviors_file, field, msg);
        let spring_model = FuzzySystem::from_config(spring_cfg, "spring_model")?;
        let behaviors = FuzzySystem::from_config(behaviors_cfg, "behaviors")?;
        if spring_model.rule_count() + behaviors.rule_count() > MAX_FIRING {
            return Err(behaviors_err(
                "rules",
                format!("expected at most {MAX_FIRING} rules in the two rule bases together"),
            ));
        }
        if spring_model.input_count() != 2 {
            return Err(spring_err(
                "inputs",
                format!("expected exactly the inputs {SPRING_LENGTH_ESTIMATE} and {DELTA_SPRING_LENGTH_ESTIMATE}"),
            ));
        }
        let find = |name: &str| {
            spring_model
                .input_index(name)
                .ok_or_else(|| spring_err("inputs", format!("expected an input named {name}")))
        };
        let spring_inputs = [find(SPRING_LENGTH_ESTIMATE)?, find(DELTA_SPRING_LENGTH_ESTIMATE)?];
        let n = behaviors.input_count();
        if n > MAX_INPUTS {
            return Err(behaviors_err("inputs", format!("expected at most {MAX_INPUTS} inputs")));
        }
        let mut behavior_sources = [0; MAX_INPUTS];
        for (i, slot) in behavior_sources.iter_mut().enumerate().take(n) {
            let name = behaviors.input_name(i);
            *slot = BEHAVIOR_INPUTS.iter().position(|b| *b == name).ok_or_else(|| {
                behaviors_err(
                    &format!("inputs[{i}]"),
                    format!("input {name:?}: expected one of {}", BEHAVIOR_INPUTS.join(", ")),
                )
            })?;
        }
        if let Some(l) = config.output_limit_n
            && !(l.is_finite() && l > 0.0)
        {
            return Err(ControllerError::new(
                "controller.output_limit_n",
                "expected a finite number > 0",
            ));
        }
        let estimator = match config.estimator.filter() {
            None => None,
            Some((k, pfi)) => Some(KalmanEstimator::new(&config.model, &k, pfi.as_ref(), period_s)?),
        };
        Ok(Self {
            spring_model,
            behaviors,
            estimator,
            spring_inputs,
            behavior_sources,
            behavior_input_count: n,
            output_limit_n: config.output_limit_n,
            firing: [0.0; MAX_FIRING],
            estimate: [0.0; 4],
            q_l: 0.0,
        })
    }

    /// One step: estimate, spring state, behaviors, then the filter update.
    #[inline]
    pub fn step(&mut self, r: &SensorReading) -> f64 {
        let x = match &self.estimator {
            Some(f) => f.estimate(),
            None => r.state_measured,
        };
        let spring_length = x[1] - x[0];
        let spring_rate = x[3] - x[2];
        let mut spring_in = [0.0; 2];
        spring_in[self.spring_inputs[0]] = spring_length;
        spring_in[self.spring_inputs[1]] = spring_rate;
        let n_spring = self.spring_model.rule_count();
        let (spring_firing, behavior_firing) = self.firing.split_at_mut(n_spring);
        let q_l = self.spring_model.evaluate(&spring_in, spring_firing);
        let signals = [q_l, x[1] - r.reference_m, x[3], spring_length];
        let mut inputs = [0.0; MAX_INPUTS];
        for (slot, &source) in inputs
            .iter_mut()
            .zip(&self.behavior_sources)
            .take(self.behavior_input_count)
        {
            *slot = signals[source];
        }
        let n_behaviors = self.behaviors.rule_count();
        let mut u = self.behaviors.evaluate(
            &inputs[..self.behavior_input_count],
            &mut behavior_firing[..n_behaviors],
        );
        if !u.is_finite() {
            u = self.behaviors.default_output();
        }
        if let Some(l) = self.output_limit_n {
            u = u.clamp(-l, l);
        }
        if let Some(f) = &mut self.estimator {
            f.update(u, r.y_m);
        }
        self.estimate = x;
        self.q_l = q_l;
        u
    }

    /// Zeroes the estimator and the introspection.
    pub fn reset(&mut self) {
        if let Some(f) = &mut self.estimator {
            f.reset();
        }
        self.firing = [0.0; MAX_FIRING];
        self.estimate = [0.0; 4];
        self.q_l = 0.0;
    }

    /// The last step's estimate, spring state and firing strengths (spring model rules first).
    pub fn introspection(&self) -> Introspection<'_> {
        Introspection {
            estimate: Some(self.estimate),
            q_l: Some(self.q_l),
            rule_firing: &self.firing[..self.spring_model.rule_count() + self.behaviors.rule_count()],
        }
    }

    /// Rule names, `spring/<name>` then `behavior/<name>`.
    pub fn rule_names(&self) -> Vec<String> {
        let spring = (0..self.spring_model.rule_count()).map(|i| format!("spring/{}", self.spring_model.rule_name(i)));
        let behaviors = (0..self.behaviors.rule_count()).map(|i| format!("behavior/{}", self.behaviors.rule_name(i)));
        spring.chain(behaviors).collect()
    }

    /// The spring process model.
    pub fn spring_model(&self) -> &FuzzySystem {
        &self.spring_model
    }

    /// The behavior rule base.
    pub fn behaviors(&self) -> &FuzzySystem {
        &self.behaviors
    }
}
