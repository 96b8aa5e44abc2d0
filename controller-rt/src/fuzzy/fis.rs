//! MATLAB Fuzzy Logic Toolbox `.fis` files (the text `writefis` writes and `readfis` reads;
//! also read by Octave's fuzzy-logic-toolkit and fuzzylite).
//!
//! ```text
//! [System]            Name, Type ('mamdani'|'sugeno'), Version, NumInputs, NumOutputs,
//!                     NumRules, AndMethod, OrMethod, ImpMethod, AggMethod, DefuzzMethod
//! [Input1]            Name, Range=[lo hi], NumMFs, MF1='name':'trimf',[a b c] ...
//! [Output1]           the same; Sugeno outputs: 'constant',[c] or 'linear',[c1 .. cn c0]
//! [Rules]             one line per rule: input MF indices (0: input unused), `,` output MF
//!                     index, `(weight)`, `:` connection (1 AND, 2 OR)
//! ```
//!
//! Lines starting with `%` or `#` are comments; `% testbench: key = value` comments carry
//! what the format has no slot for (see [`super::exchange`]).

use std::collections::BTreeMap;

use super::config::{
    AndOperator, BellConfig, FuzzySystemConfig, GaussianConfig, InferenceKind, InputConfig, OutputConfig,
    SugenoAggregation, TermConfig,
};
use super::exchange::{
    ImportOptions, Imported, LineMap, META, at, canonical_function, escape, metadata, number, parse_number, unescape,
};
use super::membership::MembershipFunction;
use super::rule::parse_rule;
use super::{FuzzyError, FuzzyLoadError};

/// The MF types this engine reads and writes.
const SUPPORTED: &str =
    "trimf, trapmf, gaussmf, gbellmf (inputs and mamdani outputs); constant, linear (sugeno outputs)";

