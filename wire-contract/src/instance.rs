//! Per-instance iceoryx2 configuration: every testbench instance gets its own shared-memory
//! prefix and root path, so two testbenches (or parallel tests) never see each other.

use crate::services::{InstanceNameError, validate_instance};
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

/// Shared-memory file prefix of an instance (`/dev/shm/<prefix>...`).
pub fn shm_prefix(instance: &str) -> String {
    format!("acchil_{instance}_")
}

/// Root path of an instance's iceoryx2 bookkeeping files.
pub fn root_path(instance: &str) -> String {
    format!("/tmp/acc-hil/{instance}/")
}

/// Errors building an instance's iceoryx2 config.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceError {
    /// The instance name is not usable.
    #[error(transparent)]
    Name(#[from] InstanceNameError),
    /// iceoryx2 refused the prefix or path.
    #[error("iceoryx2 refused {what} {value:?}")]
    Refused {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: String,
    },
}

/// The iceoryx2 config of an instance: default settings with the instance's prefix and root.
pub fn iceoryx_config(instance: &str) -> Result<Config, InstanceError> {
    validate_instance(instance)?;
    let mut config = Config::default();
    let prefix = shm_prefix(instance);
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|_| InstanceError::Refused {
        what: "prefix",
        value: prefix.clone(),
    })?;
    let root = root_path(instance);
    let path = Path::new(root.as_bytes()).map_err(|_| InstanceError::Refused {
        what: "root path",
        value: root.clone(),
    })?;
    config.global.set_root_path(&path);
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instances_get_distinct_prefixes_and_roots() {
        let a = iceoryx_config("bench_a").expect("valid");
        let b = iceoryx_config("bench_b").expect("valid");
        assert_ne!(a.global.prefix, b.global.prefix);
        assert_ne!(a.global.root_path(), b.global.root_path());
        assert!(iceoryx_config("bad/name").is_err());
    }
}
