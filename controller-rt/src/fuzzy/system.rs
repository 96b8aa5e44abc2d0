//! [`FuzzySystem`]: a validated, compiled rule base and its allocation-free evaluation.

use std::collections::HashSet;

use super::FuzzyError;
use super::centroid::{self, ExactCentroid, MAX_OUTPUT_TERMS};
use super::config::{AndOperator, FuzzySystemConfig, InferenceKind, SugenoAggregation, TermConfig};
use super::membership::{BLOCK_LANES, CompiledTerm, MembershipFunction, RampBlock, Ramps};
use super::rule::{is_identifier, parse_rule};

/// The largest total number of input terms of a system (a stack buffer in the hot path).
pub const MAX_INPUT_TERMS: usize = 64;

// A term index fits the u8 of [`PairPlan`].
const _: () = assert!(MAX_INPUT_TERMS <= 256);

/// Input-term buffer of the small evaluation form (most rule bases fit).
const SMALL_INPUT_TERMS: usize = 16;

/// The largest accepted `centroid_grid_intervals`.
pub const MAX_GRID_INTERVALS: usize = 1_000_000;

/// What happened in one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EvaluationStatus {
    /// At least one rule fired; the output is the defuzzified value.
    Fired,
    /// No rule fired (every firing strength is 0): the output is `default_output`.
    NoRuleFired,
    /// An input was NaN or infinite: every firing strength is reported as 0 and the output is
    /// `default_output`.
    NonFiniteInput,
    /// `inputs.len() != input_count()` or `firing.len() != rule_count()`: nothing was
    /// evaluated, `firing` is zeroed and the output is `default_output`.
    LengthMismatch,
}

/// The result of [`FuzzySystem::evaluate_with_status`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// The crisp output.
    pub output: f64,
    /// Whether it came from the rules or from the fallback.
    pub status: EvaluationStatus,
}

#[derive(Debug, Clone)]
struct Input {
    name: String,
    /// `(lo, hi)` for an input with terms; `None` for a crisp input.
    universe: Option<(f64, f64)>,
    /// Range of this input's terms in `FuzzySystem::terms`.
    first_term: usize,
    term_count: usize,
}

/// One input's degrees as [`FuzzySystem::evaluate_in`] computes them (inputs with terms
/// only, in input order).
#[derive(Debug, Clone)]
struct DegreeStep {
    /// The input's index.
    input: usize,
    /// Its universe, to which the input is clamped.
    lo: f64,
    hi: f64,
    /// Its first term's index (and degree slot).
    first_term: usize,
    /// How its degrees are computed.
    degrees: Degrees,
}

/// How an input's degrees are computed.
#[derive(Debug, Clone)]
enum Degrees {
    /// Term by term, by the input's terms in their compiled form.
    Terms(Box<[CompiledTerm]>),
    /// Every term is a trapezoid and there are at most [`BLOCK_LANES`]: all degrees in one
    /// pass of `lanes` lanes. The lanes past the input's terms are written into the slots
    /// of the inputs after it, which overwrite them (inputs are evaluated in order, and an
    /// input with terms writes all of its slots), or past the last term, where no rule
    /// reads; the load checks that the degree buffer holds them.
    Block { lanes: usize, block: Box<RampBlock> },
}

#[derive(Debug, Clone)]
struct Rule {
    /// Range in `FuzzySystem::antecedents`.
    first: usize,
    count: usize,
    /// Index of the output term.
    consequent: usize,
    weight: f64,
    /// The first two antecedents' term indices inline (the second repeats the first for a
    /// one-clause rule), read when `count <= 2` without going through `antecedents`.
    pair: [u16; 2],
}

/// A Sugeno output function `y = constant + sum(c_i input_i)`.
#[derive(Debug, Clone)]
struct OutputFunction {
    constant: f64,
    /// `(input index, coefficient)`.
    coefficients: Vec<(usize, f64)>,
}

/// A Mamdani system's centroid: exact (every output term piecewise linear, no grid asked
/// for) or on a midpoint grid of `n` cells.
#[derive(Debug, Clone)]
enum Centroid {
    Exact(ExactCentroid),
    Grid(usize),
}

#[derive(Debug, Clone)]
enum OutputModel {
    Mamdani {
        lo: f64,
        hi: f64,
        terms: Vec<MembershipFunction>,
        /// How the centroid is computed.
        centroid: Centroid,
        /// For the grid error bound.
        max_slope: f64,
        jumps: usize,
    },
    Sugeno {
        functions: Vec<OutputFunction>,
        weighted_sum: bool,
    },
}

/// A compiled fuzzy inference system (Mamdani or Sugeno) with one output.
///
/// Evaluation semantics:
/// - an input with terms is clamped to its universe before its terms are evaluated (a value
///   beyond the universe counts as the nearest edge); crisp inputs used in Sugeno output
///   functions are used as given;
/// - a rule's strength is the AND (`min` or product) of its antecedent degrees times its weight;
/// - Mamdani: each output term is clipped at the largest strength of the rules concluding it,
///   the clipped sets are max-aggregated, the output is the centroid over the output universe
///   (exact for piecewise-linear terms, midpoint grid otherwise);
/// - Sugeno: the output is `sum(w_r z_r) / sum(w_r)` with `z_r` the rule's output function
///   (or `sum(w_r z_r)` with `sugeno_aggregation = "weighted_sum"`);
/// - no rule firing, a non-finite input or wrong slice lengths give `default_output`
///   ([`EvaluationStatus`] tells which).
#[derive(Debug, Clone)]
pub struct FuzzySystem {
    name: String,
    kind: InferenceKind,
    and: AndOperator,
    default_output: f64,
    inputs: Vec<Input>,
    terms: Vec<MembershipFunction>,
    term_names: Vec<String>,
    /// Flat antecedent list: index into `terms` (each input's terms are contiguous).
    antecedents: Vec<usize>,
    rules: Vec<Rule>,
    rule_texts: Vec<String>,
    rule_names: Vec<String>,
    output_name: String,
    output_term_names: Vec<String>,
    output: OutputModel,
    /// Rule indices grouped by consequent (ascending within a group), and for each output
    /// term that some rule concludes, `(term, end of its group in by_consequent)`: a Mamdani
    /// clip height is then one fold in a register instead of a read-modify-write per rule.
    by_consequent: Vec<usize>,
    consequent_groups: Vec<(usize, usize)>,
    /// How each input's degrees are computed, in input order.
    degree_plan: Vec<DegreeStep>,
    /// AND is `min` and every rule has one or two clauses (every QRC rule base): the rules
    /// laid out for one firing pass without dispatch ([`PairPlan`]).
    pairs: Option<PairPlan>,
}

