//! Linear controllers acting on the measurement error: transfer functions, PID, static gains.

use crate::config::{PidConfig, TransferFunctionConfig, TransferFunctionSpec};
use crate::{ControllerError, LinearModel, Measurement};
use lti::{CompiledLti, DiscreteSystem, TransferFunction};
use nalgebra::{Complex, DMatrix};
use plant_rt::SensorReading;

/// A discrete LTI controller `u = G(z) e`, `e = measurement - reference`, plus an optional
/// output limit.
#[derive(Debug, Clone)]
pub struct LinearController {
    compiled: CompiledLti,
    system: DiscreteSystem,
    measurement: Measurement,
    output_limit_n: Option<f64>,
}

fn check_limit(limit: Option<f64>, field: &str) -> Result<(), ControllerError> {
    match limit {
        Some(l) if !(l.is_finite() && l > 0.0) => Err(ControllerError::new(field, "expected a finite number > 0")),
        _ => Ok(()),
    }
}

/// Builds `T(s)` from whichever form the spec gives.
pub fn transfer_function(spec: &TransferFunctionSpec, field: &str) -> Result<TransferFunction, ControllerError> {
    let err = |e: lti::LtiError| ControllerError::new(field, e.to_string());
    let forms = [
        spec.numerator.is_some() || spec.denominator.is_some(),
        spec.numerator_factors.is_some() || spec.denominator_factors.is_some(),
        spec.zeros.is_some() || spec.poles.is_some(),
    ];
    if forms.iter().filter(|f| **f).count() != 1 {
        return Err(ControllerError::new(
            field,
            "expected exactly one form: numerator/denominator, gain with numerator_factors/denominator_factors, or gain with zeros/poles",
        ));
    }
    if let (Some(n), Some(d)) = (&spec.numerator, &spec.denominator) {
        if spec.gain.is_some() {
            return Err(ControllerError::new(
                format!("{field}.gain"),
                "not used with numerator/denominator coefficients",
            ));
        }
        return TransferFunction::new(n, d).map_err(err);
    }
    let gain = spec
        .gain
        .ok_or_else(|| ControllerError::new(format!("{field}.gain"), "expected a number"))?;
    if let Some(d) = &spec.denominator_factors {
        let n = spec.numerator_factors.clone().unwrap_or_default();
        return TransferFunction::from_factors(gain, &n, d).map_err(err);
    }
    if let Some(p) = &spec.poles {
        let z: Vec<Complex<f64>> = spec
            .zeros
            .clone()
            .unwrap_or_default()
            .iter()
            .map(|v| Complex::new(v[0], v[1]))
            .collect();
        let p: Vec<Complex<f64>> = p.iter().map(|v| Complex::new(v[0], v[1])).collect();
        return TransferFunction::from_zpk(&z, &p, gain).map_err(err);
    }
    Err(ControllerError::new(
        field,
        "expected a denominator (coefficients, factors or poles)",
    ))
}

impl LinearController {
    fn new(
        system: DiscreteSystem,
        measurement: Measurement,
        output_limit_n: Option<f64>,
        field: &str,
    ) -> Result<Self, ControllerError> {
        let compiled = CompiledLti::new(&system).map_err(|e| ControllerError::new(field, e.to_string()))?;
        Ok(Self {
            compiled,
            system,
            measurement,
            output_limit_n,
        })
    }

    /// `u = sign * T(s) * (y - r)` discretized at `period_s`.
    pub fn transfer_function(config: &TransferFunctionConfig, period_s: f64) -> Result<Self, ControllerError> {
        check_limit(config.output_limit_n, "controller.output_limit_n")?;
        let tf = transfer_function(&config.transfer_function, "controller.transfer_function")?;
        let mut sys = tf.realize();
        let sign = config.sign.factor();
        sys.c *= sign;
        sys.d *= sign;
        let d = sys
            .discretize(period_s, config.discretization)
            .map_err(|e| ControllerError::new("controller.discretization", e.to_string()))?;
        Self::new(
            d,
            Measurement::Output,
            config.output_limit_n,
            "controller.transfer_function",
        )
    }

    /// PID with filtered derivative: `u = -(kp + ki/s + kd s/(tf s + 1)) (y - r)`.
    pub fn pid(config: &PidConfig, period_s: f64) -> Result<Self, ControllerError> {
        check_limit(config.output_limit_n, "controller.output_limit_n")?;
        let tf = pid_transfer_function(config)?;
        let mut sys = tf.realize();
        sys.c *= -1.0;
        sys.d *= -1.0;
        let d = sys
            .discretize(period_s, config.discretization)
            .map_err(|e| ControllerError::new("controller.discretization", e.to_string()))?;
        Self::new(d, Measurement::Output, config.output_limit_n, "controller")
    }

    /// `u = -K (x_measured - x_ref)`.
    pub fn static_state_feedback(gain: [f64; 4], output_limit_n: Option<f64>) -> Result<Self, ControllerError> {
        check_limit(output_limit_n, "controller.output_limit_n")?;
        let system = DiscreteSystem {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, 4),
            c: DMatrix::zeros(1, 0),
            d: DMatrix::from_row_slice(1, 4, &gain.map(|k| -k)),
            dt_s: f64::NAN,
        };
        Self::new(system, Measurement::FullState, output_limit_n, "controller.gain")
    }

    /// One step.
    #[inline]
    pub fn step(&mut self, r: &SensorReading) -> f64 {
        let u = match self.measurement {
            Measurement::Output => self.compiled.step(&[r.y_m - r.reference_m]),
            Measurement::FullState => {
                let x = &r.state_measured;
                self.compiled
                    .step(&[x[0] - r.reference_m, x[1] - r.reference_m, x[2], x[3]])
            }
        };
        match self.output_limit_n {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }

    /// Zeroes the controller state.
    pub fn reset(&mut self) {
        self.compiled.reset();
    }

    /// The discrete model for analysis.
    pub fn linear_model(&self) -> LinearModel {
        LinearModel {
            system: self.system.clone(),
            measurement: self.measurement,
        }
    }
}

/// `kp + ki/s + kd s/(tf s + 1)` as one transfer function.
pub fn pid_transfer_function(c: &PidConfig) -> Result<TransferFunction, ControllerError> {
    for (name, v) in [
        ("kp", c.kp),
        ("ki", c.ki),
        ("kd", c.kd),
        ("derivative_filter_s", c.derivative_filter_s),
    ] {
        if !v.is_finite() {
            return Err(ControllerError::new(
                format!("controller.{name}"),
                "expected a finite number",
            ));
        }
    }
    let tf = c.derivative_filter_s;
    if tf < 0.0 || (c.kd != 0.0 && tf == 0.0) {
        return Err(ControllerError::new(
            "controller.derivative_filter_s",
            "expected a number > 0 (an unfiltered derivative cannot be realized)",
        ));
    }
    // (kp + ki/s)(tf s + 1) + kd s over s (tf s + 1)
    let num = [c.kp * tf + c.kd, c.kp + c.ki * tf, c.ki];
    let den = [tf, 1.0, 0.0];
    TransferFunction::new(&num, &den).map_err(|e| ControllerError::new("controller", e.to_string()))
}
