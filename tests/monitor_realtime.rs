//! The monitor process on real iceoryx2 services: recordings of real runs read back with the
//! PyPI rerun-sdk and compared with what the plant wrote, misses included; and a monitor
//! killed with SIGKILL mid-run leaves a readable partial file.

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;
#[path = "support/recording.rs"]
mod recording;

use processes::{config_variant, fresh_dir, json, monotonic_ns, plant_rt, serial, wait};
use recording::{Csv, Recording, same};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use wire_contract::ports::{self, NODE_CONTROLLER};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, ControllerTelemetry, MAX_RULES, SENSOR_FLAG_END_OF_RUN, SensorSample, Stream,
    answer, event_kind,
};

/// A folder of its own for a test under `target/test-output`, emptied (kept after the test,
/// to be looked at).
fn scratch(test: &str) -> PathBuf {
    fresh_dir(python::target_dir().join("test-output").join(format!("monitor_{test}")))
}

fn instance(test: &str) -> String {
    processes::instance("m", test)
}

fn spawn_monitor(inst: &str, dir: &Path, config: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_monitor"))
        .args(["--instance", inst, "--startup-timeout-s", "60"])
        .arg("--out")
        .arg(dir.join("recording.rrd"))
        .arg("--config")
        .arg(config)
        .arg("--report")
        .arg(dir.join("monitor.json"))
        .stdout(std::fs::File::create(dir.join("monitor.log")).expect("log"))
        .stderr(Stdio::inherit())
        .spawn()
        .expect("starting monitor")
}

fn spawn_plant(inst: &str, dir: &Path, config: &Path) -> Child {
    plant_rt(inst, config)
        .args(["--await-recorder", "--out"])
        .arg(dir)
        .spawn()
        .expect("starting plant-rt")
}

/// The command the test controller answers step `seq` with (bounded, deterministic).
fn command_of(seq: u64) -> f64 {
    0.2 * ((seq % 200) as f64 / 200.0 - 0.5)
}

/// Rule firing strengths the test controller reports for step `seq`: a square wave, a
/// sawtooth that changes every step, a constant.
fn rules_of(seq: u64) -> [f64; 3] {
    [
        if (seq / 100).is_multiple_of(2) { 0.0 } else { 1.0 },
        (seq % 10) as f64 / 10.0,
        0.25,
    ]
}

fn q_l_of(seq: u64) -> f64 {
    (seq % 40) as f64 / 20.0 - 1.0
}

/// A controller in a thread: busy-polls the sensor stream, answers every step for which
/// `skip` is false with [`command_of`] and publishes telemetry with three rules; ends at the
/// end-of-run sample. Returns the steps it answered.
fn spawn_controller(inst: &str, stop: Arc<AtomicBool>, skip: fn(u64) -> bool) -> std::thread::JoinHandle<Vec<u64>> {
    let inst = inst.to_string();
    std::thread::spawn(move || {
        let node = ports::create_node(&inst, NODE_CONTROLLER).expect("node");
        let sensor_service = ports::open_stream::<SensorSample>(&node, &inst, Stream::Sensor).expect("sensor");
        let sensor = ports::subscriber(&sensor_service, &inst, Stream::Sensor, 16).expect("sub");
        let telemetry_service =
            ports::open_stream::<ControllerTelemetry>(&node, &inst, Stream::Telemetry).expect("telemetry");
        let telemetry = ports::publisher(&telemetry_service, &inst, Stream::Telemetry).expect("pub");
        let actuator_service = ports::open_stream::<ActuatorSample>(&node, &inst, Stream::Actuator).expect("actuator");
        let actuator = ports::publisher(&actuator_service, &inst, Stream::Actuator).expect("pub");
        let mut answered = Vec::new();
        let until = Instant::now() + Duration::from_secs(120);
        'outer: while Instant::now() < until && !stop.load(Ordering::Relaxed) {
            while let Some(s) = sensor.receive().expect("receive") {
                let s = *s.payload();
                if s.flags & SENSOR_FLAG_END_OF_RUN != 0 {
                    break 'outer;
                }
                if skip(s.sequence) {
                    continue;
                }
                let received = monotonic_ns();
                actuator
                    .send_copy(ActuatorSample {
                        contract_version: CONTRACT_VERSION,
                        flags: 0,
                        answers_sequence: s.sequence,
                        u_command_n: command_of(s.sequence),
                        sensor_published_monotonic_ns: s.published_monotonic_ns,
                        received_monotonic_ns: received,
                        published_monotonic_ns: monotonic_ns(),
                    })
                    .expect("send");
                let mut firing = [0.0; MAX_RULES];
                firing[..3].copy_from_slice(&rules_of(s.sequence));
                telemetry
                    .send_copy(ControllerTelemetry {
                        contract_version: CONTRACT_VERSION,
                        rule_count: 3,
                        sequence: s.sequence,
                        estimate: s.state_measured,
                        q_l: q_l_of(s.sequence),
                        execution_ns: 1000,
                        rule_firing: firing,
                    })
                    .expect("send");
                answered.push(s.sequence);
            }
            std::hint::spin_loop();
        }
        answered
    })
}

