//! The recorder library on its own: a recording with small windows (many chunk boundaries)
//! read back with the PyPI rerun-sdk equals what was fed, one row per step for every series
//! (the rules in one entity per rule base), constant values and changing ones alike.

#[path = "../../tests/support/python.rs"]
mod python;
#[path = "../../tests/support/recording.rs"]
mod recording;

use monitor::{Recorder, RecorderOptions, RunInfo, Source};
use recording::{Recording, same};
use std::time::Duration;
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, ControllerInfo, ControllerTelemetry, Event, EventKind, GroundTruth, MAX_RULES,
    PlantInfo, PlantOutputs, SensorSample, StepTiming,
};

/// The bridge timing of an answered step `k` (a run with a remote controller): network round
/// trip 100 us + k ns, the other fields distinct per step.
fn bridge_timing(k: u64) -> wire_contract::BridgeTiming {
    let rtt = 100_000 + k;
    wire_contract::BridgeTiming {
        contract_version: CONTRACT_VERSION,
        flags: wire_contract::BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN,
        sequence: k,
        sensor_put_monotonic_ns: 1_000_000_000 + k * 1_000_000 + 1_000,
        actuator_received_monotonic_ns: 1_000_000_000 + k * 1_000_000 + 1_000 + rtt + 60_000,
        outbound_queueing_ns: 1_000 + k,
        remote_turnaround_ns: 60_000,
        network_round_trip_ns: rtt,
        one_way_latency_ns: rtt / 2,
        inbound_queueing_ns: 2_000 + k,
        bridge_cost_ns: 3_000 + k,
        remote_bridge_cost_ns: 4_000 + k,
        bridge_cpu_ns: 2_500 + k,
        remote_bridge_cpu_ns: 3_500 + k,
    }
}