/// Writes `config` (already validated) as a `.fis` file.
pub(crate) fn write(config: &FuzzySystemConfig) -> Result<String, FuzzyError> {
    let mamdani = config.kind == InferenceKind::Mamdani;
    let mut s = String::new();
    s.push_str("% Written by `testbench fuzzy export`. The `testbench:` comments hold what a .fis file has no\n");
    s.push_str("% field for; MATLAB, Octave and fuzzylite skip them (docs/fuzzy-engine.md, \"Interchange\").\n");
    s.push_str(&format!(
        "% {META} default_output = {}\n",
        number(config.default_output)
    ));
    if mamdani {
        match config.centroid_grid_intervals {
            None => s.push_str(&format!("% {META} centroid = exact\n")),
            Some(n) => s.push_str(&format!("% {META} centroid_grid_intervals = {n}\n")),
        }
    }
    if let Some(d) = &config.description {
        s.push_str(&format!("% {META} description = {}\n", escape(d)));
    }
    for input in &config.inputs {
        if let Some(u) = &input.unit {
            s.push_str(&format!("% {META} unit.{} = {}\n", input.name, escape(u)));
        }
    }
    if let Some(u) = &config.output.unit {
        s.push_str(&format!("% {META} unit.{} = {}\n", config.output.name, escape(u)));
    }
    s.push_str("\n[System]\n");
    s.push_str(&format!("Name='{}'\n", config.name.as_deref().unwrap_or("")));
    s.push_str(&format!("Type='{}'\n", if mamdani { "mamdani" } else { "sugeno" }));
    s.push_str("Version=2.0\n");
    s.push_str(&format!("NumInputs={}\n", config.inputs.len()));
    s.push_str("NumOutputs=1\n");
    s.push_str(&format!("NumRules={}\n", config.rules.len()));
    s.push_str(&format!(
        "AndMethod='{}'\n",
        match config.and {
            AndOperator::Min => "min",
            AndOperator::Product => "prod",
        }
    ));
    s.push_str("OrMethod='max'\n");
    if mamdani {
        s.push_str("ImpMethod='min'\nAggMethod='max'\nDefuzzMethod='centroid'\n");
    } else {
        let defuzz = match config.sugeno_aggregation {
            SugenoAggregation::WeightedAverage => "wtaver",
            SugenoAggregation::WeightedSum => "wtsum",
        };
        s.push_str(&format!("ImpMethod='prod'\nAggMethod='sum'\nDefuzzMethod='{defuzz}'\n"));
    }
    for (i, input) in config.inputs.iter().enumerate() {
        s.push_str(&format!("\n[Input{}]\nName='{}'\n", i + 1, input.name));
        let (lo, hi) = input
            .universe
            .map_or((f64::NEG_INFINITY, f64::INFINITY), |[a, b]| (a, b));
        s.push_str(&format!("Range=[{} {}]\n", number(lo), number(hi)));
        s.push_str(&format!("NumMFs={}\n", input.terms.len()));
        for (t, term) in input.terms.iter().enumerate() {
            s.push_str(&format!(
                "MF{}='{}':{}\n",
                t + 1,
                term.name,
                shape(term, &format!("inputs[{i}].terms[{t}]"))?
            ));
        }
    }
    let out = &config.output;
    s.push_str(&format!("\n[Output1]\nName='{}'\n", out.name));
    let (lo, hi) = out.universe.map_or((f64::NEG_INFINITY, f64::INFINITY), |[a, b]| (a, b));
    s.push_str(&format!("Range=[{} {}]\n", number(lo), number(hi)));
    s.push_str(&format!("NumMFs={}\n", out.terms.len()));
    for (t, term) in out.terms.iter().enumerate() {
        let body = if mamdani {
            shape(term, &format!("output.terms[{t}]"))?
        } else {
            let coefficients = term.coefficients.clone().unwrap_or_default();
            let constant = term.constant.unwrap_or(0.0);
            if coefficients.is_empty() {
                format!("'constant',[{}]", number(constant))
            } else {
                let mut params: Vec<String> = config
                    .inputs
                    .iter()
                    .map(|x| number(coefficients.get(&x.name).copied().unwrap_or(0.0)))
                    .collect();
                params.push(number(constant));
                format!("'linear',[{}]", params.join(" "))
            }
        };
        s.push_str(&format!("MF{}='{}':{}\n", t + 1, term.name, body));
    }
    s.push_str("\n[Rules]\n");
    for (r, text) in config.rules.iter().enumerate() {
        let field = format!("rules[{r}]");
        let parsed = parse_rule(text).map_err(|m| FuzzyError::new(&field, m))?;
        let mut indices = vec![0usize; config.inputs.len()];
        for clause in &parsed.antecedents {
            let Some(i) = config.inputs.iter().position(|x| x.name == clause.variable) else {
                return Err(FuzzyError::new(&field, format!("unknown input `{}`", clause.variable)));
            };
            let Some(t) = config.inputs[i].terms.iter().position(|x| x.name == clause.term) else {
                return Err(FuzzyError::new(&field, format!("unknown term `{}`", clause.term)));
            };
            indices[i] = t + 1;
        }
        let Some(o) = out.terms.iter().position(|x| x.name == parsed.consequent.term) else {
            return Err(FuzzyError::new(
                &field,
                format!("unknown term `{}`", parsed.consequent.term),
            ));
        };
        let ante: Vec<String> = indices.iter().map(usize::to_string).collect();
        s.push_str(&format!(
            "{}, {} ({}) : 1\n",
            ante.join(" "),
            o + 1,
            number(parsed.weight)
        ));
    }
    Ok(s)
}

/// `'trimf',[a b c]` and friends; shoulders are trapezoids with infinite feet (MATLAB's and
/// fuzzylite's trapmf evaluate them as the open shoulder).
fn shape(term: &TermConfig, field: &str) -> Result<String, FuzzyError> {
    let mf = MembershipFunction::from_term(term, field)?;
    let p = |v: &[f64]| v.iter().map(|x| number(*x)).collect::<Vec<_>>().join(" ");
    Ok(if let Some(t) = term.triangle {
        format!("'trimf',[{}]", p(&t))
    } else if let MembershipFunction::Trapezoid { a, b, c, d } = mf {
        format!("'trapmf',[{}]", p(&[a, b, c, d]))
    } else if let Some(g) = term.gaussian {
        format!("'gaussmf',[{}]", p(&[g.sigma, g.mean]))
    } else if let Some(b) = term.bell {
        format!("'gbellmf',[{}]", p(&[b.half_width, b.slope, b.center]))
    } else {
        return Err(FuzzyError::new(field, format!("term `{}` has no shape", term.name)));
    })
}

/// A `key=value` line of a section.
#[derive(Debug, Clone)]
struct Entry {
    key: String,
    value: String,
    line: usize,
}