/// Plant series against the plant's own time series (timeseries.csv of plant-rt, steps
/// `0..steps`): bit for bit. The recording has one more sensor and ground-truth row, the
/// end-of-run sample `steps`.
fn check_plant_series(rec: &Recording, csv: &Csv, steps: u64) {
    for (path, column) in [
        ("/plant/reference", "reference_m"),
        ("/plant/y_measured", "y_measured_m"),
        ("/plant/y", "x2_m"),
        ("/plant/x1", "x1_m"),
        ("/plant/x1_dot", "x1_dot_m_per_s"),
        ("/plant/x2_dot", "x2_dot_m_per_s"),
        ("/plant/spring_length", "spring_length_m"),
        ("/actuator/u_applied", "u_applied_n"),
    ] {
        let series = rec.dense_series(path, steps + 1);
        let expected = csv.column(column);
        assert_eq!(expected.len() as u64, steps);
        for (k, (got, want)) in series.values.iter().zip(&expected).enumerate() {
            assert!(
                same(*got, *want),
                "{path} at step {k}: recording {got:?}, plant {want:?}"
            );
        }
        let times = csv.column("time_s");
        for (k, (&got, &t)) in series.sim_time_ns.iter().zip(&times).enumerate() {
            assert_eq!(got, (t * 1e9).round() as i64, "{path}: sim_time at step {k}");
        }
    }
    // The command the plant held over [t_n, t_n+1) is reported with sample n+1.
    let held = rec.dense_series("/actuator/u_held", steps + 1);
    for (k, want) in csv.column("u_command_n").iter().enumerate() {
        assert!(
            same(held.values[k + 1], *want),
            "u_held at step {}: {:?} vs {want:?}",
            k + 1,
            held.values[k + 1]
        );
    }
    let measured = rec.rows("/plant/measured_state");
    assert_eq!(measured.step.len() as u64, steps + 1);
    assert!(measured.values.iter().all(|r| r.len() == 4));
}

