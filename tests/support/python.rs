//! The Python of the integration tests: a venv at `target/pyenv` with the pinned packages of
//! `tests/support/requirements.txt`, created on first use.
//!
//! Include it with `#[path = "support/python.rs"] mod python;` and call [`python`]. Parallel
//! tests (and parallel test binaries) serialize on an exclusive lock of `target/pyenv.lock`;
//! the venv is (re)installed when the requirements differ from the ones it was built with,
//! so adding a package to requirements.txt is all another test needs. A package whose pins
//! conflict with those gets a venv of its own ([`python_with`]; pyfuzzylite:
//! `requirements-fuzzy.txt`, `target/pyenv-fuzzy`). Needs `python3` (or
//! `$PYTHON3`) with the venv module, and network access to PyPI the first time.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The requirements, compiled in so a changed file rebuilds the tests.
const REQUIREMENTS: &str = include_str!("requirements.txt");

/// The cargo target dir the running test binary lives in.
pub fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    exe.ancestors()
        .find(|p| p.join("CACHEDIR.TAG").is_file())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| {
            // Fall back to <workspace>/target next to Cargo.lock.
            let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
            manifest
                .ancestors()
                .find(|p| p.join("Cargo.lock").is_file())
                .unwrap_or(&manifest)
                .join("target")
        })
}

/// Path of the venv's python, creating or updating the venv first if needed.
pub fn python() -> PathBuf {
    python_with("pyenv", REQUIREMENTS)
}

/// The pinned pyfuzzylite of the fuzzy interchange tests, in a venv of its own
/// (`target/pyenv-fuzzy`): pyfuzzylite 8.0.6 requires numpy < 2, the main venv pins numpy 2
/// for rerun-sdk.
pub const FUZZY_REQUIREMENTS: &str = include_str!("requirements-fuzzy.txt");

/// FMPy and pythonfmu of the FMU plant tests, in a venv of their own (`target/pyenv-fmu`).
pub const FMU_REQUIREMENTS: &str = include_str!("requirements-fmu.txt");
/// The zenoh venv's pinned packages (`eclipse-zenoh`, for the cross-host tests' Python peers).
pub const ZENOH_REQUIREMENTS: &str = include_str!("requirements-zenoh.txt");

/// Python of the venv `target/<name>` with the pinned `requirements`, created or updated
/// first if needed (the same locking and stamp as [`python`]).
pub fn python_with(name: &str, requirements: &str) -> PathBuf {
    let target = target_dir();
    std::fs::create_dir_all(&target).expect("creating the target dir");
    let venv = target.join(name);
    let py = venv.join("bin").join("python");
    let stamp = venv.join(".requirements-installed");

    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(target.join(format!("{name}.lock")))
        .unwrap_or_else(|e| panic!("opening target/{name}.lock: {e}"));
    // Exclusive advisory lock (flock), released when `lock` is dropped, also if we panic.
    lock.lock().expect("locking the venv lock");

    if py.is_file() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(requirements) {
        return py;
    }
    if !py.is_file() {
        let base = std::env::var("PYTHON3").unwrap_or_else(|_| "python3".into());
        run(
            Command::new(&base).arg("-m").arg("venv").arg(&venv),
            "creating the venv",
        );
    }
    let req = venv.join("requirements.txt");
    std::fs::write(&req, requirements).expect("writing requirements.txt");
    run(
        Command::new(&py)
            .args(["-m", "pip", "install", "--disable-pip-version-check", "-q", "-r"])
            .arg(&req),
        "installing the pinned requirements of tests/support",
    );
    std::fs::write(&stamp, requirements).expect("writing the venv stamp");
    py
}

fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{what}: {cmd:?} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `script` with the venv's python and `args`; panics with its output if it fails.
/// Returns stdout.
pub fn run_script(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let py = python();
    let out = Command::new(&py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("starting python");
    assert!(
        out.status.success(),
        "python script failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `rerun rrd verify` of the venv's rerun-sdk (with or without its footer check): the file is
/// one the pinned reader accepts.
pub fn rrd_verify(rrd: &Path, footer: bool) {
    let out = Command::new(python().with_file_name("rerun"))
        .args([
            "rrd",
            "verify",
            "--check-footers",
            if footer { "true" } else { "false" },
        ])
        .arg(rrd)
        .output()
        .expect("rerun rrd verify");
    assert!(
        out.status.success(),
        "rerun rrd verify {}:\n{}\n{}",
        rrd.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
