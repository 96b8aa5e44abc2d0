//! Serde types of a fuzzy system config. Unknown fields are refused.
//!
//! ```toml
//! kind = "mamdani"            # or "sugeno"
//! and = "min"                 # or "product"
//! default_output = 0.0        # the output when no rule fires or an input is not finite
//! rules = [
//!   "if error is negative and rate is zero then force is push",
//!   "if (error is zero) then (force is none) with 0.5",   # optional weight in (0, 1]
//! ]
//!
//! [[inputs]]
//! name = "error"
//! unit = "m"                  # documentation only
//! universe = [-1.0, 1.0]      # inputs are clamped to it before membership evaluation
//! terms = [
//!   { name = "negative", left_shoulder = [-0.5, 0.0] },
//!   { name = "zero", triangle = [-0.5, 0.0, 0.5] },
//! ]
//!
//! [output]
//! name = "force"
//! universe = [-1.0, 1.0]
//! terms = [{ name = "push", trapezoid = [0.0, 0.5, 1.0, 1.0] }, { name = "none", triangle = [-0.5, 0.0, 0.5] }]
//! ```

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A whole fuzzy inference system: variables, terms and the rule base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuzzySystemConfig {
    /// Short name shown in reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text: source, paper table, reasoning.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Mamdani (fuzzy output sets, centroid) or Sugeno (output functions, weighted average).
    pub kind: InferenceKind,
    /// The AND of a rule's antecedents.
    #[serde(default)]
    pub and: AndOperator,
    /// The output when no rule fires (all firing strengths 0) or an input is NaN or infinite.
    pub default_output: f64,
    /// Mamdani only: centroid on a midpoint grid of this many intervals over the output
    /// universe. Required when an output term is smooth (Gaussian, bell); when absent and every
    /// output term is piecewise linear the centroid is computed exactly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centroid_grid_intervals: Option<usize>,
    /// Sugeno only: how the rule outputs combine, `weighted_average` (`sum(w z) / sum(w)`,
    /// Matlab's `wtaver`, the default) or `weighted_sum` (`sum(w z)`, Matlab's `wtsum`: the
    /// behaviors add up instead of diluting each other).
    #[serde(default)]
    pub sugeno_aggregation: SugenoAggregation,
    /// The rules in linguistic form: `if <input> is <term> [and <input> is <term>]... then
    /// <output> is <term> [with <weight>]`. Keywords are case-insensitive, each clause may be
    /// parenthesized as printed in the paper.
    pub rules: Vec<String>,
    /// The inputs, in the order `evaluate` takes them.
    pub inputs: Vec<InputConfig>,
    /// The single output.
    pub output: OutputConfig,
}

/// `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InferenceKind {
    /// Min implication (clip), max aggregation, centroid defuzzification.
    Mamdani,
    /// Output functions `y = c0 + sum(c_i input_i)`, weighted average by firing strength.
    Sugeno,
}

/// `sugeno_aggregation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SugenoAggregation {
    /// `sum(w_r z_r) / sum(w_r)`.
    #[default]
    WeightedAverage,
    /// `sum(w_r z_r)`.
    WeightedSum,
}

/// `and`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AndOperator {
    /// `min(mu_1, mu_2, ...)`.
    #[default]
    Min,
    /// `mu_1 * mu_2 * ...`.
    Product,
}

/// `[[inputs]]`: one input variable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// Identifier used in rules and output functions.
    pub name: String,
    /// Unit, documentation only (e.g. `m`, `m/s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// `[lo, hi]`, required when the input has terms: the value is clamped to it before
    /// the terms are evaluated. Not allowed on a crisp input (no terms).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub universe: Option<[f64; 2]>,
    /// The linguistic terms. Empty for a crisp input of a Sugeno system, used only in output
    /// functions (e.g. position and velocity).
    #[serde(default)]
    pub terms: Vec<TermConfig>,
}

/// `[output]`: the output variable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Identifier used in the `then` part of rules.
    pub name: String,
    /// Unit, documentation only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// `[lo, hi]`: the centroid's integration range. Required for Mamdani, not allowed for
    /// Sugeno.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub universe: Option<[f64; 2]>,
    /// The output terms: shapes for Mamdani, `constant` / `coefficients` for Sugeno.
    pub terms: Vec<TermConfig>,
}

/// One term: a name and exactly one shape (inputs, Mamdani output) or an output function
/// (Sugeno output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TermConfig {
    /// Identifier used in rules.
    pub name: String,
    /// `[a, b, c]`: 0 at `a`, 1 at `b`, 0 at `c`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangle: Option<[f64; 3]>,
    /// `[a, b, c, d]`: 0 at `a`, 1 on `[b, c]`, 0 at `d`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trapezoid: Option<[f64; 4]>,
    /// `[c, d]`: 1 for every x up to `c`, 0 from `d` on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_shoulder: Option<[f64; 2]>,
    /// `[a, b]`: 0 up to `a`, 1 for every x from `b` on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_shoulder: Option<[f64; 2]>,
    /// `{ mean, sigma }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gaussian: Option<GaussianConfig>,
    /// `{ center, half_width, slope }`: `1 / (1 + |(x - center) / half_width|^(2 slope))`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bell: Option<BellConfig>,
    /// Sugeno output only: the constant `c0` of `y = c0 + sum(c_i input_i)` (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant: Option<f64>,
    /// Sugeno output only: `c_i` by input name (default none: a constant output).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coefficients: Option<BTreeMap<String, f64>>,
}

/// `gaussian = { mean, sigma }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianConfig {
    /// Centre.
    pub mean: f64,
    /// Standard deviation, > 0.
    pub sigma: f64,
}

/// `bell = { center, half_width, slope }` (Matlab `gbellmf` `[a = half_width, b = slope, c = center]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BellConfig {
    /// Centre.
    pub center: f64,
    /// Half width at half height, > 0.
    pub half_width: f64,
    /// Steepness `b` > 0 (the exponent is `2 b`).
    pub slope: f64,
}
