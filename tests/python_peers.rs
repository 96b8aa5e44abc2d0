//! Foreign peers: the Python controller and plant of `examples/python/` (the PyPI `iceoryx2`
//! 0.10 bindings and numpy, nothing of this workspace) in mixed runs with the Rust processes,
//! and their ctypes layouts checked against docs/wire-contract.md.
//!
//! "Independently" means: the expected response of every mixed run is the in-process
//! `testbench simulate` of the same config, which uses only the Rust code (the `lti` crate's
//! realization and nalgebra matrix exponential for the compensator, `plant_rt::Plant` for the
//! plant). The Python side computes its compensator or plant itself from the same TOML (numpy,
//! its own Taylor matrix exponential); the two share nothing but the config file and the wire
//! contract. They cannot agree bit for bit (different matrix exponentials), so the time series
//! are compared to 1e-9 (measured differences are about 1e-12); a wrong sign, discretization,
//! period, realization or step protocol (an answer applied one period early or late) differs
//! by many orders more.

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;

use processes::{json, read, repo, serial, wait};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// Kept under the target dir for a look after a failure.
fn scratch(test: &str) -> PathBuf {
    processes::fresh_dir(
        python::target_dir()
            .join("test-output")
            .join(format!("python_peers_{test}")),
    )
}

fn instance(test: &str) -> String {
    processes::instance("py", test)
}

/// A copy of a config with some text replaced.
fn config_variant(base: &str, dir: &Path, replace: &[(&str, &str)]) -> PathBuf {
    processes::config_variant(base, dir, replace, "")
}

/// The in-process run of a config: its timeseries.csv and summary.json.
fn simulate(config: &Path, out: &Path) -> (Csv, Value) {
    processes::simulate(config, out);
    (Csv::read(&out.join("timeseries.csv")), json(&out.join("summary.json")))
}

/// A CSV of numbers with a header.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Csv {
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines.next().expect("header").split(',').map(str::to_string).collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|v| {
                        v.parse::<f64>()
                            .unwrap_or_else(|e| panic!("{}: {v:?}: {e}", path.display()))
                    })
                    .collect()
            })
            .collect();
        Self { header, rows }
    }

    /// Largest absolute difference per column; panics unless both have the same shape and
    /// the step, time and reference columns agree exactly.
    fn max_differences(&self, want: &Csv) -> Vec<(String, f64)> {
        assert_eq!(self.header, want.header, "columns");
        assert_eq!(self.rows.len(), want.rows.len(), "rows");
        let mut out: Vec<(String, f64)> = self.header.iter().map(|h| (h.clone(), 0.0)).collect();
        for (i, (a, b)) in self.rows.iter().zip(&want.rows).enumerate() {
            assert_eq!(a[..3], b[..3], "row {i}: step, time_s, reference_m");
            for (j, (x, y)) in a.iter().zip(b).enumerate() {
                let d = (x - y).abs();
                assert!(d.is_finite(), "row {i} column {}: {x} vs {y}", self.header[j]);
                out[j].1 = out[j].1.max(d);
            }
        }
        out
    }
}

/// `testbench run CONFIG --no-monitor --instance INST --out DIR` plus `extra`, output to DIR.out.
fn testbench_run(config: &Path, inst: &str, out: &Path, extra: &[&str]) -> Child {
    let log = std::fs::File::create(out.with_extension("out")).expect("log");
    processes::testbench_run(config, inst, out)
        .arg("--no-monitor")
        .args(extra)
        .stdout(log.try_clone().expect("log"))
        .stderr(log)
        .spawn()
        .expect("testbench run")
}

/// A script of examples/python with the test venv's python, output to `log`.
fn python_peer(script: &str, args: &[&str], log: &Path) -> Child {
    let py = python::python();
    let f = std::fs::File::create(log).expect("log");
    Command::new(py)
        .arg(repo(&format!("examples/python/{script}")))
        .args(args)
        .stdout(f.try_clone().expect("log"))
        .stderr(f)
        .spawn()
        .expect("python peer")
}

fn assert_close(got: &[(String, f64)], tolerance: f64, what: &str) {
    for (column, d) in got {
        assert!(
            *d <= tolerance,
            "{what}: {column} differs from in-process by {d:e} (> {tolerance:e})"
        );
    }
}

/// The paper's metrics of two runs: settling status and times (to one plant step), peaks and
/// efforts (to 1e-9).
fn assert_same_metrics(got: &Value, want: &Value) {
    for key in ["t_y", "t_l"] {
        assert_eq!(got[key]["status"], want[key]["status"], "{key}");
        if let (Some(a), Some(b)) = (got[key]["time_s"].as_f64(), want[key]["time_s"].as_f64()) {
            assert!((a - b).abs() <= 1.001e-3, "{key}: {a} vs {b}");
        }
    }
    for key in ["y_max_m", "effort_abs_n_s", "effort_signed_n_s", "u_abs_max_n"] {
        let (a, b) = (got[key].as_f64().expect(key), want[key].as_f64().expect(key));
        assert!((a - b).abs() <= 1e-9, "{key}: {a} vs {b}");
    }
}

