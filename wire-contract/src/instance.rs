//! Per-instance iceoryx2 configuration: every testbench instance gets its own shared-memory
//! prefix and root path, so two testbenches (or parallel tests) never see each other.
//!
//! Both are derived from the instance's [`instance_key`], a fixed-length hash of its name,
//! not from the name itself: an iceoryx2 event listener binds a Unix datagram socket at
//! `<root path><prefix><listener id>.event`, and a socket path has at most 108 bytes
//! (`sun_path`). With the name in both the root path and the prefix, names over 20 characters
//! could fail to listen (`ResourceCreationFailed`), and names over about 50 overran iceoryx2's
//! 255-byte path limit on zero-copy connections; with the key the socket path has at most
//! [`MAX_EVENT_SOCKET_PATH`] bytes for every name. Service names keep the full name.

use crate::services::{InstanceNameError, validate_instance};
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

/// Hex digits of an [`instance_key`].
pub const KEY_LEN: usize = 16;

/// FNV-1a, 64 bits (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`).
fn fnv1a_64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The key of an instance in file names: the 64-bit FNV-1a hash of the name's bytes as
/// [`KEY_LEN`] lowercase hex digits, zero-padded (`demo`: `a5e41b674276d396`). Stable by
/// contract: every peer computes it from the name alone (docs/wire-contract.md). FNV-1a is
/// written here rather than taken from a crate: it is a few lines that a peer in any language
/// reproduces without a library, and 64 bits keep accidental collisions between the instances
/// of one machine out of reach (it is no defence against names chosen to collide).
pub fn instance_key(instance: &str) -> String {
    format!("{:016x}", fnv1a_64(instance.as_bytes()))
}

/// Whether `s` has the form of an [`instance_key`].
fn is_key(s: &str) -> bool {
    s.len() == KEY_LEN && s.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

/// Shared-memory file prefix of a key: `acchil_<key>.`.
fn key_prefix(key: &str) -> String {
    format!("acchil_{key}.")
}

/// Root path of a key: `/tmp/acc-hil/<key>/`.
fn key_root(key: &str) -> String {
    format!("{ROOT_DIR}/{key}/")
}

/// Shared-memory file prefix of an instance (`/dev/shm/<prefix>...`): `acchil_<key>.` with
/// the instance's [`instance_key`]. Keys have a fixed length, so no instance's prefix is a
/// prefix of another's.
pub fn shm_prefix(instance: &str) -> String {
    key_prefix(&instance_key(instance))
}

/// Longest Unix socket path iceoryx2 binds for an event listener of any instance:
/// `/tmp/acc-hil/<key>/` (30 bytes), `acchil_<key>.` (24), the listener id (a `u128` in
/// decimal, at most 39 digits) and `.event` (6). The limit is 108 (`sun_path`).
pub const MAX_EVENT_SOCKET_PATH: usize = (ROOT_DIR.len() + 2 + KEY_LEN) + (8 + KEY_LEN) + 39 + 6;

/// Bytes of a Unix socket path on Linux (`sun_path`), the limit iceoryx2 checks.
const SUN_PATH_LEN: usize = 108;
// Every instance name fits, with a margin (the listener id's width or iceoryx2's suffix may grow).
const _: () = assert!(MAX_EVENT_SOCKET_PATH + 8 <= SUN_PATH_LEN);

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
    Ok(remove_key_leftovers(&instance_key(instance)))
}

fn remove_key_leftovers(key: &str) -> Leftovers {
    let prefix = key_prefix(key);
    let mut out = Leftovers::default();
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for entry in entries.flatten() {
            let name = entry.file_name();
            if name.to_string_lossy().starts_with(&prefix) && std::fs::remove_file(entry.path()).is_ok() {
                out.shm_files += 1;
            }
        }
    }
    let root = key_root(key);
    if std::path::Path::new(&root).exists() {
        out.root_removed = std::fs::remove_dir_all(&root).is_ok();
    }
    out
}

/// The [`instance_key`]s of the instances that have files in [`SHM_DIR`] or under
/// [`ROOT_DIR`] (the names themselves are not on disk).
pub fn instance_keys_on_disk() -> Vec<String> {
    let mut keys: Vec<String> = Vec::new();
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if let Some(rest) = n.strip_prefix("acchil_")
                && let Some((key, _)) = rest.split_once('.')
                && is_key(key)
            {
                keys.push(key.to_string());
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(ROOT_DIR) {
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if is_key(&n) {
                keys.push(n);
            }
        }
    }
    keys.sort();
    keys.dedup();
    keys
}

/// Youngest modification time of a key's files, if it has any.
fn newest_file_age(key: &str) -> Option<std::time::Duration> {
    let prefix = key_prefix(key);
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
    see(std::fs::metadata(key_root(key)));
    newest.map(|t| t.elapsed().unwrap_or_default())
}

