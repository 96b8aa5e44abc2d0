#![warn(missing_docs)]
//! Reading TOML config files with one-line errors: `<file>: <field>: <what was expected>`.
//!
//! Every loader of the testbench (the launcher's run config, the sections plant-rt and
//! controller-rt read, the monitor, the fuzzy rule bases) goes through [`parse_toml`] or
//! [`load_toml`], so they all name a bad field the same way: the dotted serde path
//! (`plant.m1_kg`, `inputs[0].terms[2].triangle`) and the line it is on, `line N` for a
//! syntax error, `(top level)` for the whole document and `(file)` for a file that cannot be
//! read.
//!
//! A file can be made of base files plus its own overrides: a top-level
//! `extends = ["../scenarios/scenario1.toml", ...]` ([`resolve`], docs/configs.md). Both
//! loaders resolve it; [`resolved_text`] gives the merged document as text. An error in a
//! value a base wrote names the base and its line, `plant.m1_kg (in configs/base.toml line
//! 9)`; a base that cannot be used is named by the `extends` entry that leads to it,
//! `extends[1] (line 2): cannot read configs/controllers/x.toml: ...`.

mod resolve;

pub use resolve::{EXTENDS, Resolved, resolve, resolve_str};
use serde::de::DeserializeOwned;
use std::ops::Range;
use std::path::Path;

/// A config value that cannot be used: the dotted field (`plant.m1_kg`,
/// `controller.spring_model.inputs[0].terms[2]`) and what was expected, on one line. The one
/// error type of every check of a config value, in every crate (plant, controllers, fuzzy
/// engine, `[realtime]`, faults); [`FieldError::in_file`] names the file it came from.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct FieldError {
    /// Dotted config path.
    pub field: String,
    /// What was expected.
    pub message: String,
}

impl FieldError {
    /// An error at `field`; the message is folded onto one line.
    pub fn new(field: impl Into<String>, message: impl AsRef<str>) -> Self {
        Self {
            field: field.into(),
            message: one_line(message.as_ref()),
        }
    }

    /// The same error, named in `file`.
    pub fn in_file(self, file: impl Into<String>) -> ConfigFileError {
        ConfigFileError {
            file: file.into(),
            field: self.field,
            message: self.message,
        }
    }
}

/// A config file that cannot be used: one line naming the file, the field and what was
/// expected (a [`FieldError`] with its file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {field}: {message}")]
pub struct ConfigFileError {
    /// The file, as given.
    pub file: String,
    /// Dotted field path (with ` (line N)` when the parser knows it), `line N` for a syntax
    /// error, `(top level)` or `(file)`.
    pub field: String,
    /// What was expected.
    pub message: String,
}

impl ConfigFileError {
    /// An error of `file` at `field`; the message is folded onto one line.
    pub fn new(file: impl Into<String>, field: impl Into<String>, message: impl AsRef<str>) -> Self {
        Self {
            file: file.into(),
            field: field.into(),
            message: one_line(message.as_ref()),
        }
    }
}

/// `s` with every run of whitespace (newlines included) replaced by one space.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The 1-based line of a byte offset of `text`: the newlines before it, plus one. Offsets
/// beyond the text count the whole text; never panics.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let before = text.as_bytes().get(..offset).unwrap_or(text.as_bytes());
    before.iter().filter(|&&b| b == b'\n').count() + 1
}

/// `<file>: line N: <message>` for a TOML syntax error at `span` of `text`.
pub(crate) fn syntax_error(text: &str, file: &str, span: Option<Range<usize>>, message: &str) -> ConfigFileError {
    let field = span.map_or_else(
        || "(syntax)".to_string(),
        |s| format!("line {}", line_of(text, s.start)),
    );
    ConfigFileError::new(file, field, message)
}

