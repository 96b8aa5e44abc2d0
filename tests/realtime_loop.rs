//! The real-time loop with real processes over real iceoryx2 services: plant-rt,
//! controller-rt and `testbench run`, each test on its own instance (`t_<test>_<pid>`).

#[path = "support/processes.rs"]
mod processes;

use iceoryx2::prelude::*;
use processes::{config_variant, json, monotonic_ns, no_leftovers, repo};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};
use wire_contract::ports::{self, NODE_CONTROLLER};
use wire_contract::{ActuatorSample, SensorSample, Stream, answer, event_kind};

/// Timing-sensitive tests run one at a time.
fn quiet() -> std::sync::MutexGuard<'static, ()> {
    processes::serial()
}

fn scratch(test: &str) -> std::path::PathBuf {
    processes::scratch(&format!("rt-{test}"))
}

fn instance(test: &str) -> String {
    processes::instance("t", test)
}

/// The in-process run's timeseries.csv.
fn simulate(config: &Path, out: &Path) -> Vec<u8> {
    processes::simulate(config, out);
    std::fs::read(out.join("timeseries.csv")).expect("csv")
}

#[test]
fn lockstep_over_ipc_equals_in_process_bit_for_bit() {
    let dir = scratch("lockstep");
    for cfg in ["configs/scenario1_comp1.toml", "configs/scenario1_lqg.toml"] {
        let inst = instance(&format!("lockstep_{}", cfg.len()));
        let expected = simulate(&repo(cfg), &dir.join("sim"));
        let out = dir.join(&inst);
        let st = processes::testbench_run(&repo(cfg), &inst, &out)
            .args(["--mode", "lockstep", "--no-monitor"])
            .status()
            .expect("testbench run");
        assert!(st.success(), "{cfg}: {st}");
        let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
        assert_eq!(got.iter().filter(|&&b| b == b'\n').count(), 60_001);
        assert!(got == expected, "{cfg}: lockstep IPC differs from in-process");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["misses"]["total"], 0);
        assert_eq!(s["steps"], 60_000);
        assert_eq!(s["mode"], "lockstep");
        no_leftovers(&inst);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn realtime_10_s_at_1_khz_completes_with_its_timing_report() {
    let _q = quiet();
    let dir = scratch("realtime");
    let inst = instance("realtime");
    let cfg = repo("configs/realtime/scenario1_comp1_10s.toml");
    let expected = simulate(&cfg, &dir.join("sim"));
    let out = dir.join("run");
    let started = Instant::now();
    let o = processes::testbench_run(&cfg, &inst, &out)
        .arg("--no-monitor")
        .stdout(Stdio::piped())
        .output()
        .expect("testbench run");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}\n{}", stdout, String::from_utf8_lossy(&o.stderr));
    let wall = started.elapsed();
    assert!(wall >= Duration::from_secs(10), "a 10 s real-time run took {wall:?}");
    // One progress line per second, then the timing report.
    let progress = stdout.lines().filter(|l| l.contains("round trip p99")).count();
    assert!((8..=13).contains(&progress), "{progress} progress lines:\n{stdout}");
    for label in ["wake-up error", "round trip", "controller step", "misses"] {
        assert!(stdout.contains(label), "report lacks {label}:\n{stdout}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["steps"], 10_000);
    assert_eq!(s["timing"]["clock_source"], "CLOCK_MONOTONIC");
    assert!(s["timing"]["plant_scheduling"]["policy"].is_string());
    for key in ["wakeup_error", "round_trip", "controller_execution"] {
        let t = &s["timing"][key];
        for stat in ["min_ns", "mean_ns", "p50_ns", "p99_ns", "p999_ns", "max_ns"] {
            assert!(t[stat].is_number(), "{key}.{stat}");
        }
        assert!(
            t["histogram"].as_array().is_some_and(|h| !h.is_empty()),
            "{key} histogram"
        );
    }
    assert_eq!(s["timing"]["wakeup_error"]["count"], 10_001);
    let rtt = &s["timing"]["round_trip"];
    assert!(rtt["p50_ns"].as_u64().expect("p50") > 0);
    assert!(rtt["p50_ns"].as_u64() <= rtt["p99_ns"].as_u64());
    // Bit-identical to in-process up to the first miss (all of it when there was none).
    let misses = s["misses"]["total"].as_u64().expect("misses");
    let first_miss = s["events"]["received"]
        .as_array()
        .expect("events")
        .iter()
        .find(|e| e["kind"] == event_kind::DEADLINE_MISS)
        .and_then(|e| e["step"].as_u64());
    let got = std::fs::read_to_string(out.join("timeseries.csv")).expect("csv");
    let want = String::from_utf8(expected).expect("utf8");
    match first_miss {
        None => {
            assert_eq!(misses, 0);
            assert!(got == want, "a real-time run without misses must equal in-process");
        }
        Some(k) => {
            let n = k as usize + 1; // header + rows before step k
            let a: Vec<&str> = got.lines().take(n).collect();
            let b: Vec<&str> = want.lines().take(n).collect();
            assert_eq!(a, b, "rows before the first miss (step {k}) must equal in-process");
            eprintln!("note: {misses} misses on this machine, first at step {k}");
        }
    }
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_instances_in_parallel_stay_separate() {
    let dir = scratch("parallel");
    let mut runs = Vec::new();
    for seed in [3u64, 4] {
        let d = dir.join(format!("seed{seed}"));
        std::fs::create_dir_all(&d).expect("dir");
        let cfg = config_variant(
            "configs/scenario1_comp1.toml",
            &d,
            &[
                ("seed = 1", &format!("seed = {seed}")),
                ("duration_s = 60.0", "duration_s = 10.0"),
            ],
            "",
        );
        let expected = simulate(&cfg, &d.join("sim"));
        let inst = instance(&format!("parallel{seed}"));
        let child = processes::testbench_run(&cfg, &inst, &d.join("run"))
            .args(["--mode", "lockstep", "--no-monitor"])
            .spawn()
            .expect("testbench run");
        runs.push((inst, d, expected, child));
    }
    let mut outputs = Vec::new();
    for (inst, d, expected, mut child) in runs {
        assert!(child.wait().expect("wait").success(), "{inst}");
        let got = std::fs::read(d.join("run/timeseries.csv")).expect("csv");
        assert!(got == expected, "{inst} differs from its own in-process run");
        no_leftovers(&inst);
        outputs.push(got);
    }
    assert_ne!(outputs[0], outputs[1], "different seeds, different runs");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An `ActuatorSample` layout under another contract's type name.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("acc_hil_v0_ActuatorSample")]
struct OldActuatorSample {
    contract_version: u32,
    flags: u32,
    answers_sequence: u64,
    u_command_n: f64,
    sensor_published_monotonic_ns: u64,
    received_monotonic_ns: u64,
    published_monotonic_ns: u64,
}

#[test]
fn a_peer_with_another_type_name_is_refused_with_a_clear_error() {
    let dir = scratch("typename");
    let inst = instance("typename");
    let config = wire_contract::instance::iceoryx_config(&inst).expect("config");
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .expect("node");
    let name = ServiceName::new(&wire_contract::service_name(&inst, Stream::Actuator)).expect("name");
    let service = node
        .service_builder(&name)
        .publish_subscribe::<OldActuatorSample>()
        .open_or_create()
        .expect("old service");
    let o = processes::plant_rt(&inst, &repo("configs/realtime/scenario1_comp1_10s.toml"))
        .stdout(Stdio::piped())
        .output()
        .expect("plant-rt");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("acc_hil_v1_ActuatorSample"), "{err}");
    assert!(err.contains("another contract version or layout"), "{err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    drop(service);
    drop(node);
    let _ = wire_contract::instance::remove_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn answers_with_a_bad_contract_version_are_refused_counted_and_stop_the_plant_safely() {
    let _q = quiet();
    let dir = scratch("badversion");
    let inst = instance("badversion");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[
            ("duration_s = 10.0", "duration_s = 2.0"),
            ("[realtime]\n", "[realtime]\nstop_after_consecutive_misses = 100\n"),
        ],
        "",
    );
    let mut plant = processes::plant_rt(&inst, &cfg)
        .arg("--out")
        .arg(&dir)
        .spawn()
        .expect("plant-rt");
    // A controller of another version: right type name, wrong contract_version field.
    let node = ports::create_node(&inst, NODE_CONTROLLER).expect("node");
    let sensor_service = ports::open_stream::<SensorSample>(&node, &inst, Stream::Sensor).expect("sensor");
    let sensor = ports::subscriber(&sensor_service, &inst, Stream::Sensor, 16).expect("sub");
    let actuator_service = ports::open_stream::<ActuatorSample>(&node, &inst, Stream::Actuator).expect("actuator");
    let actuator = ports::publisher(&actuator_service, &inst, Stream::Actuator).expect("pub");
    let until = Instant::now() + Duration::from_secs(20);
    let mut answered = 0u64;
    'outer: while Instant::now() < until {
        while let Some(s) = sensor.receive().expect("receive") {
            let s = *s.payload();
            if s.flags & wire_contract::SENSOR_FLAG_END_OF_RUN != 0 {
                break 'outer;
            }
            actuator
                .send_copy(ActuatorSample {
                    contract_version: 99,
                    flags: 0,
                    answers_sequence: s.sequence,
                    u_command_n: 0.0,
                    sensor_published_monotonic_ns: s.published_monotonic_ns,
                    received_monotonic_ns: monotonic_ns(),
                    published_monotonic_ns: monotonic_ns(),
                })
                .expect("send");
            answered += 1;
        }
        std::hint::spin_loop();
    }
    let st = plant.wait().expect("plant exits");
    assert_eq!(st.code(), Some(3), "safe stop exit status");
    let r = json(&dir.join("plant.json"));
    assert_eq!(r["ended"], "safe_stop");
    assert_eq!(r["misses"]["total"], 100);
    assert_eq!(r["steps"], 100);
    // Each step's miss is BAD_VERSION when at least one refused answer reached the plant
    // while it handled the step (before the next tick), else MISSING. How many answers come
    // in time depends on the machine's load (this test's controller is a spinning thread
    // beside two processes on two cores), so the counts are checked against each other, not
    // against fixed shares: every miss is one of the two codes, each BAD_VERSION step refused
    // at least one answer, nothing was refused that was not sent, and every refusal is an
    // event.
    let bad = r["misses"]["bad_version"].as_u64().expect("n");
    let missing = r["misses"]["missing"].as_u64().expect("n");
    let refused = r["refused_samples"].as_u64().expect("n");
    eprintln!("{bad} BAD_VERSION and {missing} MISSING steps; {refused} of {answered} answers refused");
    assert_eq!(bad + missing, 100, "{}", r["misses"]);
    assert!(bad >= 1, "no refused answer was told as BAD_VERSION: {}", r["misses"]);
    assert!(
        bad <= refused && refused <= answered,
        "{bad} BAD_VERSION steps, {refused} refused, {answered} sent"
    );
    let events = r["events"].as_array().expect("events");
    let count = |k: u32| events.iter().filter(|e| e["kind"] == k).count();
    assert_eq!(
        count(event_kind::SAMPLE_REFUSED) as u64,
        refused,
        "one event per refusal"
    );
    assert_eq!(count(event_kind::DEADLINE_MISS), 100);
    assert_eq!(count(event_kind::SAFE_STOP), 1);
    assert!(
        events
            .iter()
            .any(|e| e["kind"] == event_kind::DEADLINE_MISS && e["value"] == f64::from(answer::BAD_VERSION))
    );
    drop(actuator);
    drop(sensor);
    drop(node);
    let _ = wire_contract::instance::remove_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_controller_is_detected_and_a_restarted_one_rejoins() {
    let _q = quiet();
    let dir = scratch("rejoin");
    let inst = instance("rejoin");
    let cfg = config_variant(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[("duration_s = 10.0", "duration_s = 3.0")],
        "",
    );
    let controller = || processes::controller_rt(&inst, &cfg).spawn().expect("controller-rt");
    let mut first = controller();
    let mut plant = processes::plant_rt(&inst, &cfg)
        .arg("--out")
        .arg(&dir)
        .spawn()
        .expect("plant-rt");
    // The loop is going: a third of the run answered, however long the start took.
    processes::wait_for_step(&inst, 1000, Duration::from_secs(30));
    let killed_ns = monotonic_ns();
    first.kill().expect("SIGKILL");
    first.wait().expect("reaped");
    // Reaped: dead for sure by now (the kernel tears a process down for a while after
    // SIGKILL; iceoryx2 sees the node dead once its files are closed, before the reap).
    let reaped_ns = monotonic_ns();
    std::thread::sleep(Duration::from_millis(300));
    let restarted_ns = monotonic_ns();
    let mut second = controller();
    assert!(plant.wait().expect("plant").success(), "plant completes");
    assert!(
        second.wait().expect("controller").success(),
        "the second controller ends with the run"
    );
    let r = json(&dir.join("plant.json"));
    assert_eq!(r["ended"], "completed");
    let events = r["events"].as_array().expect("events");
    let dead = events
        .iter()
        .find(|e| e["kind"] == event_kind::PEER_DEAD)
        .expect("PEER_DEAD reported");
    let detected_ns = dead["monotonic_ns"].as_u64().expect("ns");
    let after_kill_ms = (detected_ns as f64 - killed_ns as f64) * 1e-6;
    let after_reap_ms = (detected_ns as f64 - reaped_ns as f64) * 1e-6;
    eprintln!(
        "controller death detected {after_kill_ms:.3} ms after SIGKILL, {after_reap_ms:.3} ms after the reap (reaped {:.3} ms after SIGKILL)",
        (reaped_ns - killed_ns) as f64 * 1e-6
    );
    assert!(after_kill_ms > 0.0, "detected before the kill");
    // Detected at the first step whose deadline passed with the process gone: the plant
    // checks the controller's process at each miss. In steps, which a loaded machine does not
    // change (a late plant settles the same steps, later): the step of PEER_DEAD is at most
    // the first whose deadline `t0 + k T + D` is at or after the reap.
    let t0 = events
        .iter()
        .find(|e| e["kind"] == event_kind::RUN_STARTED)
        .and_then(|e| e["monotonic_ns"].as_u64())
        .expect("RUN_STARTED");
    let (period_ns, deadline_ns) = (
        1_000_000,
        (r["timing"]["deadline_s"].as_f64().expect("deadline_s") * 1e9) as u64,
    );
    let first_after_reap = (reaped_ns.saturating_sub(t0 + deadline_ns)).div_ceil(period_ns);
    let dead_step = dead["step"].as_u64().expect("step");
    let said = format!("PEER_DEAD at step {dead_step}, the first deadline after the reap is step {first_after_reap}'s");
    eprintln!("{said}");
    assert!(dead_step <= first_after_reap, "{said}");
    let rejoined = events
        .iter()
        .find(|e| e["kind"] == event_kind::PEER_JOINED && e["monotonic_ns"].as_u64() > Some(detected_ns))
        .expect("PEER_JOINED after the restart");
    assert!(
        rejoined["monotonic_ns"].as_u64() > Some(restarted_ns),
        "rejoined after the restart: {rejoined}"
    );
    let misses = r["misses"]["total"].as_u64().expect("n");
    assert!(misses >= 250, "the 300 ms gap shows as misses: {misses}");
    let _ = wire_contract::instance::remove_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}