#[derive(Debug, Default)]
struct Section {
    header: String,
    line: usize,
    entries: Vec<Entry>,
    /// `[Rules]` lines.
    rows: Vec<(String, usize)>,
}

impl Section {
    fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.key == key)
    }
}

fn unquote(value: &str) -> &str {
    let v = value.trim();
    v.strip_prefix('\'').and_then(|v| v.strip_suffix('\'')).unwrap_or(v)
}

/// `[lo hi]`.
fn parse_range(entry: &Entry, file: &str, what: &str) -> Result<(f64, f64), FuzzyLoadError> {
    let inner = entry.value.trim().strip_prefix('[').and_then(|v| v.strip_suffix(']'));
    let parts: Vec<&str> = inner
        .unwrap_or("")
        .split([' ', ',', '\t'])
        .filter(|s| !s.is_empty())
        .collect();
    if inner.is_none() || parts.len() != 2 {
        return Err(at(
            file,
            entry.line,
            format!("Range of {what}: expected [lo hi], found `{}`", entry.value),
        ));
    }
    let lo = parse_number(parts[0]).map_err(|m| at(file, entry.line, format!("Range of {what}: {m}")))?;
    let hi = parse_number(parts[1]).map_err(|m| at(file, entry.line, format!("Range of {what}: {m}")))?;
    Ok((lo, hi))
}

fn parse_count(entry: Option<&Entry>, key: &str, section: &Section, file: &str) -> Result<usize, FuzzyLoadError> {
    let Some(e) = entry else {
        return Err(at(file, section.line, format!("{}: missing {key}=", section.header)));
    };
    e.value
        .trim()
        .parse::<usize>()
        .map_err(|_| at(file, e.line, format!("{key}: expected a count, found `{}`", e.value)))
}

/// One `MFk='name':'type',[params]` of a variable.
struct Mf {
    name: String,
    kind: String,
    params: Vec<f64>,
    line: usize,
}

fn parse_mf(entry: &Entry, of: &str, file: &str) -> Result<Mf, FuzzyLoadError> {
    let err = |m: String| at(file, entry.line, format!("{} of {of}: {m}", entry.key));
    let Some((name, rest)) = entry.value.split_once(':') else {
        return Err(err(format!("expected 'name':'type',[params], found `{}`", entry.value)));
    };
    let Some((kind, params)) = rest.split_once(',') else {
        return Err(err(format!("expected 'name':'type',[params], found `{}`", entry.value)));
    };
    let Some(inner) = params.trim().strip_prefix('[').and_then(|v| v.strip_suffix(']')) else {
        return Err(err(format!(
            "expected the parameters in [ ], found `{}`",
            params.trim()
        )));
    };
    let params = inner
        .split([' ', ',', '\t'])
        .filter(|s| !s.is_empty())
        .map(parse_number)
        .collect::<Result<Vec<f64>, String>>()
        .map_err(&err)?;
    Ok(Mf {
        name: unquote(name).to_string(),
        kind: unquote(kind).to_string(),
        params,
        line: entry.line,
    })
}

/// An input or Mamdani output MF as a term of the engine.
fn shape_term(mf: &Mf, of: &str, file: &str) -> Result<TermConfig, FuzzyLoadError> {
    let err = |m: String| at(file, mf.line, format!("MF `{}` of {of}: {m}", mf.name));
    let want = |n: usize| {
        if mf.params.len() == n {
            Ok(())
        } else {
            Err(err(format!(
                "'{}' takes {n} parameters, found {}",
                mf.kind,
                mf.params.len()
            )))
        }
    };
    let mut term = TermConfig {
        name: mf.name.clone(),
        ..TermConfig::default()
    };
    let p = &mf.params;
    match mf.kind.as_str() {
        "trimf" => {
            want(3)?;
            term.triangle = Some([p[0], p[1], p[2]]);
        }
        "trapmf" => {
            want(4)?;
            let (ninf, pinf) = (f64::NEG_INFINITY, f64::INFINITY);
            match (p[0] == ninf && p[1] == ninf, p[2] == pinf && p[3] == pinf) {
                (true, true) => return Err(err("trapmf [-inf -inf inf inf] is 1 everywhere".into())),
                (true, false) => term.left_shoulder = Some([p[2], p[3]]),
                (false, true) => term.right_shoulder = Some([p[0], p[1]]),
                (false, false) => term.trapezoid = Some([p[0], p[1], p[2], p[3]]),
            }
        }
        "gaussmf" => {
            want(2)?;
            term.gaussian = Some(GaussianConfig {
                sigma: p[0],
                mean: p[1],
            });
        }
        "gbellmf" => {
            want(3)?;
            term.bell = Some(BellConfig {
                half_width: p[0],
                slope: p[1],
                center: p[2],
            });
        }
        "constant" | "linear" => {
            return Err(err(format!(
                "'{}' is a sugeno output function; an input or mamdani output term needs a shape ({SUPPORTED})",
                mf.kind
            )));
        }
        other => {
            return Err(err(format!(
                "membership function type '{other}' is not supported by this engine (supported: {SUPPORTED})"
            )));
        }
    }
    Ok(term)
}

