//! The testbench's processes in integration tests: instance names, scratch folders, config
//! variants, plant-rt / controller-rt / `testbench` commands, waiting with a limit, and the
//! check that a run left no shared memory behind.
//!
//! Include it with `#[path = "support/processes.rs"] mod processes;`. The command builders
//! return a [`Command`] with the arguments every caller needs and stdout discarded; add the
//! rest (`--out`, `--mode`, `--await-recorder`, ...) and spawn it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A path of the repository.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Tests that spin on the machine's cores (timing-sensitive or mixed runs) take this lock to
/// run one at a time within their test binary; a panicked holder does not poison it.
pub fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// An instance name of its own for a test, `<prefix>_<test>_<pid>`: the prefix names the
/// test binary, so that parallel test binaries and parallel tests never share services.
pub fn instance(prefix: &str, test: &str) -> String {
    format!("{prefix}_{test}_{}", std::process::id())
}

/// `dir`, emptied (or created).
pub fn fresh_dir(dir: PathBuf) -> PathBuf {
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("creating {}: {e}", dir.display()));
    dir
}

/// An empty folder of the temp dir for a test, `<name>-<pid>`.
pub fn scratch(name: &str) -> PathBuf {
    fresh_dir(std::env::temp_dir().join(format!("{name}-{}", std::process::id())))
}

/// `dir/config.toml`: the repository config `base`, resolved and with absolute rule-base paths
/// ([`config_file::standalone_text`]), with each `(from, to)` replaced (every `from` must
/// occur) and `append` added at the end.
pub fn config_variant(base: &str, dir: &Path, replace: &[(&str, &str)], append: &str) -> PathBuf {
    let mut text = config_file::standalone_text(&repo(base)).unwrap_or_else(|e| panic!("{base}: {e}"));
    for (a, b) in replace {
        assert!(text.contains(a), "{a} in {base}");
        text = text.replace(a, b);
    }
    text.push_str(append);
    let p = dir.join("config.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

/// A JSON file, parsed; panics naming the file.
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A text file, or "" if it cannot be read (logs of processes that may not have written one).
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// `testbench simulate CONFIG --out OUT` (the in-process run), which must succeed.
pub fn simulate(config: &Path, out: &Path) {
    let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(config)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .status()
        .expect("testbench simulate runs");
    assert!(st.success(), "testbench simulate {}: {st}", config.display());
}

/// `testbench run CONFIG --instance INST --out OUT`.
pub fn testbench_run(config: &Path, inst: &str, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_testbench"));
    c.arg("run")
        .arg(config)
        .args(["--instance", inst, "--out"])
        .arg(out)
        .stdout(Stdio::null());
    c
}

/// `plant-rt --instance INST --config CONFIG`.
pub fn plant_rt(inst: &str, config: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plant-rt"));
    c.args(["--instance", inst, "--config"])
        .arg(config)
        .stdout(Stdio::null());
    c
}

/// `controller-rt --instance INST --config CONFIG`.
pub fn controller_rt(inst: &str, config: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_controller-rt"));
    c.args(["--instance", inst, "--config"])
        .arg(config)
        .stdout(Stdio::null());
    c
}

/// Waits for a child up to `limit`; kills it and panics after that.
pub fn wait(child: &mut Child, what: &str, limit: Duration) -> ExitStatus {
    let until = Instant::now() + limit;
    loop {
        if let Some(st) = child.try_wait().expect("try_wait") {
            return st;
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Panics if the instance left shared memory in /dev/shm or its folder under /tmp/acc-hil.
pub fn no_leftovers(inst: &str) {
    let prefix = wire_contract::instance::shm_prefix(inst);
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .expect("/dev/shm")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "leftovers of {inst}: {left:?}");
    let root = wire_contract::instance::root_path(inst);
    assert!(!Path::new(&root).exists(), "leftover {root}");
}

/// CLOCK_MONOTONIC now, ns: the clock of every timestamp on the wire.
#[allow(unused_imports)]
pub use wire_contract::clock::monotonic_ns;

/// Waits until a live node named `name` runs on the instance; panics after `limit`.
pub fn wait_for_node(instance: &str, name: &str, limit: Duration) {
    use wire_contract::ports::{self, PeerStatus};
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if let Ok(config) = wire_contract::instance::iceoryx_config(instance)
            && matches!(ports::peer_status(&config, name), Ok(PeerStatus::Alive))
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no live {name} node on {instance} within {limit:?}");
}

/// Waits until the plant of `inst` has published the timing of step `step` or a later one:
/// the plant is stepping, whatever the machine's load made of its start. Reads the `timing`
/// stream on a node of its own (dropped on return), made once the plant's node is alive: a
/// launcher starting up removes the instance's shared memory while no peer of a role runs.
/// Panics after `limit`.
pub fn wait_for_step(inst: &str, step: u64, limit: Duration) {
    use wire_contract::{StepTiming, Stream, ports};
    let until = Instant::now() + limit;
    wait_for_node(inst, ports::NODE_PLANT, limit);
    let node = ports::create_node(inst, "test_probe").expect("probe node");
    let service = ports::open_stream::<StepTiming>(&node, inst, Stream::Timing).expect("timing service");
    let sub = ports::subscriber(&service, inst, Stream::Timing, 16).expect("timing subscriber");
    loop {
        while let Ok(Some(s)) = sub.receive() {
            if s.payload().sequence >= step {
                return;
            }
        }
        assert!(
            Instant::now() < until,
            "{inst}: the plant did not reach step {step} within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}
