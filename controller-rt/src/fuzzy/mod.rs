//! A fuzzy inference engine: Mamdani and Sugeno rule bases written in linguistic form in TOML,
//! compiled at load and evaluated without allocation.
//!
//! - [`config`]: the serde schema ([`FuzzySystemConfig`]).
//! - [`membership`]: triangle, trapezoid, open shoulders, Gaussian, generalized bell.
//! - [`centroid`]: exact centroid of piecewise-linear aggregates, grid centroid and its bound.
//! - [`exchange`], [`fis`], [`fll`]: rule bases as MATLAB `.fis` and fuzzylite `.fll` files
//!   (export, import, and loading a rule base of any of the three formats by its extension).
//! - [`FuzzySystem`]: the compiled system; [`FuzzySystem::evaluate`] writes every rule's firing
//!   strength into a caller-provided slice and returns the crisp output.
//!
//! ```
//! use controller_rt::fuzzy::FuzzySystem;
//! let text = r#"
//! kind = "mamdani"
//! default_output = 0.0
//! rules = ["if e is neg then u is push", "if e is pos then u is pull"]
//! [[inputs]]
//! name = "e"
//! universe = [-1.0, 1.0]
//! terms = [{ name = "neg", left_shoulder = [-1.0, 1.0] }, { name = "pos", right_shoulder = [-1.0, 1.0] }]
//! [output]
//! name = "u"
//! universe = [-1.0, 1.0]
//! terms = [{ name = "pull", triangle = [-1.0, -1.0, 0.0] }, { name = "push", triangle = [0.0, 1.0, 1.0] }]
//! "#;
//! let system = FuzzySystem::from_toml_str(text, "example.toml").expect("valid");
//! let mut firing = vec![0.0; system.rule_count()];
//! let u = system.evaluate(&[-1.0], &mut firing);
//! assert_eq!(firing, [1.0, 0.0]);
//! assert!((u - 2.0 / 3.0).abs() < 1e-12); // centroid of the triangle [0, 1, 1]
//! ```
//!
//! Boundary behaviour: inputs with terms are clamped to their universe; a NaN or infinite
//! input, wrong slice lengths, or no rule firing give the configured `default_output` (see
//! [`EvaluationStatus`]). Nothing panics on any input value.

pub mod centroid;
pub mod config;
pub mod exchange;
pub mod fis;
pub mod fll;
pub mod membership;
mod rule;
mod system;

use std::path::Path;

pub use config::{AndOperator, FuzzySystemConfig, InferenceKind, SugenoAggregation, TermConfig};
pub use exchange::{Format, ImportOptions, Imported};
pub use membership::MembershipFunction;
pub use system::{Evaluation, EvaluationStatus, FuzzySystem, MAX_GRID_INTERVALS, MAX_INPUT_TERMS};

/// A config error of a fuzzy system: the field (config path, e.g.
/// `controller.spring_model.inputs[0].terms[2].triangle`) and what was expected.
pub type FuzzyError = config_file::FieldError;

/// An error loading a standalone fuzzy-system file; one line: `<file>: <field>: <message>`,
/// the field a path inside the rule base (`rules[3]`, `inputs[0].terms[2].triangle`), or
/// `line N` for a syntax error.
pub type FuzzyLoadError = config_file::ConfigFileError;

impl FuzzySystemConfig {
    /// Parses config text (no semantic validation; [`FuzzySystem::from_config`] does that);
    /// `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, FuzzyLoadError> {
        config_file::parse_toml(text, file)
    }

    /// Reads and parses a config file.
    pub fn load(path: &Path) -> Result<Self, FuzzyLoadError> {
        config_file::load_toml(path)
    }
}

impl FuzzySystem {
    /// Parses and compiles a standalone fuzzy-system TOML text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, FuzzyLoadError> {
        let config = FuzzySystemConfig::from_toml_str(text, file)?;
        Self::from_config(&config, "").map_err(|e| FuzzyLoadError::new(file, e.field, e.message))
    }

    /// Reads, parses and compiles a standalone fuzzy-system TOML file, e.g.
    /// `configs/qrc/spring_model.toml`.
    pub fn load(path: &Path) -> Result<Self, FuzzyLoadError> {
        let file = path.display().to_string();
        let config = FuzzySystemConfig::load(path)?;
        Self::from_config(&config, "").map_err(|e| FuzzyLoadError::new(file, e.field, e.message))
    }
}

/// What the engine's unit tests share.
#[cfg(test)]
pub(crate) mod test_support {
    /// A xorshift generator of uniform numbers in [0, 1), reproducible from `seed`.
    pub(crate) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