fn us(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN) / 1e3
}

#[test]
fn python_ctypes_layouts_match_the_document() {
    let dir = scratch("layouts");
    let script = repo("examples/python/check_layouts.py");
    let py = python::python();
    let o = Command::new(&py).arg(&script).output().expect("python");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("agrees with"), "{stdout}");
    // The check fails on a document whose table disagrees with the ctypes structures.
    let doc = read(&repo("docs/wire-contract.md"));
    let row = "| 72 | 8 | f64 | reference_m |";
    assert!(doc.contains(row), "the SensorSample table has the row {row}");
    let bad = dir.join("wire-contract.md");
    std::fs::write(&bad, doc.replace(row, "| 64 | 8 | f64 | reference_m |")).expect("write");
    let o = Command::new(&py).arg(&script).arg(&bad).output().expect("python");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("acc_hil_v1_SensorSample"), "{stderr}");
}

/// The Python controller (Ly's compensator) against plant-rt, lockstep, 60 s with noise:
/// equal to the in-process run with controller-rt's Ly compensator, and its round trip in the
/// run's timing summary like any external controller's.
#[test]
fn python_controller_against_plant_rt_in_lockstep_matches_in_process() {
    let _s = serial();
    let dir = scratch("controller");
    let cfg = repo("configs/scenario1_ly.toml");
    let (want, sim) = simulate(&cfg, &dir.join("sim"));
    let inst = instance("controller");
    let out = dir.join("run");
    let started = Instant::now();
    let mut run = testbench_run(&cfg, &inst, &out, &["--mode", "lockstep", "--no-controller"]);
    let cfg_arg = cfg.to_str().expect("utf8 path");
    let log = dir.join("controller.log");
    let mut ctl = python_peer(
        "controller.py",
        &["--instance", &inst, "--config", cfg_arg, "--mode", "lockstep"],
        &log,
    );
    let st = wait(&mut ctl, "controller.py", Duration::from_secs(120));
    assert!(st.success(), "controller.py: {st}\n{}", read(&log));
    let st = wait(&mut run, "testbench run", Duration::from_secs(30));
    let run_log = read(&out.with_extension("out"));
    assert!(st.success(), "testbench run: {st}\n{run_log}");
    assert!(run_log.contains("waiting up to"), "{run_log}");
    assert!(read(&log).contains("end_of_run, 60000 answered"), "{}", read(&log));
    eprintln!("mixed run (Python controller) took {:?}", started.elapsed());

    let got = Csv::read(&out.join("timeseries.csv"));
    assert_close(&got.max_differences(&want), 1e-9, "Python controller");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ok"], true);
    assert_eq!(s["steps"], 60_000);
    assert_eq!(s["misses"]["total"], 0);
    assert_same_metrics(&s["metrics"], &sim["metrics"]);
    let procs = s["processes"].as_object().expect("processes");
    assert_eq!(
        procs.keys().collect::<Vec<_>>(),
        ["plant-rt"],
        "only plant-rt was started"
    );
    // The Python controller's round trip and receive-to-publish time, as for any controller.
    let rtt = &s["timing"]["round_trip"];
    assert_eq!(rtt["count"], 60_000, "{rtt}");
    assert!(rtt["p50_ns"].as_u64().expect("p50") > 0);
    assert!(rtt["p50_ns"].as_u64() <= rtt["p99_ns"].as_u64());
    assert!(rtt["histogram"].as_array().is_some_and(|h| !h.is_empty()));
    let rx_tx = &s["timing"]["controller_receive_to_publish"];
    assert_eq!(rx_tx["count"], 60_000);
    assert!(
        rx_tx["p50_ns"].as_u64() < rtt["p50_ns"].as_u64(),
        "inside the round trip"
    );
    eprintln!(
        "Python controller, lockstep: round trip p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; receive to publish p50 {:.1} us",
        us(&rtt["p50_ns"]),
        us(&rtt["p99_ns"]),
        us(&rtt["p999_ns"]),
        us(&rtt["max_ns"]),
        us(&rx_tx["p50_ns"])
    );
}

