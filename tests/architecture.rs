//! The layering of docs/architecture.md, checked on the real dependency graph: every crate
//! depends only on the layers below it, and the domain crates (the math: config files, LTI,
//! plant, controllers) have no IPC, no OS bindings and no recorder in their normal
//! dependency tree (`cargo tree -e normal`), so they build and test anywhere and a plant or
//! controller can never reach the wire by accident.

use std::collections::BTreeSet;
use std::process::Command;

/// The normal (non-dev, non-build) dependencies of `package`, transitively, by name.
fn normal_tree(package: &str) -> BTreeSet<String> {
    let out = Command::new(env!("CARGO"))
        .args([
            "tree", "-e", "normal", "--prefix", "none", "--format", "{p}", "-p", package,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != package)
        .map(str::to_string)
        .collect()
}

/// The crates of this workspace, lowest layer first, with the workspace crates each may
/// depend on (the layers below it).
const LAYERS: &[(&str, &[&str])] = &[
    ("config-file", &[]),
    ("lti", &[]),
    ("plant-rt", &["config-file", "lti"]),
    ("controller-rt", &["config-file", "lti", "plant-rt"]),
    ("wire-contract", &[]),
    // Plant adapters: a plant behind plant-rt's `Rig` (an FMU) or packed for other tools.
    ("fmu-plant", &["config-file", "lti", "plant-rt"]),
    ("benchmark-fmu", &["config-file", "lti", "plant-rt"]),
    (
        "hil-runtime",
        &[
            "config-file",
            "lti",
            "plant-rt",
            "controller-rt",
            "wire-contract",
            "fmu-plant",
        ],
    ),
    ("monitor", &["config-file", "wire-contract"]),
    ("wire-bridge", &["config-file", "wire-contract"]),
];

const WORKSPACE: &[&str] = &[
    "config-file",
    "lti",
    "plant-rt",
    "controller-rt",
    "wire-contract",
    "fmu-plant",
    "benchmark-fmu",
    "hil-runtime",
    "monitor",
    "wire-bridge",
    "testbench",
];

#[test]
fn every_crate_depends_only_on_the_layers_below_it() {
    for (package, allowed) in LAYERS {
        let tree = normal_tree(package);
        for dep in tree.iter().filter(|d| WORKSPACE.contains(&d.as_str())) {
            assert!(
                allowed.contains(&dep.as_str()),
                "{package} depends on {dep}, which is not below it (docs/architecture.md)"
            );
        }
    }
}

#[test]
fn the_domain_crates_have_no_ipc_no_os_bindings_and_no_recorder() {
    for package in ["config-file", "lti", "plant-rt", "controller-rt"] {
        let tree = normal_tree(package);
        for forbidden in ["iceoryx2", "libc", "rerun", "signal-hook", "getrandom"] {
            assert!(
                !tree.contains(forbidden),
                "{package} has {forbidden} in its normal dependency tree: the domain crates hold no IPC, OS or recording code"
            );
        }
    }
}

#[test]
fn the_monitor_needs_no_plant_and_no_controller() {
    let tree = normal_tree("monitor");
    for forbidden in ["plant-rt", "controller-rt", "hil-runtime"] {
        assert!(
            !tree.contains(forbidden),
            "monitor depends on {forbidden}: it must learn everything from the wire"
        );
    }
}

#[test]
fn the_bridge_needs_no_plant_no_controller_and_no_recorder() {
    let tree = normal_tree("wire-bridge");
    for forbidden in ["plant-rt", "controller-rt", "hil-runtime", "monitor", "rerun"] {
        assert!(
            !tree.contains(forbidden),
            "wire-bridge depends on {forbidden}: it carries bytes of the wire contract, nothing else"
        );
    }
}
