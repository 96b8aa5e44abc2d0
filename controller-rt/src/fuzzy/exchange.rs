//! Rule bases in the formats fuzzy-control engineers use: MATLAB's `.fis` ([`super::fis`])
//! and fuzzylite's `.fll` ([`super::fll`]), beside the engine's own TOML.
//!
//! Export writes every element the engine has; what a format has no slot for (the output
//! when no rule fires in `.fis`, an exact centroid, units) goes into comment lines
//! `testbench: key = value` that other tools skip and [`import_str`] reads back, so that
//! export then import gives the same config. Import refuses, in one line naming the element
//! and its line, whatever the engine cannot compute (an OR rule, a hedge, a sigmoid, bisector
//! defuzzification, ...) instead of changing it; what it had to choose for a foreign file (the
//! centroid, the fallback output) it reports as [`Imported::notes`].
//!
//! The mapping table and the refusals: docs/fuzzy-engine.md, "Interchange".

use std::path::Path;

use super::config::{FuzzySystemConfig, TermConfig};
use super::rule::parse_rule;
use super::{FuzzyError, FuzzyLoadError, FuzzySystem};

/// The comment prefix of the fields a format has no slot for.
pub(crate) const META: &str = "testbench:";

/// A rule-base file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The engine's own TOML schema ([`FuzzySystemConfig`]).
    Toml,
    /// MATLAB Fuzzy Logic Toolbox `.fis` (also read by Octave's fuzzy-logic-toolkit and fuzzylite).
    Fis,
    /// The FuzzyLite Language `.fll` (fuzzylite, QtFuzzyLite, pyfuzzylite).
    Fll,
}

impl Format {
    /// The format of a file by its extension (`.toml`, `.fis`, `.fll`, any case).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "toml" => Some(Self::Toml),
            "fis" => Some(Self::Fis),
            "fll" => Some(Self::Fll),
            _ => None,
        }
    }

    /// `toml`, `fis` or `fll`.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Toml => "toml",
            Self::Fis => "fis",
            Self::Fll => "fll",
        }
    }
}

/// Choices for importing a foreign file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImportOptions {
    /// The output when no rule fires, for a file that does not give a finite one (fuzzylite's
    /// `default: nan`, a `.fis` Sugeno output with an unbounded range). Overrides the file's.
    pub default_output: Option<f64>,
}

/// An imported rule base: the config (validated: it compiles) and what the importer had to
/// decide for a file written by another tool, one line each.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The rule base.
    pub config: FuzzySystemConfig,
    /// Decisions taken for elements the file leaves to the tool that reads it (e.g. "no
    /// `testbench: centroid` line: exact centroid, all output terms are piecewise linear").
    pub notes: Vec<String>,
}

/// Writes a rule base in `format` (`Toml` is refused here: serialize the config with a TOML
/// writer). The config must compile ([`FuzzySystem::from_config`]); an element the format
/// cannot hold is refused in one line naming it.
pub fn export(config: &FuzzySystemConfig, format: Format) -> Result<String, FuzzyError> {
    FuzzySystem::from_config(config, "")?;
    match format {
        Format::Fis => super::fis::write(config),
        Format::Fll => super::fll::write(config),
        Format::Toml => Err(FuzzyError::new(
            "(format)",
            "TOML is the engine's own format; serialize the config with a TOML writer",
        )),
    }
}

/// Reads a rule base from `text` in `format`; `file` names it in errors
/// (`<file>: line N: <message>`).
pub fn import_str(text: &str, file: &str, format: Format, options: &ImportOptions) -> Result<Imported, FuzzyLoadError> {
    match format {
        Format::Fis => super::fis::read(text, file, options),
        Format::Fll => super::fll::read(text, file, options),
        Format::Toml => {
            let mut config = FuzzySystemConfig::from_toml_str(text, file)?;
            if let Some(d) = options.default_output {
                config.default_output = d;
            }
            FuzzySystem::from_config(&config, "").map_err(|e| FuzzyLoadError::new(file, e.field, e.message))?;
            Ok(Imported {
                config,
                notes: Vec::new(),
            })
        }
    }
}

