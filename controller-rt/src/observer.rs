//! Observer-based state feedback: `u = -K (xhat - x_ref)` with a Kalman filter on the model.

use crate::config::{KalmanConfig, StateFeedbackConfig};
use crate::{ControllerError, LinearModel, Measurement, design};
use lti::{CompiledLti, ContinuousSystem, DiscreteSystem};
use nalgebra::DMatrix;
use plant_rt::SensorReading;

/// LQR gain on the state estimate of a Kalman filter (LQG).
#[derive(Debug, Clone)]
pub struct ObserverFeedback {
    filter: CompiledLti,
    filter_system: DiscreteSystem,
    gain: [f64; 4],
    output_limit_n: Option<f64>,
}

impl ObserverFeedback {
    /// Builds the filter `xhat' = (A - L C) xhat + B u + L y` on the configured model,
    /// discretized at the controller period with inputs `[u, y]`.
    pub fn new(
        gain: [f64; 4],
        kalman: &KalmanConfig,
        config: &StateFeedbackConfig,
        period_s: f64,
    ) -> Result<Self, ControllerError> {
        if let Some(l) = config.output_limit_n
            && !(l.is_finite() && l > 0.0)
        {
            return Err(ControllerError::new(
                "controller.output_limit_n",
                "expected a finite number > 0",
            ));
        }
        let model = &config.model;
        let l = design::kalman_gain(kalman, model)?;
        let a = model.state_matrix();
        let c = model.output_matrix();
        let lm = DMatrix::from_column_slice(4, 1, &l);
        let mut b = DMatrix::zeros(4, 2);
        b.set_column(0, &model.control_matrix().column(0));
        b.set_column(1, &lm.column(0));
        let sys = ContinuousSystem {
            a: &a - &lm * &c,
            b,
            c: DMatrix::zeros(1, 4),
            d: DMatrix::zeros(1, 2),
        };
        let filter_system = sys
            .discretize(period_s, kalman.discretization)
            .map_err(|e| ControllerError::new("controller.estimator.discretization", e.to_string()))?;
        let filter = CompiledLti::new(&filter_system)
            .map_err(|e| ControllerError::new("controller.estimator", e.to_string()))?;
        Ok(Self {
            filter,
            filter_system,
            gain,
            output_limit_n: config.output_limit_n,
        })
    }

    /// The current state estimate `[x1, x2, x1_dot, x2_dot]`.
    pub fn estimate(&self) -> [f64; 4] {
        let s = self.filter.state();
        [s[0], s[1], s[2], s[3]]
    }

    /// One step: command from the current estimate, then the filter update with `[u, y]`.
    #[inline]
    pub fn step(&mut self, r: &SensorReading) -> f64 {
        let x = self.filter.state();
        let x_ref = [r.reference_m, r.reference_m, 0.0, 0.0];
        let mut u = 0.0;
        for i in 0..4 {
            u -= self.gain[i] * (x[i] - x_ref[i]);
        }
        if let Some(l) = self.output_limit_n {
            u = u.clamp(-l, l);
        }
        self.filter.step(&[u, r.y_m]);
        u
    }

    /// Zeroes the estimate.
    pub fn reset(&mut self) {
        self.filter.reset();
    }

    /// `xhat[n+1] = (Phi - Gamma_u K) xhat + Gamma_y y`, `u = -K xhat`.
    pub fn linear_model(&self) -> LinearModel {
        let fs = &self.filter_system;
        let k = DMatrix::from_row_slice(1, 4, &self.gain);
        let gamma_u = fs.b.columns(0, 1).into_owned();
        let gamma_y = fs.b.columns(1, 1).into_owned();
        LinearModel {
            system: DiscreteSystem {
                a: &fs.a - &gamma_u * &k,
                b: gamma_y,
                c: -k,
                d: DMatrix::zeros(1, 1),
                dt_s: fs.dt_s,
            },
            measurement: Measurement::Output,
        }
    }
}
