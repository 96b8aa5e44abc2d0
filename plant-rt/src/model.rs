//! The continuous-time benchmark model (paper equations (1)-(3)).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Physical parameters of the two-mass-spring plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoMassSpring {
    /// Mass of the actuated body, kg.
    pub m1_kg: f64,
    /// Mass of the sensed body, kg.
    pub m2_kg: f64,
    /// Spring constant, N/m.
    pub k_n_per_m: f64,
}

impl TwoMassSpring {
    /// The benchmark's nominal plant `m1 = m2 = k = 1`.
    pub const NOMINAL: Self = Self {
        m1_kg: 1.0,
        m2_kg: 1.0,
        k_n_per_m: 1.0,
    };

    /// `state_from_state` (A) of equation (1).
    pub fn state_matrix(&self) -> DMatrix<f64> {
        let (k, m1, m2) = (self.k_n_per_m, self.m1_kg, self.m2_kg);
        DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0,
                0.0,
                1.0,
                0.0, //
                0.0,
                0.0,
                0.0,
                1.0, //
                -k / m1,
                k / m1,
                0.0,
                0.0, //
                k / m2,
                -k / m2,
                0.0,
                0.0,
            ],
        )
    }

    /// `state_from_control` (B): the force `u` on m1.
    pub fn control_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 1.0 / self.m1_kg, 0.0])
    }

    /// `state_from_disturbance`: the force `w` on m2.
    pub fn disturbance_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 0.0, 1.0 / self.m2_kg])
    }

    /// `output_from_state` (C): `y = x2`.
    pub fn output_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(1, 4, &[0.0, 1.0, 0.0, 0.0])
    }

    /// Frequency of the flexible mode, rad/s: `sqrt(k (m1 + m2) / (m1 m2))`.
    pub fn flexible_mode_rad_s(&self) -> f64 {
        (self.k_n_per_m * (self.m1_kg + self.m2_kg) / (self.m1_kg * self.m2_kg)).sqrt()
    }

    /// Mechanical energy (kinetic plus spring), J, of a state `[x1, x2, v1, v2]`.
    pub fn energy_j(&self, x: &DVector<f64>) -> f64 {
        let l = x[1] - x[0];
        0.5 * self.m1_kg * x[2] * x[2] + 0.5 * self.m2_kg * x[3] * x[3] + 0.5 * self.k_n_per_m * l * l
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lti::TransferFunction;
    use nalgebra::Complex;

    #[test]
    fn state_space_matches_transfer_functions_2_and_3() {
        let p = TwoMassSpring {
            m1_kg: 0.7,
            m2_kg: 1.3,
            k_n_per_m: 2.1,
        };
        let a = p.state_matrix();
        let (m1, m2, k) = (p.m1_kg, p.m2_kg, p.k_n_per_m);
        let tuy =
            TransferFunction::new(&[k / (m1 * m2)], &[1.0, 0.0, k * (m1 + m2) / (m1 * m2), 0.0, 0.0]).expect("valid");
        let twy = TransferFunction::new(
            &[1.0 / m2, 0.0, k / (m1 * m2)],
            &[1.0, 0.0, k * (m1 + m2) / (m1 * m2), 0.0, 0.0],
        )
        .expect("valid");
        for w in [0.3, 1.1, 4.0] {
            let s = Complex::new(0.2, w);
            for (b, tf) in [(p.control_matrix(), &tuy), (p.disturbance_matrix(), &twy)] {
                let sys = lti::ContinuousSystem {
                    a: a.clone(),
                    b,
                    c: p.output_matrix(),
                    d: DMatrix::zeros(1, 1),
                };
                let got = sys.frequency_response(s);
                let want = tf.eval(s);
                assert!((got - want).norm() < 1e-10 * want.norm(), "{got} vs {want}");
            }
        }
    }
}
