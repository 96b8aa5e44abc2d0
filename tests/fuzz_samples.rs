//! Property tests of the sample validators (proptest) on arbitrary bit patterns and on the
//! edge values a broken peer sends, and the same garbage sent by a rogue peer into real
//! processes: plant-rt and controller-rt refuse and count it, never apply it, never panic.
//!
//! `PROPTEST_CASES` overrides the case counts; each test prints how many inputs it judged.

use iceoryx2::prelude::PortFactory;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestRunner};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wire_contract::ports::{self, NODE_CONTROLLER, NODE_PLANT};
use wire_contract::validate::{ActuatorVerdict, SENSOR_VALUE_LIMIT, SensorRefusal, check_actuator, check_sensor};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, Event, GroundTruth, SENSOR_FLAG_END_OF_RUN, SensorSample, Stream, event_kind,
};

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn runner(n: u32) -> TestRunner {
    TestRunner::new(Config {
        cases: n,
        failure_persistence: None,
        ..Config::default()
    })
}

/// Doubles as a broken peer writes them: any bit pattern, and the edge values.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>().prop_map(f64::from_bits),
        Just(f64::NAN),
        Just(-f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(-0.0),
        Just(1e4),
        Just(1e4 + 1e-9),
        Just(SENSOR_VALUE_LIMIT),
        Just(SENSOR_VALUE_LIMIT * 1.000001),
        -2e4f64..2e4,
    ]
}

fn any_version() -> impl Strategy<Value = u32> {
    prop_oneof![4 => Just(CONTRACT_VERSION), 1 => any::<u32>()]
}

fn any_actuator() -> impl Strategy<Value = ActuatorSample> {
    (
        any_version(),
        any::<u32>(),
        prop_oneof![Just(5u64), Just(4), Just(6), any::<u64>()],
        any_f64(),
        any::<[u64; 3]>(),
    )
        .prop_map(|(v, flags, seq, u, t)| ActuatorSample {
            contract_version: v,
            flags,
            answers_sequence: seq,
            u_command_n: u,
            sensor_published_monotonic_ns: t[0],
            received_monotonic_ns: t[1],
            published_monotonic_ns: t[2],
        })
}

fn any_sensor() -> impl Strategy<Value = SensorSample> {
    (
        any_version(),
        prop_oneof![Just(0u32), Just(SENSOR_FLAG_END_OF_RUN), any::<u32>()],
        any::<u64>(),
        any_f64(),
        any::<u64>(),
        any_f64(),
        [any_f64(), any_f64(), any_f64(), any_f64()],
        any_f64(),
    )
        .prop_map(|(v, flags, seq, t, ns, y, x, r)| SensorSample {
            contract_version: v,
            flags,
            sequence: seq,
            sim_time_s: t,
            published_monotonic_ns: ns,
            y_measured_m: y,
            state_measured: x,
            reference_m: r,
        })
}

#[test]
fn the_actuator_validator_accepts_exactly_the_valid_answers() {
    let limit = 1e4;
    let mut r = runner(cases(40_000));
    let accepted = Cell::new(0u64);
    let n = Cell::new(0u64);
    let res = r.run(
        &(any_actuator(), prop_oneof![Just(5u64), any::<u64>()]),
        |(s, expected)| {
            n.set(n.get() + 1);
            let v = check_actuator(&s, expected, limit);
            let valid = s.contract_version == CONTRACT_VERSION
                && s.answers_sequence == expected
                && s.u_command_n.is_finite()
                && s.u_command_n.abs() <= limit;
            match v {
                ActuatorVerdict::Answer(u) => {
                    accepted.set(accepted.get() + 1);
                    prop_assert!(valid, "{s:?} accepted for {expected}");
                    prop_assert_eq!(u.to_bits(), s.u_command_n.to_bits());
                }
                other => {
                    prop_assert!(!valid, "{s:?} refused as {other:?}");
                    // Every refusal has a miss code.
                    prop_assert!(other.code().is_miss());
                    if s.contract_version != CONTRACT_VERSION {
                        prop_assert_eq!(other, ActuatorVerdict::BadVersion);
                    }
                }
            }
            Ok(())
        },
    );
    eprintln!(
        "actuator samples: {} inputs, {} accepted, no panic",
        n.get(),
        accepted.get()
    );
    if let Err(e) = res {
        panic!("{e}");
    }
    assert!(accepted.get() > 0);
}