/// Removes the leftovers of crashed runs of instances other than `except`: every instance
/// whose files are all older than `min_age` and that has no live iceoryx2 node (its processes
/// died without cleaning up, e.g. after a SIGKILL of everything). Instances with a live node,
/// or with fresh files (a run starting right now), are left alone. Returns the
/// [`instance_key`]s of the instances removed.
pub fn remove_stale_instances(min_age: std::time::Duration, except: &str) -> Vec<String> {
    let except = instance_key(except);
    let mut removed = Vec::new();
    for key in instance_keys_on_disk() {
        if key == except || newest_file_age(&key).is_some_and(|age| age < min_age) {
            continue;
        }
        let Ok(config) = key_config(&key) else { continue };
        let mut alive = false;
        let listed = iceoryx2::node::Node::<iceoryx2::service::ipc::Service>::list(&config, |state| {
            if matches!(state, iceoryx2::node::NodeState::Alive(_)) {
                alive = true;
            }
            iceoryx2::prelude::CallbackProgression::Continue
        });
        if listed.is_ok() && !alive {
            remove_key_leftovers(&key);
            removed.push(key);
        }
    }
    removed
}

/// Folder of the instances' root paths.
pub const ROOT_DIR: &str = "/tmp/acc-hil";

/// Root path of an instance's iceoryx2 bookkeeping files (and event sockets):
/// `/tmp/acc-hil/<key>/` with the instance's [`instance_key`].
pub fn root_path(instance: &str) -> String {
    key_root(&instance_key(instance))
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
    key_config(&instance_key(instance))
}

fn key_config(key: &str) -> Result<Config, InstanceError> {
    let mut config = Config::default();
    let prefix = key_prefix(key);
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|_| InstanceError::Refused {
        what: "prefix",
        value: prefix.clone(),
    })?;
    let root = key_root(key);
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

    #[test]
    fn the_key_is_fnv1a_64_in_hex() {
        // Test vectors of FNV-1a 64 (Fowler, Noll, Vo), then the document's examples.
        assert_eq!(instance_key(""), "cbf29ce484222325");
        assert_eq!(instance_key("a"), "af63dc4c8601ec8c");
        assert_eq!(instance_key("foobar"), "85944171f73967e8");
        assert_eq!(instance_key("demo"), "a5e41b674276d396");
        assert_eq!(shm_prefix("demo"), "acchil_a5e41b674276d396.");
        assert_eq!(root_path("demo"), "/tmp/acc-hil/a5e41b674276d396/");
        for name in ["", "a", "demo", &"x".repeat(64)] {
            assert!(is_key(&instance_key(name)), "{name}");
        }
    }

    #[test]
    fn an_instance_on_disk_is_found_by_its_key_and_removed() {
        let inst = format!("unit_keys_on_disk_{}", std::process::id());
        let key = instance_key(&inst);
        let node = crate::ports::create_node(&inst, crate::ports::NODE_MONITOR).expect("node");
        assert!(std::path::Path::new(&root_path(&inst)).is_dir());
        drop(node);
        // iceoryx2 keeps the global management segment of the prefix after the node is gone.
        assert!(instance_keys_on_disk().contains(&key), "{key} not found");
        let removed = remove_leftovers(&inst).expect("valid name");
        assert!(removed.shm_files > 0 && removed.root_removed, "{removed:?}");
        assert!(!instance_keys_on_disk().contains(&key));
    }

    #[test]
    fn the_document_states_the_rule_of_the_code() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/wire-contract.md");
        let text = std::fs::read_to_string(path).expect("docs/wire-contract.md exists");
        // Compared with every run of whitespace as one space: rewrapping the prose is fine.
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        for row in [
            format!("| `global.prefix` | `acchil_<key>.` | `{}` |", shm_prefix("demo")),
            format!(
                "| `global.root_path` | `/tmp/acc-hil/<key>/` | `{}` |",
                root_path("demo")
            ),
            format!(
                "`run_12345_1700000000` gives `{}`",
                instance_key("run_12345_1700000000")
            ),
            format!("at most 30 + 24 + 39 + 6 = {MAX_EVENT_SOCKET_PATH} bytes"),
            format!(
                "`{}`",
                root_path("demo") + &shm_prefix("demo") + "316913065534996674879644764110.event"
            ),
        ] {
            assert!(text.contains(&row), "docs/wire-contract.md lacks {row:?}");
        }
    }

    #[test]
    fn an_event_socket_path_fits_sun_path_for_the_longest_name() {
        let config = iceoryx_config(&"z".repeat(64)).expect("64 characters are valid");
        let g = &config.global;
        // iceoryx2 0.10: `path_hint` (the root path) + prefix + listener id + suffix.
        let worst = g.root_path().len()
            + g.prefix.len()
            + u128::MAX.to_string().len()
            + g.service.event_connection_suffix.len();
        assert_eq!(worst, MAX_EVENT_SOCKET_PATH);
        assert_eq!(g.root_path().len(), ROOT_DIR.len() + 2 + KEY_LEN);
        // The longest other path: a zero-copy connection, `<root><prefix><service hash, 40 hex
        // digits>_<sender id>_<receiver id>.connection`, within iceoryx2's 255 bytes.
        let id = u128::MAX.to_string().len();
        let connection =
            g.root_path().len() + g.prefix.len() + 40 + 1 + id + 1 + id + g.service.connection_suffix.len();
        assert_eq!(connection, 185);
        assert!(connection <= 255);
    }
}