/// Reads a `.fis` file.
pub(crate) fn read(text: &str, file: &str, options: &ImportOptions) -> Result<Imported, FuzzyLoadError> {
    let mut sections: Vec<Section> = Vec::new();
    let mut meta: BTreeMap<String, (String, usize)> = BTreeMap::new();
    let mut last_line = 0;
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        last_line = line_no;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('%').or_else(|| line.strip_prefix('#')) {
            if let Some((k, v)) = metadata(comment) {
                meta.insert(k.to_string(), (v.to_string(), line_no));
            }
            continue;
        }
        if line.starts_with('[') && !line.contains('=') {
            let Some(header) = line.strip_suffix(']') else {
                return Err(at(
                    file,
                    line_no,
                    format!("expected a section header like [Input1], found `{line}`"),
                ));
            };
            sections.push(Section {
                header: format!("{header}]"),
                line: line_no,
                ..Section::default()
            });
            continue;
        }
        let Some(section) = sections.last_mut() else {
            return Err(at(
                file,
                line_no,
                format!("expected the [System] section, found `{line}`"),
            ));
        };
        if section.header == "[Rules]" {
            section.rows.push((line.to_string(), line_no));
        } else {
            let Some((key, value)) = line.split_once('=') else {
                return Err(at(
                    file,
                    line_no,
                    format!("expected key=value in {}, found `{line}`", section.header),
                ));
            };
            section.entries.push(Entry {
                key: key.trim().to_string(),
                value: value.trim().to_string(),
                line: line_no,
            });
        }
    }
    let end = |what: String| {
        at(
            file,
            last_line.max(1),
            format!("{what} (the file ends here: truncated?)"),
        )
    };

    let Some(system) = sections.iter().find(|s| s.header == "[System]") else {
        return Err(end("no [System] section".into()));
    };
    for e in &system.entries {
        if !matches!(
            e.key.as_str(),
            "Name"
                | "Type"
                | "Version"
                | "NumInputs"
                | "NumOutputs"
                | "NumRules"
                | "AndMethod"
                | "OrMethod"
                | "ImpMethod"
                | "AggMethod"
                | "DefuzzMethod"
        ) {
            return Err(at(file, e.line, format!("[System]: unknown key `{}`", e.key)));
        }
    }
    let sys = |key: &str| system.get(key);
    let kind = match sys("Type").map(|e| (unquote(&e.value), e.line)) {
        Some(("mamdani", _)) => InferenceKind::Mamdani,
        Some(("sugeno", _)) => InferenceKind::Sugeno,
        Some((other, line)) => {
            return Err(at(
                file,
                line,
                format!("Type '{other}': this engine computes 'mamdani' and 'sugeno' systems"),
            ));
        }
        None => return Err(at(file, system.line, "[System]: missing Type=")),
    };
    let mamdani = kind == InferenceKind::Mamdani;
    let method = |key: &str| sys(key).map(|e| (unquote(&e.value).to_string(), e.line));
    let and = match method("AndMethod") {
        None => AndOperator::Min,
        Some((m, line)) => match m.as_str() {
            "min" => AndOperator::Min,
            "prod" => AndOperator::Product,
            other => {
                return Err(at(
                    file,
                    line,
                    format!("AndMethod '{other}': this engine computes 'min' and 'prod'"),
                ));
            }
        },
    };
    if mamdani {
        if let Some((m, line)) = method("ImpMethod")
            && m != "min"
        {
            return Err(at(
                file,
                line,
                format!("ImpMethod '{m}': this engine's mamdani implication is 'min' (clipping) only"),
            ));
        }
        if let Some((m, line)) = method("AggMethod")
            && m != "max"
        {
            return Err(at(
                file,
                line,
                format!("AggMethod '{m}': this engine's mamdani aggregation is 'max' only"),
            ));
        }
    }
    let mut sugeno_notes = Vec::new();
    if !mamdani
        && let Some((m, line)) = method("AggMethod")
        && m != "sum"
    {
        sugeno_notes.push(format!(
            "line {line}: AggMethod '{m}' of a sugeno system: this engine averages over the rules (MATLAB's              'sum'); fuzzylite with '{m}' first combines rules that conclude the same output function"
        ));
    }
    let mut sugeno_aggregation = SugenoAggregation::WeightedAverage;
    match (method("DefuzzMethod"), mamdani) {
        (None, _) => return Err(at(file, system.line, "[System]: missing DefuzzMethod=")),
        (Some((m, _)), true) if m == "centroid" => {}
        (Some((m, _)), false) if m == "wtaver" => {}
        (Some((m, _)), false) if m == "wtsum" => sugeno_aggregation = SugenoAggregation::WeightedSum,
        (Some((m, line)), true) => {
            return Err(at(
                file,
                line,
                format!("DefuzzMethod '{m}': this engine defuzzifies a mamdani system by 'centroid' only"),
            ));
        }
        (Some((m, line)), false) => {
            return Err(at(
                file,
                line,
                format!("DefuzzMethod '{m}': a sugeno system is 'wtaver' or 'wtsum'"),
            ));
        }
    }
    let num_inputs = parse_count(sys("NumInputs"), "NumInputs", system, file)?;
    let num_outputs = parse_count(sys("NumOutputs"), "NumOutputs", system, file)?;
    let num_rules = parse_count(sys("NumRules"), "NumRules", system, file)?;
    if num_outputs != 1 {
        let line = sys("NumOutputs").map_or(system.line, |e| e.line);
        return Err(at(
            file,
            line,
            format!(
                "NumOutputs={num_outputs}: this engine has exactly one output per rule base (split it into one file per output)"
            ),
        ));
    }

    let mut lines = LineMap::new(last_line);
    let mut notes = sugeno_notes;
    let input_sections: Vec<&Section> = sections.iter().filter(|s| s.header.starts_with("[Input")).collect();
    let output_sections: Vec<&Section> = sections.iter().filter(|s| s.header.starts_with("[Output")).collect();
    for s in &sections {
        if s.header != "[System]"
            && s.header != "[Rules]"
            && !s.header.starts_with("[Input")
            && !s.header.starts_with("[Output")
        {
            return Err(at(file, s.line, format!("unknown section {}", s.header)));
        }
    }
    if input_sections.len() < num_inputs {
        return Err(end(format!(
            "NumInputs={num_inputs} but the file has {} [Input] sections",
            input_sections.len()
        )));
    }
    if input_sections.len() > num_inputs {
        return Err(at(
            file,
            input_sections[num_inputs].line,
            format!("NumInputs={num_inputs} but this is input section {}", num_inputs + 1),
        ));
    }

    let mut inputs = Vec::new();
    for (i, section) in input_sections.iter().enumerate() {
        let expected = format!("[Input{}]", i + 1);
        if section.header != expected {
            return Err(at(
                file,
                section.line,
                format!("expected {expected}, found {}", section.header),
            ));
        }
        let (name, mfs, range) = variable(section, file)?;
        let of = format!("input `{name}`");
        lines.insert(format!("inputs[{i}]"), section.line);
        let mut terms = Vec::new();
        for (t, mf) in mfs.iter().enumerate() {
            lines.insert(format!("inputs[{i}].terms[{t}]"), mf.line);
            terms.push(shape_term(mf, &of, file)?);
        }
        let universe = if terms.is_empty() {
            None
        } else {
            let (lo, hi) = range.ok_or_else(|| at(file, section.line, format!("{of}: missing Range=")))?;
            if let Some(e) = section.get("Range") {
                lines.insert(format!("inputs[{i}].universe"), e.line);
            }
            Some([lo, hi])
        };
        inputs.push(InputConfig {
            name,
            unit: None,
            universe,
            terms,
        });
    }

    let Some(output) = output_sections.first() else {
        return Err(end("no [Output1] section".into()));
    };
    if let Some(second) = output_sections.get(1) {
        return Err(at(
            file,
            second.line,
            format!("{}: this engine has exactly one output per rule base", second.header),
        ));
    }

    let (out_name, out_mfs, out_range) = variable(output, file)?;
    lines.insert("output", output.line);
    let out_of = format!("output `{out_name}`");
    let mut out_terms = Vec::new();
    for (t, mf) in out_mfs.iter().enumerate() {
        lines.insert(format!("output.terms[{t}]"), mf.line);
        if mamdani {
            out_terms.push(shape_term(mf, &out_of, file)?);
            continue;
        }
        let err = |m: String| at(file, mf.line, format!("MF `{}` of {out_of}: {m}", mf.name));
        let mut term = TermConfig {
            name: mf.name.clone(),
            ..TermConfig::default()
        };
        match mf.kind.as_str() {
            "constant" => {
                if mf.params.len() != 1 {
                    return Err(err(format!("'constant' takes 1 parameter, found {}", mf.params.len())));
                }
                term.constant = Some(mf.params[0]);
            }
            "linear" => {
                if mf.params.len() != inputs.len() + 1 {
                    return Err(err(format!(
                        "'linear' takes one coefficient per input and the constant ({} numbers), found {}",
                        inputs.len() + 1,
                        mf.params.len()
                    )));
                }
                term.coefficients = Some(
                    inputs
                        .iter()
                        .zip(&mf.params)
                        .map(|(x, c)| (x.name.clone(), *c))
                        .collect(),
                );
                term.constant = mf.params.last().copied();
                canonical_function(&mut term);
            }
            other => {
                return Err(err(format!(
                    "'{other}': a sugeno output is 'constant' or 'linear' (supported: {SUPPORTED})"
                )));
            }
        }
        out_terms.push(term);
    }
    let universe = if mamdani {
        let (lo, hi) = out_range.ok_or_else(|| at(file, output.line, format!("{out_of}: missing Range=")))?;
        if let Some(e) = output.get("Range") {
            lines.insert("output.universe", e.line);
        }
        Some([lo, hi])
    } else {
        None
    };

    // rules
    let Some(rules_section) = sections.iter().find(|s| s.header == "[Rules]") else {
        return Err(end("no [Rules] section".into()));
    };
    if rules_section.rows.len() < num_rules {
        return Err(end(format!(
            "NumRules={num_rules} but the file has {} rule lines",
            rules_section.rows.len()
        )));
    }
    if rules_section.rows.len() > num_rules {
        return Err(at(
            file,
            rules_section.rows[num_rules].1,
            format!("NumRules={num_rules} but this is rule {}", num_rules + 1),
        ));
    }
    let mut rules = Vec::new();
    for (r, (row, line)) in rules_section.rows.iter().enumerate() {
        lines.insert(format!("rules[{r}]"), *line);
        rules.push(rule(row, *line, r, &inputs, &out_name, &out_terms, file)?);
    }

    // what the format leaves to the tool
    let meta_number = |key: &str| -> Result<Option<(f64, usize)>, FuzzyLoadError> {
        match meta.get(key) {
            None => Ok(None),
            Some((v, line)) => parse_number(v)
                .map(|x| Some((x, *line)))
                .map_err(|m| at(file, *line, format!("{META} {key}: {m}"))),
        }
    };
    let default_output = if let Some(d) = options.default_output {
        d
    } else if let Some((d, line)) = meta_number("default_output")? {
        lines.insert("default_output", line);
        d
    } else {
        let mid = out_range.map(|(lo, hi)| 0.5 * (lo + hi)).filter(|m| m.is_finite());
        let Some(mid) = mid else {
            return Err(at(
                file,
                output.line,
                format!(
                    "{out_of}: no finite Range to take MATLAB's no-rule-fired output (its middle) from; give \
                     --default-output (import option default_output)"
                ),
            ));
        };
        notes.push(format!(
            "default_output = {}: MATLAB's output when no rule fires, the middle of the output Range (no `{META} default_output` line)",
            number(mid)
        ));
        mid
    };
    let mut centroid_grid_intervals = None;
    if mamdani {
        match (meta.get("centroid"), meta_number("centroid_grid_intervals")?) {
            (Some((v, _)), None) if v == "exact" => {}
            (None, Some((n, line))) => {
                if !(n >= 1.0 && n.fract() == 0.0 && n <= 1e15) {
                    return Err(at(
                        file,
                        line,
                        format!("{META} centroid_grid_intervals: expected a count"),
                    ));
                }
                lines.insert("centroid_grid_intervals", line);
                centroid_grid_intervals = Some(n as usize);
            }
            (None, None) => {
                let smooth = out_terms.iter().any(|t| t.gaussian.is_some() || t.bell.is_some());
                if smooth {
                    centroid_grid_intervals = Some(1000);
                    notes.push(
                        "centroid on a 1000-cell midpoint grid: an output term is smooth and the file gives no \
                         `testbench: centroid` line (MATLAB samples 101 points)"
                            .into(),
                    );
                } else {
                    notes.push(
                        "exact centroid: every output term is piecewise linear and the file gives no `testbench: \
                         centroid` line (MATLAB samples 101 points)"
                            .into(),
                    );
                }
            }
            (Some((v, line)), _) => {
                return Err(at(
                    file,
                    *line,
                    format!("{META} centroid = {v}: expected `exact` (and no centroid_grid_intervals line)"),
                ));
            }
        }
    }
    let text_meta = |key: &str| meta.get(key).map(|(v, _)| unescape(v));
    for input in &mut inputs {
        input.unit = text_meta(&format!("unit.{}", input.name));
    }
    for key in meta.keys() {
        let known = matches!(
            key.as_str(),
            "default_output" | "centroid" | "centroid_grid_intervals" | "description"
        ) || key
            .strip_prefix("unit.")
            .is_some_and(|v| v == out_name || inputs.iter().any(|x| x.name == v));
        if !known {
            let line = meta.get(key).map_or(1, |(_, l)| *l);
            return Err(at(file, line, format!("unknown `{META}` key `{key}`")));
        }
    }
    let name = sys("Name")
        .map(|e| unquote(&e.value).to_string())
        .filter(|n| !n.is_empty());
    let config = FuzzySystemConfig {
        name,
        description: text_meta("description"),
        kind,
        and,
        default_output,
        centroid_grid_intervals,
        sugeno_aggregation,
        rules,
        inputs,
        output: OutputConfig {
            unit: text_meta(&format!("unit.{out_name}")),
            name: out_name,
            universe,
            terms: out_terms,
        },
    };
    lines.validate(&config, file)?;
    Ok(Imported { config, notes })
}