/// The steps of the deadline misses a plant report (plant.json) lists, sorted.
fn plant_miss_steps(report: &serde_json::Value) -> Vec<i64> {
    let mut steps: Vec<i64> = report["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["kind"] == event_kind::DEADLINE_MISS)
        .map(|e| e["step"].as_i64().expect("step"))
        .collect();
    steps.sort();
    steps
}

#[test]
fn lockstep_run_recording_equals_the_plant_time_series_and_has_every_stream() {
    let _s = serial();
    let dir = scratch("lockstep");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[("duration_s = 10.0", "duration_s = 5.0")],
        "",
    );
    let out = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--mode", "lockstep", "--instance", &instance("lockstep"), "--out"])
        .arg(dir.join("run"))
        .output()
        .expect("testbench run");
    let run = dir.join("run");
    assert!(
        out.status.success(),
        "testbench run failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = json(&run.join("summary.json"));
    assert_eq!(summary["processes"]["monitor"]["ok"], true, "{}", summary["processes"]);
    let steps = summary["steps"].as_u64().expect("steps");
    assert_eq!(steps, 5000);

    python::rrd_verify(&run.join("recording.rrd"), true);
    let rec = Recording::read(&run.join("recording.rrd"), true);
    let csv = Csv::read(&run.join("timeseries.csv"));
    check_plant_series(&rec, &csv, steps);
    // The native plant has no named outputs: no plant_outputs entities, no panel for them.
    assert!(!rec.scalars.keys().any(|k| k.starts_with("/plant/outputs")));
    assert!(!rec.views.iter().any(|v| v == "plant outputs"), "{:?}", rec.views);
    // No misses: the controller's commands are the plant's.
    let u_cmd = rec.dense_series("/actuator/u_cmd", steps);
    for (k, want) in csv.column("u_command_n").iter().enumerate() {
        assert!(same(u_cmd.values[k], *want), "u_cmd at step {k}");
    }
    // Telemetry and timing: one row per step (Comp1 has no Q_L, no estimate: NaN).
    let q_l = rec.dense_series("/controller/q_l", steps);
    assert!(q_l.values.iter().all(|v| v.is_nan()));
    rec.dense_series("/controller/estimate/x1", steps);
    let round_trip = rec.dense_series("/timing/round_trip_us", steps);
    assert!(round_trip.values.iter().all(|v| *v > 0.0), "every step answered");
    rec.dense_series("/timing/wakeup_error_us", steps);
    rec.dense_series("/timing/controller_exec_us", steps);
    let misses = rec.dense_series("/timing/misses_total", steps).values;
    assert!(misses.iter().all(|m| *m == 0.0));
    assert_eq!(summary["misses"]["total"], 0);
    assert_eq!(rec.deadline_miss_events(), 0);
    let events = &rec.logs["/events"];
    assert!(events.iter().any(|e| e.text.starts_with("run started")));
    assert!(
        events
            .iter()
            .any(|e| e.text.starts_with("run ended") && e.step == steps as i64)
    );
    assert!(
        rec.logs["/monitor/log"]
            .iter()
            .any(|l| l.text.contains("monitor ended: the run ended"))
    );
    for view in ["Q_L and rule activity", "timing", "y and reference"] {
        assert!(
            rec.views.iter().any(|v| v == view),
            "view {view:?} missing: {:?}",
            rec.views
        );
    }
    assert_eq!(rec.statics["/run/info"]["seed"], "1");
}

#[test]
fn realtime_run_with_injected_misses_records_each_miss_at_its_step() {
    let _s = serial();
    let dir = scratch("misses");
    let inst = instance("misses");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[("duration_s = 10.0", "duration_s = 2.0")],
        "",
    );
    let mut monitor = spawn_monitor(&inst, &dir, &cfg);
    let stop = Arc::new(AtomicBool::new(false));
    let controller = spawn_controller(&inst, Arc::clone(&stop), |seq| seq % 50 == 7);
    let mut plant = spawn_plant(&inst, &dir, &cfg);
    let plant_status = wait(&mut plant, "plant-rt", Duration::from_secs(60));
    assert!(plant_status.success(), "plant-rt: {plant_status}");
    let monitor_status = wait(&mut monitor, "monitor", Duration::from_secs(20));
    stop.store(true, Ordering::Relaxed);
    let answered = controller.join().expect("controller thread");
    assert!(monitor_status.success(), "monitor: {monitor_status}");

    let plant_report = json(&dir.join("plant.json"));
    let steps = plant_report["steps"].as_u64().expect("steps");
    assert_eq!(steps, 2000);
    let misses = plant_report["misses"]["total"].as_u64().expect("misses");
    assert!(misses >= 40, "every 50th step is skipped: {}", plant_report["misses"]);
    let report = json(&dir.join("monitor.json"));
    assert_eq!(report["dropped"]["total"], 0, "{report}");
    assert_eq!(report["ended"], "RunEnded");

    let rec = Recording::read(&dir.join("recording.rrd"), false);
    let csv = Csv::read(&dir.join("timeseries.csv"));
    check_plant_series(&rec, &csv, steps);

    // Each miss is an event at its step, as the plant reported it.
    let plant_miss_steps = plant_miss_steps(&plant_report);
    let recorded = rec.deadline_miss_steps();
    assert_eq!(recorded.len() as u64, misses);
    assert_eq!(recorded, plant_miss_steps);
    for skipped in (0..steps).filter(|s| s % 50 == 7) {
        assert!(
            recorded.binary_search(&(skipped as i64)).is_ok(),
            "skipped step {skipped} is a miss"
        );
    }
    assert!(rec.deadline_miss_logs().all(|e| e.level == "WARN"));
    // The miss counter: one row per step, the plant's count at every step.
    let counter = rec.dense_series("/timing/misses_total", steps).values;
    assert_eq!(counter[steps as usize - 1], misses as f64);
    for (k, m) in counter.iter().enumerate() {
        let upto = recorded.iter().filter(|&&s| s <= k as i64).count();
        assert_eq!(*m, upto as f64, "misses_total at step {k}");
    }

    // The controller's side: one actuator and telemetry row per answered step, exact values.
    let u = rec.rows("/actuator/u_cmd");
    let mut rows: Vec<(i64, f64)> = u.step.iter().zip(&u.values).map(|(s, v)| (*s, v[0])).collect();
    rows.sort_by_key(|r| r.0);
    let answered_steps: Vec<i64> = answered.iter().map(|s| *s as i64).collect();
    assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), answered_steps);
    assert!(rows.iter().all(|(s, v)| same(*v, command_of(*s as u64))));
    let q = rec.rows("/controller/q_l");
    assert_eq!(q.step.len(), answered.len());
    for (s, v) in q.step.iter().zip(&q.values) {
        assert!(same(v[0], q_l_of(*s as u64)), "q_l at step {s}");
    }
    // Rules without names in the config are rule_NN, in one `unnamed` rule-base entity: one
    // row per answered step (the steps with telemetry) holding the three, exact values.
    let path = "/controller/rules/unnamed";
    let rules = rec.rows(path);
    let mut pairs: Vec<(i64, Vec<f64>)> = rules.step.iter().copied().zip(rules.values.clone()).collect();
    pairs.sort_by_key(|p| p.0);
    assert_eq!(
        pairs.iter().map(|p| p.0).collect::<Vec<_>>(),
        answered_steps,
        "{path}: one row per answered step"
    );
    for (s, v) in &pairs {
        let want = rules_of(*s as u64);
        assert_eq!(v.len(), want.len(), "{path} at step {s}: one value per rule");
        assert!(
            v.iter().zip(want).all(|(a, b)| same(*a, b)),
            "{path} at step {s}: {v:?} vs {want:?}"
        );
    }
    assert_eq!(
        rec.statics[path]["SeriesLines:names"],
        serde_json::json!(["rule_01", "rule_02", "rule_03"])
    );
}

