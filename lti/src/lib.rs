//! Linear time-invariant (LTI) system math shared by the plant and the controllers.
//!
//! Everything here is design-time code: it runs when a configuration is loaded or a
//! parameter changes, never inside a control step. The step-time representation is
//! [`CompiledLti`], a flat, allocation-free discrete system.
//!
//! - [`polynomial`]: real polynomials in descending powers of `s`.
//! - [`transfer_function`]: SISO transfer functions from coefficients, factors or
//!   zeros/poles/gain, realized in controllable canonical form.
//! - [`state_space`]: continuous systems and their exact zero-order-hold (matrix
//!   exponential) or Tustin discretization.
//! - [`riccati`]: continuous (CARE) and discrete (DARE) algebraic Riccati solvers, LQR
//!   and Kalman gains.
//! - [`spectrum`]: eigenvalues and stability margins of a system matrix.
#![warn(missing_docs)]

pub mod compiled;
pub mod polynomial;
pub mod riccati;
pub mod spectrum;
pub mod state_space;
pub mod transfer_function;

pub use compiled::CompiledLti;
pub use state_space::{ContinuousSystem, DiscreteSystem, Discretization};
pub use transfer_function::TransferFunction;

/// Errors of the LTI design-time math.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// A transfer function has more zeros than poles, cannot be realized causally.
    #[error("improper transfer function: numerator degree {num} exceeds denominator degree {den}")]
    Improper {
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// The leading denominator coefficient is zero (or the polynomial is empty).
    #[error("denominator is zero or has a zero leading coefficient")]
    ZeroDenominator,
    /// A coefficient is NaN or infinite.
    #[error("coefficient is not finite")]
    NotFinite,
    /// Matrix dimensions disagree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A matrix that must be inverted is singular.
    #[error("singular matrix in {0}")]
    Singular(&'static str),
    /// An iterative solver did not converge.
    #[error("{0} did not converge")]
    NoConvergence(&'static str),
    /// A system is too large for the compiled, allocation-free form.
    #[error(
        "system of order {order} with {inputs} inputs exceeds the compiled capacity ({max_order} states, {max_inputs} inputs)"
    )]
    TooLarge {
        /// Requested order.
        order: usize,
        /// Requested inputs.
        inputs: usize,
        /// Capacity in states.
        max_order: usize,
        /// Capacity in inputs.
        max_inputs: usize,
    },
}