type Variable = (String, Vec<Mf>, Option<(f64, f64)>);

/// Name, MFs (checked against NumMFs and numbered 1..n) and Range of an input or output section.
fn variable(section: &Section, file: &str) -> Result<Variable, FuzzyLoadError> {
    let name = section
        .get("Name")
        .map(|e| unquote(&e.value).to_string())
        .ok_or_else(|| at(file, section.line, format!("{}: missing Name=", section.header)))?;
    let of = format!(
        "{} `{name}`",
        if section.header.starts_with("[Input") {
            "input"
        } else {
            "output"
        }
    );
    let mut mfs = Vec::new();
    for e in &section.entries {
        match e.key.as_str() {
            "Name" | "Range" | "NumMFs" => {}
            key if key.starts_with("MF") => {
                let index = key[2..].parse::<usize>().ok();
                if index != Some(mfs.len() + 1) {
                    return Err(at(
                        file,
                        e.line,
                        format!("{of}: expected MF{}, found {key}", mfs.len() + 1),
                    ));
                }
                mfs.push(parse_mf(e, &of, file)?);
            }
            other => return Err(at(file, e.line, format!("{of}: unknown key `{other}`"))),
        }
    }
    let count = parse_count(section.get("NumMFs"), "NumMFs", section, file)?;
    if mfs.len() != count {
        let line = section.entries.last().map_or(section.line, |e| e.line);
        return Err(at(
            file,
            line,
            format!(
                "{of}: NumMFs={count} but the section has {} MF lines (truncated?)",
                mfs.len()
            ),
        ));
    }
    let range = section.get("Range").map(|e| parse_range(e, file, &of)).transpose()?;
    Ok((name, mfs, range))
}

