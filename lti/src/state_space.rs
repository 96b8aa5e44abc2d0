//! Continuous and discrete state-space systems and exact discretization.

use crate::LtiError;
use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};

/// `x' = A x + B u`, `y = C x + D u`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousSystem {
    /// State matrix (`state_from_state`).
    pub a: DMatrix<f64>,
    /// Input matrix (`state_from_input`).
    pub b: DMatrix<f64>,
    /// Output matrix (`output_from_state`).
    pub c: DMatrix<f64>,
    /// Feed-through (`output_from_input`).
    pub d: DMatrix<f64>,
}

/// `x[n+1] = A x[n] + B u[n]`, `y[n] = C x[n] + D u[n]`, with sample period `dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteSystem {
    /// State transition over one period.
    pub a: DMatrix<f64>,
    /// Input matrix over one period.
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feed-through.
    pub d: DMatrix<f64>,
    /// Sample period in seconds.
    pub dt_s: f64,
}

/// How a continuous system becomes a discrete one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Discretization {
    /// Exact for inputs held constant over each period (matrix exponential).
    #[default]
    Zoh,
    /// Bilinear (trapezoidal) map; preserves stability of the continuous design.
    Tustin,
}

impl ContinuousSystem {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// `C (sI - A)^-1 B + D` for a SISO system, evaluated at complex `s`.
    pub fn frequency_response(&self, s: Complex<f64>) -> Complex<f64> {
        let n = self.order();
        let d = Complex::new(self.d[(0, 0)], 0.0);
        if n == 0 {
            return d;
        }
        let a = self.a.map(|v| Complex::new(v, 0.0));
        let si_minus_a = DMatrix::<Complex<f64>>::identity(n, n) * s - a;
        let b = self.b.column(0).map(|v| Complex::new(v, 0.0));
        match si_minus_a.lu().solve(&b) {
            Some(x) => {
                let c = self.c.row(0).map(|v| Complex::new(v, 0.0));
                (c * x)[(0, 0)] + d
            }
            None => Complex::new(f64::INFINITY, 0.0),
        }
    }

    /// Discretizes with the given method and period.
    pub fn discretize(&self, dt_s: f64, method: Discretization) -> Result<DiscreteSystem, LtiError> {
        match method {
            Discretization::Zoh => Ok(self.zoh(dt_s)),
            Discretization::Tustin => self.tustin(dt_s),
        }
    }

    /// Exact zero-order-hold discretization: `exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]`.
    pub fn zoh(&self, dt_s: f64) -> DiscreteSystem {
        let (ad, bd) = zoh_matrices(&self.a, &self.b, dt_s);
        DiscreteSystem {
            a: ad,
            b: bd,
            c: self.c.clone(),
            d: self.d.clone(),
            dt_s,
        }
    }

    /// Bilinear discretization.
    pub fn tustin(&self, dt_s: f64) -> Result<DiscreteSystem, LtiError> {
        let n = self.order();
        let eye = DMatrix::<f64>::identity(n, n);
        let half = &self.a * (dt_s / 2.0);
        let inv = (&eye - &half)
            .try_inverse()
            .ok_or(LtiError::Singular("Tustin (I - A dt/2)"))?;
        let a = &inv * (&eye + &half);
        let b = &inv * &self.b * dt_s;
        let c = &self.c * &inv;
        let d = &self.d + &self.c * &inv * &self.b * (dt_s / 2.0);
        Ok(DiscreteSystem { a, b, c, d, dt_s })
    }
}

/// Largest entry-sum norm of `[[A, B], [0, 0]] dt` that [`zoh_matrices`] exponentiates.
pub const MAX_EXP_NORM: f64 = 1e12;

/// `(Ad, Bd)` of the exact zero-order-hold discretization of `x' = A x + B u` over `dt`
/// (NaN when `[[A, B], [0, 0]] dt` exceeds [`MAX_EXP_NORM`]).
pub fn zoh_matrices(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    // nalgebra's exp() squares ceil(log2(eta)) times, eta from norms of powers up to the
    // 10th: a huge norm (overflowing coefficients from a bad config) makes eta infinite and
    // the loop never ends. Above 1e12 no finite discretization exists anyway: NaN, which the
    // callers refuse as not finite.
    let norm: f64 = aug.iter().map(|v| v.abs()).sum();
    if norm.is_nan() || norm > MAX_EXP_NORM {
        return (
            DMatrix::from_element(n, n, f64::NAN),
            DMatrix::from_element(n, m, f64::NAN),
        );
    }
    let e = aug.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_of_double_integrator_is_exact() {
        // x'' = u: Ad = [[1, h], [0, 1]], Bd = [h^2/2, h].
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let h = 0.37;
        let (ad, bd) = zoh_matrices(&a, &b, h);
        assert!((ad[(0, 1)] - h).abs() < 1e-14);
        assert!((bd[(0, 0)] - h * h / 2.0).abs() < 1e-14);
        assert!((bd[(1, 0)] - h).abs() < 1e-14);
    }

    #[test]
    fn zoh_of_overflowing_coefficients_is_nan_not_a_hang() {
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        for big in [1e308, 1e40] {
            let a = DMatrix::from_row_slice(2, 2, &[0.0, big, -big, -big]);
            let (ad, bd) = zoh_matrices(&a, &b, 10.0);
            assert!(ad.iter().chain(bd.iter()).all(|v| v.is_nan()));
        }
    }

    #[test]
    fn tustin_maps_a_stable_pole_inside_the_unit_circle() {
        let sys = ContinuousSystem {
            a: DMatrix::from_element(1, 1, -2.0),
            b: DMatrix::from_element(1, 1, 1.0),
            c: DMatrix::from_element(1, 1, 1.0),
            d: DMatrix::from_element(1, 1, 0.0),
        };
        let d = sys.tustin(0.1).expect("regular");
        let expected = (1.0 - 0.1) / (1.0 + 0.1);
        assert!((d.a[(0, 0)] - expected).abs() < 1e-14);
        // DC gain is preserved: C (I - Ad)^-1 Bd + Dd = 0.5.
        let dc = d.c[(0, 0)] * d.b[(0, 0)] / (1.0 - d.a[(0, 0)]) + d.d[(0, 0)];
        assert!((dc - 0.5).abs() < 1e-12);
    }
}