#[test]
fn a_monitor_killed_with_sigkill_leaves_a_readable_partial_file() {
    let _s = serial();
    let dir = scratch("sigkill");
    let inst = instance("sigkill");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[("duration_s = 10.0", "duration_s = 6.0")],
        "",
    );
    let mut monitor = spawn_monitor(&inst, &dir, &cfg);
    let stop = Arc::new(AtomicBool::new(false));
    let controller = spawn_controller(&inst, Arc::clone(&stop), |_| false);
    let mut plant = spawn_plant(&inst, &dir, &cfg);

    // Kill the monitor after about 3 s of the run (the plant starts when the monitor and the
    // controller are there; the run folder's plant.json comes at the end).
    let rrd = dir.join("recording.rrd");
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(30) {
        if std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0) > 400_000 {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_secs(2));
    let kill_ns = monotonic_ns();
    monitor.kill().expect("SIGKILL the monitor");
    let killed_at = Instant::now();
    let st = monitor.wait().expect("reap");
    assert_eq!(std::os::unix::process::ExitStatusExt::signal(&st), Some(libc::SIGKILL));
    let size_at_kill = std::fs::metadata(&rrd).expect("partial file").len();

    // The loop does not notice: the plant finishes its run.
    let plant_status = wait(&mut plant, "plant-rt", Duration::from_secs(60));
    stop.store(true, Ordering::Relaxed);
    controller.join().expect("controller thread");
    assert!(
        plant_status.success(),
        "plant-rt after the monitor died: {plant_status}"
    );
    let plant_report = json(&dir.join("plant.json"));
    assert_eq!(plant_report["steps"], 6000);

    // The partial file is readable by Rerun's own tools and by the reader.
    // A killed writer cannot write the footer (the chunk manifest): everything else must verify.
    python::rrd_verify(&rrd, false);
    assert_eq!(std::fs::metadata(&rrd).expect("file").len(), size_at_kill);
    let rec = Recording::read(&rrd, false);
    let y = rec.rows("/plant/y");
    let mut steps: Vec<i64> = y.step.clone();
    steps.sort();
    let recorded = steps.len() as u64;
    // Contiguous from step 0: nothing lost but the tail.
    assert_eq!(steps, (0..recorded as i64).collect::<Vec<_>>());
    // Steps the plant had published when the monitor was killed (tick n at t0 + n ms): the
    // file misses at most the last second of them (windows flushed every 0.8 s).
    let t0 = plant_report["events"]
        .as_array()
        .expect("events")
        .iter()
        .find(|e| e["kind"] == event_kind::RUN_STARTED)
        .and_then(|e| e["monotonic_ns"].as_u64())
        .expect("run start");
    let published_at_kill = (kill_ns.saturating_sub(t0) / 1_000_000).min(6000);
    assert!(
        published_at_kill >= 1500,
        "killed only {published_at_kill} steps into the run"
    );
    assert!(
        recorded + 1000 >= published_at_kill,
        "{recorded} steps in the file, {published_at_kill} published when killed: more than 1 s lost"
    );
    assert!(
        recorded < 6000,
        "the file has the whole run ({recorded} steps): was the monitor killed?"
    );
    let csv = Csv::read(&dir.join("timeseries.csv"));
    let rec_y = rec.dense_series("/plant/y", recorded);
    for (k, (got, want)) in rec_y.values.iter().zip(csv.column("x2_m")).enumerate() {
        assert!(same(*got, want), "/plant/y at step {k}");
    }
    eprintln!(
        "partial file: {recorded} of {published_at_kill} published steps, {size_at_kill} bytes, killed {:.2} s after start",
        (killed_at - started).as_secs_f64()
    );
}