/// A deterministic, irregular value for step `k` and channel `c` (an LCG: no structure that
/// could hide an off-by-one).
fn value(k: u64, c: u64) -> f64 {
    let x = (k
        .wrapping_mul(6364136223846793005)
        .wrapping_add(c.wrapping_mul(1442695040888963407)))
        >> 11;
    (x as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// Firing strength of rule `r` at step `k`: long runs of zeros, runs of a constant, and
/// stretches that change every step, with NaN and -0.0 thrown in.
fn firing(k: u64, r: usize) -> f64 {
    match r {
        0 => 0.0,
        1 => {
            if (k / 13).is_multiple_of(3) {
                value(k, 99).abs()
            } else {
                0.0
            }
        }
        2 => ((k / 40) % 4) as f64 / 4.0,
        3 => {
            if k % 97 == 5 {
                f64::NAN
            } else if k % 89 == 3 {
                -0.0
            } else {
                0.5
            }
        }
        _ => value(k, r as u64).abs(),
    }
}

const STEPS: u64 = 500;
const RULES: usize = 5;

#[test]
fn small_windows_read_back_exactly() {
    let opts = RecorderOptions {
        batch_rows: 7,
        flush_interval: Duration::from_secs(3600),
        ..RecorderOptions::default()
    };
    let (stats, path) = record_and_check("small", opts);
    assert!(!stats.footer_dropped, "{} chunks", stats.chunks);
    python::rrd_verify(&path, true);
}

/// A footer bound below the recording's chunk count: the footer is given up (its memory
/// freed), the file closes without one, and reads back just the same.
#[test]
fn a_footer_given_up_to_bound_memory_leaves_the_same_data() {
    let opts = RecorderOptions {
        batch_rows: 7,
        flush_interval: Duration::from_secs(3600),
        footer: monitor::sink::FooterPolicy { max_chunks: 50 },
    };
    let (stats, path) = record_and_check("no_footer", opts);
    assert!(stats.chunks > 50, "{} chunks", stats.chunks);
    assert!(stats.footer_dropped);
    python::rrd_verify(&path, false);
    let r = Recording::read(&path, false);
    assert!(
        r.logs["/monitor/log"]
            .iter()
            .any(|e| e.text.starts_with("file footer given up after 50 chunks")),
        "the monitor log says why the footer is missing"
    );
}

fn record_and_check(name: &str, opts: RecorderOptions) -> (monitor::RecorderStats, std::path::PathBuf) {
    let dir = python::target_dir()
        .join("test-output")
        .join("monitor_recorder_readback");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join(format!("{name}.rrd"));
    let _ = std::fs::remove_file(&path);
    let mut info = RunInfo::new(Source::Ipc {
        instance: "readback".into(),
    });
    info.seed = Some(42);
    info.controller_period_s = Some(0.001);
    info.config_text = Some("[run]\nseed = 42\n".into());
    info.config_files = vec![("qrc/rules.toml".into(), "rules = 1\n".into())];
    let mut rec = Recorder::create(&path, &info, opts).expect("create");
    // The names come as the controller sends them over IPC, before its first telemetry.
    let names = [
        "spring/r01 negative".to_string(),
        "spring/r02".into(),
        "behavior/r01".into(),
    ];
    rec.controller_info(&ControllerInfo::new("qrc", &names, 1))
        .expect("info");
    let mut misses = 0u64;
    for k in 0..STEPS {
        rec.sensor(&SensorSample {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            sequence: k,
            sim_time_s: k as f64 * 0.001,
            published_monotonic_ns: 1_000_000_000 + k * 1_000_000,
            y_measured_m: value(k, 0),
            state_measured: [value(k, 1), value(k, 2), value(k, 3), value(k, 4)],
            reference_m: 0.5,
        })
        .expect("sensor");
        rec.ground_truth(&GroundTruth {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            sequence: k,
            sim_time_s: k as f64 * 0.001,
            state: [value(k, 5), value(k, 6), value(k, 7), value(k, 8)],
            spring_length_m: value(k, 9),
            u_held_n: value(k, 10),
            u_applied_n: value(k, 11),
        })
        .expect("truth");
        // The controller skips every 11th step.
        if k % 11 != 4 {
            rec.actuator(&ActuatorSample {
                contract_version: CONTRACT_VERSION,
                flags: 0,
                answers_sequence: k,
                u_command_n: value(k, 12),
                sensor_published_monotonic_ns: 0,
                received_monotonic_ns: 0,
                published_monotonic_ns: 1_000_000_000 + k * 1_000_000 + 5000,
            })
            .expect("actuator");
            let mut f = [0.0; MAX_RULES];
            for (r, slot) in f.iter_mut().enumerate().take(RULES) {
                *slot = firing(k, r);
            }
            rec.telemetry(&ControllerTelemetry {
                contract_version: CONTRACT_VERSION,
                rule_count: RULES as u32,
                sequence: k,
                estimate: [value(k, 13); 4],
                q_l: value(k, 14),
                execution_ns: 700,
                rule_firing: f,
            })
            .expect("telemetry");
            rec.bridge_timing(&bridge_timing(k)).expect("bridge timing");
        } else {
            misses += 1;
            rec.event(&Event::new(EventKind::DeadlineMiss, k, 0, 2.0, "answer missing"))
                .expect("event");
        }
        rec.timing(&StepTiming {
            contract_version: CONTRACT_VERSION,
            answer: 0,
            sequence: k,
            tick_monotonic_ns: 1_000_000_000 + k * 1_000_000,
            wakeup_error_ns: (k % 17) as i64 * 1000 - 3000,
            round_trip_ns: 1234 + k,
            controller_execution_ns: 700,
            misses_total: misses,
        })
        .expect("timing");
    }
    rec.event(&Event::new(EventKind::PeerDead, 321, 0, 0.5, "controller died"))
        .expect("event");
    rec.event(&Event::new(EventKind::FaultCleared, 100, 0, 0.0, "#0 drop"))
        .expect("event");
    rec.event(&Event::new(EventKind::ProcessRestarted, 200, 0, 1.0, "controller-rt"))
        .expect("event");
    // a kind of a newer contract revision: not an EventKind here, still recorded
    let newer = Event {
        kind: 99,
        ..Event::new(EventKind::RunEnded, 300, 0, 2.0, "from a newer contract")
    };
    rec.event(&newer).expect("event");
    let stats = rec.finish().expect("finish");
    assert_eq!(stats.sensor, STEPS);
    assert_eq!(stats.deadline_misses, misses);
    assert_eq!(stats.bridge_timing, STEPS - misses);

    let r = Recording::read(&path, false);
    let dense = |p: &str, c: u64| {
        let s = r.dense_series(p, STEPS);
        for (k, v) in s.values.iter().enumerate() {
            assert!(same(*v, value(k as u64, c)), "{p} at step {k}: {v:?}");
        }
        for (k, t) in s.sim_time_ns.iter().enumerate() {
            assert_eq!(*t, k as i64 * 1_000_000, "{p}: sim_time at step {k}");
        }
    };
    dense("/plant/y_measured", 0);
    dense("/plant/y", 6);
    dense("/plant/x1", 5);
    dense("/plant/x1_dot", 7);
    dense("/plant/x2_dot", 8);
    assert!(!r.scalars.contains_key("/plant/x2"), "x2 is plant/y");
    dense("/plant/spring_length", 9);
    dense("/actuator/u_held", 10);
    dense("/actuator/u_applied", 11);
    let measured = r.rows("/plant/measured_state");
    for (i, row) in measured.values.iter().enumerate() {
        let k = measured.step[i] as u64;
        let want: Vec<f64> = (1..=4).map(|c| value(k, c)).collect();
        assert_eq!(row.len(), 4);
        assert!(
            row.iter().zip(&want).all(|(a, b)| same(*a, *b)),
            "measured_state at step {k}"
        );
    }
    // Wall time of a sensor sample: its CLOCK_MONOTONIC stamp mapped by one offset.
    let w = r.rows("/plant/y_measured");
    let offset = w.wall_time_ns[0] - 1_000_000_000;
    for (s, t) in w.step.iter().zip(&w.wall_time_ns) {
        assert_eq!(*t - offset, 1_000_000_000 + s * 1_000_000);
    }

    let answered: Vec<u64> = (0..STEPS).filter(|k| k % 11 != 4).collect();
    let u = r.rows("/actuator/u_cmd");
    let mut got: Vec<(i64, f64)> = u.step.iter().zip(&u.values).map(|(s, v)| (*s, v[0])).collect();
    got.sort_by_key(|g| g.0);
    assert_eq!(got.len(), answered.len());
    for ((s, v), k) in got.iter().zip(&answered) {
        assert_eq!(*s, *k as i64);
        assert!(same(*v, value(*k, 12)));
    }

    // Rules: one entity per rule base (spring model, behavior, and the two the info does not
    // name), each row holding every rule of the base in telemetry order, one row per answered
    // step (the steps with telemetry), exact values, constant or not.
    let groups: [(&str, &[usize], &[&str]); 3] = [
        (
            "/controller/rules/spring_model",
            &[0, 1],
            &["spring/r01 negative", "spring/r02"],
        ),
        ("/controller/rules/behavior", &[2], &["behavior/r01"]),
        ("/controller/rules/unnamed", &[3, 4], &["rule_04", "rule_05"]),
    ];
    for (p, rules, names) in groups {
        let rows = r.rows(p);
        let mut order: Vec<usize> = (0..rows.step.len()).collect();
        order.sort_by_key(|&i| rows.step[i]);
        let steps: Vec<u64> = order.iter().map(|&i| rows.step[i] as u64).collect();
        assert_eq!(steps, answered, "{p}: one row per answered step");
        for &i in &order {
            let k = rows.step[i] as u64;
            assert_eq!(rows.values[i].len(), rules.len(), "{p} at step {k}: one value per rule");
            for (j, &rule) in rules.iter().enumerate() {
                let want = firing(k, rule);
                assert!(
                    same(rows.values[i][j], want),
                    "{p} rule {rule} at step {k}: {:?} vs {want:?}",
                    rows.values[i][j]
                );
            }
        }
        let legend = &r.statics[p]["SeriesLines:names"];
        let want: serde_json::Value = if names.len() == 1 {
            names[0].into()
        } else {
            (*names).into()
        };
        assert_eq!(*legend, want, "{p}: legend names");
    }
    let rule_entities = r.scalars.keys().filter(|k| k.starts_with("/controller/rules/")).count();
    assert_eq!(
        rule_entities,
        groups.len(),
        "one entity per rule base: {:?}",
        r.scalars.keys().collect::<Vec<_>>()
    );

    // Misses: one event per skipped step, the counter exact at every step.
    assert_eq!(r.deadline_miss_events() as u64, misses);
    let counter = r.dense_series("/timing/misses_total", STEPS).values;
    let mut m = 0;
    for (k, c) in counter.iter().enumerate() {
        if k % 11 == 4 {
            m += 1;
        }
        assert_eq!(*c, m as f64, "misses_total at step {k}");
    }
    let dead: Vec<_> = r.logs["/events"]
        .iter()
        .filter(|e| e.text.starts_with("peer dead"))
        .collect();
    assert_eq!(dead.len(), 1);
    assert_eq!(dead[0].step, 321);
    assert_eq!(dead[0].level, "ERROR");
    // Kinds 10 and 11 by name, an unknown kind by its number.
    let line = |step: i64| {
        r.logs["/events"]
            .iter()
            .find(|e| e.step == step)
            .unwrap_or_else(|| panic!("no event at step {step}"))
    };
    assert_eq!(line(100).text, "fault cleared: #0 drop (value 0)");
    assert_eq!(line(100).level, "INFO");
    assert_eq!(line(200).text, "process restarted: controller-rt (value 1)");
    assert_eq!(line(200).level, "WARN");
    assert_eq!(line(300).text, "event kind 99: from a newer contract (value 2)");
    // The bridge's timing: one row per step answered over it, its legend from its first sample.
    for (p, f) in [
        (
            "/timing/bridge/one_way_us",
            (|b| b.one_way_latency_ns) as fn(&wire_contract::BridgeTiming) -> u64,
        ),
        ("/timing/bridge/network_round_trip_us", |b| b.network_round_trip_ns),
        ("/timing/bridge/inbound_queueing_us", |b| b.inbound_queueing_ns),
        ("/timing/bridge/cost_us", |b| b.bridge_cost_ns),
        ("/timing/bridge/remote_turnaround_us", |b| b.remote_turnaround_ns),
        ("/timing/bridge/remote_cost_us", |b| b.remote_bridge_cost_ns),
        ("/timing/bridge/cpu_us", |b| b.bridge_cpu_ns),
        ("/timing/bridge/remote_cpu_us", |b| b.remote_bridge_cpu_ns),
    ] {
        let rows = r.rows(p);
        let mut got: Vec<(i64, f64)> = rows.step.iter().zip(&rows.values).map(|(s, v)| (*s, v[0])).collect();
        got.sort_by_key(|g| g.0);
        let want: Vec<(i64, f64)> = answered
            .iter()
            .map(|&k| (k as i64, f(&bridge_timing(k)) as f64 / 1e3))
            .collect();
        assert_eq!(got, want, "{p}");
    }
    // Without BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN the outbound queueing is a gap at every step.
    let outbound = r.rows("/timing/bridge/outbound_queueing_us");
    assert_eq!(outbound.step.len(), answered.len());
    assert!(outbound.values.iter().all(|v| v[0].is_nan()), "{:?}", outbound.values);
    assert_eq!(
        r.statics["/timing/bridge/one_way_us"]["SeriesLines:names"],
        "bridge one-way estimate [us]"
    );
    let rt = r.dense_series("/timing/round_trip_us", STEPS);
    for (k, v) in rt.values.iter().enumerate() {
        assert_eq!(*v, (1234 + k) as f64 / 1e3);
    }
    assert_eq!(r.statics["/run/info"]["seed"], "42");
    assert_eq!(r.statics["/run/config"]["TextDocument:text"], "[run]\nseed = 42\n");
    read_back_in_rust(&path, misses);
    (stats, path)
}

/// The same file through the project's own reader (`monitor::readback`, the Rerun SDK's
/// decoder), which replay uses: the same values, bit for bit.
fn read_back_in_rust(path: &std::path::Path, misses: u64) {
    let rb = monitor::readback::read(path).expect("reads");
    assert!(rb.truncated.is_none(), "{:?}", rb.truncated);
    assert_eq!(rb.config_text.as_deref(), Some("[run]\nseed = 42\n"));
    assert_eq!(rb.files, [("qrc/rules.toml".to_string(), "rules = 1\n".to_string())]);
    assert_eq!(rb.info.get("seed").map(String::as_str), Some("42"));
    let exact = |p: &str, c: u64| {
        let got = rb.scalar_by_step(p);
        assert_eq!(got.len() as u64, STEPS, "{p}");
        for (k, v) in got {
            assert!(same(v, value(k, c)), "{p} at step {k}: {v:?}");
        }
    };
    exact("plant/y_measured", 0);
    exact("plant/y", 6);
    exact("plant/x1", 5);
    exact("actuator/u_applied", 11);
    for (k, row) in rb.rows_by_step("plant/measured_state") {
        let want: Vec<f64> = (1..=4).map(|c| value(k, c)).collect();
        assert!(
            row.iter().zip(&want).all(|(a, b)| same(*a, *b)),
            "measured_state at step {k}"
        );
    }
    let u = rb.scalar_by_step("actuator/u_cmd");
    assert_eq!(u.len() as u64, STEPS - misses);
    assert!(u.iter().all(|(k, v)| k % 11 != 4 && same(*v, value(*k, 12))));
    let q = rb.scalar_by_step("controller/q_l");
    assert!(q.keys().all(|k| k % 11 != 4) && q.len() as u64 == STEPS - misses);
    let counter = rb.scalar_by_step("timing/misses_total");
    assert_eq!(counter.get(&(STEPS - 1)).copied(), Some(misses as f64));
    let one_way = rb.scalar_by_step("timing/bridge/one_way_us");
    assert_eq!(one_way.len() as u64, STEPS - misses);
    for (k, v) in &one_way {
        assert_eq!(*v, ((100_000 + k) / 2) as f64 / 1e3, "one-way at step {k}");
    }
    let rtt = rb.scalar_by_step("timing/bridge/network_round_trip_us");
    assert!(
        one_way.iter().all(|(k, v)| (*v - rtt[k] / 2.0).abs() <= 0.000_51),
        "one-way = rtt / 2 (to the ns)"
    );
    assert!(
        rb.events
            .iter()
            .any(|(k, t)| *k == 200 && t == "process restarted: controller-rt (value 1)")
    );
    assert_eq!(
        rb.events.iter().filter(|(_, t)| t.starts_with("deadline miss")).count() as u64,
        misses
    );
    // cut short, the file still reads: up to its last whole message, and says so
    let bytes = std::fs::read(path).expect("read");
    let cut = path.with_extension("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    // (the decoder stops at the last whole message; `truncated` names an error if it met one)
    let half = monitor::readback::read(&cut).expect("a cut file still reads");
    let y = half.scalar_by_step("plant/y_measured");
    assert!(!y.is_empty() && (y.len() as u64) < STEPS, "{}", y.len());
    assert!(y.iter().all(|(k, v)| same(*v, value(*k, 0))));
    let _ = std::fs::remove_file(&cut);
    std::fs::write(&cut, b"not a recording at all").expect("write");
    assert!(monitor::readback::read(&cut).is_err(), "not an .rrd: an error");
    let _ = std::fs::remove_file(&cut);
}

#[test]
fn plant_outputs_are_one_entity_each_under_their_names_also_when_values_come_first() {
    let dir = python::target_dir().join("test-output").join("monitor_plant_outputs");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("outputs.rrd");
    let _ = std::fs::remove_file(&path);
    let mut info = RunInfo::new(Source::Ipc {
        instance: "outputs".into(),
    });
    info.controller_period_s = Some(0.001);
    info.plant_outputs = true;
    let opts = RecorderOptions {
        batch_rows: 7,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, &info, opts).expect("create");
    let names = ["angle".to_string(), "motor.speed".into(), "current".into()];
    for k in 0..100u64 {
        // The names come at step 30 (a monitor that joined late and got the values first):
        // the 30 rows before them are recorded under the fallback names.
        if k == 30 {
            rec.plant_info(&PlantInfo::new("DcMotor", &names, 1)).expect("info");
        }
        let values = [value(k, 0), value(k, 1), value(k, 2)];
        rec.plant_outputs(&PlantOutputs::new(k, k as f64 * 1e-3, &values))
            .expect("outputs");
    }
    let stats = rec.finish().expect("finish");
    assert_eq!(stats.plant_outputs, 100);
    let rb = monitor::readback::read(&path).expect("reads");
    for (c, (before, after)) in [
        ("output_01", "angle"),
        ("output_02", "motor_speed"),
        ("output_03", "current"),
    ]
    .iter()
    .enumerate()
    {
        let early = rb.scalar_by_step(&format!("plant/outputs/{before}"));
        let late = rb.scalar_by_step(&format!("plant/outputs/{after}"));
        assert_eq!(early.keys().copied().collect::<Vec<_>>(), (0..30).collect::<Vec<u64>>());
        assert_eq!(
            late.keys().copied().collect::<Vec<_>>(),
            (30..100).collect::<Vec<u64>>()
        );
        for (k, v) in early.iter().chain(late.iter()) {
            assert!(same(*v, value(*k, c as u64)), "{after} at step {k}");
        }
    }
    let _ = std::fs::remove_file(&path);
}
