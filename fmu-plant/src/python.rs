//! FMUs written in Python (pythonfmu): their binary embeds a Python interpreter but does not
//! link libpython; it leaves the Python C API (`_Py_NoneStruct`, ...) for the process to
//! provide. A process that is not Python itself gets `undefined symbol: _Py_NoneStruct` on
//! `dlopen`. The plant therefore asks the configured interpreter (`[plant] python`) where its
//! libpython, standard library and packages are, loads that libpython with global symbols
//! before the FMU's binary, and points the embedded interpreter at the same installation
//! (`PYTHONHOME`, `PYTHONPATH`), so the FMU finds the `pythonfmu` package it was built with.

use crate::FmuError;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const FIELD: &str = "plant.python";

/// Where an interpreter's parts are.
#[derive(Debug, Clone, PartialEq)]
pub struct PythonInstallation {
    /// The shared libpython.
    pub libpython: PathBuf,
    /// `sys.base_prefix`: the standard library's installation (`PYTHONHOME`).
    pub home: PathBuf,
    /// `sys.path` without the standard library's own entries (`PYTHONPATH`): the
    /// virtual environment's site-packages and anything else it adds.
    pub path: Vec<PathBuf>,
}

const QUERY: &str = r#"
import sys, sysconfig, os
libdir = sysconfig.get_config_var('LIBDIR') or ''
names = [sysconfig.get_config_var('INSTSONAME'), sysconfig.get_config_var('LDLIBRARY')]
lib = next((os.path.join(libdir, n) for n in names if n and n.endswith(('.so', '.so.1.0', '.so.1')) and os.path.exists(os.path.join(libdir, n))), '')
print(lib)
print(sys.base_prefix)
std = {os.path.realpath(p) for p in (sysconfig.get_path('stdlib'), sysconfig.get_path('platstdlib'))}
for p in sys.path:
    if p and os.path.realpath(p) not in std and not p.endswith('.zip') and 'lib-dynload' not in p:
        print(p)
"#;

/// Asks `python` where its libpython, home and packages are.
pub fn locate(python: &Path) -> Result<PythonInstallation, FmuError> {
    let shown = python.display();
    let out = Command::new(python)
        .args(["-I", "-c", QUERY])
        .output()
        .map_err(|e| FmuError::new(FIELD, format!("{shown}: cannot run the Python interpreter: {e}")))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(FmuError::new(
            FIELD,
            format!("{shown}: the interpreter failed: {}", err.lines().last().unwrap_or("")),
        ));
    }
    // `-I` ignores the caller's PYTHONPATH and user site; a venv's interpreter still adds
    // its own site-packages (pyvenv.cfg), which is what the FMU needs.
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let libpython = lines.next().unwrap_or("").trim();
    if libpython.is_empty() {
        return Err(FmuError::new(
            FIELD,
            format!("{shown}: expected an interpreter built with a shared libpython (Py_ENABLE_SHARED), found none"),
        ));
    }
    let home = lines.next().unwrap_or("").trim();
    Ok(PythonInstallation {
        libpython: PathBuf::from(libpython),
        home: PathBuf::from(home),
        path: lines.map(PathBuf::from).collect(),
    })
}

static LOADED: OnceLock<Result<PythonInstallation, String>> = OnceLock::new();

/// Makes the process ready to load pythonfmu FMUs: loads `python`'s libpython with global
/// symbols (once per process; later calls must name the same installation) and sets
/// `PYTHONHOME` and `PYTHONPATH` for the interpreter the FMU starts.
///
/// Called while the plant is built, before the loop's threads start (plant-rt and
/// `testbench simulate` build their rig first); the environment is written only here.
pub fn prepare(python: &Path) -> Result<(), FmuError> {
    let loaded = LOADED.get_or_init(|| {
        let inst = locate(python).map_err(|e| e.message)?;
        // SAFETY: RTLD_GLOBAL loading of a shared library with no initializers that race;
        // the handle is leaked on purpose: the FMU's binary needs its symbols until exit.
        let lib =
            unsafe { libloading::os::unix::Library::open(Some(&inst.libpython), libc::RTLD_NOW | libc::RTLD_GLOBAL) }
                .map_err(|e| {
                format!(
                    "{}: cannot load libpython with global symbols: {e}",
                    inst.libpython.display()
                )
            })?;
        std::mem::forget(lib);
        let joined = std::env::join_paths(&inst.path).map_err(|e| format!("cannot join sys.path: {e}"))?;
        // SAFETY: see above: the rig is built before any other thread of the process runs or
        // reads the environment.
        unsafe {
            std::env::set_var("PYTHONHOME", &inst.home);
            std::env::set_var("PYTHONPATH", joined);
        }
        Ok(inst)
    });
    match loaded {
        Ok(_) => Ok(()),
        Err(message) => Err(FmuError::new(FIELD, message.clone())),
    }
}

/// True if the FMU was written with pythonfmu (its `generationTool`).
pub fn is_pythonfmu(generation_tool: Option<&str>) -> bool {
    generation_tool.is_some_and(|t| t.to_ascii_lowercase().contains("pythonfmu"))
}
