//! Algebraic Riccati equations and the optimal gains built on them.
//!
//! - Continuous (CARE): `A'X + XA - X B R^-1 B' X + Q = 0`, solved with the matrix sign
//!   function of the Hamiltonian (Roberts 1971, Byers 1987) with determinant scaling.
//! - Discrete (DARE): `X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q`, solved with the structured
//!   doubling algorithm (Chu, Fan, Lin 2005), which converges quadratically.
//!
//! Both return a symmetric `X` and are checked against closed-form solutions in the tests.

use crate::LtiError;
use nalgebra::DMatrix;

const MAX_ITERATIONS: usize = 200;
const TOLERANCE: f64 = 1e-13;

fn check_dims(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<(), LtiError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(LtiError::Dimension(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    if a.iter()
        .chain(b.iter())
        .chain(q.iter())
        .chain(r.iter())
        .any(|v| !v.is_finite())
    {
        return Err(LtiError::NotFinite);
    }
    Ok(())
}

fn symmetrize(x: DMatrix<f64>) -> DMatrix<f64> {
    (&x + x.transpose()) * 0.5
}

/// Stabilizing solution of the continuous algebraic Riccati equation.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LtiError> {
    check_dims(a, b, q, r)?;
    let n = a.nrows();
    let r_inv = r.clone().try_inverse().ok_or(LtiError::Singular("CARE R"))?;
    let g = b * r_inv * b.transpose();
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let dim = (2 * n) as f64;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let lu = z.clone().lu();
        let det = lu.determinant().abs();
        let z_inv = lu.try_inverse().ok_or(LtiError::Singular(
            "CARE sign iteration (eigenvalue on the imaginary axis)",
        ))?;
        let c = if det.is_finite() && det > 0.0 {
            det.powf(-1.0 / dim)
        } else {
            1.0
        };
        let next = (&z * c + z_inv / c) * 0.5;
        let change = (&next - &z).norm();
        let size = next.norm();
        z = next;
        if change <= TOLERANCE.sqrt() * 1e-3 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LtiError::NoConvergence("CARE sign iteration"));
    }
    // [W12; W22 + I] X = -[W11 + I; W21]
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    let x = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|_| LtiError::Singular("CARE least squares"))?;
    Ok(symmetrize(x))
}

/// Stabilizing solution of the discrete algebraic Riccati equation.
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LtiError> {
    check_dims(a, b, q, r)?;
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let r_inv = r.clone().try_inverse().ok_or(LtiError::Singular("DARE R"))?;
    let mut ak = a.clone();
    let mut gk = b * r_inv * b.transpose();
    let mut hk = q.clone();
    for _ in 0..MAX_ITERATIONS {
        let w_inv = (&eye + &gk * &hk)
            .try_inverse()
            .ok_or(LtiError::Singular("DARE doubling step"))?;
        let a_next = &ak * &w_inv * &ak;
        let g_next = &gk + &ak * &w_inv * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w_inv * &ak;
        let change = (&h_next - &hk).norm();
        let size = h_next.norm();
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if !size.is_finite() {
            return Err(LtiError::NoConvergence("DARE doubling"));
        }
        if change <= TOLERANCE * size.max(1.0) {
            return Ok(symmetrize(hk));
        }
    }
    Err(LtiError::NoConvergence("DARE doubling"))
}

/// Continuous LQR gain `K = R^-1 B' X` for `u = -K x`.
pub fn lqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, LtiError> {
    let x = solve_care(a, b, q, r)?;
    let r_inv = r.clone().try_inverse().ok_or(LtiError::Singular("LQR R"))?;
    Ok(r_inv * b.transpose() * x)
}

/// Discrete LQR gain `K = (R + B'XB)^-1 B'XA` for `u[n] = -K x[n]`.
pub fn dlqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, LtiError> {
    let x = solve_dare(a, b, q, r)?;
    let s = r + b.transpose() * &x * b;
    let s_inv = s.try_inverse().ok_or(LtiError::Singular("DLQR R + B'XB"))?;
    Ok(s_inv * b.transpose() * x * a)
}

