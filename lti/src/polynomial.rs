//! Real polynomials with coefficients in descending powers: `[a_n, ..., a_1, a_0]`.

use nalgebra::Complex;

/// Multiplies two polynomials given in descending powers.
pub fn multiply(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &ai) in a.iter().enumerate() {
        for (j, &bj) in b.iter().enumerate() {
            out[i + j] += ai * bj;
        }
    }
    out
}

/// Product of a list of factors (each in descending powers); the empty product is `[1]`.
pub fn product(factors: &[Vec<f64>]) -> Vec<f64> {
    factors.iter().fold(vec![1.0], |acc, f| multiply(&acc, f))
}

/// Monic polynomial with the given roots. A root with a nonzero imaginary part brings its
/// conjugate with it, so the result is always real: pass each complex pair once.
pub fn from_roots(roots: &[Complex<f64>]) -> Vec<f64> {
    let mut poly = vec![1.0];
    for r in roots {
        if r.im == 0.0 {
            poly = multiply(&poly, &[1.0, -r.re]);
        } else {
            poly = multiply(&poly, &[1.0, -2.0 * r.re, r.re * r.re + r.im * r.im]);
        }
    }
    poly
}

/// Removes leading zero coefficients (keeps at least one coefficient).
pub fn trim(p: &[f64]) -> Vec<f64> {
    let first = p.iter().position(|&c| c != 0.0).unwrap_or(p.len().saturating_sub(1));
    p[first..].to_vec()
}

/// Evaluates the polynomial at a complex point (Horner).
pub fn eval(p: &[f64], s: Complex<f64>) -> Complex<f64> {
    p.iter().fold(Complex::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// Degree of the polynomial after trimming leading zeros.
pub fn degree(p: &[f64]) -> usize {
    trim(p).len().saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_of_factors_matches_expansion() {
        // (s - 0.8)(s + 5.7) = s^2 + 4.9 s - 4.56
        let p = product(&[vec![1.0, -0.8], vec![1.0, 5.7]]);
        assert_eq!(p.len(), 3);
        assert!((p[1] - 4.9).abs() < 1e-12 && (p[2] + 4.56).abs() < 1e-12);
    }

    #[test]
    fn complex_root_brings_its_conjugate() {
        let p = from_roots(&[Complex::new(-1.0, 2.0)]);
        assert_eq!(p, vec![1.0, 2.0, 5.0]);
        let v = eval(&p, Complex::new(-1.0, -2.0));
        assert!(v.norm() < 1e-12);
    }

    #[test]
    fn trim_and_degree() {
        assert_eq!(trim(&[0.0, 0.0, 1.0, 2.0]), vec![1.0, 2.0]);
        assert_eq!(degree(&[0.0, 3.0]), 0);
    }
}
