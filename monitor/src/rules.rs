//! Rule names from a run config, for the legends of the `controller/rules/<rule base>` series
//! (and their grouping by base, see [`crate::paths::rule_groups`]).
//!
//! The telemetry carries rule firing strengths by index only. The names are the ones the
//! controller itself reports: the config's `[controller]` section is loaded and built with
//! `controller-rt` (rule-base files included) and asked for
//! [`controller_rt::Controller::rule_names`] (`spring/<rule>`, then `behavior/<rule>` for
//! QRC). Linear controllers have none; rules beyond the names get `rule_NN`.

use controller_rt::process::config::ControllerProcessConfig;
use controller_rt::{Controller, ControllerConfig};
use plant_rt::process::config::load_sections;
use std::path::Path;

/// The controller of a run config file, built as controller-rt builds it (QRC rule-base files
/// loaded relative to the config's folder); a one-line error naming the file and field.
pub fn controller_from_config(path: &Path) -> Result<Controller, String> {
    let mut config: ControllerProcessConfig =
        load_sections(path).map_err(|e| format!("{}: {}: {}", e.file, e.field, e.message))?;
    if let ControllerConfig::Qrc(q) = &mut config.controller {
        let base = path.parent().unwrap_or(Path::new("."));
        q.load_rule_bases(base)
            .map_err(|e| format!("{}: {}: {}", path.display(), e.field, e.message))?;
    }
    config
        .controller()
        .map_err(|e| format!("{}: {}: {}", path.display(), e.field, e.message))
}

/// Rule names in telemetry order, from a run config file; a one-line error naming the file
/// and field if the controller cannot be built from it.
pub fn rule_names_from_config(path: &Path) -> Result<Vec<String>, String> {
    Ok(controller_from_config(path)?.rule_names())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configs() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
    }

    #[test]
    fn qrc_rules_are_named_by_the_controller_and_linear_ones_have_none() {
        let names = rule_names_from_config(&configs().join("scenario1_qrc_a_pfi.toml")).expect("QRC config");
        assert!(names.len() > 17, "{names:?}");
        assert!(names[0].starts_with("spring/"), "{names:?}");
        assert!(names.iter().any(|n| n.starts_with("behavior/")), "{names:?}");
        let linear = rule_names_from_config(&configs().join("scenario1_comp1.toml")).expect("Comp1 config");
        assert!(linear.is_empty());
    }

    #[test]
    fn a_missing_file_is_named() {
        let err = rule_names_from_config(Path::new("/nonexistent/x.toml")).expect_err("missing");
        assert!(err.contains("/nonexistent/x.toml"), "{err}");
    }
}