/// The rules of a `min` rule base whose rules have one or two clauses: each rule's two term
/// indices inline (a one-clause rule repeats its term, and `min(d, d) = d`), its output term
/// and its weight. Mamdani: in the order of `by_consequent`; one pass writes every firing
/// strength and folds each clip height in a register. Sugeno: in rule order; one pass writes
/// every firing strength and adds it to the weighted sums in the order the general loop
/// does. Each operation is the general loop's, on the same operands in the same order,
/// except `min(1, d)`, dropped because it is `d` for every degree in `[0, 1]`: the bits are
/// the general loop's (unit test below).
#[derive(Debug, Clone)]
struct PairPlan {
    rules: Vec<PairRule>,
}

/// One rule of a [`PairPlan`].
#[derive(Debug, Clone, Copy)]
struct PairRule {
    terms: [u8; 2],
    /// The rule's index (its slot in `firing`; a Sugeno plan, in rule order, is zipped with
    /// `firing` instead).
    rule: u16,
    /// Its output term (Sugeno: its output function).
    output: u16,
    weight: f64,
}

/// The first `N` lanes of `block` at `x` into the start of `out` (which the load made long
/// enough; were it not, nothing is written and the degrees stay 0).
#[inline(always)]
fn block_degrees<const N: usize>(block: &RampBlock, x: f64, out: &mut [f64]) {
    if let Some(out) = out.first_chunk_mut::<N>() {
        block.degrees::<N>(x, out);
    }
}

impl PairRule {
    /// The rule's firing strength from the degrees. `T` is a power of two and every term
    /// index is below it, so `& (T - 1)` keeps the index and spares the bounds test.
    #[inline(always)]
    fn strength<const T: usize>(&self, degree: &[f64; T]) -> f64 {
        const { assert!(T.is_power_of_two()) };
        let at = |t: u8| degree[usize::from(t) & (T - 1)];
        lesser(at(self.terms[0]), at(self.terms[1])) * self.weight
    }
}

