//! Per-instance iceoryx2 configuration: every testbench instance gets its own shared-memory
//! prefix and root path, so two testbenches (or parallel tests) never see each other.

use crate::services::{InstanceNameError, validate_instance};
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

/// Shared-memory file prefix of an instance (`/dev/shm/<prefix>...`): `acchil_<instance>.`.
/// The `.` cannot occur in an instance name, so no instance's prefix is a prefix of another's.
pub fn shm_prefix(instance: &str) -> String {
    format!("acchil_{instance}.")
}

/// Where iceoryx2 keeps shared-memory files on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// What [`remove_leftovers`] removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Leftovers {
    /// Shared-memory files removed from [`SHM_DIR`].
    pub shm_files: usize,
    /// Whether the root path existed and was removed.
    pub root_removed: bool,
}

/// Removes everything an instance left behind: its shared-memory files (iceoryx2 keeps one
/// small global management segment per prefix even after every node exited cleanly, and a
/// killed process leaves more) and its root path. Call it only when no process of the
/// instance runs any more.
pub fn remove_leftovers(instance: &str) -> Result<Leftovers, InstanceError> {
    validate_instance(instance)?;
    let prefix = shm_prefix(instance);
    let mut out = Leftovers::default();
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for entry in entries.flatten() {
            let name = entry.file_name();
            if name.to_string_lossy().starts_with(&prefix) && std::fs::remove_file(entry.path()).is_ok() {
                out.shm_files += 1;
            }
        }
    }
    let root = root_path(instance);
    if std::path::Path::new(&root).exists() {
        out.root_removed = std::fs::remove_dir_all(&root).is_ok();
    }
    Ok(out)
}

/// Names of the instances that have files in [`SHM_DIR`] or under `/tmp/acc-hil/`.
pub fn instances_on_disk() -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if let Some(rest) = n.strip_prefix("acchil_")
                && let Some((inst, _)) = rest.split_once('.')
                && validate_instance(inst).is_ok()
            {
                names.push(inst.to_string());
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(ROOT_DIR) {
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if validate_instance(&n).is_ok() {
                names.push(n);
            }
        }
    }
    names.sort();
    names.dedup();
    names
}

/// Youngest modification time of an instance's files, if it has any.
fn newest_file_age(instance: &str) -> Option<std::time::Duration> {
    let prefix = shm_prefix(instance);
    let mut newest: Option<std::time::SystemTime> = None;
    let mut see = |m: std::io::Result<std::fs::Metadata>| {
        if let Ok(t) = m.and_then(|m| m.modified()) {
            newest = Some(newest.map_or(t, |n| n.max(t)));
        }
    };
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                see(e.metadata());
            }
        }
    }
    see(std::fs::metadata(root_path(instance)));
    newest.map(|t| t.elapsed().unwrap_or_default())
}

/// Removes the leftovers of crashed runs of *other* instances: every instance whose files are
/// all older than `min_age` and that has no live iceoryx2 node (its processes died without
/// cleaning up, e.g. after a SIGKILL of everything). Instances with a live node, or with
/// fresh files (a run starting right now), are left alone. Returns the instances removed.
pub fn remove_stale_instances(min_age: std::time::Duration, except: &str) -> Vec<String> {
    let mut removed = Vec::new();
    for inst in instances_on_disk() {
        if inst == except || newest_file_age(&inst).is_some_and(|age| age < min_age) {
            continue;
        }
        let Ok(config) = iceoryx_config(&inst) else { continue };
        let mut alive = false;
        let listed = iceoryx2::node::Node::<iceoryx2::service::ipc::Service>::list(&config, |state| {
            if matches!(state, iceoryx2::node::NodeState::Alive(_)) {
                alive = true;
            }
            iceoryx2::prelude::CallbackProgression::Continue
        });
        if listed.is_ok() && !alive && remove_leftovers(&inst).is_ok() {
            removed.push(inst);
        }
    }
    removed
}

/// Folder of the instances' root paths.
pub const ROOT_DIR: &str = "/tmp/acc-hil";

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
