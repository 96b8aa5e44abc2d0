//! The step-time form of a discrete SISO-output system: flat arrays, no allocation.

use crate::LtiError;
use crate::state_space::DiscreteSystem;

/// Largest state dimension a [`CompiledLti`] holds.
pub const MAX_ORDER: usize = 12;
/// Largest input dimension a [`CompiledLti`] holds.
pub const MAX_INPUTS: usize = 4;

/// `x[n+1] = A x[n] + B u[n]`, `y[n] = C x[n] + D u[n]` with one output, stored row-major
/// in fixed arrays so that a step is a few dozen multiply-adds and never allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct CompiledLti {
    order: usize,
    inputs: usize,
    state_from_state: [[f64; MAX_ORDER]; MAX_ORDER],
    state_from_input: [[f64; MAX_INPUTS]; MAX_ORDER],
    output_from_state: [f64; MAX_ORDER],
    output_from_input: [f64; MAX_INPUTS],
    state: [f64; MAX_ORDER],
}

impl CompiledLti {
    /// Compiles a discrete system with one output.
    pub fn new(sys: &DiscreteSystem) -> Result<Self, LtiError> {
        let order = sys.a.nrows();
        let inputs = sys.b.ncols();
        if order > MAX_ORDER || inputs > MAX_INPUTS || inputs == 0 {
            return Err(LtiError::TooLarge {
                order,
                inputs,
                max_order: MAX_ORDER,
                max_inputs: MAX_INPUTS,
            });
        }
        if sys.c.nrows() != 1 || sys.c.ncols() != order || sys.d.shape() != (1, inputs) || sys.b.nrows() != order {
            return Err(LtiError::Dimension(format!(
                "compiled system needs one output: A {:?} B {:?} C {:?} D {:?}",
                sys.a.shape(),
                sys.b.shape(),
                sys.c.shape(),
                sys.d.shape()
            )));
        }
        let mut out = Self {
            order,
            inputs,
            state_from_state: [[0.0; MAX_ORDER]; MAX_ORDER],
            state_from_input: [[0.0; MAX_INPUTS]; MAX_ORDER],
            output_from_state: [0.0; MAX_ORDER],
            output_from_input: [0.0; MAX_INPUTS],
            state: [0.0; MAX_ORDER],
        };
        for i in 0..order {
            for j in 0..order {
                out.state_from_state[i][j] = sys.a[(i, j)];
            }
            for j in 0..inputs {
                out.state_from_input[i][j] = sys.b[(i, j)];
            }
            out.output_from_state[i] = sys.c[(0, i)];
        }
        for j in 0..inputs {
            out.output_from_input[j] = sys.d[(0, j)];
        }
        Ok(out)
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Current state.
    pub fn state(&self) -> &[f64] {
        &self.state[..self.order]
    }

    /// Zeroes the state.
    pub fn reset(&mut self) {
        self.state = [0.0; MAX_ORDER];
    }

    /// One step: returns `y[n] = C x[n] + D u[n]` and advances `x` to `x[n+1]`.
    /// `input` must have [`inputs`](Self::inputs) elements; extra elements are ignored.
    #[inline]
    pub fn step(&mut self, input: &[f64]) -> f64 {
        let n = self.order;
        let m = self.inputs.min(input.len());
        let x = &self.state[..n];
        let u = &input[..m];
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let y = dot(&self.output_from_state[..n], x) + dot(&self.output_from_input[..m], u);
        let mut next = [0.0; MAX_ORDER];
        for ((slot, row), brow) in next
            .iter_mut()
            .zip(&self.state_from_state)
            .zip(&self.state_from_input)
            .take(n)
        {
            *slot = dot(&row[..n], x) + dot(&brow[..m], u);
        }
        self.state = next;
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TransferFunction;

    #[test]
    fn compiled_step_matches_matrix_form() {
        let tf = TransferFunction::new(&[5.3697, -1.3702, -0.17375], &[1.0, 3.6767, 4.884]).expect("valid");
        let d = tf.realize().zoh(0.001);
        let mut compiled = CompiledLti::new(&d).expect("fits");
        let mut x = nalgebra::DMatrix::<f64>::zeros(2, 1);
        for n in 0..100 {
            let u = (n as f64 * 0.1).sin();
            let y_ref = (&d.c * &x)[(0, 0)] + d.d[(0, 0)] * u;
            x = &d.a * &x + &d.b * u;
            let y = compiled.step(&[u]);
            assert!((y - y_ref).abs() < 1e-12);
        }
    }
}