/// Continuous Kalman-Bucy gain `L = P C' V^-1` for `x' = Ax + Bu + G w`, `y = Cx + v`,
/// with process noise intensity `Q` (of `w`) and measurement noise intensity `V`.
pub fn kalman_continuous(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LtiError> {
    let gqg = g * q * g.transpose();
    let p = solve_care(&a.transpose(), &c.transpose(), &gqg, v)?;
    let v_inv = v.clone().try_inverse().ok_or(LtiError::Singular("Kalman V"))?;
    Ok(p * c.transpose() * v_inv)
}

/// Residual norm of the CARE for a candidate `X` (for checks and reports).
pub fn care_residual(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let r_inv = r
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(r.nrows(), r.ncols(), f64::NAN));
    (a.transpose() * x + x * a - x * b * r_inv * b.transpose() * x + q).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, v)
    }

    #[test]
    fn care_scalar_closed_form() {
        // a x + x a - x^2 b^2 / r + q = 0  =>  x = r (a + sqrt(a^2 + b^2 q / r)) / b^2
        for (a, b, q, r) in [(0.0, 1.0, 1.0, 1.0), (2.0, 0.5, 3.0, 0.1), (-1.0, 2.0, 0.5, 4.0)] {
            let x = solve_care(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).expect("solvable");
            let expected = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            assert!(
                (x[(0, 0)] - expected).abs() < 1e-10 * expected.abs().max(1.0),
                "{x} vs {expected}"
            );
        }
    }

    #[test]
    fn care_double_integrator_closed_form() {
        // x'' = u, Q = I, R = 1: X = [[sqrt3, 1], [1, sqrt3]], K = [1, sqrt3].
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let x = solve_care(&a, &b, &q, &r).expect("solvable");
        let s3 = 3f64.sqrt();
        assert!((x - m(2, 2, &[s3, 1.0, 1.0, s3])).norm() < 1e-10);
        let k = lqr(&a, &b, &q, &r).expect("solvable");
        assert!((k - m(1, 2, &[1.0, s3])).norm() < 1e-10);
    }

    #[test]
    fn dare_scalar_closed_form() {
        // a = b = q = r = 1: x^2 - x - 1 = 0, x = golden ratio.
        let x = solve_dare(&m(1, 1, &[1.0]), &m(1, 1, &[1.0]), &m(1, 1, &[1.0]), &m(1, 1, &[1.0])).expect("solvable");
        assert!((x[(0, 0)] - (1.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn dare_converges_to_care_as_the_period_shrinks() {
        // Discretized double integrator with Q dt, R dt: the DARE solution tends to the CARE one.
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let h = 1e-3;
        let (ad, bd) = crate::state_space::zoh_matrices(&a, &b, h);
        let xd = solve_dare(&ad, &bd, &(&q * h), &(&r * h)).expect("solvable");
        let xc = solve_care(&a, &b, &q, &r).expect("solvable");
        assert!((xd - xc).norm() < 5e-3);
    }

    #[test]
    fn kalman_gain_is_the_dual_of_lqr() {
        let a = m(2, 2, &[0.0, 1.0, -2.0, -0.5]);
        let c = m(1, 2, &[1.0, 0.0]);
        let g = DMatrix::identity(2, 2);
        let q = DMatrix::identity(2, 2);
        let v = m(1, 1, &[0.1]);
        let l = kalman_continuous(&a, &g, &c, &q, &v).expect("solvable");
        let k = lqr(&a.transpose(), &c.transpose(), &q, &v).expect("solvable");
        assert!((l - k.transpose()).norm() < 1e-10);
    }

    #[test]
    fn care_residual_is_small_for_a_random_like_system() {
        let a = m(3, 3, &[0.1, 1.0, 0.0, -2.0, 0.3, 1.0, 0.5, 0.0, -1.0]);
        let b = m(3, 1, &[0.0, 1.0, 0.5]);
        let q = DMatrix::identity(3, 3) * 2.0;
        let r = m(1, 1, &[0.3]);
        let x = solve_care(&a, &b, &q, &r).expect("solvable");
        assert!(care_residual(&a, &b, &q, &r, &x) < 1e-8);
    }
}
