//! SISO transfer functions `N(s)/D(s)` and their state-space realization.

use crate::LtiError;
use crate::polynomial;
use crate::state_space::ContinuousSystem;
use nalgebra::{Complex, DMatrix};

/// A proper SISO transfer function with real coefficients in descending powers of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients, descending powers.
    pub numerator: Vec<f64>,
    /// Denominator coefficients, descending powers.
    pub denominator: Vec<f64>,
}

impl TransferFunction {
    /// From coefficient vectors (descending powers). Leading zeros are dropped.
    pub fn new(numerator: &[f64], denominator: &[f64]) -> Result<Self, LtiError> {
        if numerator.iter().chain(denominator).any(|c| !c.is_finite()) {
            return Err(LtiError::NotFinite);
        }
        let numerator = polynomial::trim(numerator);
        let denominator = polynomial::trim(denominator);
        if denominator.is_empty() || denominator[0] == 0.0 {
            return Err(LtiError::ZeroDenominator);
        }
        if numerator.len() > denominator.len() {
            return Err(LtiError::Improper {
                num: numerator.len() - 1,
                den: denominator.len() - 1,
            });
        }
        Ok(Self { numerator, denominator })
    }

    /// `gain * prod(numerator_factors) / prod(denominator_factors)`, each factor a polynomial
    /// in descending powers, e.g. `(s^2 + 3.84 s + 10.24)` is `[1, 3.84, 10.24]`.
    pub fn from_factors(
        gain: f64,
        numerator_factors: &[Vec<f64>],
        denominator_factors: &[Vec<f64>],
    ) -> Result<Self, LtiError> {
        let num: Vec<f64> = polynomial::product(numerator_factors)
            .into_iter()
            .map(|c| c * gain)
            .collect();
        Self::new(&num, &polynomial::product(denominator_factors))
    }

    /// `gain * prod(s - z) / prod(s - p)`. A complex zero or pole brings its conjugate:
    /// list each pair once.
    pub fn from_zpk(zeros: &[Complex<f64>], poles: &[Complex<f64>], gain: f64) -> Result<Self, LtiError> {
        let num: Vec<f64> = polynomial::from_roots(zeros).into_iter().map(|c| c * gain).collect();
        Self::new(&num, &polynomial::from_roots(poles))
    }

    /// Order of the realization (denominator degree).
    pub fn order(&self) -> usize {
        self.denominator.len() - 1
    }

    /// Evaluates the transfer function at a complex frequency.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        polynomial::eval(&self.numerator, s) / polynomial::eval(&self.denominator, s)
    }

    /// Realization in controllable canonical form: `A` is the companion matrix with the
    /// negated monic denominator in its first row, `B = e1`, and `C`, `D` from the numerator
    /// after removing the direct feed-through.
    pub fn realize(&self) -> ContinuousSystem {
        let n = self.order();
        let lead = self.denominator[0];
        let den: Vec<f64> = self.denominator.iter().map(|c| c / lead).collect();
        let mut num = vec![0.0; n + 1 - self.numerator.len()];
        num.extend(self.numerator.iter().map(|c| c / lead));
        let d = num[0];
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, 1);
        let mut c = DMatrix::zeros(1, n);
        for i in 0..n {
            a[(0, i)] = -den[i + 1];
            c[(0, i)] = num[i + 1] - d * den[i + 1];
            if i + 1 < n {
                a[(i + 1, i)] = 1.0;
            }
        }
        if n > 0 {
            b[(0, 0)] = 1.0;
        }
        ContinuousSystem {
            a,
            b,
            c,
            d: DMatrix::from_element(1, 1, d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frequency_response_matches(tf: &TransferFunction) {
        let sys = tf.realize();
        for w in [0.01, 0.3, 1.0, 3.0, 30.0] {
            let s = Complex::new(0.0, w);
            let expected = tf.eval(s);
            let got = sys.frequency_response(s);
            assert!(
                (expected - got).norm() < 1e-9 * (1.0 + expected.norm()),
                "at w={w}: {expected} vs {got}"
            );
        }
    }

    #[test]
    fn realization_reproduces_the_frequency_response() {
        // Ly's compensator (paper eq. 5), biproper.
        let ly = TransferFunction::new(&[5.3697, -1.3702, -0.17375], &[1.0, 3.6767, 4.884]).expect("valid");
        frequency_response_matches(&ly);
        // Comp1 (paper eq. 6), strictly proper, from factors.
        let comp1 = TransferFunction::from_factors(
            -79.3,
            &[vec![1.0, -0.8], vec![1.0, 5.7], vec![1.0, 0.11]],
            &[vec![1.0, 3.84, 10.24], vec![1.0, 6.882, 13.69], vec![1.0, 0.46]],
        )
        .expect("valid");
        assert_eq!(comp1.order(), 5);
        frequency_response_matches(&comp1);
    }

    #[test]
    fn zpk_equals_factors() {
        let a = TransferFunction::from_zpk(
            &[Complex::new(-1.0, 0.0)],
            &[Complex::new(-2.0, 1.0), Complex::new(-3.0, 0.0)],
            2.0,
        )
        .expect("valid");
        let b = TransferFunction::from_factors(2.0, &[vec![1.0, 1.0]], &[vec![1.0, 4.0, 5.0], vec![1.0, 3.0]])
            .expect("valid");
        assert_eq!(a, b);
    }

    #[test]
    fn improper_and_bad_inputs_are_refused() {
        assert!(matches!(
            TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]),
            Err(LtiError::Improper { .. })
        ));
        assert_eq!(TransferFunction::new(&[1.0], &[0.0]), Err(LtiError::ZeroDenominator));
        assert_eq!(TransferFunction::new(&[f64::NAN], &[1.0]), Err(LtiError::NotFinite));
    }
}
