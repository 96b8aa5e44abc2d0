//! The FuzzyLite Language, `.fll` (fuzzylite 6, QtFuzzyLite, pyfuzzylite 8).
//!
//! ```text
//! Engine: name
//! description: text
//! InputVariable: name          enabled, range, lock-range, term: name Type params...
//! OutputVariable: name         the same, and aggregation, defuzzifier, default, lock-previous
//! RuleBlock: name              enabled, conjunction, disjunction, implication, activation,
//!                              rule: if x is a and y is b then z is c with 0.5
//! ```
//!
//! `#` starts a comment; `# testbench: key = value` comments carry what the format has no
//! slot for (see [`super::exchange`]).

use std::collections::BTreeMap;

use super::config::{
    AndOperator, BellConfig, FuzzySystemConfig, GaussianConfig, InferenceKind, InputConfig, OutputConfig,
    SugenoAggregation, TermConfig,
};
use super::exchange::{
    ImportOptions, Imported, LineMap, META, at, canonical_function, canonical_rule, escape, metadata, number,
    parse_number, unescape,
};
use super::rule::is_identifier;
use super::{FuzzyError, FuzzyLoadError};

const SUPPORTED: &str =
    "Triangle, Trapezoid, Gaussian, Bell (inputs and mamdani outputs); Constant, Linear (sugeno outputs)";

/// The resolution written for an exact centroid: pyfuzzylite's default; the
/// `testbench: centroid = exact` comment tells this engine to integrate exactly.
pub const EXACT_CENTROID_RESOLUTION: usize = 1000;

/// fuzzylite's hedges, refused by name in rules.
const HEDGES: [&str; 6] = ["not", "very", "somewhat", "seldom", "extremely", "any"];

/// Writes `config` (already validated) as an `.fll` file.
pub(crate) fn write(config: &FuzzySystemConfig) -> Result<String, FuzzyError> {
    let mamdani = config.kind == InferenceKind::Mamdani;
    let mut s = String::new();
    s.push_str("# Written by `testbench fuzzy export`. The `testbench:` comments hold what an .fll file has no\n");
    s.push_str("# field for; fuzzylite and pyfuzzylite skip them (docs/fuzzy-engine.md, \"Interchange\").\n");
    if mamdani && config.centroid_grid_intervals.is_none() {
        s.push_str(&format!("# {META} centroid = exact\n"));
    }
    for input in &config.inputs {
        if let Some(u) = &input.unit {
            s.push_str(&format!("# {META} unit.{} = {}\n", input.name, escape(u)));
        }
    }
    if let Some(u) = &config.output.unit {
        s.push_str(&format!("# {META} unit.{} = {}\n", config.output.name, escape(u)));
    }
    s.push_str(&format!("Engine: {}\n", config.name.as_deref().unwrap_or("")));
    if let Some(d) = &config.description {
        if d.contains(['#', '\n', '\r']) {
            return Err(FuzzyError::new(
                "description",
                "contains `#` or a line break, which an .fll `description:` cannot hold (fuzzylite reads `#` as a \
                 comment); shorten it to one line without `#`",
            ));
        }
        s.push_str(&format!("description: {d}\n"));
    }
    for input in &config.inputs {
        s.push_str(&format!("InputVariable: {}\n  enabled: true\n", input.name));
        match input.universe {
            Some([lo, hi]) => s.push_str(&format!("  range: {} {}\n  lock-range: true\n", number(lo), number(hi))),
            None => s.push_str("  range: -inf inf\n  lock-range: false\n"),
        }
        for (t, term) in input.terms.iter().enumerate() {
            s.push_str(&format!(
                "  term: {} {}\n",
                term.name,
                shape(term, &format!("inputs[{}].terms[{t}]", input.name))?
            ));
        }
    }
    let out = &config.output;
    s.push_str(&format!("OutputVariable: {}\n  enabled: true\n", out.name));
    let (lo, hi) = out.universe.map_or((f64::NEG_INFINITY, f64::INFINITY), |[a, b]| (a, b));
    s.push_str(&format!(
        "  range: {} {}\n  lock-range: false\n",
        number(lo),
        number(hi)
    ));
    if mamdani {
        let n = config.centroid_grid_intervals.unwrap_or(EXACT_CENTROID_RESOLUTION);
        s.push_str(&format!("  aggregation: Maximum\n  defuzzifier: Centroid {n}\n"));
    } else {
        let d = match config.sugeno_aggregation {
            SugenoAggregation::WeightedAverage => "WeightedAverage",
            SugenoAggregation::WeightedSum => "WeightedSum",
        };
        s.push_str(&format!("  aggregation: none\n  defuzzifier: {d} TakagiSugeno\n"));
    }
    s.push_str(&format!(
        "  default: {}\n  lock-previous: false\n",
        number(config.default_output)
    ));
    for (t, term) in out.terms.iter().enumerate() {
        let body = if mamdani {
            shape(term, &format!("output.terms[{t}]"))?
        } else {
            let coefficients = term.coefficients.clone().unwrap_or_default();
            let constant = term.constant.unwrap_or(0.0);
            if coefficients.is_empty() {
                format!("Constant {}", number(constant))
            } else {
                let mut params: Vec<String> = config
                    .inputs
                    .iter()
                    .map(|x| number(coefficients.get(&x.name).copied().unwrap_or(0.0)))
                    .collect();
                params.push(number(constant));
                format!("Linear {}", params.join(" "))
            }
        };
        s.push_str(&format!("  term: {} {body}\n", term.name));
    }
    let and = match config.and {
        AndOperator::Min => "Minimum",
        AndOperator::Product => "AlgebraicProduct",
    };
    s.push_str(&format!(
        "RuleBlock: rules\n  enabled: true\n  conjunction: {and}\n  disjunction: none\n  implication: {}\n  \
         activation: General\n",
        if mamdani { "Minimum" } else { "none" }
    ));
    for (r, text) in config.rules.iter().enumerate() {
        let rule = canonical_rule(text).map_err(|m| FuzzyError::new(format!("rules[{r}]"), m))?;
        s.push_str(&format!("  rule: {rule}\n"));
    }
    Ok(s)
}

