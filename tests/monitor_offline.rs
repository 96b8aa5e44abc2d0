//! `testbench simulate --rrd`: the recording of an in-process run, read back with the PyPI
//! rerun-sdk (code independent of the Rust writer), equals the run's CSV time series exactly.

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;
#[path = "support/recording.rs"]
mod recording;

use processes::{json, repo};
use recording::{Csv, Recording};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A folder of its own for a test under `target/test-output`, emptied (kept after the test).
fn out_dir(name: &str) -> PathBuf {
    processes::fresh_dir(python::target_dir().join("test-output").join(name))
}

fn simulate(config: &Path, dir: &Path, seed: u64) -> PathBuf {
    let rrd = dir.join("run.rrd");
    simulate_to(config, dir, seed, Some(&rrd));
    rrd
}

fn simulate_to(config: &Path, dir: &Path, seed: u64, rrd: Option<&Path>) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_testbench"));
    cmd.arg("simulate")
        .arg(config)
        .arg("--out")
        .arg(dir)
        .arg("--seed")
        .arg(seed.to_string());
    if let Some(rrd) = rrd {
        cmd.arg("--rrd").arg(rrd);
    }
    let out = cmd.output().expect("running testbench simulate");
    assert!(
        out.status.success(),
        "testbench simulate failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The two rule bases of a QRC controller, each one entity whose legend is its rules' names in
/// telemetry order, and no other rule entity.
fn check_rule_bases(rec: &Recording, groups: &[monitor::paths::RuleGroup]) {
    let sizes: Vec<(&str, usize)> = groups.iter().map(|g| (g.path.as_str(), g.rules.len())).collect();
    assert_eq!(
        sizes,
        [("controller/rules/spring_model", 17), ("controller/rules/behavior", 10)]
    );
    for g in groups {
        let legend = &rec.statics[&format!("/{}", g.path)]["SeriesLines:names"];
        assert_eq!(*legend, serde_json::json!(g.names), "{}: legend", g.path);
    }
    let recorded: Vec<&String> = rec
        .scalars
        .keys()
        .filter(|k| k.starts_with("/controller/rules"))
        .collect();
    assert_eq!(recorded.len(), groups.len(), "{recorded:?}");
}

/// A QRC run in-process: the controller telemetry (Q_L, the estimate, every rule by name) and
/// the controller's execution time are recorded one row per step under the monitor's paths,
/// equal to the config's controller replayed on the run's time series; the recorded run is the
/// run without `--rrd`, bit for bit.
#[test]
fn simulate_recording_has_the_controller_telemetry() {
    let config = repo("configs/scenario1_qrc_b_pfi.toml");
    let dir = out_dir("monitor_offline_qrc");
    let rrd = simulate(&config, &dir, 11);
    let plain = out_dir("monitor_offline_qrc_plain");
    simulate_to(&config, &plain, 11, None);
    assert!(!plain.join("run.rrd").exists());
    let a = std::fs::read(dir.join("timeseries.csv")).expect("timeseries.csv");
    let b = std::fs::read(plain.join("timeseries.csv")).expect("timeseries.csv");
    assert!(a == b, "recording changed the run: the time series differ");

    let rec = Recording::read(&rrd, true);
    let csv = Csv::read(&dir.join("timeseries.csv"));
    let steps = csv.rows() as u64;
    assert!(steps >= 10_000, "{steps} steps");

    let mut controller = hil_runtime::controller_loop::config::ControllerProcessConfig::load(&config)
        .expect("QRC config")
        .controller()
        .expect("builds");
    let names = controller.rule_names();
    assert_eq!(names.len(), 27, "{names:?}");
    let groups = monitor::paths::rule_groups(&names, names.len());
    let measured = rec.rows("/plant/measured_state");
    assert_eq!(measured.step.len() as u64, steps, "measured_state: one row per step");
    let record = rec.controller_record(&groups, steps);
    let times = csv.column("time_s");
    let y = csv.column("y_measured_m");
    let reference = csv.column("reference_m");
    let u_cmd = csv.column("u_command_n");
    let mut fired = vec![false; names.len()];
    for (k, &state_measured) in record.measured_state.iter().enumerate() {
        let reading = plant_rt::SensorReading {
            step: k as u64,
            time_s: times[k],
            y_m: y[k],
            state_measured,
            reference_m: reference[k],
        };
        let u = controller.step(&reading);
        assert!(
            recording::same(u, u_cmd[k]),
            "u at step {k}: replay {u:?}, csv {:?}",
            u_cmd[k]
        );
        record.assert_step(k, &controller.introspection(), &names);
        for (r, series) in record.rules.iter().enumerate() {
            fired[r] |= series[k] > 0.0;
        }
    }
    assert!(
        fired.iter().filter(|f| **f).count() >= 10,
        "rules that fired: {fired:?}"
    );
    check_rule_bases(&rec, &groups);
    // The one timing path in-process: the controller's step, measured around it.
    let exec = rec.dense_series("/timing/controller_exec_us", steps);
    assert!(exec.values.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(exec.values.iter().any(|v| *v > 0.0), "no execution time measured");
    assert!(
        rec.views.iter().any(|v| v == "Q_L and rule activity"),
        "{:?}",
        rec.views
    );
}

#[test]
fn simulate_recording_equals_the_csv_time_series() {
    let config = repo("configs/scenario1_comp1.toml");
    let dir = out_dir("monitor_offline");
    let rrd = simulate(&config, &dir, 7);

    let rec = Recording::read(&rrd, true);
    let csv = Csv::read(&dir.join("timeseries.csv"));
    let summary = json(&dir.join("summary.json"));
    let steps = summary["steps"].as_u64().expect("controller_steps");
    assert_eq!(csv.rows() as u64, steps);
    assert!(steps > 1000);

    assert_eq!(rec.recordings, 1);
    assert_eq!(rec.application_id.as_deref(), Some("acc_hil_testbench"));

    // Every series the in-process run has: one row per step, values bit for bit.
    for (path, column) in [
        ("/plant/reference", "reference_m"),
        ("/plant/y_measured", "y_measured_m"),
        ("/plant/y", "x2_m"),
        ("/plant/x1", "x1_m"),
        ("/plant/x1_dot", "x1_dot_m_per_s"),
        ("/plant/x2_dot", "x2_dot_m_per_s"),
        ("/plant/spring_length", "spring_length_m"),
        ("/actuator/u_cmd", "u_command_n"),
        ("/actuator/u_applied", "u_applied_n"),
    ] {
        let series = rec.dense_series(path, steps);
        let expected = csv.column(column);
        for (k, (got, want)) in series.values.iter().zip(&expected).enumerate() {
            assert!(
                recording::same(*got, *want),
                "{path} at step {k}: recording {got:?}, timeseries.csv {want:?}"
            );
        }
        let times = csv.column("time_s");
        for (k, (&got, &t)) in series.sim_time_ns.iter().zip(&times).enumerate() {
            assert_eq!(got, (t * 1e9).round() as i64, "{path}: sim_time at step {k}");
        }
    }
    // The in-process run has no held command and of the timing only the controller's
    // execution time: nothing travels, waits or can be late.
    for absent in [
        "/actuator/u_held",
        "/timing/round_trip_us",
        "/timing/wakeup_error_us",
        "/timing/misses_total",
        "/plant/x2",
    ] {
        assert!(
            !rec.scalars.contains_key(absent),
            "{absent} should not be recorded in-process"
        );
    }
    // No misses in a lockstep in-process run: no deadline-miss events.
    assert_eq!(rec.deadline_miss_events(), 0);

    // Static data: config text, seed, contract version, git revision.
    let info = &rec.statics["/run/info"];
    assert_eq!(info["seed"], "7");
    assert_eq!(info["contract_version"], wire_contract::CONTRACT_VERSION.to_string());
    assert!(info["git_revision"].as_str().is_some_and(|g| !g.is_empty()));
    assert_eq!(
        rec.statics["/run/config"]["TextDocument:text"].as_str(),
        Some(config_file::resolved_text(&config).expect("config").as_str()),
        "the resolved config, as `testbench run` records it"
    );
    // Named, coloured series.
    assert_eq!(rec.statics["/plant/y"]["SeriesLines:names"], "y = x2 true [m]");
    assert!(rec.statics["/actuator/u_cmd"]["SeriesLines:colors"].is_u64());

    // The blueprint travels with the recording, with the panels an in-process run has.
    assert_eq!(rec.blueprints, 1);
    for view in [
        "y and reference",
        "spring length L",
        "u commanded and applied",
        "events",
    ] {
        assert!(
            rec.views.iter().any(|v| v == view),
            "view {view:?} missing: {:?}",
            rec.views
        );
    }
}

#[test]
fn simulate_without_rrd_writes_no_recording_and_a_bad_path_is_an_error() {
    let config = repo("configs/scenario1_comp1.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(&config)
        .arg("--rrd")
        .arg("/nonexistent-dir/run.rrd")
        .output()
        .expect("running testbench simulate");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent-dir/run.rrd"), "{err}");
}