/// The index of a rule row: an integer; negative (NOT) and fractional (fuzzylite's hedges)
/// codes are refused.
fn index(token: &str, what: &str, line: usize, rule: usize, file: &str) -> Result<usize, FuzzyLoadError> {
    let x = parse_number(token).map_err(|m| at(file, line, format!("rule {}: {what}: {m}", rule + 1)))?;
    if x < 0.0 {
        return Err(at(
            file,
            line,
            format!(
                "rule {}: {what} is {token}: NOT (a negative index) is not supported; name the complementary term",
                rule + 1
            ),
        ));
    }
    if x.fract() != 0.0 {
        return Err(at(
            file,
            line,
            format!(
                "rule {}: {what} is {token}: hedges (fractional indices) are not supported",
                rule + 1
            ),
        ));
    }
    Ok(x as usize)
}

/// One `[Rules]` row as a rule of the engine.
fn rule(
    row: &str,
    line: usize,
    r: usize,
    inputs: &[InputConfig],
    out_name: &str,
    out_terms: &[TermConfig],
    file: &str,
) -> Result<String, FuzzyLoadError> {
    let shape_err = || {
        at(
            file,
            line,
            format!(
                "rule {}: expected `<input MF indices>, <output MF index> (<weight>) : <1|2>`, found `{row}`",
                r + 1
            ),
        )
    };
    let (ante, rest) = row.split_once(',').ok_or_else(shape_err)?;
    let (cons, connection) = rest.split_once(':').ok_or_else(shape_err)?;
    let (out_index, weight) = match cons.split_once('(') {
        Some((o, w)) => (o.trim(), w.trim().strip_suffix(')').ok_or_else(shape_err)?.trim()),
        None => (cons.trim(), "1"),
    };
    let ante: Vec<&str> = ante.split_whitespace().collect();
    if ante.len() != inputs.len() {
        return Err(at(
            file,
            line,
            format!(
                "rule {}: expected {} input indices, found {}",
                r + 1,
                inputs.len(),
                ante.len()
            ),
        ));
    }
    if out_index.split_whitespace().count() != 1 {
        return Err(at(
            file,
            line,
            format!("rule {}: expected one output index (one output)", r + 1),
        ));
    }
    let mut clauses = Vec::new();
    for (i, token) in ante.iter().enumerate() {
        let input = &inputs[i];
        let k = index(token, &format!("the index of input `{}`", input.name), line, r, file)?;
        if k == 0 {
            continue;
        }
        let Some(term) = input.terms.get(k - 1) else {
            return Err(at(
                file,
                line,
                format!(
                    "rule {} names MF {k} of input `{}`, which has {} MFs",
                    r + 1,
                    input.name,
                    input.terms.len()
                ),
            ));
        };
        clauses.push(format!("{} is {}", input.name, term.name));
    }
    let o = index(out_index, "the output index", line, r, file)?;
    if o == 0 {
        return Err(at(
            file,
            line,
            format!("rule {}: output index 0: the rule concludes nothing", r + 1),
        ));
    }
    let Some(out_term) = out_terms.get(o - 1) else {
        return Err(at(
            file,
            line,
            format!(
                "rule {} names MF {o} of output `{out_name}`, which has {} MFs",
                r + 1,
                out_terms.len()
            ),
        ));
    };
    if clauses.is_empty() {
        return Err(at(
            file,
            line,
            format!("rule {}: every input index is 0: the rule has no antecedent", r + 1),
        ));
    }
    match connection.trim() {
        "1" => {}
        "2" if clauses.len() == 1 => {}
        "2" => {
            return Err(at(
                file,
                line,
                format!(
                    "rule {}: connection 2 (OR) is not supported; write one rule per alternative",
                    r + 1
                ),
            ));
        }
        other => {
            return Err(at(
                file,
                line,
                format!("rule {}: expected connection 1 (AND) or 2 (OR), found `{other}`", r + 1),
            ));
        }
    }
    let w = parse_number(weight).map_err(|m| at(file, line, format!("rule {}: weight: {m}", r + 1)))?;
    if !(w > 0.0 && w <= 1.0) {
        return Err(at(
            file,
            line,
            format!("rule {}: expected a weight in (0, 1], found {weight}", r + 1),
        ));
    }
    let mut text = format!("if {} then {out_name} is {}", clauses.join(" and "), out_term.name);
    if w != 1.0 {
        text.push_str(&format!(" with {}", number(w)));
    }
    Ok(text)
}
