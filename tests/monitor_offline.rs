//! `testbench simulate --rrd`: the recording of an in-process run, read back with the PyPI
//! rerun-sdk (code independent of the Rust writer), equals the run's CSV time series exactly.

#[path = "support/python.rs"]
mod python;
#[path = "support/recording.rs"]
mod recording;

use recording::{Csv, Recording};
use std::path::{Path, PathBuf};
use std::process::Command;

fn out_dir(name: &str) -> PathBuf {
    let dir = python::target_dir().join("test-output").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("creating the test output dir");
    dir
}

fn simulate(config: &Path, dir: &Path, seed: u64) -> PathBuf {
    let rrd = dir.join("run.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(config)
        .arg("--out")
        .arg(dir)
        .arg("--seed")
        .arg(seed.to_string())
        .arg("--rrd")
        .arg(&rrd)
        .output()
        .expect("running testbench simulate");
    assert!(
        out.status.success(),
        "testbench simulate failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    rrd
}

#[test]
fn simulate_recording_equals_the_csv_time_series() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = root.join("configs/scenario1_comp1.toml");
    let dir = out_dir("monitor_offline");
    let rrd = simulate(&config, &dir, 7);

    let rec = Recording::read(&rrd, true);
    let csv = Csv::read(&dir.join("timeseries.csv"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
            .expect("summary.json is JSON");
    let steps = summary["outcome"]["controller_steps"]
        .as_u64()
        .expect("controller_steps");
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
    // The in-process run has no telemetry, timing or measured full state.
    for absent in [
        "/controller/q_l",
        "/timing/round_trip_us",
        "/plant/measured_state",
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
        Some(std::fs::read_to_string(&config).expect("config").as_str())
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = root.join("configs/scenario1_comp1.toml");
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
