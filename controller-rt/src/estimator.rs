//! State estimators on the nominal plant model: the Kalman filter of eq. (9) and the
//! Proportional Fading-Integral (PFI) Kalman filter of eq. (10),
//!
//! ```text
//! xhat' = A xhat + L (y - C xhat) + B u + B_I v
//! v'    = K_I (y - C xhat) + K_F v
//! ```
//!
//! The integral state `v` enters the accelerations through `B_I` (the paper's
//! `[0 0 -1 1]^T`: equal and opposite on the two masses, the form a spring-constant error
//! takes); `K_F < 0` makes it fade. With `B_I = 0` and `K_I = 0` it is the plain filter.
//! The continuous filter is discretized at the controller period with inputs `[u, y]`.
//!
//! The signs are implemented exactly as eq. (10) reads. With the paper's `B_I` the printed
//! `K_I = -20` makes the spring-length estimate of a perturbed plant worse than the plain
//! filter's, and `K_I = +20` better; the configs use +20 (docs/qrc.md, "PFI integral sign").

use crate::ControllerError;
use crate::config::{KalmanConfig, PfiConfig};
use crate::design;
use lti::{CompiledLti, ContinuousSystem, DiscreteSystem, Discretization};
use nalgebra::DMatrix;
use plant_rt::TwoMassSpring;

/// A (PFI) Kalman filter, stepped once per controller period.
#[derive(Debug, Clone)]
pub struct KalmanEstimator {
    filter: CompiledLti,
    system: DiscreteSystem,
    gain: [f64; 4],
}

impl KalmanEstimator {
    /// The filter of `kalman` on `model`, with the PFI integral if `pfi` is given.
    pub fn new(
        model: &TwoMassSpring,
        kalman: &KalmanConfig,
        pfi: Option<&PfiConfig>,
        period_s: f64,
    ) -> Result<Self, ControllerError> {
        let l = design::kalman_gain(kalman, model)?;
        Self::with_gain(model, l, pfi, period_s, kalman.discretization)
    }

    /// The filter with a given gain `L`.
    pub fn with_gain(
        model: &TwoMassSpring,
        l: [f64; 4],
        pfi: Option<&PfiConfig>,
        period_s: f64,
        discretization: Discretization,
    ) -> Result<Self, ControllerError> {
        let n = if pfi.is_some() { 5 } else { 4 };
        let a = model.state_matrix();
        let c = model.output_matrix();
        let lm = DMatrix::from_column_slice(4, 1, &l);
        let mut af = DMatrix::zeros(n, n);
        af.view_mut((0, 0), (4, 4)).copy_from(&(&a - &lm * &c));
        let mut bf = DMatrix::zeros(n, 2);
        bf.view_mut((0, 0), (4, 1)).copy_from(&model.control_matrix());
        bf.view_mut((0, 1), (4, 1)).copy_from(&lm);
        if let Some(p) = pfi {
            for (field, v) in [
                ("integral_gain_k_i", p.integral_gain_k_i),
                ("fading_gain_k_f", p.fading_gain_k_f),
            ] {
                if !v.is_finite() {
                    return Err(ControllerError::new(
                        format!("controller.estimator.{field}"),
                        "expected a finite number",
                    ));
                }
            }
            if p.integral_distribution_b_i.iter().any(|v| !v.is_finite()) {
                return Err(ControllerError::new(
                    "controller.estimator.integral_distribution_b_i",
                    "expected four finite numbers",
                ));
            }
            for i in 0..4 {
                af[(i, 4)] = p.integral_distribution_b_i[i];
            }
            // v' = K_I (y - C xhat) + K_F v
            for j in 0..4 {
                af[(4, j)] = -p.integral_gain_k_i * c[(0, j)];
            }
            af[(4, 4)] = p.fading_gain_k_f;
            bf[(4, 1)] = p.integral_gain_k_i;
        }
        let sys = ContinuousSystem {
            a: af,
            b: bf,
            c: DMatrix::zeros(1, n),
            d: DMatrix::zeros(1, 2),
        };
        let system = sys
            .discretize(period_s, discretization)
            .map_err(|e| ControllerError::new("controller.estimator.discretization", e.to_string()))?;
        let filter =
            CompiledLti::new(&system).map_err(|e| ControllerError::new("controller.estimator", e.to_string()))?;
        Ok(Self {
            filter,
            system,
            gain: l,
        })
    }