fn shape(term: &TermConfig, field: &str) -> Result<String, FuzzyError> {
    let p = |v: &[f64]| v.iter().map(|x| number(*x)).collect::<Vec<_>>().join(" ");
    let inf = f64::INFINITY;
    Ok(if let Some(t) = term.triangle {
        format!("Triangle {}", p(&t))
    } else if let Some(t) = term.trapezoid {
        format!("Trapezoid {}", p(&t))
    } else if let Some([c, d]) = term.left_shoulder {
        format!("Trapezoid {}", p(&[-inf, -inf, c, d]))
    } else if let Some([a, b]) = term.right_shoulder {
        format!("Trapezoid {}", p(&[a, b, inf, inf]))
    } else if let Some(g) = term.gaussian {
        format!("Gaussian {}", p(&[g.mean, g.sigma]))
    } else if let Some(b) = term.bell {
        format!("Bell {}", p(&[b.center, b.half_width, b.slope]))
    } else {
        return Err(FuzzyError::new(field, format!("term `{}` has no shape", term.name)));
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    None,
    Engine,
    Input,
    Output,
    Rules,
}

#[derive(Debug, Default)]
struct Variable {
    name: String,
    line: usize,
    range: Option<(f64, f64, usize)>,
    lock_range: Option<(bool, usize)>,
    /// `(name, type, params, line)`.
    terms: Vec<(String, String, Vec<f64>, usize)>,
}

/// Reads an `.fll` file.
pub(crate) fn read(text: &str, file: &str, options: &ImportOptions) -> Result<Imported, FuzzyLoadError> {
    let mut meta: BTreeMap<String, (String, usize)> = BTreeMap::new();
    let mut block = Block::None;
    let mut name: Option<String> = None;
    let mut description: Option<String> = None;
    let mut inputs: Vec<Variable> = Vec::new();
    let mut output: Option<Variable> = None;
    let mut rule_block: Option<usize> = None;
    let mut out_default: Option<(String, usize)> = None;
    let mut aggregation: Option<(String, usize)> = None;
    let mut defuzzifier: Option<(String, usize)> = None;
    let mut conjunction: Option<(String, usize)> = None;
    let mut implication: Option<(String, usize)> = None;
    let mut rules: Vec<(String, usize)> = Vec::new();
    let mut notes = Vec::new();
    let mut last_line = 0;

    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        last_line = line_no;
        let err = |m: String| at(file, line_no, m);
        let (content, comment) = match raw.split_once('#') {
            Some((c, comment)) => (c, Some(comment)),
            None => (raw, None),
        };
        if let Some((k, v)) = comment.and_then(metadata) {
            meta.insert(k.to_string(), (v.to_string(), line_no));
        }
        let line = content.trim();
        if line.is_empty() {
            continue;
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(err(format!("expected `key: value`, found `{line}`")));
        };
        let (key, value) = (key.trim(), value.trim());
        let boolean = |v: &str| match v {
            "true" => Ok(true),
            "false" => Ok(false),
            other => Err(err(format!("{key}: expected true or false, found `{other}`"))),
        };
        match key {
            "Engine" => {
                block = Block::Engine;
                name = Some(value.to_string()).filter(|v| !v.is_empty());
            }
            "InputVariable" => {
                block = Block::Input;
                inputs.push(Variable {
                    name: value.to_string(),
                    line: line_no,
                    ..Variable::default()
                });
            }
            "OutputVariable" => {
                if output.is_some() {
                    return Err(err(format!(
                        "a second OutputVariable `{value}`: this engine has exactly one output per rule base"
                    )));
                }
                block = Block::Output;
                output = Some(Variable {
                    name: value.to_string(),
                    line: line_no,
                    ..Variable::default()
                });
            }
            "RuleBlock" => {
                if rule_block.is_some() {
                    return Err(err("a second RuleBlock: this engine has one rule block".into()));
                }
                block = Block::Rules;
                rule_block = Some(line_no);
            }
            _ => {
                let variable = match block {
                    Block::Input => inputs.last_mut(),
                    Block::Output => output.as_mut(),
                    _ => None,
                };
                match (block, key, variable) {
                    (Block::Engine, "description", _) => description = Some(value.to_string()),
                    (Block::Input | Block::Output, "description", Some(v)) => {
                        notes.push(format!(
                            "line {line_no}: the description of `{}` is dropped (the engine keeps none per variable)",
                            v.name
                        ));
                    }
                    (Block::Rules, "description", _) => {
                        notes.push(format!(
                            "line {line_no}: the description of the rule block is dropped (the engine keeps only the \
                             engine's)"
                        ));
                    }
                    (Block::Input | Block::Output | Block::Rules, "enabled", _) => {
                        if !boolean(value)? {
                            return Err(err(
                                "enabled: false: disabled variables and rule blocks are not supported; remove them"
                                    .into(),
                            ));
                        }
                    }
                    (Block::Input | Block::Output, "range", Some(v)) => {
                        let parts: Vec<&str> = value.split_whitespace().collect();
                        if parts.len() != 2 {
                            return Err(err(format!("range: expected two numbers, found `{value}`")));
                        }
                        let lo = parse_number(parts[0]).map_err(|m| err(format!("range of `{}`: {m}", v.name)))?;
                        let hi = parse_number(parts[1]).map_err(|m| err(format!("range of `{}`: {m}", v.name)))?;
                        v.range = Some((lo, hi, line_no));
                    }
                    (Block::Input | Block::Output, "lock-range", Some(v)) => {
                        v.lock_range = Some((boolean(value)?, line_no))
                    }
                    (Block::Input | Block::Output, "term", Some(v)) => {
                        let mut parts = value.split_whitespace();
                        let (Some(term), Some(kind)) = (parts.next(), parts.next()) else {
                            return Err(err(format!(
                                "term: expected `name Type parameters...`, found `{value}`"
                            )));
                        };
                        let params = parts
                            .map(parse_number)
                            .collect::<Result<Vec<f64>, String>>()
                            .map_err(|m| err(format!("term `{term}` of `{}`: {m}", v.name)))?;
                        v.terms.push((term.to_string(), kind.to_string(), params, line_no));
                    }
                    (Block::Output, "default", _) => out_default = Some((value.to_string(), line_no)),
                    (Block::Output, "lock-previous", _) => {
                        if boolean(value)? {
                            return Err(err(
                                "lock-previous: true: the engine has no memory of the previous output; this rule \
                                 base needs `lock-previous: false`"
                                    .into(),
                            ));
                        }
                    }
                    (Block::Output, "aggregation", _) => aggregation = Some((value.to_string(), line_no)),
                    (Block::Output, "defuzzifier", _) => defuzzifier = Some((value.to_string(), line_no)),
                    (Block::Rules, "conjunction", _) => conjunction = Some((value.to_string(), line_no)),
                    (Block::Rules, "disjunction", _) => {}
                    (Block::Rules, "implication", _) => implication = Some((value.to_string(), line_no)),
                    (Block::Rules, "activation", _) => {
                        if !(value.is_empty() || value == "none" || value == "General") {
                            return Err(err(format!(
                                "activation: {value}: this engine fires every rule (fuzzylite's `General`)"
                            )));
                        }
                    }
                    (Block::Rules, "rule", _) => rules.push((value.to_string(), line_no)),
                    _ => return Err(err(format!("unknown key `{key}` here"))),
                }
            }
        }
    }
    let end = |what: String| {
        at(
            file,
            last_line.max(1),
            format!("{what} (the file ends here: truncated?)"),
        )
    };
    if inputs.is_empty() {
        return Err(end("no InputVariable".into()));
    }
    let Some(output) = output else {
        return Err(end("no OutputVariable".into()));
    };
    let Some(_) = rule_block else {
        return Err(end("no RuleBlock".into()));
    };
    if rules.is_empty() {
        return Err(end("the RuleBlock has no rule".into()));
    }

    // kind from the output terms
    let functions = output
        .terms
        .iter()
        .filter(|t| t.1 == "Constant" || t.1 == "Linear")
        .count();
    let kind = if output.terms.is_empty() {
        return Err(at(file, output.line, format!("output `{}` has no terms", output.name)));
    } else if functions == output.terms.len() {
        InferenceKind::Sugeno
    } else if functions == 0 {
        InferenceKind::Mamdani
    } else {
        return Err(at(
            file,
            output.line,
            format!(
                "output `{}` mixes output functions (Constant, Linear) with shapes; a rule base is mamdani or sugeno",
                output.name
            ),
        ));
    };
    let mamdani = kind == InferenceKind::Mamdani;

    let mut lines = LineMap::new(last_line);
    let input_names: Vec<String> = inputs.iter().map(|v| v.name.clone()).collect();
    let mut input_configs = Vec::new();
    for (i, v) in inputs.iter().enumerate() {
        lines.insert(format!("inputs[{i}]"), v.line);
        let mut terms = Vec::new();
        for (t, term) in v.terms.iter().enumerate() {
            lines.insert(format!("inputs[{i}].terms[{t}]"), term.3);
            terms.push(shape_term(term, &format!("input `{}`", v.name), file)?);
        }
        let universe = if terms.is_empty() {
            None
        } else {
            let Some((lo, hi, line)) = v.range else {
                return Err(at(file, v.line, format!("input `{}` has terms but no range", v.name)));
            };
            lines.insert(format!("inputs[{i}].universe"), line);
            if v.lock_range.is_none_or(|(locked, _)| !locked) {
                notes.push(format!(
                    "input `{}`: this engine clamps an input to its range before evaluating its terms (fuzzylite's \
                     lock-range: true); the file says lock-range: false, so values outside [{}, {}] evaluate \
                     differently there",
                    v.name,
                    number(lo),
                    number(hi)
                ));
            }
            Some([lo, hi])
        };
        input_configs.push(InputConfig {
            name: v.name.clone(),
            unit: None,
            universe,
            terms,
        });
    }

    lines.insert("output", output.line);
    let of = format!("output `{}`", output.name);
    let mut out_terms = Vec::new();
    for (t, term) in output.terms.iter().enumerate() {
        lines.insert(format!("output.terms[{t}]"), term.3);
        if mamdani {
            out_terms.push(shape_term(term, &of, file)?);
            continue;
        }
        let (tname, kind, params, line) = term;
        let err = |m: String| at(file, *line, format!("term `{tname}` of {of}: {m}"));
        let mut config = TermConfig {
            name: tname.clone(),
            ..TermConfig::default()
        };
        if kind == "Constant" {
            if params.len() != 1 {
                return Err(err(format!("Constant takes 1 parameter, found {}", params.len())));
            }
            config.constant = Some(params[0]);
        } else {
            if params.len() != input_names.len() + 1 {
                return Err(err(format!(
                    "Linear takes one coefficient per input and the constant ({} numbers), found {}",
                    input_names.len() + 1,
                    params.len()
                )));
            }
            config.coefficients = Some(input_names.iter().cloned().zip(params.iter().copied()).collect());
            config.constant = params.last().copied();
            canonical_function(&mut config);
        }
        out_terms.push(config);
    }
    let universe = if mamdani {
        let Some((lo, hi, line)) = output.range else {
            return Err(at(file, output.line, format!("{of} has no range")));
        };
        lines.insert("output.universe", line);
        Some([lo, hi])
    } else {
        if let Some((lo, hi, line)) = output.range
            && output.lock_range.is_some_and(|(locked, _)| locked)
            && (lo.is_finite() || hi.is_finite())
        {
            return Err(at(
                file,
                line,
                format!("{of}: lock-range: true clamps a sugeno output to its range, which this engine does not do"),
            ));
        }
        None
    };

    // operators
    let and = match conjunction.as_ref().map(|(v, l)| (v.as_str(), *l)) {
        None | Some(("none" | "" | "Minimum", _)) => AndOperator::Min,
        Some(("AlgebraicProduct", _)) => AndOperator::Product,
        Some((other, line)) => {
            return Err(at(
                file,
                line,
                format!("conjunction: {other}: this engine computes Minimum and AlgebraicProduct"),
            ));
        }
    };
    if mamdani {
        match implication.as_ref().map(|(v, l)| (v.as_str(), *l)) {
            None | Some(("Minimum", _)) => {}
            Some((other, line)) => {
                return Err(at(
                    file,
                    line,
                    format!("implication: {other}: this engine's mamdani implication is Minimum (clipping) only"),
                ));
            }
        }
        match aggregation.as_ref().map(|(v, l)| (v.as_str(), *l)) {
            Some(("Maximum", _)) => {}
            None => {
                return Err(at(
                    file,
                    output.line,
                    format!("{of}: no aggregation (expected Maximum)"),
                ));
            }
            Some((other, line)) => {
                return Err(at(
                    file,
                    line,
                    format!("aggregation: {other}: this engine's mamdani aggregation is Maximum only"),
                ));
            }
        }
    } else if let Some((a, line)) = &aggregation
        && !(a == "none" || a.is_empty())
    {
        return Err(at(
            file,
            *line,
            format!("aggregation: {a}: a sugeno output has no aggregation here (expected none)"),
        ));
    }
    let Some((defuzz, defuzz_line)) = defuzzifier else {
        return Err(at(file, output.line, format!("{of}: no defuzzifier")));
    };
    let mut parts = defuzz.split_whitespace();
    let defuzz_name = parts.next().unwrap_or("");
    let defuzz_param = parts.next();
    let mut centroid_grid_intervals = None;
    let mut sugeno_aggregation = SugenoAggregation::WeightedAverage;
    match (mamdani, defuzz_name) {
        (true, "Centroid") => {
            let resolution = match defuzz_param {
                None => {
                    notes.push(format!(
                        "line {defuzz_line}: Centroid without a resolution: {EXACT_CENTROID_RESOLUTION} cells, \
                         pyfuzzylite's default"
                    ));
                    EXACT_CENTROID_RESOLUTION
                }
                Some(p) => p.parse::<usize>().map_err(|_| {
                    at(
                        file,
                        defuzz_line,
                        format!("defuzzifier: Centroid {p}: expected a whole number of cells"),
                    )
                })?,
            };
            match meta.get("centroid") {
                Some((v, _)) if v == "exact" => {}
                Some((v, line)) => {
                    return Err(at(file, *line, format!("{META} centroid = {v}: expected `exact`")));
                }
                None => {
                    lines.insert("centroid_grid_intervals", defuzz_line);
                    centroid_grid_intervals = Some(resolution);
                }
            }
        }
        (false, "WeightedAverage" | "WeightedSum") => {
            if defuzz_name == "WeightedSum" {
                sugeno_aggregation = SugenoAggregation::WeightedSum;
            }
            if let Some(t) = defuzz_param
                && !(t == "TakagiSugeno" || t == "Automatic")
            {
                return Err(at(
                    file,
                    defuzz_line,
                    format!("defuzzifier: {defuzz}: this engine computes the TakagiSugeno form only"),
                ));
            }
        }
        (true, other) => {
            return Err(at(
                file,
                defuzz_line,
                format!("defuzzifier: {other}: this engine defuzzifies a mamdani system by Centroid only"),
            ));
        }
        (false, other) => {
            return Err(at(
                file,
                defuzz_line,
                format!("defuzzifier: {other}: a sugeno system is WeightedAverage or WeightedSum"),
            ));
        }
    }
    let default_output = match (options.default_output, &out_default) {
        (Some(d), _) => d,
        (None, Some((v, line))) => match parse_number(v) {
            Ok(d) if d.is_finite() => {
                lines.insert("default_output", *line);
                d
            }
            _ => {
                return Err(at(
                    file,
                    *line,
                    format!(
                        "default: {v}: this engine needs a finite output for when no rule fires; write a number, or \
                         import with --default-output"
                    ),
                ));
            }
        },
        (None, None) => {
            return Err(at(
                file,
                output.line,
                format!(
                    "{of}: no `default:` (the output when no rule fires); write one, or import with --default-output"
                ),
            ));
        }
    };

    // rules
    let mut rule_texts = Vec::new();
    for (r, (text, line)) in rules.iter().enumerate() {
        lines.insert(format!("rules[{r}]"), *line);
        let words: Vec<&str> = text.split_whitespace().collect();
        for w in &words {
            let w = w.trim_matches(['(', ')']);
            if HEDGES.contains(&w) {
                return Err(at(
                    file,
                    *line,
                    format!("rule {}: hedge `{w}` is not supported by this engine", r + 1),
                ));
            }
        }
        let canonical = canonical_rule(text).map_err(|m| at(file, *line, format!("rule {}: {m}", r + 1)))?;
        rule_texts.push(canonical);
    }

    let text_meta = |key: &str| meta.get(key).map(|(v, _)| unescape(v));
    for input in &mut input_configs {
        input.unit = text_meta(&format!("unit.{}", input.name));
    }
    for (key, (_, line)) in &meta {
        let known = key == "centroid"
            || key
                .strip_prefix("unit.")
                .is_some_and(|v| v == output.name || input_names.iter().any(|x| x == v));
        if !known {
            return Err(at(file, *line, format!("unknown `{META}` key `{key}`")));
        }
    }
    for (i, v) in inputs.iter().enumerate() {
        if !is_identifier(&v.name) {
            return Err(at(
                file,
                v.line,
                format!(
                    "inputs[{i}]: expected a name [A-Za-z_][A-Za-z0-9_]*, found `{}`",
                    v.name
                ),
            ));
        }
    }
    let config = FuzzySystemConfig {
        name,
        description,
        kind,
        and,
        default_output,
        centroid_grid_intervals,
        sugeno_aggregation,
        rules: rule_texts,
        inputs: input_configs,
        output: OutputConfig {
            unit: text_meta(&format!("unit.{}", output.name)),
            name: output.name.clone(),
            universe,
            terms: out_terms,
        },
    };
    lines.validate(&config, file)?;
    Ok(Imported { config, notes })
}

/// A shape term of an input or a Mamdani output.
fn shape_term(term: &(String, String, Vec<f64>, usize), of: &str, file: &str) -> Result<TermConfig, FuzzyLoadError> {
    let (name, kind, p, line) = term;
    let err = |m: String| at(file, *line, format!("term `{name}` of {of}: {m}"));
    let want = |n: usize| {
        // fuzzylite's optional last parameter is the height; only 1 is the engine's
        if p.len() == n || (p.len() == n + 1 && p[n] == 1.0) {
            Ok(())
        } else if p.len() == n + 1 {
            Err(err(format!(
                "{kind} with height {}: only height 1 is supported",
                number(p[n])
            )))
        } else {
            Err(err(format!("{kind} takes {n} parameters, found {}", p.len())))
        }
    };
    let mut t = TermConfig {
        name: name.clone(),
        ..TermConfig::default()
    };
    let (ninf, pinf) = (f64::NEG_INFINITY, f64::INFINITY);
    match kind.as_str() {
        "Triangle" => {
            want(3)?;
            t.triangle = Some([p[0], p[1], p[2]]);
        }
        "Trapezoid" => {
            want(4)?;
            match (p[0] == ninf && p[1] == ninf, p[2] == pinf && p[3] == pinf) {
                (true, true) => return Err(err("Trapezoid -inf -inf inf inf is 1 everywhere".into())),
                (true, false) => t.left_shoulder = Some([p[2], p[3]]),
                (false, true) => t.right_shoulder = Some([p[0], p[1]]),
                (false, false) => t.trapezoid = Some([p[0], p[1], p[2], p[3]]),
            }
        }
        "Gaussian" => {
            want(2)?;
            t.gaussian = Some(GaussianConfig {
                mean: p[0],
                sigma: p[1],
            });
        }
        "Bell" => {
            want(3)?;
            t.bell = Some(BellConfig {
                center: p[0],
                half_width: p[1],
                slope: p[2],
            });
        }
        "Constant" | "Linear" => {
            return Err(err(format!(
                "{kind} is a sugeno output function; an input or mamdani output term needs a shape ({SUPPORTED})"
            )));
        }
        other => {
            return Err(err(format!(
                "term type `{other}` is not supported by this engine (supported: {SUPPORTED})"
            )));
        }
    }
    Ok(t)
}
