//! `testbench run` with peers it did not start. `--no-plant` against plant-rt started by the
//! test (standing in for a rig adapter): summary.json's plant side (steps, misses by kind,
//! round trip, controller execution, wake-up error) is built from the `timing` stream, and it
//! agrees with the plant's own report (faults make the miss counts non-trivial); a plant that
//! is up first keeps its shared memory; an instance in use is refused. `--no-controller` with
//! a controller-rt configured for real time joining a lockstep run: it needs the period and
//! the deadline, not the mode, and the run equals the in-process one bit for bit.

#[path = "support/processes.rs"]
mod processes;

use processes::{
    config_variant, controller_rt, instance, json, plant_rt, repo, scratch, simulate, testbench_run, wait,
    wait_for_node,
};
use std::process::{Output, Stdio};
use std::time::Duration;
use wire_contract::ports::NODE_PLANT;

/// Standard output and error of a finished process, for assertion messages.
fn logs(o: &Output) -> String {
    format!(
        "{}\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn summary_of_a_run_with_an_external_plant_comes_from_the_timing_stream_and_matches_the_plant() {
    let dir = scratch("external_timing_stream");
    let inst = instance("ext", "timing_stream");
    // The one dropped answer costs the lockstep timeout once; any stall of controller-rt
    // shorter than it is no miss, so 2 s keeps the counts below exact on a loaded machine.
    let cfg = config_variant(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 2.0")],
        "\n[realtime]\nlockstep_timeout_s = 2.0\n",
    );
    let out = dir.join("run");
    let plant_out = dir.join("plant");
    // The "external" plant is up first (it waits for a controller): the launcher must keep
    // its shared memory, and wait for it to end before cleaning up.
    let mut plant = plant_rt(&inst, &cfg)
        .args(["--mode", "lockstep", "--out"])
        .arg(&plant_out)
        .spawn()
        .expect("plant-rt");
    wait_for_node(&inst, NODE_PLANT, Duration::from_secs(30));
    // Lockstep: the plant waits (up to its lockstep timeout) for each answer, so the dropped
    // and corrupted answers are misses at exactly these steps, however loaded the machine.
    let run = testbench_run(&cfg, &inst, &out)
        .args(["--mode", "lockstep", "--no-plant"])
        .args([
            "--fault",
            "drop:step=300",
            "--fault",
            "corrupt:from=700,to=703,value=nan",
        ])
        .stdout(Stdio::piped())
        .output()
        .expect("testbench run");
    assert!(run.status.success(), "testbench run: {}", logs(&run));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("the external plant is already up"), "{stdout}");
    let plant_status = wait(&mut plant, "plant-rt", Duration::from_secs(30));
    assert!(plant_status.success(), "plant-rt: {plant_status}");

    let s = json(&out.join("summary.json"));
    let p = json(&plant_out.join("plant.json"));
    assert_eq!(s["sources"]["plant"], "timing stream (no plant.json: external plant)");
    assert_eq!(s["ended"], "run_ended_event");
    assert_eq!(s["steps"], p["steps"]);
    assert_eq!(s["steps"], 2000);
    assert_eq!(s["timing_samples_lost"], 0);
    assert!(s["metrics"].is_null(), "the external plant's metrics are its own");
    // The same misses, kind by kind: one dropped answer, three not finite.
    assert_eq!(s["misses"], p["misses"]);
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
    let detected: Vec<(i64, i64)> = s["faults"]["injected"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(|f| Some((f["detected"]["step"].as_i64()?, f["misses"].as_i64()?)))
        .collect();
    assert_eq!(detected, [(300, 1), (700, 3)], "{}", s["faults"]["injected"]);
}

#[test]
fn a_run_on_an_instance_in_use_is_refused_before_anything_starts() {
    let dir = scratch("external_in_use");
    let inst = instance("ext", "in_use");
    let cfg = repo("configs/scenario1_comp1.toml");
    let mut plant = plant_rt(&inst, &cfg)
        .args(["--mode", "lockstep", "--out"])
        .arg(dir.join("plant"))
        .stderr(Stdio::null())
        .spawn()
        .expect("plant-rt");
    wait_for_node(&inst, NODE_PLANT, Duration::from_secs(30));
    let run = testbench_run(&cfg, &inst, &dir.join("run"))
        .args(["--mode", "lockstep"])
        .output()
        .expect("testbench run");
    // The plant is still there, untouched; then it is stopped.
    let alive = matches!(plant.try_wait(), Ok(None));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(plant.id() as i32, libc::SIGINT) };
    let st = wait(&mut plant, "plant-rt", Duration::from_secs(10));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{}", logs(&run));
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
    let dir = scratch("external_mode");
    let inst = instance("ext", "mode");
    // No [realtime] section: the file's mode is the default, real time. A controller in
    // real-time mode sleeps until a period after each sample: the run goes at about 1 kHz.
    let cfg = config_variant(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 5.0")],
        "",
    );
    assert!(!std::fs::read_to_string(&cfg).expect("config").contains("[realtime]"));
    let sim = dir.join("sim");
    simulate(&cfg, &sim);
    let out = dir.join("run");
    let mut run = testbench_run(&cfg, &inst, &out)
        .args(["--mode", "lockstep", "--no-controller"])
        .spawn()
        .expect("testbench run");
    wait_for_node(&inst, NODE_PLANT, Duration::from_secs(30));
    // Told nothing about the mode: it opens the event services with period + deadline.
    let controller = controller_rt(&inst, &cfg).output().expect("controller-rt");
    assert!(controller.status.success(), "controller-rt: {}", logs(&controller));
    let st = wait(&mut run, "testbench run", Duration::from_secs(60));
    assert!(st.success(), "testbench run: {st}");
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
