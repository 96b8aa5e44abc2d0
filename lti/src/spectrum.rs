//! Eigenvalues of system matrices and the stability tests built on them.

use crate::LtiError;
use nalgebra::{Complex, DMatrix, Schur};

/// Eigenvalues of a square real matrix (real Schur form).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, LtiError> {
    if a.nrows() != a.ncols() {
        return Err(LtiError::Dimension(format!("eigenvalues of a {:?} matrix", a.shape())));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(LtiError::NotFinite);
    }
    let schur =
        Schur::try_new(a.clone(), f64::EPSILON, 10_000).ok_or(LtiError::NoConvergence("Schur decomposition"))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Largest eigenvalue modulus: a discrete system is asymptotically stable iff it is < 1.
pub fn spectral_radius(a: &DMatrix<f64>) -> Result<f64, LtiError> {
    Ok(eigenvalues(a)?.iter().map(|e| e.norm()).fold(0.0, f64::max))
}

/// Largest real part: a continuous system is asymptotically stable iff it is < 0.
pub fn spectral_abscissa(a: &DMatrix<f64>) -> Result<f64, LtiError> {
    Ok(eigenvalues(a)?.iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oscillator_eigenvalues() {
        let w = 1.7;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, 0.0]);
        let mut e = eigenvalues(&a).expect("converges");
        e.sort_by(|x, y| x.im.total_cmp(&y.im));
        assert!((e[0] - Complex::new(0.0, -w)).norm() < 1e-12);
        assert!((e[1] - Complex::new(0.0, w)).norm() < 1e-12);
        assert!(spectral_abscissa(&a).expect("converges").abs() < 1e-12);
    }
}
