//! FMU plants (docs/fmu.md): the benchmark plant exported as an FMI 3.0 FMU and loaded back
//! runs bit for bit like the native plant in process, in lockstep and in real time; bad FMUs
//! and bad mappings are refused with one line naming the field; an FMU that fails mid-run
//! ends it as `plant_failed`.

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;
#[path = "support/recording.rs"]
mod recording;

use hil_runtime::closed_loop::{ClosedLoop, Sample};
use hil_runtime::run_config::RunConfig;
use processes::{instance, json, no_leftovers, repo, scratch};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The benchmark plant's FMU, written into `dir` by the exporter `testbench export-fmu` uses.
fn exported_fmu(dir: &Path) -> PathBuf {
    let exe = std::env::current_exe().expect("test exe");
    let library = benchmark_fmu::export::library_beside(&exe).expect("libbenchmark_fmu.so is built");
    let out = dir.join("acc_benchmark.fmu");
    benchmark_fmu::export::write_fmu(&out, &library).expect("writes the FMU");
    out
}

/// configs/fmu/acc_benchmark_comp1.toml resolved on its own, with `fmu_file = fmu`, each
/// `(from, to)` replaced and `append` added; written to `dir/<name>.toml`.
fn fmu_config(dir: &Path, name: &str, fmu: &Path, replace: &[(&str, &str)], append: &str) -> PathBuf {
    let base = repo("configs/fmu/acc_benchmark_comp1.toml");
    let mut text = config_file::standalone_text(&base).expect("resolves");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("fmu_file"))
        .expect("an fmu_file line")
        .to_string();
    text = text.replace(&line, &format!("fmu_file = {:?}", fmu.display().to_string()));
    for (a, b) in replace {
        assert!(text.contains(a), "{a} in the FMU config");
        text = text.replace(a, b);
    }
    text.push_str(append);
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).expect("write config");
    p
}

fn samples(config: &RunConfig) -> (Vec<Sample>, hil_runtime::closed_loop::RunOutcome) {
    let mut out = Vec::new();
    let outcome = ClosedLoop::new(config).expect("builds").run(|s| out.push(*s));
    (out, outcome)
}

#[test]
fn the_exported_fmu_loaded_back_runs_bit_for_bit_like_the_native_plant() {
    let dir = scratch("fmu-roundtrip");
    let fmu = exported_fmu(&dir);
    // Scenario 1 with Comp1 (ideal actuator), then with the paper's 40 rad/s actuator lag.
    let native = RunConfig::load(&repo("configs/scenario1_comp1.toml")).expect("loads");
    let cases: [(&str, &str, Option<f64>); 2] = [("ideal", "", None), ("lag", "lag_bandwidth = 40.0\n", Some(40.0))];
    for (name, extra, lag) in cases {
        let path = fmu_config(
            &dir,
            name,
            &fmu,
            &[("[plant.start_values]\n", &format!("[plant.start_values]\n{extra}"))],
            "",
        );
        let mut via_fmu = RunConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
        via_fmu.run.duration_s = 20.0;
        let mut reference = native.clone();
        reference.run.duration_s = 20.0;
        reference
            .plant
            .benchmark_mut()
            .expect("benchmark")
            .actuator
            .lag_bandwidth_rad_s = lag;
        let (a, oa) = samples(&via_fmu);
        let (b, ob) = samples(&reference);
        assert_eq!(a.len(), 20_000, "{name}");
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert!(first.is_none(), "{name}: first differing sample {first:?}");
        assert_eq!(oa.metrics, ob.metrics, "{name}");
        assert_eq!(oa.plant_steps, ob.plant_steps, "{name}");
        assert_eq!(oa.plant_fault, None);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_fmu_plant_runs_in_lockstep_equal_to_simulate_and_in_real_time_at_1_khz() {
    let dir = scratch("fmu-processes");
    let fmu = exported_fmu(&dir);
    let cfg = fmu_config(&dir, "comp1", &fmu, &[], "");
    let text = std::fs::read_to_string(&cfg).expect("config");
    let short = dir.join("short.toml");
    std::fs::write(&short, text.replacen("duration_s = 60.0", "duration_s = 5.0", 1)).expect("write");
    let sim = dir.join("sim");
    processes::simulate(&short, &sim);
    let expected = std::fs::read(sim.join("timeseries.csv")).expect("csv");
    let s = json(&sim.join("summary.json"));
    assert_eq!(s["ended"], "completed");
    for mode in ["lockstep", "realtime"] {
        let inst = instance("fmu", mode);
        let out = dir.join(mode);
        let st = processes::testbench_run(&short, &inst, &out)
            .args(["--mode", mode, "--no-monitor"])
            .status()
            .expect("testbench run");
        assert!(st.success(), "{mode}: {st}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["steps"], 5_000, "{mode}");
        assert_eq!(s["ended"], "completed", "{mode}");
        let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
        if mode == "lockstep" {
            assert!(got == expected, "lockstep through the FMU differs from simulate");
            assert_eq!(s["misses"]["total"], 0);
        } else {
            // real time: misses are the host's (held by the miss policy), the run is judged
            // by the same metrics; a miss-free run equals simulate bit for bit.
            let misses = s["misses"]["total"].as_u64().expect("misses");
            if misses == 0 {
                assert!(
                    got == expected,
                    "a miss-free real-time run through the FMU differs from simulate"
                );
            }
        }
        no_leftovers(&inst);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The FMU archive `from` rewritten into `to`: every entry through `edit` (name, bytes) ->
/// `None` to drop it.
fn rewrite_fmu(from: &Path, to: &Path, edit: impl Fn(&str, Vec<u8>) -> Option<Vec<u8>>) {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(from).expect("open")).expect("zip");
    let mut w = zip::ZipWriter::new(std::fs::File::create(to).expect("create"));
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).expect("entry");
        let name = entry.name().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).expect("read");
        if let Some(bytes) = edit(&name, bytes) {
            w.start_file(name, zip::write::SimpleFileOptions::default())
                .expect("start");
            w.write_all(&bytes).expect("write");
        }
    }
    w.finish().expect("finish");
}

fn refused(path: &Path) -> String {
    match RunConfig::load(path) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => {
            let e = e.to_string();
            assert!(!e.contains('\n'), "not one line: {e}");
            assert!(e.starts_with(&path.display().to_string()), "names the file: {e}");
            e
        }
    }
}