/// `a.min(b)` for operands that are never NaN (degrees and firing strengths: the inputs are
/// checked finite and every shape maps to `[0, 1]`), one `minsd` instead of `min`'s NaN test.
#[inline(always)]
fn lesser(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// `a.max(b)` for operands that are never NaN (see [`lesser`]).
#[inline(always)]
fn greater(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

fn join(prefix: &str, field: &str) -> String {
    if prefix.is_empty() {
        field.to_string()
    } else {
        format!("{prefix}.{field}")
    }
}

fn universe(value: [f64; 2], field: &str, what: &str) -> Result<(f64, f64), FuzzyError> {
    let [lo, hi] = value;
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(FuzzyError::new(
            field,
            format!("expected finite [lo, hi] for {what}, got [{lo}, {hi}]"),
        ));
    }
    if lo >= hi {
        return Err(FuzzyError::new(
            field,
            format!("expected a non-empty universe [lo, hi] with lo < hi for {what}, got [{lo}, {hi}]"),
        ));
    }
    Ok((lo, hi))
}

fn check_name(name: &str, field: &str, what: &str) -> Result<(), FuzzyError> {
    if is_identifier(name) {
        Ok(())
    } else {
        Err(FuzzyError::new(
            field,
            format!("expected {what} to be an identifier ([A-Za-z_][A-Za-z0-9_]*), got `{name}`"),
        ))
    }
}

fn refuse_sugeno_fields(term: &TermConfig, field: &str) -> Result<(), FuzzyError> {
    if term.constant.is_some() || term.coefficients.is_some() {
        return Err(FuzzyError::new(
            field,
            format!(
                "term `{}`: `constant` and `coefficients` belong to sugeno output terms only; give a shape",
                term.name
            ),
        ));
    }
    Ok(())
}

fn check_terms_unique(terms: &[TermConfig], field: &str) -> Result<(), FuzzyError> {
    let mut seen = HashSet::new();
    for (t, term) in terms.iter().enumerate() {
        let f = format!("{field}[{t}].name");
        check_name(&term.name, &f, "a term name")?;
        if !seen.insert(term.name.as_str()) {
            return Err(FuzzyError::new(f, format!("duplicate term name `{}`", term.name)));
        }
    }
    Ok(())
}

impl FuzzySystem {
    /// Validates and compiles a config. `field_prefix` is the config path of the system
    /// (e.g. `controller.spring_model`, or `""` for a standalone file) and starts every error's
    /// field.
    pub fn from_config(config: &FuzzySystemConfig, field_prefix: &str) -> Result<Self, FuzzyError> {
        let f = |field: &str| join(field_prefix, field);
        if !config.default_output.is_finite() {
            return Err(FuzzyError::new(f("default_output"), "expected a finite number"));
        }
        if config.inputs.is_empty() {
            return Err(FuzzyError::new(f("inputs"), "expected at least one input"));
        }
        check_name(&config.output.name, &f("output.name"), "the output name")?;

        // inputs and their terms
        let mut inputs = Vec::with_capacity(config.inputs.len());
        let mut terms = Vec::new();
        let mut term_names = Vec::new();
        for (i, input) in config.inputs.iter().enumerate() {
            let field = f(&format!("inputs[{i}]"));
            check_name(&input.name, &format!("{field}.name"), "an input name")?;
            if input.name == config.output.name || inputs.iter().any(|x: &Input| x.name == input.name) {
                return Err(FuzzyError::new(
                    format!("{field}.name"),
                    format!("duplicate variable name `{}`", input.name),
                ));
            }
            let universe = if input.terms.is_empty() {
                if config.kind == InferenceKind::Mamdani {
                    return Err(FuzzyError::new(
                        format!("{field}.terms"),
                        format!(
                            "input `{}` has no terms; a mamdani system reads inputs only through terms",
                            input.name
                        ),
                    ));
                }
                if input.universe.is_some() {
                    return Err(FuzzyError::new(
                        format!("{field}.universe"),
                        format!(
                            "input `{}` has no terms, so it is a crisp input of the output functions and is never \
                             clamped; remove `universe` or add terms",
                            input.name
                        ),
                    ));
                }
                None
            } else {
                let Some(u) = input.universe else {
                    return Err(FuzzyError::new(
                        format!("{field}.universe"),
                        format!("expected [lo, hi] for input `{}`, which has terms", input.name),
                    ));
                };
                Some(universe(
                    u,
                    &format!("{field}.universe"),
                    &format!("input `{}`", input.name),
                )?)
            };
            check_terms_unique(&input.terms, &format!("{field}.terms"))?;
            let first_term = terms.len();
            for (t, term) in input.terms.iter().enumerate() {
                let tf = format!("{field}.terms[{t}]");
                refuse_sugeno_fields(term, &tf)?;
                let mf = MembershipFunction::from_term(term, &tf)?;
                if let Some((lo, hi)) = universe
                    && mf.max_on(lo, hi) <= 0.0
                {
                    return Err(FuzzyError::new(
                        tf,
                        format!(
                            "term `{}` is 0 everywhere on the universe [{lo}, {hi}] of `{}`, so a rule using it could \
                             never fire",
                            term.name, input.name
                        ),
                    ));
                }
                terms.push(mf);
                term_names.push(term.name.clone());
            }
            if terms.len() > MAX_INPUT_TERMS {
                return Err(FuzzyError::new(
                    format!("{field}.terms"),
                    format!("at most {MAX_INPUT_TERMS} input terms in all are supported"),
                ));
            }
            inputs.push(Input {
                name: input.name.clone(),
                universe,
                first_term,
                term_count: input.terms.len(),
            });
        }
        // The degree buffer `evaluate_in` is given for this many terms.
        let buffer = if terms.len() <= SMALL_INPUT_TERMS {
            SMALL_INPUT_TERMS
        } else {
            MAX_INPUT_TERMS
        };
        let degree_plan = inputs
            .iter()
            .enumerate()
            .filter_map(|(i, input)| {
                let (lo, hi) = input.universe?;
                let range = input.first_term..input.first_term + input.term_count;
                let ramps: Option<Vec<Ramps>> = terms[range.clone()].iter().map(MembershipFunction::ramps).collect();
                let degrees = match ramps {
                    Some(ramps) => match RampBlock::new(&ramps) {
                        Some((block, lanes)) if input.first_term + lanes <= buffer => Degrees::Block {
                            lanes,
                            block: Box::new(block),
                        },
                        _ => Degrees::Terms(ramps.into_iter().map(CompiledTerm::Ramps).collect()),
                    },
                    None => Degrees::Terms(terms[range].iter().map(|&mf| CompiledTerm::new(mf)).collect()),
                };
                Some(DegreeStep {
                    input: i,
                    lo,
                    hi,
                    first_term: input.first_term,
                    degrees,
                })
            })
            .collect();

        // output
        let out = &config.output;
        let of = f("output");
        check_terms_unique(&out.terms, &format!("{of}.terms"))?;
        if out.terms.is_empty() {
            return Err(FuzzyError::new(
                format!("{of}.terms"),
                "expected at least one output term",
            ));
        }
        let output = match config.kind {
            InferenceKind::Mamdani => {
                if config.sugeno_aggregation != SugenoAggregation::WeightedAverage {
                    return Err(FuzzyError::new(
                        f("sugeno_aggregation"),
                        "only applies to a sugeno system (a mamdani output is a centroid)",
                    ));
                }
                if out.terms.len() > MAX_OUTPUT_TERMS {
                    return Err(FuzzyError::new(
                        format!("{of}.terms"),
                        format!("at most {MAX_OUTPUT_TERMS} output terms are supported"),
                    ));
                }
                let Some(u) = out.universe else {
                    return Err(FuzzyError::new(
                        format!("{of}.universe"),
                        "expected [lo, hi]: a mamdani output needs a universe for its centroid",
                    ));
                };
                let (lo, hi) = universe(u, &format!("{of}.universe"), &format!("output `{}`", out.name))?;
                let mut mfs = Vec::with_capacity(out.terms.len());
                for (t, term) in out.terms.iter().enumerate() {
                    let tf = format!("{of}.terms[{t}]");
                    refuse_sugeno_fields(term, &tf)?;
                    let mf = MembershipFunction::from_term(term, &tf)?;
                    mfs.push(mf);
                }
                let all_linear = mfs.iter().all(MembershipFunction::is_piecewise_linear);
                let centroid = match config.centroid_grid_intervals {
                    Some(n) if !(1..=MAX_GRID_INTERVALS).contains(&n) => {
                        return Err(FuzzyError::new(
                            f("centroid_grid_intervals"),
                            format!("expected 1 to {MAX_GRID_INTERVALS}, got {n}"),
                        ));
                    }
                    Some(n) => Centroid::Grid(n),
                    None if all_linear => {
                        let knots: Vec<[f64; 4]> = mfs.iter().map(MembershipFunction::knots).collect();
                        Centroid::Exact(ExactCentroid::new(&knots, lo, hi))
                    }
                    None => {
                        return Err(FuzzyError::new(
                            f("centroid_grid_intervals"),
                            "expected a number of grid intervals: an output term is smooth (gaussian or bell), so the \
                             centroid cannot be computed exactly",
                        ));
                    }
                };
                // every output term must have positive area inside the universe, else a rule
                // concluding it would leave the aggregate empty
                for (t, mf) in mfs.iter().enumerate() {
                    let area_ok = if mf.is_piecewise_linear() {
                        centroid::exact_centroid(&[mf.knots()], &[1.0], lo, hi).is_some()
                    } else {
                        centroid::grid_centroid(std::slice::from_ref(mf), &[1.0], lo, hi, 1000).is_some()
                    };
                    if !area_ok {
                        return Err(FuzzyError::new(
                            format!("{of}.terms[{t}]"),
                            format!(
                                "term `{}` has no area inside the output universe [{lo}, {hi}], so a rule concluding \
                                 it could never move the output",
                                out.terms[t].name
                            ),
                        ));
                    }
                }
                OutputModel::Mamdani {
                    lo,
                    hi,
                    max_slope: mfs.iter().map(MembershipFunction::max_slope).fold(0.0, f64::max),
                    jumps: mfs.iter().map(MembershipFunction::jump_count).sum(),
                    terms: mfs,
                    centroid,
                }
            }
            InferenceKind::Sugeno => {
                if out.universe.is_some() {
                    return Err(FuzzyError::new(
                        format!("{of}.universe"),
                        "a sugeno output has no universe (its value is a weighted average of the output functions)",
                    ));
                }
                if config.centroid_grid_intervals.is_some() {
                    return Err(FuzzyError::new(
                        f("centroid_grid_intervals"),
                        "only a mamdani system has a centroid",
                    ));
                }
                let mut functions = Vec::with_capacity(out.terms.len());
                for (t, term) in out.terms.iter().enumerate() {
                    let tf = format!("{of}.terms[{t}]");
                    let shape = [
                        ("triangle", term.triangle.is_some()),
                        ("trapezoid", term.trapezoid.is_some()),
                        ("left_shoulder", term.left_shoulder.is_some()),
                        ("right_shoulder", term.right_shoulder.is_some()),
                        ("gaussian", term.gaussian.is_some()),
                        ("bell", term.bell.is_some()),
                    ]
                    .into_iter()
                    .find(|(_, given)| *given);
                    if let Some((key, _)) = shape {
                        return Err(FuzzyError::new(
                            format!("{tf}.{key}"),
                            format!(
                                "term `{}`: a sugeno output term is an output function; expected `constant` and/or \
                                 `coefficients`, not a shape",
                                term.name
                            ),
                        ));
                    }
                    if term.constant.is_none() && term.coefficients.is_none() {
                        return Err(FuzzyError::new(
                            tf,
                            format!(
                                "term `{}`: expected `constant` and/or `coefficients` (write `constant = 0.0` for a zero \
                                 output)",
                                term.name
                            ),
                        ));
                    }
                    let constant = term.constant.unwrap_or(0.0);
                    if !constant.is_finite() {
                        return Err(FuzzyError::new(format!("{tf}.constant"), "expected a finite number"));
                    }
                    let mut coefficients = Vec::new();
                    for (name, &c) in term.coefficients.iter().flatten() {
                        let cf = format!("{tf}.coefficients.{name}");
                        let Some(i) = inputs.iter().position(|x| &x.name == name) else {
                            return Err(FuzzyError::new(
                                cf,
                                format!(
                                    "unknown input `{name}` (inputs: {})",
                                    inputs.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ")
                                ),
                            ));
                        };
                        if !c.is_finite() {
                            return Err(FuzzyError::new(cf, "expected a finite number"));
                        }
                        coefficients.push((i, c));
                    }
                    functions.push(OutputFunction { constant, coefficients });
                }
                OutputModel::Sugeno {
                    functions,
                    weighted_sum: config.sugeno_aggregation == SugenoAggregation::WeightedSum,
                }
            }
        };

        // rules
        if config.rules.is_empty() {
            return Err(FuzzyError::new(f("rules"), "expected at least one rule"));
        }
        let width = config.rules.len().to_string().len().max(2);
        let mut rules = Vec::with_capacity(config.rules.len());
        let mut antecedents = Vec::new();
        let mut rule_names = Vec::with_capacity(config.rules.len());
        for (r, text) in config.rules.iter().enumerate() {
            let rf = f(&format!("rules[{r}]"));
            let parsed = parse_rule(text).map_err(|m| FuzzyError::new(&rf, m))?;
            let first = antecedents.len();
            let mut used = Vec::new();
            let mut name = format!("r{:0width$}", r + 1);
            for (k, clause) in parsed.antecedents.iter().enumerate() {
                let Some(i) = inputs.iter().position(|x| x.name == clause.variable) else {
                    let hint = if clause.variable == out.name {
                        " (it is the output)".to_string()
                    } else {
                        format!(
                            " (inputs: {})",
                            inputs.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ")
                        )
                    };
                    return Err(FuzzyError::new(
                        rf,
                        format!("unknown input `{}`{hint}", clause.variable),
                    ));
                };
                if used.contains(&i) {
                    return Err(FuzzyError::new(
                        rf,
                        format!("input `{}` appears twice in one rule", clause.variable),
                    ));
                }
                used.push(i);
                let input = &inputs[i];
                if input.term_count == 0 {
                    return Err(FuzzyError::new(
                        rf,
                        format!(
                            "input `{}` has no terms (a crisp input is used only in output functions)",
                            clause.variable
                        ),
                    ));
                }
                let own = &term_names[input.first_term..input.first_term + input.term_count];
                let Some(t) = own.iter().position(|n| n == clause.term) else {
                    return Err(FuzzyError::new(
                        rf,
                        format!(
                            "unknown term `{}` of input `{}` (terms: {})",
                            clause.term,
                            clause.variable,
                            own.join(", ")
                        ),
                    ));
                };
                antecedents.push(input.first_term + t);
                name.push('_');
                if k > 0 {
                    name.push_str("and_");
                }
                name.push_str(clause.term);
            }
            if parsed.consequent.variable != out.name {
                return Err(FuzzyError::new(
                    rf,
                    format!(
                        "expected the output `{}` after `then`, found `{}`",
                        out.name, parsed.consequent.variable
                    ),
                ));
            }
            let Some(consequent) = out.terms.iter().position(|t| t.name == parsed.consequent.term) else {
                return Err(FuzzyError::new(
                    rf,
                    format!(
                        "unknown term `{}` of output `{}` (terms: {})",
                        parsed.consequent.term,
                        out.name,
                        out.terms.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                ));
            };
            let own = &antecedents[first..];
            let pair = [own[0] as u16, own[own.len().min(2) - 1] as u16];
            rules.push(Rule {
                first,
                count: parsed.antecedents.len(),
                consequent,
                weight: parsed.weight,
                pair,
            });
            rule_names.push(name);
        }

        let mut by_consequent: Vec<usize> = (0..rules.len()).collect();
        by_consequent.sort_by_key(|&i| rules[i].consequent);
        let mut consequent_groups: Vec<(usize, usize)> = Vec::new();
        for (end, &i) in by_consequent.iter().enumerate() {
            let term = rules[i].consequent;
            match consequent_groups.last_mut() {
                Some(last) if last.0 == term => last.1 = end + 1,
                _ => consequent_groups.push((term, end + 1)),
            }
        }
        let min_pairs = config.and == AndOperator::Min && rules.iter().all(|r| (1..=2).contains(&r.count));
        let fits = rules.len() <= usize::from(u16::MAX) && out.terms.len() <= usize::from(u16::MAX);
        let in_rule_order: Vec<usize> = (0..rules.len()).collect();
        let order = match config.kind {
            InferenceKind::Mamdani => &by_consequent,
            InferenceKind::Sugeno => &in_rule_order,
        };
        let pairs = (min_pairs && fits).then(|| PairPlan {
            rules: order
                .iter()
                .map(|&i| PairRule {
                    // term indices are below MAX_INPUT_TERMS (checked above), so they fit a u8
                    terms: rules[i].pair.map(|t| t as u8),
                    rule: i as u16,
                    output: rules[i].consequent as u16,
                    weight: rules[i].weight,
                })
                .collect(),
        });
        Ok(Self {
            degree_plan,
            by_consequent,
            consequent_groups,
            pairs,
            name: config.name.clone().unwrap_or_default(),
            kind: config.kind,
            and: config.and,
            default_output: config.default_output,
            inputs,
            terms,
            term_names,
            antecedents,
            rules,
            rule_texts: config.rules.clone(),
            rule_names,
            output_name: out.name.clone(),
            output_term_names: out.terms.iter().map(|t| t.name.clone()).collect(),
            output,
        })
    }

    /// The config's `name` (empty if none).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Mamdani or Sugeno.
    pub fn kind(&self) -> InferenceKind {
        self.kind
    }

    /// The number of inputs `evaluate` takes.
    pub fn input_count(&self) -> usize {
        self.inputs.len()
    }

    /// The position of an input in the `inputs` slice of `evaluate`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|x| x.name == name)
    }

    /// The name of input `i`. Panics if `i >= input_count()`.
    pub fn input_name(&self, i: usize) -> &str {
        &self.inputs[i].name
    }

    /// The universe of input `i` (`None` for a crisp input). Panics if `i >= input_count()`.
    pub fn input_universe(&self, i: usize) -> Option<(f64, f64)> {
        self.inputs[i].universe
    }

    /// The names of input `i`'s terms. Panics if `i >= input_count()`.
    pub fn input_term_names(&self, i: usize) -> &[String] {
        let x = &self.inputs[i];
        &self.term_names[x.first_term..x.first_term + x.term_count]
    }

    /// The membership functions of input `i`'s terms, in the order of
    /// [`Self::input_term_names`]. Panics if `i >= input_count()`.
    pub fn input_terms(&self, i: usize) -> &[MembershipFunction] {
        let x = &self.inputs[i];
        &self.terms[x.first_term..x.first_term + x.term_count]
    }

    /// The output's name.
    pub fn output_name(&self) -> &str {
        &self.output_name
    }

    /// The output's term names (sets or output functions), in config order.
    pub fn output_term_names(&self) -> &[String] {
        &self.output_term_names
    }

    /// The output universe of a Mamdani system.
    pub fn output_universe(&self) -> Option<(f64, f64)> {
        match self.output {
            OutputModel::Mamdani { lo, hi, .. } => Some((lo, hi)),
            OutputModel::Sugeno { .. } => None,
        }
    }

    /// Whether a Mamdani centroid is exact (all output terms piecewise linear, no grid set).
    pub fn centroid_is_exact(&self) -> bool {
        matches!(
            self.output,
            OutputModel::Mamdani {
                centroid: Centroid::Exact(_),
                ..
            }
        )
    }

    /// The fallback output.
    pub fn default_output(&self) -> f64 {
        self.default_output
    }

    /// The number of rules, the length of the `firing` slice.
    pub fn rule_count(&self) -> usize {
        self.rules.len()
    }

    /// Rule `i` as written in the config. Panics if `i >= rule_count()`.
    pub fn rule_text(&self, i: usize) -> &str {
        &self.rule_texts[i]
    }

    /// A short identifier of rule `i`, usable as an entity path: `r<number>_<antecedent
    /// terms joined by _and_>`, e.g. `r07_zero_and_negative` (numbered from 1, at least two
    /// digits). Panics if `i >= rule_count()`.
    pub fn rule_name(&self, i: usize) -> &str {
        &self.rule_names[i]
    }

    /// The weight of rule `i` (1 unless the rule says `with w`). Panics if `i >= rule_count()`.
    pub fn rule_weight(&self, i: usize) -> f64 {
        self.rules[i].weight
    }

    /// The index of rule `i`'s consequent in [`Self::output_term_names`].
    pub fn rule_consequent(&self, i: usize) -> usize {
        self.rules[i].consequent
    }

    /// One evaluation: writes each rule's firing strength (AND of its antecedents times its
    /// weight, in `[0, 1]`) into `firing` and returns the crisp output. No allocation.
    /// See [`Self::evaluate_with_status`] for the fallback cases.
    #[inline]
    pub fn evaluate(&self, inputs: &[f64], firing: &mut [f64]) -> f64 {
        self.evaluate_with_status(inputs, firing).output
    }

    /// [`Self::evaluate`], also telling whether the output came from the rules or from
    /// `default_output`. Never panics: wrong slice lengths and non-finite inputs give the
    /// fallback (with `firing` zeroed).
    pub fn evaluate_with_status(&self, inputs: &[f64], firing: &mut [f64]) -> Evaluation {
        let fallback = |status| Evaluation {
            output: self.default_output,
            status,
        };
        if inputs.len() != self.inputs.len() || firing.len() != self.rules.len() {
            firing.fill(0.0);
            return fallback(EvaluationStatus::LengthMismatch);
        }
        if !inputs.iter().all(|x| x.is_finite()) {
            firing.fill(0.0);
            return fallback(EvaluationStatus::NonFiniteInput);
        }
        if self.terms.len() <= SMALL_INPUT_TERMS {
            self.evaluate_in::<SMALL_INPUT_TERMS>(inputs, firing)
        } else {
            self.evaluate_in::<MAX_INPUT_TERMS>(inputs, firing)
        }
    }

    /// Writes every rule's firing strength. The same fold as the general case, spelled out
    /// for one and two clauses (the operations and their order are the fold's, so the bits
    /// are too). Whether any rule fired is left to the output stages, as in
    /// [`Self::fire_pairs`].
    #[inline(always)]
    fn fire(&self, degree: &[f64], firing: &mut [f64]) {
        for (rule, w) in self.rules.iter().zip(firing.iter_mut()) {
            let [t0, t1] = rule.pair.map(usize::from);
            let strength = match (self.and, rule.count) {
                (AndOperator::Min, 1) => lesser(1.0, degree[t0]),
                (AndOperator::Min, 2) => lesser(lesser(1.0, degree[t0]), degree[t1]),
                (AndOperator::Product, 1) => 1.0f64 * degree[t0],
                (AndOperator::Product, 2) => 1.0f64 * degree[t0] * degree[t1],
                (and, _) => {
                    let ante = &self.antecedents[rule.first..rule.first + rule.count];
                    match and {
                        AndOperator::Min => ante.iter().fold(1.0f64, |acc, &t| lesser(acc, degree[t])),
                        AndOperator::Product => ante.iter().fold(1.0f64, |acc, &t| acc * degree[t]),
                    }
                }
            };
            *w = strength * rule.weight;
        }
    }

    /// [`Self::fire`] by a Mamdani [`PairPlan`]: every firing strength, and each concluded
    /// term's clip height into `heights` (one per output term). There is no test of whether
    /// a rule fired: no rule fired exactly when every height is 0 and the centroid has no
    /// area, which the output stage sees.
    #[inline(always)]
    fn fire_pairs<const T: usize>(&self, plan: &PairPlan, degree: &[f64; T], firing: &mut [f64], heights: &mut [f64]) {
        let mut start = 0;
        for &(term, end) in &self.consequent_groups {
            let mut h = 0.0f64;
            for r in plan.rules.get(start..end).unwrap_or_default() {
                let w = r.strength(degree);
                if let Some(slot) = firing.get_mut(usize::from(r.rule)) {
                    *slot = w;
                }
                h = greater(h, w);
            }
            if let Some(slot) = heights.get_mut(term) {
                *slot = h;
            }
            start = end;
        }
    }

    /// The evaluation proper, on checked slices; `T` bounds the number of input terms (a
    /// stack buffer, so a small rule base does not clear the large one on every call).
    #[inline(always)]
    fn evaluate_in<const T: usize>(&self, inputs: &[f64], firing: &mut [f64]) -> Evaluation {
        let fallback = |status| Evaluation {
            output: self.default_output,
            status,
        };
        let mut degree = [0.0f64; T];
        for step in &self.degree_plan {
            let Some(&x) = inputs.get(step.input) else { continue };
            // `x.clamp(lo, hi)` for a finite x, without its check that lo <= hi (the load's)
            let x = if x < step.lo {
                step.lo
            } else if x > step.hi {
                step.hi
            } else {
                x
            };
            let out = &mut degree[step.first_term..];
            match &step.degrees {
                Degrees::Block { lanes, block } => match lanes {
                    2 => block_degrees::<2>(block, x, out),
                    4 => block_degrees::<4>(block, x, out),
                    6 => block_degrees::<6>(block, x, out),
                    _ => block_degrees::<BLOCK_LANES>(block, x, out),
                },
                Degrees::Terms(terms) => {
                    for (d, term) in out.iter_mut().zip(terms.iter()) {
                        *d = term.degree(x);
                    }
                }
            }
        }
        let output = match &self.output {
            OutputModel::Mamdani {
                lo,
                hi,
                terms,
                centroid,
                ..
            } => {
                let mut heights = [0.0f64; MAX_OUTPUT_TERMS];
                match &self.pairs {
                    Some(plan) => self.fire_pairs::<T>(plan, &degree, firing, &mut heights),
                    None => {
                        self.fire(&degree, firing);
                        let mut start = 0;
                        for &(term, end) in &self.consequent_groups {
                            heights[term] = self.by_consequent[start..end]
                                .iter()
                                .fold(0.0f64, |h, &i| greater(h, firing[i]));
                            start = end;
                        }
                    }
                }
                let heights = &heights[..terms.len()];
                match centroid {
                    Centroid::Exact(exact) => exact.centroid(heights),
                    Centroid::Grid(n) => centroid::grid_centroid(terms, heights, *lo, *hi, *n).map(|(c, _)| c),
                }
            }
            OutputModel::Sugeno {
                functions,
                weighted_sum,
            } => {
                let mut num = 0.0;
                let mut den = 0.0;
                let mut add = |w: f64, output: usize| {
                    if w > 0.0 {
                        let func = &functions[output];
                        let z = func
                            .coefficients
                            .iter()
                            .fold(func.constant, |acc, &(i, c)| acc + c * inputs[i]);
                        num += w * z;
                        den += w;
                    }
                };
                match &self.pairs {
                    // in rule order: fired and summed in one pass, in the general loop's order
                    Some(plan) => {
                        for (r, slot) in plan.rules.iter().zip(firing.iter_mut()) {
                            let w = r.strength(&degree);
                            *slot = w;
                            add(w, usize::from(r.output));
                        }
                    }
                    None => {
                        self.fire(&degree, firing);
                        for (rule, &w) in self.rules.iter().zip(firing.iter()) {
                            add(w, rule.consequent);
                        }
                    }
                }
                match (den > 0.0, weighted_sum) {
                    (false, _) => None,
                    (true, true) => Some(num),
                    (true, false) => Some(num / den),
                }
            }
        };
        match output {
            Some(y) => Evaluation {
                output: y,
                status: EvaluationStatus::Fired,
            },
            None => fallback(EvaluationStatus::NoRuleFired),
        }
    }

    /// Mamdani with a grid centroid only: the guaranteed error bound of the grid centroid for
    /// `inputs` (see [`centroid::grid_error_bound`]), or `None` (exact centroid, Sugeno, or
    /// the fallback case). Allocates; meant for tests and reports, not the hot path.
    pub fn grid_centroid_error_bound(&self, inputs: &[f64]) -> Option<f64> {
        let OutputModel::Mamdani {
            lo,
            hi,
            terms,
            centroid: Centroid::Grid(n),
            max_slope,
            jumps,
            ..
        } = &self.output
        else {
            return None;
        };
        let mut firing = vec![0.0; self.rules.len()];
        if self.evaluate_with_status(inputs, &mut firing).status != EvaluationStatus::Fired {
            return None;
        }
        let mut heights = [0.0f64; MAX_OUTPUT_TERMS];
        for (rule, &w) in self.rules.iter().zip(firing.iter()) {
            heights[rule.consequent] = heights[rule.consequent].max(w);
        }
        let (_, area_h) = centroid::grid_centroid(terms, &heights[..terms.len()], *lo, *hi, *n)?;
        Some(centroid::grid_error_bound(*lo, *hi, *n, *max_slope, *jumps, area_h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two rules whose strengths do not sum to 1: at e = 0.5, `neg` = 0.25 and `pos` = 0.5.
    fn sugeno(aggregation: &str) -> String {
        format!(
            r#"
kind = "sugeno"
default_output = 0.0
sugeno_aggregation = "{aggregation}"
rules = ["if e is neg then u is f1", "if e is pos then u is f2"]
[[inputs]]
name = "e"
universe = [-1.0, 1.0]
terms = [{{ name = "neg", left_shoulder = [-1.0, 1.0] }}, {{ name = "pos", right_shoulder = [0.0, 1.0] }}]
[[inputs]]
name = "x"
[output]
name = "u"
terms = [{{ name = "f1", constant = 1.0, coefficients = {{ x = 2.0 }} }}, {{ name = "f2", constant = -0.5 }}]
"#
        )
    }

    fn build(text: &str) -> Result<FuzzySystem, FuzzyError> {
        let config = FuzzySystemConfig::from_toml_str(text, "test.toml").expect("parses");
        FuzzySystem::from_config(&config, "")
    }

    #[test]
    fn weighted_average_and_weighted_sum_hand_computed() {
        let mut firing = [0.0; 2];
        // f1 = 1 + 2 * (-0.7) = -0.4, f2 = -0.5; strengths 0.25 and 0.5.
        let avg = build(&sugeno("weighted_average")).expect("builds");
        let y = avg.evaluate(&[0.5, -0.7], &mut firing);
        assert_eq!(firing, [0.25, 0.5]);
        assert!((y - (0.25 * -0.4 + 0.5 * -0.5) / 0.75).abs() < 1e-15, "{y}");
        let sum = build(&sugeno("weighted_sum")).expect("builds");
        let y = sum.evaluate(&[0.5, -0.7], &mut firing);
        assert!((y - (0.25 * -0.4 + 0.5 * -0.5)).abs() < 1e-15, "{y}");
        // No rule firing is the fallback for both, not a zero sum.
        let text = sugeno("weighted_sum").replace("left_shoulder = [-1.0, 1.0]", "left_shoulder = [-1.0, -0.5]");
        let e = build(&text)
            .expect("builds")
            .evaluate_with_status(&[-0.2, 0.0], &mut firing);
        assert_eq!(e.status, EvaluationStatus::NoRuleFired);
    }

    #[test]
    fn weighted_sum_is_refused_on_a_mamdani_system() {
        let text = r#"
kind = "mamdani"
default_output = 0.0
sugeno_aggregation = "weighted_sum"
rules = ["if e is a then u is b"]
[[inputs]]
name = "e"
universe = [0.0, 1.0]
terms = [{ name = "a", triangle = [0.0, 0.5, 1.0] }]
[output]
name = "u"
universe = [0.0, 1.0]
terms = [{ name = "b", triangle = [0.0, 0.5, 1.0] }]
"#;
        let err = build(text).expect_err("refused").to_string();
        assert!(err.contains("sugeno_aggregation"), "{err}");
    }

    /// The firing pass of the [`PairPlan`] against the general loop ([`FuzzySystem::fire`]
    /// and the separate height fold), bit for bit in every firing strength, the output and the
    /// status: on the QRC rule bases (one Mamdani, three Sugeno) and a Mamdani system with
    /// weights and one-clause rules, at random inputs, at the terms' knots and beyond the
    /// universe.
    #[test]
    fn the_pair_plan_fires_bit_for_bit_as_the_general_loop() {
        let mut systems = qrc_systems();
        systems.push(
            build(
                r#"
kind = "mamdani"
default_output = 0.25
rules = ["if e is a then u is low with 0.5", "if e is b and f is c then u is high", "if f is d then u is low with 0.75"]
[[inputs]]
name = "e"
universe = [-1.0, 1.0]
terms = [{ name = "a", triangle = [-1.0, -0.5, 0.2] }, { name = "b", right_shoulder = [0.0, 0.6] }]
[[inputs]]
name = "f"
universe = [0.0, 2.0]
terms = [{ name = "c", trapezoid = [0.0, 0.5, 1.0, 1.5] }, { name = "d", gaussian = [1.5, 0.3] }]
[output]
name = "u"
universe = [0.0, 1.0]
terms = [{ name = "low", triangle = [0.0, 0.25, 0.6] }, { name = "high", triangle = [0.4, 0.75, 1.0] }]
"#,
            )
            .expect("builds"),
        );
        let mut rnd = crate::fuzzy::test_support::uniform(0x6a09_e667_f3bc_c909);
        let mut fired = 0;
        for system in &systems {
            assert!(system.pairs.is_some(), "{} takes the plan", system.name());
            let mut general = system.clone();
            general.pairs = None;
            fired += assert_same_evaluations(system, &general, &mut rnd);
        }
        assert!(fired > 50_000, "{fired}");
    }

    /// The four QRC rule bases of configs/qrc.
    fn qrc_systems() -> Vec<FuzzySystem> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/qrc");
        ["spring_model", "behaviors_a", "behaviors_b", "behaviors_stability"]
            .iter()
            .map(|name| {
                let config = FuzzySystemConfig::load(&dir.join(format!("{name}.toml"))).expect("loads");
                FuzzySystem::from_config(&config, "").expect("builds")
            })
            .collect()
    }

    /// Evaluates `system` and `reference` at 20 000 inputs (a quarter at the terms' knots, the
    /// rest uniform over the universes and 20 % beyond them) and asserts that every firing
    /// strength, output and status is the same bit for bit. Returns how many fired.
    fn assert_same_evaluations(system: &FuzzySystem, reference: &FuzzySystem, rnd: &mut impl FnMut() -> f64) -> usize {
        let n = system.input_count();
        let knots: Vec<f64> = system
            .terms
            .iter()
            .flat_map(|mf| mf.knots())
            .filter(|x| x.is_finite())
            .collect();
        let mut fired = 0;
        for case in 0..20_000 {
            let inputs: Vec<f64> = (0..n)
                .map(|i| {
                    let (lo, hi) = system.input_universe(i).unwrap_or((-3.0, 3.0));
                    match case % 4 {
                        0 => knots[(rnd() * knots.len() as f64) as usize % knots.len()],
                        _ => lo - 0.2 * (hi - lo) + 1.4 * (hi - lo) * rnd(),
                    }
                })
                .collect();
            let mut want_firing = vec![0.0; system.rule_count()];
            let mut got_firing = vec![f64::NAN; system.rule_count()];
            let want = reference.evaluate_with_status(&inputs, &mut want_firing);
            let got = system.evaluate_with_status(&inputs, &mut got_firing);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&want_firing), bits(&got_firing), "{} at {inputs:?}", system.name());
            assert_eq!(
                want.output.to_bits(),
                got.output.to_bits(),
                "{} at {inputs:?}",
                system.name()
            );
            assert_eq!(want.status, got.status, "{} at {inputs:?}", system.name());
            fired += usize::from(got.status == EvaluationStatus::Fired);
        }
        fired
    }

    /// The kinds of an input degree plan, `B<lanes>`, `R` (ramps term by term) or `T` (other
    /// terms, term by term).
    fn plan_kinds(system: &FuzzySystem) -> Vec<String> {
        system
            .degree_plan
            .iter()
            .map(|step| match &step.degrees {
                Degrees::Block { lanes, .. } => format!("B{lanes}"),
                Degrees::Terms(terms) if terms.iter().all(|t| matches!(t, CompiledTerm::Ramps(_))) => "R".into(),
                Degrees::Terms(_) => "T".into(),
            })
            .collect()
    }

    #[test]
    fn ramp_blocks_give_the_degrees_of_the_term_by_term_loop_bit_for_bit() {
        // Inputs of 9 trapezoids (more than a block holds), 1, 3 (its padding lane written
        // into the gaussian's slot, which is evaluated after it), a gaussian (term by term);
        // blocks that fill the 16-slot buffer to its end; a last block that would pass it;
        // and a 21-term system (the 64-slot buffer).
        let term = |i: usize, n: usize| {
            let c = -1.0 + 2.0 * i as f64 / n.max(2) as f64;
            match i % 4 {
                0 => format!(r#"{{ name = "t{i}", triangle = [{}, {c}, {}] }}"#, c - 0.4, c + 0.3),
                1 => format!(
                    r#"{{ name = "t{i}", trapezoid = [{}, {}, {}, {}] }}"#,
                    c - 0.5,
                    c - 0.1,
                    c + 0.1,
                    c + 0.2
                ),
                2 => format!(r#"{{ name = "t{i}", left_shoulder = [{c}, {}] }}"#, c + 0.25),
                _ => format!(r#"{{ name = "t{i}", right_shoulder = [{}, {c}] }}"#, c - 0.35),
            }
        };
        let system = |sizes: &[usize]| {
            let mut inputs = String::new();
            let mut rules = Vec::new();
            for (k, &n) in sizes.iter().enumerate() {
                let terms: Vec<String> = if n == 0 {
                    vec![r#"{ name = "t0", gaussian = [0.2, 0.3] }"#.into()]
                } else {
                    (0..n).map(|i| term(i, n)).collect()
                };
                inputs += &format!(
                    "[[inputs]]\nname = \"x{k}\"\nuniverse = [-1.0, 1.0]\nterms = [{}]\n",
                    terms.join(", ")
                );
                for i in 0..terms.len() {
                    let next = (k + 1) % sizes.len();
                    let out = if (i + k) % 2 == 0 { "low" } else { "high" };
                    rules.push(format!("\"if x{k} is t{i} and x{next} is t0 then u is {out}\""));
                }
            }
            let text = format!(
                "kind = \"mamdani\"\ndefault_output = 0.5\nrules = [{}]\n{}[output]\nname = \"u\"\nuniverse = [0.0, 1.0]\nterms = [{{ name = \"low\", triangle = [0.0, 0.25, 0.6] }}, {{ name = \"high\", triangle = [0.4, 0.75, 1.0] }}]\n",
                rules.join(", "),
                inputs
            );
            build(&text).expect("builds")
        };
        let small = system(&[9, 1, 3, 0]);
        assert_eq!(plan_kinds(&small), ["R", "B2", "B4", "T"]);
        let tight = system(&[2, 4, 2, 8]);
        assert_eq!(
            plan_kinds(&tight),
            ["B2", "B4", "B2", "B8"],
            "16 terms fill the small buffer"
        );
        let over = system(&[8, 4, 1, 3]);
        assert_eq!(
            plan_kinds(&over),
            ["B8", "B4", "B2", "R"],
            "the last block would pass slot 16"
        );
        let large = system(&[8, 6, 3, 4]);
        assert_eq!(plan_kinds(&large), ["B8", "B6", "B4", "B4"]);
        let mut systems = qrc_systems();
        systems.extend([small, tight, over, large]);
        let mut rnd = crate::fuzzy::test_support::uniform(0xbb67_ae85_84ca_a73b);
        let mut blocks = 0;
        let mut fired = 0;
        for system in &systems {
            let mut reference = system.clone();
            for step in &mut reference.degree_plan {
                if matches!(step.degrees, Degrees::Block { .. }) {
                    let input = &system.inputs[step.input];
                    let terms = &system.terms[input.first_term..input.first_term + input.term_count];
                    let ramps = terms.iter().filter_map(MembershipFunction::ramps);
                    step.degrees = Degrees::Terms(ramps.map(CompiledTerm::Ramps).collect());
                    blocks += 1;
                }
            }
            fired += assert_same_evaluations(system, &reference, &mut rnd);
        }
        assert!(blocks >= 16, "{blocks} inputs took a block");
        assert!(fired > 100_000, "{fired}");
    }
}
