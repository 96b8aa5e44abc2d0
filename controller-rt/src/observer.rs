//! Observer-based state feedback: `u = -K (xhat - x_ref)` with a (PFI) Kalman filter (LQG).

use crate::config::{PfiConfig, StateFeedbackConfig};
use crate::estimator::KalmanEstimator;
use crate::{ControllerError, LinearModel, Measurement};
use lti::DiscreteSystem;
use nalgebra::DMatrix;
use plant_rt::SensorReading;

/// LQR gain on the state estimate of a Kalman or PFI Kalman filter (LQG).
#[derive(Debug, Clone)]
pub struct ObserverFeedback {
    estimator: KalmanEstimator,
    gain: [f64; 4],
    output_limit_n: Option<f64>,
}

impl ObserverFeedback {
    /// Builds the filter on the configured model, discretized at the controller period.
    pub fn new(
        gain: [f64; 4],
        kalman: &crate::config::KalmanConfig,
        pfi: Option<&PfiConfig>,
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
        Ok(Self {
            estimator: KalmanEstimator::new(&config.model, kalman, pfi, period_s)?,
            gain,
            output_limit_n: config.output_limit_n,
        })
    }

    /// The current state estimate `[x1, x2, x1_dot, x2_dot]`.
    pub fn estimate(&self) -> [f64; 4] {
        self.estimator.estimate()
    }

    /// One step: command from the current estimate, then the filter update with `[u, y]`.
    #[inline]
    pub fn step(&mut self, r: &SensorReading) -> f64 {
        let x = self.estimator.estimate();
        let x_ref = [r.reference_m, r.reference_m, 0.0, 0.0];
        let mut u = 0.0;
        for i in 0..4 {
            u -= self.gain[i] * (x[i] - x_ref[i]);
        }
        if let Some(l) = self.output_limit_n {
            u = u.clamp(-l, l);
        }
        self.estimator.update(u, r.y_m);
        u
    }

    /// Zeroes the estimate.
    pub fn reset(&mut self) {
        self.estimator.reset();
    }

    /// `z[n+1] = (Phi - Gamma_u K) z + Gamma_y y`, `u = -K xhat`, with `z` the filter state
    /// (the estimate, plus the PFI integral).
    pub fn linear_model(&self) -> LinearModel {
        let fs: &DiscreteSystem = self.estimator.system();
        let n = fs.a.nrows();
        let mut k = DMatrix::zeros(1, n);
        for i in 0..4 {
            k[(0, i)] = self.gain[i];
        }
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