#[test]
fn bad_fmus_and_bad_mappings_are_refused_with_one_line_naming_the_field() {
    let dir = scratch("fmu-bad");
    let fmu = exported_fmu(&dir);
    let xml_edit = |f: &'static dyn Fn(String) -> String| {
        move |name: &str, bytes: Vec<u8>| {
            Some(if name == "modelDescription.xml" {
                f(String::from_utf8(bytes).expect("utf-8")).into_bytes()
            } else {
                bytes
            })
        }
    };
    let not_zip = dir.join("not_zip.fmu");
    std::fs::write(&not_zip, b"this is not a zip archive").expect("write");
    let no_description = dir.join("no_description.fmu");
    rewrite_fmu(&fmu, &no_description, |n, b| (n != "modelDescription.xml").then_some(b));
    let bad_xml = dir.join("bad_xml.fmu");
    rewrite_fmu(
        &fmu,
        &bad_xml,
        xml_edit(&|x| x.replace("<ModelVariables>", "<ModelVariables><Float64")),
    );
    let no_binary = dir.join("no_binary.fmu");
    rewrite_fmu(&fmu, &no_binary, |n, b| (!n.starts_with("binaries/")).then_some(b));
    let me_only = dir.join("me_only.fmu");
    rewrite_fmu(
        &fmu,
        &me_only,
        xml_edit(&|x| {
            let start = x.find("<CoSimulation").expect("CoSimulation");
            let end = start + x[start..].find("/>").expect("end") + 2;
            format!(
                "{}<ModelExchange modelIdentifier=\"benchmark_fmu\"/>{}",
                &x[..start],
                &x[end..]
            )
        }),
    );
    let missing_file = dir.join("absent.fmu");
    // (FMU, replacements in the config, field named, what the message says)
    type Case<'a> = (PathBuf, Vec<(&'a str, &'a str)>, &'a str, &'a str);
    let cases: Vec<Case> = vec![
        (not_zip, vec![], "plant.fmu_file", "expected a zip archive"),
        (no_description, vec![], "plant.fmu_file", "no modelDescription.xml"),
        (bad_xml, vec![], "plant.fmu_file", "modelDescription.xml"),
        (
            no_binary,
            vec![],
            "plant.fmu_file",
            "binaries/x86_64-linux/benchmark_fmu.so",
        ),
        (me_only, vec![], "plant.fmu_file", "co-simulation"),
        (missing_file, vec![], "plant.fmu_file", "cannot open"),
        (
            fmu.clone(),
            vec![("y = \"x2\"", "y = \"x3\"")],
            "plant.outputs.y",
            "no variable \"x3\"",
        ),
        (
            fmu.clone(),
            vec![("input = \"u\"", "input = \"x1\"")],
            "plant.input",
            "causality input",
        ),
        (
            fmu.clone(),
            vec![("y = \"x2\"", "y = \"u\"")],
            "plant.outputs.y",
            "causality output",
        ),
        (
            fmu.clone(),
            vec![("force = \"force\"", "force = \"force\"\nrecord = [\"x1\", \"u\"]")],
            "plant.outputs.record",
            "\"u\" has causality input",
        ),
        (
            fmu.clone(),
            vec![("force = \"force\"", "force = \"force\"\nrecord = [\"x9\"]")],
            "plant.outputs.record",
            "no variable \"x9\"",
        ),
        (
            fmu.clone(),
            vec![("m1 = 1.0", "mass = 1.0")],
            "plant.start_values.mass",
            "no variable \"mass\"",
        ),
        (
            fmu.clone(),
            vec![("impulse_parameter = \"impulse_m2\"\n", "")],
            "plant.impulse_parameter",
            "impulse of 1 N.s",
        ),
        (
            fmu.clone(),
            vec![("kind = \"fmu\"", "kind = \"fmi\"")],
            "plant.kind",
            "unknown variant",
        ),
        (
            fmu.clone(),
            vec![("input = \"u\"", "input = \"u\"\nm1_kg = 2.0")],
            "plant",
            "unknown field `m1_kg`",
        ),
    ];
    for (i, (file, replace, field, expected)) in cases.iter().enumerate() {
        let cfg = fmu_config(&dir, &format!("case{i}"), file, replace, "");
        let e = refused(&cfg);
        assert!(e.contains(field) && e.contains(expected), "case {i}: {e}");
    }
    // The analyses of the benchmark's k, m1, m2 refuse an FMU plant, naming plant.kind.
    let good = fmu_config(&dir, "good", &fmu, &[], "");
    for command in ["stability", "sweep", "montecarlo"] {
        let o = Command::new(env!("CARGO_BIN_EXE_testbench"))
            .arg(command)
            .arg(&good)
            .output()
            .expect("testbench runs");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{command}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{command}: {err}");
        assert!(
            err.contains("plant.kind") && err.contains("needs the benchmark plant"),
            "{command}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_fmu_whose_do_step_fails_ends_the_run_as_plant_failed() {
    let dir = scratch("fmu-fails");
    let fmu = exported_fmu(&dir);
    // An internal step that does not divide the 1 ms communication step: the FMU's doStep
    // returns fmi3Error at the first step.
    let cfg = fmu_config(&dir, "bad_step", &fmu, &[("step = 0.001", "step = 0.0007")], "");
    let config = RunConfig::load(&cfg).expect("loads: the FMU accepts the parameter");
    let (recorded, outcome) = samples(&config);
    assert_eq!(recorded.len(), 1, "the run stops at the first failed step");
    let fault = outcome.plant_fault.expect("a plant fault");
    assert!(fault.contains("fmi3DoStep") && fault.contains("t = 0 s"), "{fault}");
    // `testbench simulate` says so, writes the summary, and fails.
    let out = dir.join("sim");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the plant failed") && err.contains("fmi3DoStep"), "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ended"], "plant_failed");
    assert_eq!(s["ok"], false);
    // and so does a lockstep run over the processes (plant-rt ends plant_failed, exit 3)
    let inst = instance("fmu", "fails");
    let run = dir.join("run");
    let _ = processes::testbench_run(&cfg, &inst, &run)
        .args(["--mode", "lockstep", "--no-monitor"])
        .status()
        .expect("testbench run");
    let plant = json(&run.join("plant.json"));
    assert_eq!(plant["ended"], "plant_failed");
    assert!(
        plant["plant_fault"].as_str().is_some_and(|f| f.contains("fmi3DoStep")),
        "{plant}"
    );
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fmpy_validates_the_exported_fmu_and_its_trajectory_matches_the_native_plant_to_1e_9() {
    use plant_rt::{ActuatorConfig, Plant, TwoMassSpring};
    let dir = scratch("fmu-fmpy");
    let fmu = exported_fmu(&dir);
    // A recorded command sequence, 10 s at 1 ms, past the 1 N saturation.
    let n = 10_000;
    let u: Vec<f64> = (0..=n)
        .map(|i| {
            let t = i as f64 * 1e-3;
            1.5 * (2.1 * t).sin() + 0.8 * (7.3 * t + 0.4).sin() + 0.3 * (31.0 * t).cos()
        })
        .collect();
    let commands = dir.join("commands.csv");
    let mut text = String::from("time_s,u_n\n");
    for (i, v) in u.iter().enumerate() {
        text.push_str(&format!("{},{v:?}\n", i as f64 * 1e-3));
    }
    std::fs::write(&commands, text).expect("write");
    let outputs = dir.join("fmpy.csv");
    let py = python::python_with("pyenv-fmu", python::FMU_REQUIREMENTS);
    let o = Command::new(&py)
        .arg(repo("tests/support/fmpy_check.py"))
        .args([&fmu, &commands, &outputs])
        .output()
        .expect("python runs");
    assert!(o.status.success(), "FMPy: {}", String::from_utf8_lossy(&o.stderr));
    // The native plant under the same commands.
    let actuator = ActuatorConfig {
        lag_bandwidth_rad_s: Some(40.0),
        saturation_n: Some(1.0),
    };
    let params = TwoMassSpring {
        m1_kg: 1.0,
        m2_kg: 1.0,
        k_n_per_m: 1.0,
    };
    let mut plant = Plant::new(params, actuator, 1e-3).expect("plant");
    plant.apply_impulse_on_m2(1.0);
    let mut native = Vec::with_capacity(n + 1);
    let row = |p: &Plant| {
        let x = p.state();
        [x[0], x[1], x[2], x[3], p.applied_force_n()]
    };
    native.push(row(&plant));
    for v in &u[..n] {
        plant.step(*v);
        native.push(row(&plant));
    }
    let text = std::fs::read_to_string(&outputs).expect("FMPy's outputs");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    assert!(rows.len() >= n, "FMPy wrote {} rows", rows.len());
    let mut worst = 0.0f64;
    for (j, r) in rows.iter().enumerate().take(n + 1) {
        assert!((r[0] - j as f64 * 1e-3).abs() < 1e-9, "row {j} at t = {}", r[0]);
        for (a, b) in r[1..].iter().zip(&native[j]) {
            worst = worst.max((a - b).abs());
        }
    }
    assert!(
        worst <= 1e-9,
        "FMPy's trajectory differs from the native plant by {worst:e}"
    );
    eprintln!("FMPy vs native plant over {n} steps: largest difference {worst:e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The DC motor FMU of tests/support/dc_motor_fmu.py, built with pythonfmu into `dir`, and
/// the interpreter it runs on.
fn dc_motor_fmu(dir: &Path) -> (PathBuf, PathBuf) {
    let py = python::python_with("pyenv-fmu", python::FMU_REQUIREMENTS);
    let o = Command::new(&py)
        .args(["-m", "pythonfmu", "build", "-f"])
        .arg(repo("tests/support/dc_motor_fmu.py"))
        .arg("-d")
        .arg(dir)
        .output()
        .expect("pythonfmu runs");
    assert!(
        o.status.success(),
        "pythonfmu build: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (dir.join("DcMotor.fmu"), py)
}

/// configs/fmu/dc_motor_pid.toml with the FMU and the interpreter of this test, `append`ed
/// start values, and `duration_s`.
fn motor_config(dir: &Path, name: &str, fmu: &Path, py: &Path, start_values: &str, duration_s: f64) -> PathBuf {
    let base = repo("configs/fmu/dc_motor_pid.toml");
    let mut text = config_file::standalone_text(&base).expect("resolves");
    let mut lines: Vec<String> = Vec::new();
    for l in text.lines() {
        let t = l.trim_start();
        lines.push(if t.starts_with("fmu_file") {
            format!("fmu_file = {:?}", fmu.display().to_string())
        } else if t.starts_with("python") {
            format!("python = {:?}", py.display().to_string())
        } else if t.starts_with("duration_s") {
            format!("duration_s = {duration_s:?}")
        } else {
            l.to_string()
        });
    }
    text = lines.join("\n") + "\n";
    if !start_values.is_empty() {
        text.push_str(&format!("\n[plant.start_values]\n{start_values}\n"));
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).expect("write config");
    p
}

#[test]
fn a_pythonfmu_plant_closes_a_pid_loop_in_process_in_lockstep_and_in_real_time_at_1_khz() {
    let dir = scratch("fmu-python");
    let (fmu, py) = dc_motor_fmu(&dir);
    let cfg = motor_config(&dir, "motor", &fmu, &py, "", 5.0);
    let sim = dir.join("sim");
    processes::simulate(&cfg, &sim);
    let s = json(&sim.join("summary.json"));
    assert_eq!(s["ended"], "completed");
    // the PID settles the 1 rad step within 0.02 rad, with a small overshoot
    assert_eq!(s["metrics"]["t_y"]["status"], "settled", "{}", s["metrics"]);
    assert!(
        s["metrics"]["t_y"]["time_s"].as_f64().is_some_and(|t| t < 5.0),
        "{}",
        s["metrics"]
    );
    let y_max = s["metrics"]["y_max_m"].as_f64().expect("y_max");
    assert!((1.0..1.1).contains(&y_max), "y_max {y_max}");
    let expected = std::fs::read(sim.join("timeseries.csv")).expect("csv");
    for mode in ["lockstep", "realtime"] {
        let inst = instance("fmupy", mode);
        let out = dir.join(mode);
        let st = processes::testbench_run(&cfg, &inst, &out)
            .args(["--mode", mode, "--no-monitor"])
            .status()
            .expect("testbench run");
        assert!(st.success(), "{mode}: {st}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["ended"], "completed", "{mode}");
        assert_eq!(s["steps"], 5_000, "{mode}");
        let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
        if mode == "lockstep" {
            assert!(got == expected, "lockstep through the Python FMU differs from simulate");
        } else {
            eprintln!("real time, pythonfmu plant: {} misses of 5000", s["misses"]["total"]);
        }
        no_leftovers(&inst);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Rows of one plant output in a recording, values only, with the steps they are at.
fn output_rows(rec: &recording::Recording, name: &str) -> (Vec<i64>, Vec<f64>) {
    let rows = rec.rows(&format!("/plant/outputs/{name}"));
    let values = rows
        .values
        .iter()
        .map(|r| {
            assert_eq!(r.len(), 1, "{name}: one value per row");
            r[0]
        })
        .collect();
    (rows.step.clone(), values)
}

#[test]
fn an_fmus_outputs_are_recorded_under_their_own_names_in_lockstep_and_by_simulate() {
    let dir = scratch("fmu-outputs");
    let (fmu, py) = dc_motor_fmu(&dir);
    let cfg = motor_config(&dir, "motor", &fmu, &py, "", 2.0);
    let steps = 2000;
    // In process: simulate --rrd.
    let sim = dir.join("sim");
    let sim_rrd = dir.join("sim.rrd");
    let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(&cfg)
        .arg("--out")
        .arg(&sim)
        .arg("--rrd")
        .arg(&sim_rrd)
        .status()
        .expect("testbench simulate");
    assert!(st.success(), "simulate: {st}");
    // Over iceoryx2 in lockstep, recorded by the monitor process.
    let inst = instance("fmuout", "lockstep");
    let out = dir.join("lockstep");
    let st = processes::testbench_run(&cfg, &inst, &out)
        .args(["--mode", "lockstep"])
        .status()
        .expect("testbench run");
    assert!(st.success(), "lockstep: {st}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["processes"]["monitor"]["ok"], true, "{}", s["processes"]);
    no_leftovers(&inst);

    let monitor = recording::Recording::read(&out.join("recording.rrd"), true);
    let in_process = recording::Recording::read(&sim_rrd, true);
    for rec in [&monitor, &in_process] {
        assert!(rec.views.iter().any(|v| v == "plant outputs"), "views {:?}", rec.views);
        let outputs: Vec<&str> = rec
            .scalars
            .keys()
            .filter_map(|k| k.strip_prefix("/plant/outputs/"))
            .collect();
        // Every output of the FMU (modelDescription order), under its own name and legend.
        assert_eq!(outputs, ["angle", "current", "speed"], "BTreeMap order");
        for name in outputs {
            assert_eq!(
                rec.statics[&format!("/plant/outputs/{name}")]["SeriesLines:names"],
                name
            );
        }
    }
    // The monitor has the end-of-run sample too (steps + 1 rows, like ground truth).
    let (at, angle) = output_rows(&monitor, "angle");
    assert_eq!(at, (0..=steps).collect::<Vec<i64>>());
    let truth_y = monitor.dense_series("/plant/y", steps as u64 + 1);
    assert_eq!(angle.len(), truth_y.values.len());
    for (k, (a, y)) in angle.iter().zip(&truth_y.values).enumerate() {
        assert!(recording::same(*a, *y), "angle at step {k}");
    }
    // Lockstep equals simulate, output by output, bit for bit.
    for name in ["angle", "speed", "current"] {
        let (_, a) = output_rows(&monitor, name);
        let (sim_at, b) = output_rows(&in_process, name);
        assert_eq!(sim_at, (0..steps).collect::<Vec<i64>>(), "{name}");
        let first = (0..steps as usize).find(|&k| !recording::same(a[k], b[k]));
        assert!(
            first.is_none(),
            "{name}: lockstep and simulate differ first at step {first:?}"
        );
    }
    // The values are the motor's: the speed integrates to the angle (trapezoid, 1 ms steps),
    // and the PID drives a current.
    let (_, speed) = output_rows(&monitor, "speed");
    let (_, current) = output_rows(&monitor, "current");
    let integrated: f64 = speed.windows(2).map(|w| 0.5 * (w[0] + w[1]) * 1e-3).sum();
    let moved = angle[steps as usize] - angle[0];
    assert!(moved > 0.5, "the motor turned: {moved} rad");
    assert!(
        (integrated - moved).abs() < 0.01 * moved,
        "speed integrates to {integrated} rad, angle moved {moved} rad"
    );
    assert!(current.iter().any(|c| c.abs() > 1e-3), "a current flowed");

    // `outputs.record` chooses: the current only, and the mapped angle in any case.
    let chosen = motor_config(&dir, "chosen", &fmu, &py, "", 0.5);
    let text = std::fs::read_to_string(&chosen).expect("config");
    let text = text.replacen("y = \"angle\"", "y = \"angle\"\nrecord = [\"current\"]", 1);
    std::fs::write(&chosen, text).expect("write");
    let rrd = dir.join("chosen.rrd");
    let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(&chosen)
        .arg("--rrd")
        .arg(&rrd)
        .status()
        .expect("testbench simulate");
    assert!(st.success(), "simulate: {st}");
    let rec = recording::Recording::read(&rrd, false);
    let outputs: Vec<&str> = rec
        .scalars
        .keys()
        .filter_map(|k| k.strip_prefix("/plant/outputs/"))
        .collect();
    assert_eq!(outputs, ["angle", "current"]);
    let _ = std::fs::remove_dir_all(&dir);
}

fn testbench(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
        .args(args)
        .output()
        .expect("testbench runs")
}

#[test]
fn fmu_info_describes_an_fmu_and_its_config_skeleton_runs_once_completed() {
    let dir = scratch("fmu-info");
    let (fmu, py) = dc_motor_fmu(&dir);
    let o = testbench(&["fmu-info".as_ref(), fmu.as_os_str()]);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{report}");
    for needle in [
        "\"DcMotor\", FMI 2.0",
        "co-simulation  yes",
        "binaries/linux64/DcMotor.so (present)",
        "1 inputs",
        "3 outputs",
        "voltage",
        "current",
        "inertia",
        "usable as a plant: yes",
    ] {
        assert!(report.contains(needle), "`{needle}` in\n{report}");
    }
    // The skeleton, its interpreter set, as the [plant] of configs/fmu/dc_motor_pid.toml: runs.
    let o = testbench(&["fmu-info".as_ref(), fmu.as_os_str(), "--config".as_ref()]);
    assert!(o.status.success());
    let skeleton = String::from_utf8_lossy(&o.stdout).replace(
        "python = \"python3\"",
        &format!("python = {:?}", py.display().to_string()),
    );
    assert!(
        skeleton.contains("input = \"voltage\"") && skeleton.contains("y = \"angle\""),
        "{skeleton}"
    );
    let base = config_file::standalone_text(&repo("configs/fmu/dc_motor_pid.toml")).expect("resolves");
    let (before, rest) = base.split_once("[plant]").expect("a [plant]");
    // up to the next section that is not part of [plant]
    let end = rest
        .match_indices("\n[")
        .find(|(i, _)| !rest[i + 1..].starts_with("[plant."))
        .map_or(rest.len(), |(i, _)| i + 1);
    let after = &rest[end..];
    let cfg = dir.join("from_skeleton.toml");
    let text = format!("{before}{skeleton}\n{after}").replacen("duration_s = 5.0", "duration_s = 0.5", 1);
    std::fs::write(&cfg, text).expect("write");
    let sim = dir.join("sim");
    processes::simulate(&cfg, &sim);
    assert_eq!(json(&sim.join("summary.json"))["ended"], "completed");
    // Without its binary, the FMU is described and said unusable; not an archive: one line.
    let stripped = dir.join("no_binary.fmu");
    rewrite_fmu(&fmu, &stripped, |n, b| (!n.starts_with("binaries/")).then_some(b));
    let o = testbench(&["fmu-info".as_ref(), stripped.as_os_str()]);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{report}");
    assert!(report.contains("binary         missing:"), "{report}");
    assert!(report.contains("usable as a plant: no"), "{report}");
    let junk = dir.join("junk.fmu");
    std::fs::write(&junk, "not an archive").expect("write");
    let o = testbench(&["fmu-info".as_ref(), junk.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("junk.fmu") && err.contains("expected a zip archive"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_misbehaving_pythonfmu_plant_is_detected_recorded_and_never_hangs() {
    let dir = scratch("fmu-python-bad");
    let (fmu, py) = dc_motor_fmu(&dir);
    // an exception in doStep, then NaN outputs: the run ends as plant_failed, saying why
    for (name, start, says) in [
        ("raises", "fail_at_s = 0.5", "fmi2DoStep"),
        ("nan", "nan_at_s = 0.5", "\"angle\" is not a number"),
    ] {
        let cfg = motor_config(&dir, name, &fmu, &py, start, 2.0);
        let out = dir.join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_testbench"))
            .arg("simulate")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        assert!(!o.status.success(), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("the plant failed") && err.contains(says), "{name}: {err}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["ended"], "plant_failed", "{name}");
        let steps = s["steps"].as_u64().expect("steps");
        assert!((500..=502).contains(&steps), "{name}: stopped at step {steps}");
    }
    // a doStep slower than the 1 ms period: the plant falls behind the clock, the steps it
    // cannot serve on time are misses under the policy, and the run still ends
    let cfg = motor_config(&dir, "slow", &fmu, &py, "sleep_s = 0.003", 1.0);
    let inst = instance("fmupy", "slow");
    let out = dir.join("slow");
    let started = Instant::now();
    let mut child = processes::testbench_run(&cfg, &inst, &out)
        .args(["--no-monitor"])
        .spawn()
        .expect("testbench run");
    let st = processes::wait(&mut child, "testbench run (slow FMU)", Duration::from_secs(60));
    assert!(st.success(), "{st}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["steps"], 1_000);
    let misses = s["misses"]["total"].as_u64().expect("misses");
    assert!(misses >= 500, "a 3 ms doStep at 1 kHz: {misses} misses");
    eprintln!(
        "slow doStep (3 ms at 1 kHz): {misses} misses of 1000, {:.1} s",
        started.elapsed().as_secs_f64()
    );
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_fmi3_fmu_that_writes_units_on_its_variables_loads() {
    // Modelica tools write `unit` (and `quantity`, `displayUnit`, `nominal`) on each Float64;
    // fmi-schema 0.8 does not know these attributes: the loader removes them before parsing.
    let dir = scratch("fmu-units");
    let fmu = exported_fmu(&dir);
    let with_units = dir.join("with_units.fmu");
    rewrite_fmu(&fmu, &with_units, |name, bytes| {
        Some(if name == "modelDescription.xml" {
            String::from_utf8(bytes)
                .expect("utf-8")
                .replace(
                    "name=\"x2\"",
                    "name=\"x2\" unit=\"m\" quantity=\"Length\" displayUnit=\"mm\" nominal=\"1\"",
                )
                .into_bytes()
        } else {
            bytes
        })
    });
    let cfg = fmu_config(&dir, "units", &with_units, &[], "");
    let mut config = RunConfig::load(&cfg).unwrap_or_else(|e| panic!("{e}"));
    config.run.duration_s = 1.0;
    let (recorded, outcome) = samples(&config);
    assert_eq!(recorded.len(), 1_000);
    assert_eq!(outcome.plant_fault, None);
    let _ = std::fs::remove_dir_all(&dir);
}
