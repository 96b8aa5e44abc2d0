//! `testbench run` with peers it did not start. `--no-plant` against plant-rt started by the
//! test (standing in for a rig adapter): summary.json's plant side (steps, misses by kind,
//! round trip, controller execution, wake-up error) is built from the `timing` stream, and it
//! agrees with the plant's own report (faults make the miss counts non-trivial); a plant that
//! is up first keeps its shared memory; an instance in use is refused. `--no-controller` with
//! a controller-rt configured for real time joining a lockstep run: it needs the period and
//! the deadline, not the mode, and the run equals the in-process one bit for bit.

#[path = "support/python.rs"]
mod python;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wire_contract::ports::{self, NODE_PLANT, PeerStatus};

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .expect("valid json")
}

fn scratch(test: &str) -> PathBuf {
    let dir = python::target_dir()
        .join("test-output")
        .join(format!("external_{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Waits until a live node named `name` runs on the instance.
fn wait_for_node(instance: &str, name: &str) {
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until {
        if let Ok(config) = wire_contract::instance::iceoryx_config(instance)
            && matches!(ports::peer_status(&config, name), Ok(PeerStatus::Alive))
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no live {name} node on {instance}");
}

#[test]
fn summary_of_a_run_with_an_external_plant_comes_from_the_timing_stream_and_matches_the_plant() {
    let dir = scratch("timing_stream");
    let inst = format!("ext_plant_{}", std::process::id());
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenario1_comp1.toml"))
        .expect("config");
    let cfg = dir.join("config.toml");
    // A dropped answer costs the lockstep timeout: a short one.
    let text = text.replace("duration_s = 60.0", "duration_s = 2.0") + "\n[realtime]\nlockstep_timeout_s = 0.2\n";
    std::fs::write(&cfg, text).expect("write config");
    assert!(
        std::fs::read_to_string(&cfg)
            .expect("config")
            .contains("duration_s = 2.0")
    );

    let out = dir.join("run");
    let plant_out = dir.join("plant");
    // The "external" plant is up first (it waits for a controller): the launcher must keep
    // its shared memory, and wait for it to end before cleaning up.
    let mut plant = Command::new(env!("CARGO_BIN_EXE_plant-rt"))
        .args(["--instance", &inst, "--mode", "lockstep", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&plant_out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("plant-rt");
    wait_for_node(&inst, NODE_PLANT);
    // Lockstep: the plant waits (up to its lockstep timeout) for each answer, so the dropped
    // and corrupted answers are misses at exactly these steps, however loaded the machine.
    let run = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--instance", &inst, "--mode", "lockstep", "--no-plant", "--out"])
        .arg(&out)
        .args([
            "--fault",
            "drop:step=300",
            "--fault",
            "corrupt:from=700,to=703,value=nan",
        ])
        .output()
        .expect("testbench run");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "testbench run: {}\n{stdout}\n{}",
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("the external plant is already up"), "{stdout}");
    let plant_status = plant.wait().expect("plant-rt");
    assert!(plant_status.success(), "plant-rt: {plant_status}");

    let s = json(&out.join("summary.json"));
    let p = json(&plant_out.join("plant.json"));
    assert_eq!(s["plant_report"], "timing stream (no plant.json: external plant)");
    assert_eq!(s["ended"], "run_ended_event");
    assert_eq!(s["steps"], p["steps"]);
    assert_eq!(s["steps"], 2000);
    assert_eq!(s["timing_samples_lost"], 0);
    assert!(s["metrics"].is_null(), "the external plant's metrics are its own");
    // The same misses, kind by kind: one dropped answer, three not finite.
    assert_eq!(
        s["misses"], p["misses"],
        "summary {} plant {}",
        s["misses"], p["misses"]
    );
    assert_eq!(s["misses"]["missing"], 1);
    assert_eq!(s["misses"]["not_finite"], 3);
    assert_eq!(s["misses"]["max_consecutive"], 3);
    assert_eq!(s["misses"]["total"], 4);
    // The same round trips: same count, same histogram (the stream carries each one).
    let (srt, prt) = (&s["timing"]["round_trip"], &p["timing"]["round_trip"]);
    for key in ["count", "min_ns", "p50_ns", "p99_ns", "max_ns", "histogram"] {
        assert_eq!(srt[key], prt[key], "round trip {key}");
    }
    assert_eq!(
        s["timing"]["controller_receive_to_publish"]["count"],
        p["timing"]["controller_execution"]["count"]
    );
    assert!(s["timing"]["wakeup_error"].is_null(), "lockstep has no ticks");
    // Every fault announced by the controller was seen: detected at its steps.
    let detected: Vec<(i64, i64)> = s["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(|f| Some((f["detected"]["step"].as_i64()?, f["misses"].as_i64()?)))
        .collect();
    assert_eq!(detected, [(300, 1), (700, 3)], "{}", s["faults"]);
}

#[test]
fn a_run_on_an_instance_in_use_is_refused_before_anything_starts() {
    let dir = scratch("in_use");
    let inst = format!("ext_in_use_{}", std::process::id());
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenario1_comp1.toml");
    let mut plant = Command::new(env!("CARGO_BIN_EXE_plant-rt"))
        .args(["--instance", &inst, "--mode", "lockstep", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("plant"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("plant-rt");
    wait_for_node(&inst, NODE_PLANT);
    let run = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--instance", &inst, "--mode", "lockstep", "--out"])
        .arg(dir.join("run"))
        .output()
        .expect("testbench run");
    // The plant is still there, untouched; then it is stopped.
    let alive = matches!(plant.try_wait(), Ok(None));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(plant.id() as i32, libc::SIGINT) };
    let st = plant.wait().expect("plant-rt");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{}", String::from_utf8_lossy(&run.stdout));
    assert!(
        stderr.contains(&format!("instance {inst} is in use: a live plant node runs on it")),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert!(alive, "the running plant was not disturbed");
    assert_eq!(
        st.code(),
        Some(130),
        "plant-rt interrupted while waiting for a controller"
    );
    let _ = wire_contract::instance::remove_leftovers(&inst);
}

#[test]
fn a_controller_configured_for_real_time_joins_a_lockstep_run_bit_for_bit() {
    let dir = scratch("mode");
    let inst = format!("ext_mode_{}", std::process::id());
    // No [realtime] section: the file's mode is the default, real time.
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenario1_comp1.toml");
    assert!(!std::fs::read_to_string(&cfg).expect("config").contains("[realtime]"));
    let sim = dir.join("sim");
    let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(&cfg)
        .arg("--out")
        .arg(&sim)
        .stdout(Stdio::null())
        .status()
        .expect("simulate");
    assert!(st.success());
    let out = dir.join("run");
    let mut run = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--instance", &inst, "--mode", "lockstep", "--no-controller", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("testbench run");
    wait_for_node(&inst, NODE_PLANT);
    // Told nothing about the mode: it opens the event services with period + deadline.
    let controller = Command::new(env!("CARGO_BIN_EXE_controller-rt"))
        .args(["--instance", &inst, "--config"])
        .arg(&cfg)
        .output()
        .expect("controller-rt");
    assert!(
        controller.status.success(),
        "controller-rt: {}\n{}",
        controller.status,
        String::from_utf8_lossy(&controller.stderr)
    );
    let until = Instant::now() + Duration::from_secs(60);
    while matches!(run.try_wait(), Ok(None)) {
        assert!(Instant::now() < until, "testbench run did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
    let logs = run.wait_with_output().expect("testbench run");
    assert!(
        logs.status.success(),
        "testbench run: {}\n{}",
        String::from_utf8_lossy(&logs.stdout),
        String::from_utf8_lossy(&logs.stderr)
    );
    let want = std::fs::read(sim.join("timeseries.csv")).expect("simulate csv");
    let got = std::fs::read(out.join("timeseries.csv")).expect("run csv");
    assert!(
        got == want,
        "the lockstep run with a real-time-configured controller differs from simulate"
    );
    let s = json(&out.join("summary.json"));
    assert_eq!(s["misses"]["total"], 0);
    assert_eq!(s["mode"], "lockstep");
    let p = json(&out.join("plant.json"));
    assert_eq!(p["timing"]["event_deadline_overruns"], 0, "not counted in lockstep");
}
