//! The step-time form of a discrete SISO-output system: flat arrays, no allocation.

use crate::LtiError;
use crate::state_space::DiscreteSystem;

/// Largest state dimension a [`CompiledLti`] holds.
pub const MAX_ORDER: usize = 12;
/// Largest input dimension a [`CompiledLti`] holds.
pub const MAX_INPUTS: usize = 4;

/// `x[n+1] = A x[n] + B u[n]`, `y[n] = C x[n] + D u[n]` with one output, stored in fixed
/// arrays so that a step is a few dozen multiply-adds and never allocates. Row `i` of the
/// next state is `dot(A_i, x) + dot(B_i, u)`, each dot summed left to right from `-0.0` as
/// `Sum` does; `A` and `B` are kept by columns so that every row's sum advances at once, a
/// column at a time (in SIMD lanes).
#[derive(Debug, Clone, PartialEq)]
pub struct CompiledLti {
    order: usize,
    inputs: usize,
    /// `A` and `B` by columns: `state_columns[j][i]` is `A[i][j]`.
    state_columns: [[f64; MAX_ORDER]; MAX_ORDER],
    input_columns: [[f64; MAX_ORDER]; MAX_INPUTS],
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
            state_columns: [[0.0; MAX_ORDER]; MAX_ORDER],
            input_columns: [[0.0; MAX_ORDER]; MAX_INPUTS],
            output_from_state: [0.0; MAX_ORDER],
            output_from_input: [0.0; MAX_INPUTS],
            state: [0.0; MAX_ORDER],
        };
        for i in 0..order {
            for j in 0..order {
                out.state_columns[j][i] = sys.a[(i, j)];
            }
            for j in 0..inputs {
                out.input_columns[j][i] = sys.b[(i, j)];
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
    ///
    /// The common sizes run a copy of the loop with the order and the input count known at
    /// compile time (unrolled); every size performs the same operations in the same order,
    /// so the result is bit for bit that of the general loop (tested).
    #[inline]
    pub fn step(&mut self, input: &[f64]) -> f64 {
        self.step_with::<true>(input)
    }

    /// [`step`](Self::step) without the output: advances `x` to `x[n+1]` only (a filter
    /// whose estimate is its state).
    #[inline]
    pub fn advance(&mut self, input: &[f64]) {
        self.step_with::<false>(input);
    }

    /// The step, with the output computed if `OUTPUT` (0 otherwise).
    #[inline(always)]
    fn step_with<const OUTPUT: bool>(&mut self, input: &[f64]) -> f64 {
        let m = self.inputs.min(input.len());
        macro_rules! sized {
            ($($n:literal),*) => {
                match (self.order, m) {
                    $(($n, 1) => self.step_sized::<$n, 1, OUTPUT>(input),
                      ($n, 2) => self.step_sized::<$n, 2, OUTPUT>(input),
                      ($n, 4) => self.step_sized::<$n, 4, OUTPUT>(input),)*
                    _ => self.step_general(input),
                }
            };
        }
        sized!(0, 1, 2, 3, 4, 5, 6, 7, 8)
    }

    /// The step for `N` states and `M` inputs known at compile time (unrolled).
    #[inline(always)]
    fn step_sized<const N: usize, const M: usize, const OUTPUT: bool>(&mut self, input: &[f64]) -> f64 {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let mut x = [0.0; N];
        x.copy_from_slice(&self.state[..N]);
        let u = &input[..M];
        let y = if OUTPUT {
            dot(&self.output_from_state[..N], &x) + dot(&self.output_from_input[..M], u)
        } else {
            0.0
        };
        let mut ax = [-0.0f64; N];
        for (column, &xj) in self.state_columns.iter().zip(&x) {
            for (acc, &a) in ax.iter_mut().zip(column) {
                *acc += a * xj;
            }
        }
        let mut bu = [-0.0f64; N];
        for (column, &uk) in self.input_columns.iter().zip(u) {
            for (acc, &b) in bu.iter_mut().zip(column) {
                *acc += b * uk;
            }
        }
        for ((slot, p), q) in self.state.iter_mut().zip(ax).zip(bu) {
            *slot = p + q;
        }
        y
    }

    /// The loop for any size: [`Self::step_sized`]'s operations with the sizes at run time.
    #[inline(never)]
    fn step_general(&mut self, input: &[f64]) -> f64 {
        let n = self.order;
        let m = self.inputs.min(input.len());
        let mut x = [0.0; MAX_ORDER];
        x[..n].copy_from_slice(&self.state[..n]);
        let u = &input[..m];
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let y = dot(&self.output_from_state[..n], &x[..n]) + dot(&self.output_from_input[..m], u);
        let mut ax = [-0.0f64; MAX_ORDER];
        for (column, &xj) in self.state_columns.iter().zip(&x[..n]) {
            for (acc, &a) in ax[..n].iter_mut().zip(column) {
                *acc += a * xj;
            }
        }
        let mut bu = [-0.0f64; MAX_ORDER];
        for (column, &uk) in self.input_columns.iter().zip(u) {
            for (acc, &b) in bu[..n].iter_mut().zip(column) {
                *acc += b * uk;
            }
        }
        for ((slot, p), q) in self.state[..n].iter_mut().zip(ax).zip(bu) {
            *slot = p + q;
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TransferFunction;
    use nalgebra::DMatrix;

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

    #[test]
    fn the_sized_steps_are_bit_for_bit_the_general_one() {
        // Every specialised (order, inputs) and one beyond them, with values whose rounding
        // depends on the order of the sums.
        for order in 0..=9 {
            for inputs in [1, 2, 3, 4] {
                let a = DMatrix::from_fn(order, order, |i, j| ((i * 7 + j * 3) as f64).sin() * 0.3);
                let b = DMatrix::from_fn(order, inputs, |i, j| ((i + 5 * j) as f64).cos() * 0.7);
                let c = DMatrix::from_fn(1, order, |_, j| 1.0 / (j as f64 + 1.3));
                let d = DMatrix::from_fn(1, inputs, |_, j| 0.1 * j as f64 - 0.05);
                let sys = DiscreteSystem {
                    a,
                    b,
                    c,
                    d,
                    dt_s: 0.001,
                };
                let mut sized = CompiledLti::new(&sys).expect("fits");
                let mut general = sized.clone();
                let mut advanced = sized.clone();
                // the row form: each row's dot products in turn, as `Sum` adds them
                let row_dot =
                    |m: &DMatrix<f64>, i: usize, v: &[f64]| (0..v.len()).map(|j| m[(i, j)] * v[j]).sum::<f64>();
                let mut rows = vec![0.0; order];
                for n in 0..200 {
                    let u: Vec<f64> = (0..inputs).map(|j| ((n * (j + 1)) as f64 * 0.37).sin() * 1e3).collect();
                    let y_rows = row_dot(&sys.c, 0, &rows) + row_dot(&sys.d, 0, &u);
                    rows = (0..order)
                        .map(|i| row_dot(&sys.a, i, &rows) + row_dot(&sys.b, i, &u))
                        .collect();
                    let ys = sized.step(&u);
                    advanced.advance(&u);
                    let yg = general.step_general(&u);
                    assert_eq!(ys.to_bits(), yg.to_bits(), "order {order}, inputs {inputs}, step {n}");
                    assert_eq!(
                        ys.to_bits(),
                        y_rows.to_bits(),
                        "rows: order {order}, inputs {inputs}, step {n}"
                    );
                    let bits = |s: &[f64]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    let bits_of = |s: &CompiledLti| bits(s.state());
                    assert_eq!(
                        bits_of(&sized),
                        bits(&rows),
                        "rows: order {order}, inputs {inputs}, step {n}"
                    );
                    assert_eq!(
                        bits_of(&sized),
                        bits_of(&general),
                        "order {order}, inputs {inputs}, step {n}"
                    );
                    assert_eq!(
                        bits_of(&advanced),
                        bits_of(&general),
                        "advance: order {order}, inputs {inputs}, step {n}"
                    );
                }
            }
        }
    }
}