/// controller-rt (Comp1) against the Python plant, lockstep, Scenario 4 (reference step,
/// saturation |u| <= 1) for 60 s, noise off: plant-rt's seeded noise stream (ChaCha8 through
/// rand_distr) is not reproducible outside Rust, so the comparison runs without noise.
#[test]
fn controller_rt_against_the_python_plant_in_lockstep_matches_in_process() {
    let _s = serial();
    let dir = scratch("plant");
    let cfg = config_variant(
        "configs/scenario4_comp1.toml",
        &dir,
        &[("enabled = true", "enabled = false")],
    );
    let (want, sim) = simulate(&cfg, &dir.join("sim"));
    let inst = instance("plant");
    let out = dir.join("run");
    let started = Instant::now();
    let mut run = testbench_run(&cfg, &inst, &out, &["--mode", "lockstep", "--no-plant"]);
    let cfg_arg = cfg.to_str().expect("utf8 path");
    let out_arg = out.to_str().expect("utf8 path");
    let log = dir.join("plant.log");
    let mut plant = python_peer(
        "plant.py",
        &[
            "--instance",
            &inst,
            "--config",
            cfg_arg,
            "--mode",
            "lockstep",
            "--out",
            out_arg,
        ],
        &log,
    );
    let st = wait(&mut plant, "plant.py", Duration::from_secs(120));
    assert!(st.success(), "plant.py: {st}\n{}", read(&log));
    let st = wait(&mut run, "testbench run", Duration::from_secs(30));
    let run_log = read(&out.with_extension("out"));
    assert!(st.success(), "testbench run: {st}\n{run_log}");
    eprintln!("mixed run (Python plant) took {:?}", started.elapsed());

    let got = Csv::read(&out.join("timeseries.csv"));
    let diffs = got.max_differences(&want);
    assert_close(&diffs, 1e-9, "Python plant");
    // The scenario saturates: the Python plant's saturation is exercised.
    let u_max = want.rows.iter().map(|r| r[9].abs()).fold(0.0, f64::max);
    assert!(u_max > 1.0, "commands beyond the saturation: {u_max}");
    let p = json(&out.join("plant_py.json"));
    assert_eq!(p["ended"], "completed");
    assert_eq!(p["steps"], 60_000);
    assert_eq!(p["misses"]["total"], 0);
    assert_eq!(p["timing"]["round_trip"]["count"], 60_000);
    let c = json(&out.join("controller.json"));
    assert_eq!(c["answered"], 60_000);
    assert_eq!(c["ended"], "end_of_run");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ok"], true);
    let procs = s["processes"].as_object().expect("processes");
    assert_eq!(
        procs.keys().collect::<Vec<_>>(),
        ["controller-rt"],
        "only controller-rt was started"
    );
    assert_eq!(sim["steps"], 60_000);
    let rtt = &p["timing"]["round_trip"];
    eprintln!(
        "controller-rt behind the Python plant, lockstep: round trip p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        us(&rtt["p50_ns"]),
        us(&rtt["p99_ns"]),
        us(&rtt["max_ns"])
    );
}

/// The Python controller in real time at 1 kHz against plant-rt (2 s), both blocking on the
/// event services (two busy-polling processes on the 2-core VM starve each other whenever other
/// work runs): the event services are opened with the contract's deadline (period + deadline,
/// which iceoryx2 compares exactly), the Python controller blocks on `sensor_ready` and
/// notifies `actuator_ready`,
/// the run completes, the controller ends on the end-of-run sample, and its round trip is
/// reported. Misses and latencies depend on the machine's load (on the busy 2-core VM even
/// controller-rt misses most deadlines of a debug build at times) and are printed, not asserted.
#[test]
fn python_controller_answers_plant_rt_in_real_time() {
    let _s = serial();
    let dir = scratch("realtime");
    let cfg = config_variant(
        "configs/scenario1_ly.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 2.0")],
    );
    let inst = instance("realtime");
    let out = dir.join("run");
    let mut run = testbench_run(
        &cfg,
        &inst,
        &out,
        &["--mode", "realtime", "--wait", "event", "--no-controller"],
    );
    let cfg_arg = cfg.to_str().expect("utf8 path");
    let log = dir.join("controller.log");
    let mut ctl = python_peer(
        "controller.py",
        &[
            "--instance",
            &inst,
            "--config",
            cfg_arg,
            "--mode",
            "realtime",
            "--wait",
            "event",
        ],
        &log,
    );
    let st = wait(&mut ctl, "controller.py", Duration::from_secs(60));
    assert!(st.success(), "controller.py: {st}\n{}", read(&log));
    let st = wait(&mut run, "testbench run", Duration::from_secs(30));
    let run_log = read(&out.with_extension("out"));
    assert!(st.success(), "testbench run: {st}\n{run_log}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["mode"], "realtime");
    assert_eq!(s["ended"], "completed");
    assert_eq!(s["steps"], 2_000);
    let rtt = &s["timing"]["round_trip"];
    let answered = rtt["count"].as_u64().expect("count");
    assert!(answered > 0, "no answer of the Python controller arrived");
    assert!(rtt["p50_ns"].as_u64().expect("p50") > 0);
    let ctl_log = read(&log);
    assert!(ctl_log.contains("end_of_run"), "{ctl_log}");
    eprintln!(
        "Python controller, real time 1 kHz: round trip p50 {:.1} us, p99 {:.1} us, max {:.1} us; {} misses of 2000 ({})",
        us(&rtt["p50_ns"]),
        us(&rtt["p99_ns"]),
        us(&rtt["max_ns"]),
        s["misses"]["total"],
        s["misses"]
    );
}