#[test]
fn the_sensor_validator_refuses_every_impossible_sample() {
    let mut r = runner(cases(40_000));
    let accepted = Cell::new(0u64);
    let n = Cell::new(0u64);
    let res = r.run(&any_sensor(), |s| {
        n.set(n.get() + 1);
        let values = [
            s.y_measured_m,
            s.reference_m,
            s.state_measured[0],
            s.state_measured[1],
            s.state_measured[2],
            s.state_measured[3],
        ];
        let finite = s.sim_time_s.is_finite() && values.iter().all(|v| v.is_finite());
        let possible = s.sim_time_s >= 0.0
            && s.flags & !SENSOR_FLAG_END_OF_RUN == 0
            && values.iter().all(|v| v.abs() <= SENSOR_VALUE_LIMIT);
        match check_sensor(&s) {
            Ok(()) => {
                accepted.set(accepted.get() + 1);
                prop_assert!(
                    s.contract_version == CONTRACT_VERSION && finite && possible,
                    "{s:?} accepted"
                );
            }
            Err(SensorRefusal::BadVersion) => prop_assert!(s.contract_version != CONTRACT_VERSION),
            Err(SensorRefusal::NotFinite) => prop_assert!(s.contract_version == CONTRACT_VERSION && !finite),
            Err(SensorRefusal::Impossible) => {
                prop_assert!(s.contract_version == CONTRACT_VERSION && finite && !possible)
            }
        }
        Ok(())
    });
    eprintln!(
        "sensor samples: {} inputs, {} accepted, no panic",
        n.get(),
        accepted.get()
    );
    if let Err(e) = res {
        panic!("{e}");
    }
    assert!(accepted.get() > 0);
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The 10 s real-time Comp1 config, 2 s long, with `realtime_keys` added to its `[realtime]`.
fn short_config(dir: &Path, realtime_keys: &str) -> PathBuf {
    let text = config_file::standalone_text(&repo("configs/realtime/scenario1_comp1_10s.toml"))
        .expect("config")
        .replace("duration_s = 10.0", "duration_s = 2.0");
    assert!(text.contains("[realtime]\n"), "{text}");
    let p = dir.join("config.toml");
    std::fs::write(
        &p,
        text.replace("[realtime]\n", &format!("[realtime]\n{realtime_keys}")),
    )
    .expect("config");
    p
}

/// A rogue controller answers every sample with random garbage (right type name: the
/// contract's checks must catch it); plant-rt refuses or counts each as a miss, never
/// applies it, and completes.
#[test]
fn a_plant_fed_garbage_answers_refuses_them_and_never_applies_one() {
    // Made before the run: generating them is slow in a debug build.
    let mut source = runner(1);
    let garbage = any_actuator();
    let pool: Vec<ActuatorSample> = (0..8192)
        .map(|_| garbage.new_tree(&mut source).expect("value").current())
        .collect();
    let inst = format!("fz_plant_{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("fuzz-plant-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    // Lockstep (deterministic whatever the load: each step ends with a NaN answer if nothing
    // decided it before), a plausibility range of 1 N (random commands in it keep the plant
    // bounded), hold the last command on a miss.
    let cfg = short_config(&dir, "command_limit_n = 1.0\n");
    let mut plant = Command::new(env!("CARGO_BIN_EXE_plant-rt"))
        .args(["--instance", &inst, "--mode", "lockstep", "--out"])
        .arg(&dir)
        .arg("--config")
        .arg(&cfg)
        .stdout(Stdio::null())
        .spawn()
        .expect("plant-rt");
    let mut valid: std::collections::HashMap<u64, Vec<u64>> = std::collections::HashMap::new();
    let sent = {
        let node = ports::create_node(&inst, NODE_CONTROLLER).expect("node");
        let sensor_service = ports::open_stream::<SensorSample>(&node, &inst, Stream::Sensor).expect("sensor");
        let sensor = ports::subscriber(&sensor_service, &inst, Stream::Sensor, 16).expect("sub");
        let act_service = ports::open_stream::<ActuatorSample>(&node, &inst, Stream::Actuator).expect("actuator");
        let actuator = ports::publisher(&act_service, &inst, Stream::Actuator).expect("pub");
        let mut next = pool.iter().cycle();
        let mut sent = 0u64;
        let until = Instant::now() + Duration::from_secs(120);
        'outer: while Instant::now() < until {
            // The newest sample only, as a controller does.
            let mut newest = None;
            while let Some(s) = sensor.receive().expect("receive") {
                newest = Some(*s.payload());
            }
            if let Some(s) = newest {
                if s.flags & SENSOR_FLAG_END_OF_RUN != 0 {
                    break 'outer;
                }
                // Every 4th step a valid answer first (it must be applied).
                if s.sequence % 4 == 0 {
                    let u = 0.5 * (s.sequence as f64 * 0.01).sin();
                    actuator
                        .send_copy(ActuatorSample {
                            contract_version: CONTRACT_VERSION,
                            flags: 0,
                            answers_sequence: s.sequence,
                            u_command_n: u,
                            sensor_published_monotonic_ns: s.published_monotonic_ns,
                            received_monotonic_ns: 0,
                            published_monotonic_ns: 0,
                        })
                        .expect("send");
                    valid.entry(s.sequence).or_default().push(u.to_bits());
                }
                // Two garbage answers per step, one aimed at this step.
                for aim in [true, false] {
                    let mut a = *next.next().expect("cycle");
                    if aim {
                        a.answers_sequence = s.sequence;
                    }
                    if check_actuator(&a, a.answers_sequence, 1.0) == ActuatorVerdict::Answer(a.u_command_n) {
                        valid
                            .entry(a.answers_sequence)
                            .or_default()
                            .push(a.u_command_n.to_bits());
                    }
                    actuator.send_copy(a).expect("send");
                    sent += 1;
                }
                actuator
                    .send_copy(ActuatorSample {
                        contract_version: CONTRACT_VERSION,
                        flags: 0,
                        answers_sequence: s.sequence,
                        u_command_n: f64::NAN,
                        sensor_published_monotonic_ns: s.published_monotonic_ns,
                        received_monotonic_ns: 0,
                        published_monotonic_ns: 0,
                    })
                    .expect("send");
            }
            if plant.try_wait().expect("wait").is_some() {
                break;
            }
            std::hint::spin_loop();
        }
        sent
    };
    let st = plant.wait().expect("plant");
    assert!(st.success(), "plant-rt on garbage answers: {st}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plant.json")).expect("report")).expect("json");
    assert_eq!(r["steps"], 2000);
    let misses = r["misses"]["total"].as_u64().expect("misses");
    let refused = r["refused_samples"].as_u64().expect("refused");
    eprintln!(
        "garbage answers: {sent} sent, {misses} steps missed, {refused} refused, {} stale",
        r["stale_answers"]
    );
    assert!(misses > 1000, "most garbage is no valid answer: {}", r["misses"]);
    assert!(misses <= 1500, "the valid answers are taken: {}", r["misses"]);
    assert!(refused > 0);
    // What the plant applied at each step: a valid answer sent for that step, or the
    // command it held (hold_last); never anything else.
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "u_command_n")
        .expect("u_command_n column");
    let mut prev = 0.0f64;
    let mut applied_valid = 0;
    for (step, line) in lines.enumerate() {
        let u: f64 = line
            .split(',')
            .nth(col)
            .and_then(|x| x.parse().ok())
            .expect("u_command_n");
        assert!(u.is_finite() && u.abs() <= 1.0, "step {step}: applied {u}");
        let sent_valid = valid.get(&(step as u64)).is_some_and(|v| v.contains(&u.to_bits()));
        assert!(
            sent_valid || u.to_bits() == prev.to_bits(),
            "step {step}: applied {u}, neither sent valid nor held"
        );
        applied_valid += usize::from(sent_valid);
        prev = u;
    }
    eprintln!("applied {applied_valid} valid answers, held the rest");
    assert!(applied_valid >= 500, "valid answers among the garbage are applied");
    let events = r["events"].as_array().expect("events");
    assert!(events.iter().any(|e| e["kind"] == event_kind::SAMPLE_REFUSED));
    let _ = wire_contract::instance::remove_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rogue plant publishes random sensor samples (and a few valid ones); controller-rt