/// Deserializes TOML text into `T` straight from the parser, whose spans give every error
/// its line.
pub(crate) fn deserialize_text<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigFileError> {
    let line = |span: Option<Range<usize>>| span.map(|s| line_of(text, s.start));
    let de = toml::Deserializer::parse(text).map_err(|e| syntax_error(text, file, e.span(), e.message()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let field = if path == "." || path.is_empty() {
            "(top level)".to_string()
        } else {
            path
        };
        let at = line(inner.span()).map(|l| format!(" (line {l})")).unwrap_or_default();
        ConfigFileError::new(file, format!("{field}{at}"), inner.message())
    })
}

/// Parses TOML text into `T`, its `extends` resolved ([`resolve_str`]); `file` names it in
/// errors and is the path `extends` entries are relative to. Unknown fields are refused
/// where `T`'s types deny them; sections `T` does not declare are ignored.
pub fn parse_toml<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigFileError> {
    resolve_str(text, file)?.deserialize()
}

/// Reads a file and parses it into `T`, its `extends` resolved ([`resolve`]); the file is
/// named as `path.display()`.
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigFileError> {
    resolve(path)?.deserialize()
}

/// The file at `path` with its `extends` resolved, as TOML text ([`Resolved::text`]): what a
/// run folder keeps and a recording holds, so that they show the values that ran, not the
/// names of files that may change.
pub fn resolved_text(path: &Path) -> Result<String, ConfigFileError> {
    resolve(path)?.text()
}

/// [`resolved_text`] with every relative `*_file` path made absolute (joined to the folder of
/// `path`): a whole config that loads the same from any folder, for a copy to be edited
/// elsewhere (the tests' temporary configs).
pub fn standalone_text(path: &Path) -> Result<String, ConfigFileError> {
    let resolved = resolve(path)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let folder =
        std::path::absolute(folder).map_err(|e| ConfigFileError::new(resolved.file(), "(top level)", e.to_string()))?;
    let mut table = toml::Value::Table(resolved.table());
    resolve::rebase_files(&mut table, &folder);
    toml::to_string(&table).map_err(|e| ConfigFileError::new(resolved.file(), "(top level)", e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        a: f64,
        section: Section,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Section {
        b: Vec<u32>,
    }

    #[test]
    fn fields_lines_and_files_are_named_in_one_line() {
        parse_toml::<Doc>("a = 1.0\n[section]\nb = [1]\n", "f.toml").expect("valid");
        let e = parse_toml::<Doc>("a = 1.0\n[section]\nb = [1, -2]\n", "f.toml").expect_err("negative u32");
        assert_eq!(e.file, "f.toml");
        assert_eq!(e.field, "section.b[1] (line 3)", "{e}");
        assert!(!e.to_string().contains('\n'), "{e}");
        let e = parse_toml::<Doc>("a = 1.0\n[section]\nb = [1]\nc = 2\n", "f.toml").expect_err("unknown");
        assert!(e.field.starts_with("section"), "{e}");
        assert!(e.message.contains("unknown field `c`"), "{e}");
        // a syntax error at the start of a line is on that line, not the one before
        let e = parse_toml::<Doc>("a = 1.0\n= 2\n", "f.toml").expect_err("syntax");
        assert_eq!(e.field, "line 2", "{e}");
        let e = parse_toml::<Doc>("[section]\nb = []\n", "f.toml").expect_err("missing a");
        assert_eq!(e.field, "(top level) (line 1)", "{e}");
        let e = load_toml::<Doc>(Path::new("/nonexistent/f.toml")).expect_err("missing file");
        assert_eq!((e.file.as_str(), e.field.as_str()), ("/nonexistent/f.toml", "(file)"));
    }

    #[test]
    fn line_of_never_panics() {
        assert_eq!(line_of("", 5), 1);
        assert_eq!(line_of("a\nb", 2), 2);
        assert_eq!(line_of("é\n", 1), 1);
        assert_eq!(line_of("a\n", 99), 2);
    }
}