#[test]
fn qrc_telemetry_equals_the_controller_replayed_on_the_recorded_readings() {
    let _s = serial();
    let dir = scratch("qrc");
    let cfg = config_variant(
        "configs/scenario1_qrc_b_pfi.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 4.0")],
        "",
    );
    let run = dir.join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--mode", "lockstep", "--instance", &instance("qrc"), "--out"])
        .arg(&run)
        .output()
        .expect("testbench run");
    assert!(
        out.status.success(),
        "testbench run failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = json(&run.join("summary.json"));
    let steps = summary["steps"].as_u64().expect("steps");
    assert_eq!(steps, 4000);
    assert_eq!(summary["misses"]["total"], 0);

    let rec = Recording::read(&run.join("recording.rrd"), false);
    let csv = Csv::read(&run.join("timeseries.csv"));
    check_plant_series(&rec, &csv, steps);

    // Replay the same controller on the readings the recording holds; its command, Q_L,
    // estimate and every rule's firing strength must be the recorded ones, bit for bit.
    let mut controller = hil_runtime::controller_loop::config::ControllerProcessConfig::load(&cfg)
        .expect("QRC config")
        .controller()
        .expect("builds");
    let names = controller.rule_names();
    assert!(names.len() > 17, "{names:?}");
    let groups = monitor::paths::rule_groups(&names, names.len());
    let y = rec.dense_series("/plant/y_measured", steps + 1);
    let r = rec.dense_series("/plant/reference", steps + 1);
    let u_cmd = rec.dense_series("/actuator/u_cmd", steps);
    let record = rec.controller_record(&groups, steps);
    let times = csv.column("time_s");
    for (k, &state_measured) in record.measured_state.iter().enumerate() {
        let reading = plant_rt::SensorReading {
            step: k as u64,
            time_s: times[k],
            y_m: y.values[k],
            state_measured,
            reference_m: r.values[k],
        };
        let u = controller.step(&reading);
        assert!(
            same(u, u_cmd.values[k]),
            "u_cmd at step {k}: replay {u:?}, recorded {:?}",
            u_cmd.values[k]
        );
        record.assert_step(k, &controller.introspection(), &names);
    }
    let bases: Vec<&str> = groups.iter().map(|g| g.path.as_str()).collect();
    assert_eq!(bases, ["controller/rules/spring_model", "controller/rules/behavior"]);
    for g in &groups {
        let legend = &rec.statics[&format!("/{}", g.path)]["SeriesLines:names"];
        assert_eq!(*legend, serde_json::json!(g.names), "{}: legend", g.path);
    }
}