/// refuses and counts the impossible ones, answers only valid ones, and ends at the
/// end-of-run sample.
#[test]
fn a_controller_fed_garbage_samples_refuses_and_counts_them() {
    let inst = format!("fz_ctrl_{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("fuzz-ctrl-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let cfg = short_config(&dir, "");
    let node = ports::create_node(&inst, NODE_PLANT).expect("node");
    let sensor_service = ports::open_stream::<SensorSample>(&node, &inst, Stream::Sensor).expect("sensor");
    let sensor = ports::publisher(&sensor_service, &inst, Stream::Sensor).expect("pub");
    let truth_service = ports::open_stream::<GroundTruth>(&node, &inst, Stream::GroundTruth).expect("truth");
    let act_service = ports::open_stream::<ActuatorSample>(&node, &inst, Stream::Actuator).expect("actuator");
    let answers = ports::subscriber(&act_service, &inst, Stream::Actuator, 4096).expect("sub");
    let event_service = ports::open_stream::<Event>(&node, &inst, Stream::Events).expect("events");
    let events = ports::subscriber(&event_service, &inst, Stream::Events, 4096).expect("events sub");
    let mut controller = Command::new(env!("CARGO_BIN_EXE_controller-rt"))
        .args(["--instance", &inst, "--mode", "lockstep", "--out"])
        .arg(&dir)
        .arg("--config")
        .arg(&cfg)
        .stdout(Stdio::null())
        .spawn()
        .expect("controller-rt");
    let until = Instant::now() + Duration::from_secs(30);
    while act_service.dynamic_config().number_of_publishers() == 0 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(50));
    let mut source = runner(1);
    let garbage = any_sensor();
    let (mut valid, mut bad) = (Vec::new(), 0u64);
    let mut answered = Vec::new();
    let mut refusals_seen = 0usize;
    for k in 0..3000u64 {
        let mut s = garbage.new_tree(&mut source).expect("value").current();
        s.flags &= !SENSOR_FLAG_END_OF_RUN;
        if k % 3 == 0 {
            // A valid sample among the garbage.
            s = SensorSample {
                contract_version: CONTRACT_VERSION,
                flags: 0,
                sequence: k,
                sim_time_s: k as f64 * 1e-3,
                published_monotonic_ns: 0,
                y_measured_m: 0.01,
                state_measured: [0.0, 0.01, 0.0, 0.0],
                reference_m: 0.0,
            };
        }
        if check_sensor(&s).is_ok() {
            valid.push(s.sequence);
        } else {
            bad += 1;
        }
        sensor.send_copy(s).expect("send");
        // Paced by the controller, whose sensor queue holds one sample: the next is sent when
        // this one is answered or refused (a SAMPLE_REFUSED event), or after 200 ms for one it
        // neither answers nor refuses, so a loaded machine slows the test instead of
        // overwriting samples the controller has not taken yet.
        let before = answered.len() + refusals_seen;
        let until = Instant::now() + Duration::from_millis(200);
        loop {
            // Taken while the controller runs: a gone publisher's samples are gone with it.
            while let Some(a) = answers.receive().expect("receive") {
                answered.push(a.payload().answers_sequence);
            }
            while let Some(e) = events.receive().expect("receive") {
                refusals_seen += usize::from(e.payload().kind == event_kind::SAMPLE_REFUSED);
            }
            if answered.len() + refusals_seen > before || Instant::now() >= until {
                break;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    std::thread::sleep(Duration::from_millis(100));
    let mut end = SensorSample {
        contract_version: CONTRACT_VERSION,
        flags: SENSOR_FLAG_END_OF_RUN,
        sequence: 3000,
        sim_time_s: 3.0,
        published_monotonic_ns: 0,
        y_measured_m: 0.0,
        state_measured: [0.0; 4],
        reference_m: 0.0,
    };
    sensor.send_copy(end).expect("send");
    while let Some(a) = answers.receive().expect("receive") {
        answered.push(a.payload().answers_sequence);
    }
    let until = Instant::now() + Duration::from_secs(20);
    let st = loop {
        if let Some(st) = controller.try_wait().expect("wait") {
            break st;
        }
        assert!(Instant::now() < until, "controller-rt did not end");
        // Again, in case the first one was overwritten in a full queue.
        end.sequence += 1;
        sensor.send_copy(end).expect("send");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(st.success(), "controller-rt on garbage samples: {st}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("controller.json")).expect("report")).expect("json");
    let refused = r["refused_samples"].as_u64().expect("refused");
    eprintln!(
        "garbage samples: {bad} impossible of 3000 sent, {refused} refused, {} answered",
        answered.len()
    );
    // Every impossible sample is refused and counted (paced: none is overwritten unread; a
    // stall beyond the 200 ms wait could still lose one, hence 99 %).
    assert!(
        refused <= bad && refused * 100 >= bad * 99,
        "{refused} of {bad} refused"
    );
    assert!(
        answered.iter().all(|a| valid.contains(a)),
        "only valid samples are answered"
    );
    assert!(
        answered.len() >= valid.len() / 2,
        "valid samples are answered: {} of {}",
        answered.len(),
        valid.len()
    );
    drop(answers);
    drop(act_service);
    drop(truth_service);
    drop(sensor);
    drop(sensor_service);
    drop(node);
    let _ = wire_contract::instance::remove_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}