    /// The estimate `[x1, x2, x1_dot, x2_dot]` for the current sample (from data up to the
    /// previous one).
    #[inline]
    pub fn estimate(&self) -> [f64; 4] {
        let s = self.filter.state();
        [s[0], s[1], s[2], s[3]]
    }

    /// The PFI integral state `v`, or 0 for the plain filter.
    pub fn integral_state(&self) -> f64 {
        self.filter.state().get(4).copied().unwrap_or(0.0)
    }

    /// The Kalman gain `L`.
    pub fn gain(&self) -> [f64; 4] {
        self.gain
    }

    /// Advances with the command applied over this period and the measured output.
    #[inline]
    pub fn update(&mut self, u_n: f64, y_m: f64) {
        self.filter.advance(&[u_n, y_m]);
    }

    /// Zeroes the estimate.
    pub fn reset(&mut self) {
        self.filter.reset();
    }

    /// The discrete filter with inputs `[u, y]` (for closed-loop analysis).
    pub fn system(&self) -> &DiscreteSystem {
        &self.system
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kalman() -> KalmanConfig {
        KalmanConfig {
            printed_gain: Some([41.3051, 6.4508, 29.1938, 20.8062]),
            design: None,
            discretization: Discretization::Zoh,
        }
    }

    #[test]
    fn pfi_filter_is_stable_and_the_plain_one_is_its_special_case() {
        let model = TwoMassSpring::NOMINAL;
        let pfi = PfiConfig {
            integral_distribution_b_i: [0.0, 0.0, -1.0, 1.0],
            integral_gain_k_i: -20.0,
            fading_gain_k_f: -0.5,
        };
        let f = KalmanEstimator::new(&model, &kalman(), Some(&pfi), 0.001).expect("builds");
        assert!(lti::spectrum::spectral_radius(&f.system().a).expect("eig") < 1.0);
        let zero = PfiConfig {
            integral_distribution_b_i: [0.0; 4],
            integral_gain_k_i: 0.0,
            fading_gain_k_f: -1.0,
        };
        let mut a = KalmanEstimator::new(&model, &kalman(), Some(&zero), 0.001).expect("builds");
        let mut b = KalmanEstimator::new(&model, &kalman(), None, 0.001).expect("builds");
        for n in 0..1000 {
            let y = (n as f64 * 0.01).sin();
            a.update(0.1, y);
            b.update(0.1, y);
        }
        for (x, z) in a.estimate().iter().zip(b.estimate()) {
            assert!((x - z).abs() < 1e-12);
        }
    }

    #[test]
    fn the_filter_tracks_the_true_plant() {
        // Free plant after an impulse, no noise: the estimate converges to the truth.
        let model = TwoMassSpring::NOMINAL;
        let mut f = KalmanEstimator::new(&model, &kalman(), None, 0.001).expect("builds");
        let mut p = plant_rt::Plant::new(model, plant_rt::ActuatorConfig::default(), 0.001).expect("plant");
        p.apply_impulse_on_m2(1.0);
        // The slowest filter poles (-0.94 +- 2.63j 1/s) set the convergence.
        for _ in 0..20_000 {
            f.update(0.0, p.state()[1]);
            p.step(0.0);
        }
        for (e, x) in f.estimate().iter().zip(p.state()) {
            assert!((e - x).abs() < 1e-4 * (1.0 + x.abs()), "{e} vs {x}");
        }
    }
}