/// Reads a rule-base file of any of the three formats, chosen by its extension.
pub fn load(path: &Path, options: &ImportOptions) -> Result<Imported, FuzzyLoadError> {
    let file = path.display().to_string();
    let Some(format) = Format::from_path(path) else {
        return Err(FuzzyLoadError::new(
            file,
            "(file)",
            "expected a rule base ending in .toml, .fis or .fll",
        ));
    };
    if format == Format::Toml {
        // through config-file, so that `extends` and line numbers work as for every TOML file
        let mut config = FuzzySystemConfig::load(path)?;
        if let Some(d) = options.default_output {
            config.default_output = d;
        }
        FuzzySystem::from_config(&config, "").map_err(|e| FuzzyLoadError::new(&file, e.field, e.message))?;
        return Ok(Imported {
            config,
            notes: Vec::new(),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|e| FuzzyLoadError::new(&file, "(file)", e.to_string()))?;
    import_str(&text, &file, format, options)
}

/// The rule `text` as both formats write it back: `if v is t and ... then out is t` with
/// lower-case keywords, no parentheses, ` with w` only for a weight other than 1, the
/// antecedents in the order written. The rule must parse.
pub fn canonical_rule(text: &str) -> Result<String, String> {
    let parsed = parse_rule(text)?;
    let clauses: Vec<String> = parsed
        .antecedents
        .iter()
        .map(|c| format!("{} is {}", c.variable, c.term))
        .collect();
    let mut out = format!(
        "if {} then {} is {}",
        clauses.join(" and "),
        parsed.consequent.variable,
        parsed.consequent.term
    );
    if parsed.weight != 1.0 {
        out.push_str(&format!(" with {}", number(parsed.weight)));
    }
    Ok(out)
}

/// `config` as an export and import give it back: every rule in [`canonical_rule`] form, a
/// Sugeno function's zero coefficients dropped and a zero constant of a linear function
/// omitted (the same values: `.fis` and `.fll` write a coefficient for every input). The
/// evaluation is the same, bit for bit.
pub fn canonical(config: &FuzzySystemConfig) -> FuzzySystemConfig {
    let mut c = config.clone();
    for rule in &mut c.rules {
        if let Ok(r) = canonical_rule(rule) {
            *rule = r;
        }
    }
    if c.kind == super::InferenceKind::Sugeno {
        for term in &mut c.output.terms {
            canonical_function(term);
        }
    }
    c
}

/// A Sugeno output term as import builds it from `constant [c]` or `linear [c1 .. cn c0]`.
pub(crate) fn canonical_function(term: &mut TermConfig) {
    if let Some(map) = &mut term.coefficients {
        map.retain(|_, c| !is_positive_zero(*c));
        if map.is_empty() {
            term.coefficients = None;
        }
    }
    match (&term.coefficients, term.constant) {
        (None, None) => term.constant = Some(0.0),
        (Some(_), Some(c)) if is_positive_zero(c) => term.constant = None,
        _ => {}
    }
}

pub(crate) fn is_positive_zero(x: f64) -> bool {
    x == 0.0 && x.is_sign_positive()
}

/// A number as both formats write it: Rust's shortest round-trip form (so that reading it
/// back gives the same bits), `inf` / `-inf` for the open ends of shoulders.
pub(crate) fn number(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{x}")
    }
}

/// Parses one number of a file: decimal, `inf`, `-inf` (any case); NaN is refused.
pub(crate) fn parse_number(token: &str) -> Result<f64, String> {
    let t = token.trim();
    match t.parse::<f64>() {
        Ok(x) if x.is_nan() => Err(format!(
            "`{t}` is not a number (NaN is refused: expected a finite value)"
        )),
        Ok(x) => Ok(x),
        Err(_) => Err(format!("expected a number, found `{t}`")),
    }
}

/// Escapes a free text for one comment line (`\` and line breaks).
pub(crate) fn escape(text: &str) -> String {
    text.replace('\\', "\\\\").replace('\n', "\\n").replace('\r', "\\r")
}

/// The inverse of [`escape`].
pub(crate) fn unescape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('r') => out.push('\r'),
                Some(other) => out.push(other),
                None => out.push('\\'),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// The metadata of one `testbench: key = value` comment (the text after the comment mark),
/// or `None` for an ordinary comment.
pub(crate) fn metadata(comment: &str) -> Option<(&str, &str)> {
    let rest = comment.trim().strip_prefix(META)?;
    let (key, value) = rest.split_once('=')?;
    Some((key.trim(), value.trim()))
}

/// Where each element of an imported config came from, so that the engine's validation
/// errors (`rules[3]: unknown term ...`) name the file's line.
#[derive(Debug, Default)]
pub(crate) struct LineMap {
    entries: Vec<(String, usize)>,
    last_line: usize,
}

impl LineMap {
    pub(crate) fn new(last_line: usize) -> Self {
        Self {
            entries: Vec::new(),
            last_line,
        }
    }

    pub(crate) fn insert(&mut self, field: impl Into<String>, line: usize) {
        self.entries.push((field.into(), line));
    }

    /// The line of the longest recorded prefix of `field`.
    fn line_of(&self, field: &str) -> usize {
        self.entries
            .iter()
            .filter(|(prefix, _)| {
                field == prefix
                    || (field.starts_with(prefix.as_str())
                        && matches!(field.as_bytes().get(prefix.len()), Some(b'.') | Some(b'[')))
            })
            .max_by_key(|(prefix, _)| prefix.len())
            .map_or(self.last_line.max(1), |(_, line)| *line)
    }

    /// Compiles `config`; a refusal names the line that wrote the element.
    pub(crate) fn validate(&self, config: &FuzzySystemConfig, file: &str) -> Result<(), FuzzyLoadError> {
        FuzzySystem::from_config(config, "").map(|_| ()).map_err(|e| {
            FuzzyLoadError::new(
                file,
                format!("line {}", self.line_of(&e.field)),
                format!("{}: {}", e.field, e.message),
            )
        })
    }
}

/// `<file>: line N: <message>`.
pub(crate) fn at(file: &str, line: usize, message: impl AsRef<str>) -> FuzzyLoadError {
    FuzzyLoadError::new(file, format!("line {line}"), message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_rules_and_numbers() {
        assert_eq!(
            canonical_rule("If (x is a) and (y is b) then (z is c) WITH 0.5").as_deref(),
            Ok("if x is a and y is b then z is c with 0.5")
        );
        assert_eq!(
            canonical_rule("if x is a then z is c with 1").as_deref(),
            Ok("if x is a then z is c")
        );
        for x in [
            0.1,
            -0.4,
            0.1875,
            1.0,
            -0.0,
            1e-300,
            123456.789,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let back = parse_number(&number(x)).expect("parses");
            assert_eq!(back.to_bits(), x.to_bits(), "{x}");
        }
        assert!(parse_number("NaN").is_err());
        assert!(parse_number("nan").is_err());
        assert!(parse_number("1,5").is_err());
        assert_eq!(unescape(&escape("a\\b\nc")), "a\\b\nc");
    }
}