#[test]
fn testbench_run_with_injected_faults_records_every_miss_and_fault() {
    let _s = serial();
    let dir = scratch("faults");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[("duration_s = 10.0", "duration_s = 3.0")],
        "",
    );
    let run = dir.join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--mode", "realtime", "--rt", "--instance", &instance("faults")])
        .args([
            "--fault",
            "drop:from=1000,to=1010",
            "--fault",
            "corrupt:step=2000,value=nan",
        ])
        .arg("--out")
        .arg(&run)
        .output()
        .expect("testbench run");
    let summary = json(&run.join("summary.json"));
    assert_eq!(
        summary["processes"]["monitor"]["ok"],
        true,
        "{}\n{}\n{}",
        summary["processes"],
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let steps = summary["steps"].as_u64().expect("steps");
    let misses = summary["misses"]["total"].as_u64().expect("misses");
    assert!(misses >= 11, "10 dropped answers and a NaN: {}", summary["misses"]);

    let rec = Recording::read(&run.join("recording.rrd"), false);
    let plant = json(&run.join("plant.json"));
    let plant_misses = plant_miss_steps(&plant);
    let recorded = rec.deadline_miss_steps();
    assert_eq!(recorded.len() as u64, misses, "one event per miss of the summary");
    assert_eq!(recorded, plant_misses);
    for step in (1000..1010).chain([2000]) {
        assert!(
            recorded.binary_search(&step).is_ok(),
            "the fault at step {step} is a recorded miss"
        );
    }
    let counter = rec.dense_series("/timing/misses_total", steps).values;
    assert_eq!(counter[steps as usize - 1], misses as f64);
    // The faults themselves are events at their steps.
    let events = &rec.logs["/events"];
    // A fault fires at the first sample at or after its step that the controller takes: on
    // this VM under --rt a quarter of the samples can be replaced unread in the controller's
    // one-sample queue (skipped), so the announcement may come a few steps late.
    let first = |prefix: &str| events.iter().find(|e| e.text.starts_with(prefix)).map(|e| e.step);
    let injected = first("fault injected: #0.0 drop").expect("drop announced");
    let cleared = first("fault cleared: #0.0 drop").expect("drop cleared");
    assert!((1000..1010).contains(&injected), "injected at {injected}: {events:?}");
    assert!((1010..1020).contains(&cleared), "cleared at {cleared}: {events:?}");
    if (injected, cleared) != (1000, 1010) {
        eprintln!("note: drop window announced at {injected}..{cleared} (samples 1000/1010 skipped)");
    }
    // The answers that were dropped have no actuator row; the NaN one is recorded as sent.
    let u = rec.rows("/actuator/u_cmd");
    for step in 1000..1010 {
        assert!(!u.step.contains(&step), "dropped answer {step} recorded");
    }
    // On a loaded machine the controller may skip the sample the fault was meant for; when
    // it did answer it, the plant counted a not-finite miss. A skipped one moves the fault
    // to the next sample the controller takes: its answer carries the NaN (and is a
    // not-finite miss unless it also came late).
    let not_finite = summary["misses"]["not_finite"].as_u64().expect("not_finite");
    match u.step.iter().position(|s| *s == 2000) {
        Some(at) => {
            assert!(u.values[at][0].is_nan());
            // Its miss is NOT_FINITE (late or not), unless the NaN came after the next tick:
            // then the plant never read it for step 2000, which stays MISSING.
            let code = plant["events"]
                .as_array()
                .expect("events")
                .iter()
                .find(|e| e["kind"] == event_kind::DEADLINE_MISS && e["step"] == 2000)
                .and_then(|e| e["value"].as_f64())
                .expect("a miss at step 2000");
            if code == f64::from(answer::NOT_FINITE) {
                assert_eq!(not_finite, 1);
            } else {
                assert_eq!((code, not_finite), (f64::from(answer::MISSING), 0));
            }
        }
        None => {
            let next = u.step.iter().position(|s| *s > 2000).expect("answers after step 2000");
            assert!(
                u.values[next][0].is_nan(),
                "step {}: {:?}",
                u.step[next],
                u.values[next]
            );
            assert!(not_finite <= 1, "{not_finite}");
        }
    }
}
