//! `testbench replay` on real recordings of real runs: a real-time run with deadline misses and
//! one with injected faults replay bit for bit through their own controller (closed and open
//! loop), a changed controller shows what it would have done, tolerances gate, a bare or a
//! truncated recording replays, bad input is refused in one line.

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;

use processes::{config_variant, fresh_dir, json, serial};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn scratch(name: &str) -> PathBuf {
    fresh_dir(processes::repo("target/test-output").join(format!("replay_{name}")))
}

fn instance(test: &str) -> String {
    processes::instance("rp", test)
}

fn replay(args: &[&str], source: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("replay")
        .arg(source)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .expect("testbench replay runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A 3 s real-time run of `base` (a 60 s experiment without `[realtime]`, or the 10 s
/// real-time base) with `deadline_s` and the given faults, recorded.
fn recorded_run(dir: &Path, test: &str, base: &str, deadline_s: f64, faults: &[&str]) -> PathBuf {
    let deadline = format!("deadline_s = {deadline_s:?}\n");
    let cfg = if base.contains("realtime/") {
        let with_deadline = format!("[realtime]\n{deadline}");
        config_variant(
            base,
            dir,
            &[
                ("duration_s = 10.0", "duration_s = 3.0"),
                ("[realtime]\n", &with_deadline),
            ],
            "",
        )
    } else {
        config_variant(
            base,
            dir,
            &[("duration_s = 60.0", "duration_s = 3.0")],
            &format!("\n[realtime]\n{deadline}"),
        )
    };
    let out = dir.join("run");
    let mut c = processes::testbench_run(&cfg, &instance(test), &out);
    for f in faults {
        c.args(["--fault", f]);
    }
    let st = c.status().expect("testbench run");
    assert!(st.success(), "testbench run: {st}");
    assert!(out.join("recording.rrd").is_file());
    out
}

/// The replay through the recorded controller equals the recorded run: every recorded
/// state bit for bit, and the metrics of the run's own summary.
fn assert_reproduces(run: &Path, replayed: &serde_json::Value) {
    let d = &replayed;
    let r = &d["reproduces_recording"];
    assert!(r["first_differing_step"].is_null(), "{r}");
    assert_eq!(r["max_abs_delta_y_m"], 0.0, "{r}");
    let s = json(&run.join("summary.json"));
    assert_eq!(r["steps_compared"], s["steps"], "{r}");
    assert_eq!(d["original"]["metrics"], s["metrics"], "metrics of the recorded run");
    assert_eq!(d["original"]["misses"], s["misses"]["total"]);
}

#[test]
fn a_real_time_run_with_misses_replays_bit_for_bit_and_through_another_controller() {
    let _s = serial();
    let dir = scratch("misses");
    // 20 us from sensor sample to answer: a debug build misses some of them on any machine
    let run = recorded_run(&dir, "misses", "configs/realtime/scenario1_comp1_10s.toml", 2e-5, &[]);
    let s = json(&run.join("summary.json"));
    let misses = s["misses"]["total"].as_u64().expect("misses");
    let steps = s["steps"].as_u64().expect("steps");
    eprintln!("recorded run: {misses} misses of {steps}");
    assert!(misses > 0, "the run should have missed deadlines: {}", s["misses"]);

    let own = replay(
        &["--tolerance", "y_max=0", "--tolerance", "delta_y=0"],
        &run,
        &dir.join("own"),
    );
    assert!(own.status.success(), "{}", text(&own));
    let summary = json(&dir.join("own/summary.json"));
    assert_eq!(summary["command"], "replay");
    assert_eq!(summary["schema_version"], 1);
    assert_reproduces(&run, &summary);
    assert_eq!(summary["metrics"], s["metrics"]);

    // open loop: the recorded sensor samples give every recorded command again
    let open = replay(&["--open-loop"], &run, &dir.join("open"));
    assert!(open.status.success(), "{}", text(&open));
    let o = json(&dir.join("open/summary.json"))["open_loop_commands"].clone();
    assert!(o["compared"].as_u64().expect("compared") > 0, "{o}");
    assert_eq!(o["identical"], o["compared"], "{o}");

    // another controller through the same misses: its own trajectory, the same missed steps
    let comp3 = processes::repo("configs/scenario1_comp3.toml");
    let other = replay(
        &["--controller", comp3.to_str().expect("utf-8")],
        &run,
        &dir.join("comp3"),
    );
    assert!(other.status.success(), "{}", text(&other));
    let c = json(&dir.join("comp3/summary.json"));
    assert_eq!(c["controller"], comp3.display().to_string());
    assert_eq!(c["original"]["metrics"], s["metrics"]);
    assert_eq!(c["original"]["misses"], s["misses"]["total"]);
    if misses < steps {
        // answered steps: there the other controller's command is applied
        assert!(c["divergence"]["first_differing_step"].is_u64(), "{}", c["divergence"]);
        assert!(c["divergence"]["max_abs_delta_y_m"].as_f64().expect("delta") > 0.0);
        assert_ne!(c["metrics"], s["metrics"]);
    }

    // the regression gate: a tolerance the changed controller leaves fails with status 3
    let gate = replay(
        &[
            "--controller",
            comp3.to_str().expect("utf-8"),
            "--tolerance",
            "delta_u=0",
        ],
        &run,
        &dir.join("gate"),
    );
    if misses < steps {
        assert_eq!(gate.status.code(), Some(3), "{}", text(&gate));
        assert!(
            text(&gate).contains("tolerance delta_u <= 0: FAILED"),
            "{}",
            text(&gate)
        );
    }

    // the overlay recording holds both runs and their difference
    let rb = monitor::readback::read(&dir.join("comp3/replay.rrd")).expect("replay.rrd reads");
    for path in [
        "original/y",
        "replay/y",
        "original/u",
        "replay/u",
        "difference/y",
        "difference/u",
    ] {
        assert!(
            rb.series.get(path).is_some_and(|v| v.len() as u64 == steps),
            "{path} in replay.rrd"
        );
    }
}

#[test]
fn a_run_with_injected_faults_replays_bit_for_bit() {
    let _s = serial();
    let dir = scratch("faults");
    let run = recorded_run(
        &dir,
        "faults",
        "configs/scenario1_qrc_b_pfi.toml",
        1e-3,
        &[
            "drop:from=400,to=420",
            "corrupt:step=700,value=0.3",
            "corrupt:step=800,value=nan",
            "freeze:step=1200,for_ms=30",
            "delay:from=1600,to=1610,by_ms=2",
        ],
    );
    let s = json(&run.join("summary.json"));
    eprintln!("recorded run with faults: {} misses", s["misses"]["total"]);
    assert!(s["misses"]["total"].as_u64().expect("misses") >= 20, "{}", s["misses"]);
    let own = replay(&[], &run, &dir.join("own"));
    assert!(own.status.success(), "{}", text(&own));
    assert_reproduces(&run, &json(&dir.join("own/summary.json")));
    let open = replay(&["--open-loop"], &run, &dir.join("open"));
    assert!(open.status.success(), "{}", text(&open));
    let o = json(&dir.join("open/summary.json"))["open_loop_commands"].clone();
    // the corrupted commands were sent in place of the controller's: all others agree
    assert_eq!(
        o["identical"].as_u64().expect("identical") + 2,
        o["compared"].as_u64().expect("compared"),
        "{o}"
    );
}

#[test]
fn a_bare_or_truncated_recording_replays_and_bad_input_is_refused_in_one_line() {
    let _s = serial();
    let dir = scratch("bare");
    let run = recorded_run(&dir, "bare", "configs/realtime/scenario1_comp1_10s.toml", 5e-4, &[]);
    // the recording alone, sent to someone: replayed from what it holds
    let bare = dir.join("sent/recording.rrd");
    std::fs::create_dir_all(bare.parent().expect("folder")).expect("folder");
    std::fs::copy(run.join("recording.rrd"), &bare).expect("copy");
    let o = replay(&[], &bare, &dir.join("bare_out"));
    assert!(o.status.success(), "{}", text(&o));
    assert_reproduces(&run, &json(&dir.join("bare_out/summary.json")));

    // a killed monitor's file: what is there replays, with a note naming the last step
    let bytes = std::fs::read(&bare).expect("read");
    let cut = dir.join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).expect("write");
    let o = replay(&[], &cut, &dir.join("cut_out"));
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("replayed up to its last complete step"), "{out}");
    let c = json(&dir.join("cut_out/summary.json"));
    assert!(c["steps"].as_u64().expect("steps") < 3000, "{}", c["steps"]);
    assert!(c["reproduces_recording"]["first_differing_step"].is_null());

    // a QRC recording whose rule bases exist nowhere but in the recording (run/files)
    let exp = dir.join("qrc_exp");
    std::fs::create_dir_all(exp.join("qrc")).expect("folder");
    for f in ["behaviors_b.toml", "spring_model.toml"] {
        std::fs::copy(processes::repo("configs/qrc").join(f), exp.join("qrc").join(f)).expect("copy");
    }
    let resolved = config_file::resolved_text(&processes::repo("configs/scenario1_qrc_b_pfi.toml")).expect("config");
    assert!(resolved.contains("\"qrc/behaviors_b.toml\""), "{resolved}");
    std::fs::write(
        exp.join("config.toml"),
        resolved.replace("duration_s = 60.0", "duration_s = 2.0"),
    )
    .expect("write");
    let qrc_rrd = dir.join("qrc.rrd");
    let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("simulate")
        .arg(exp.join("config.toml"))
        .arg("--rrd")
        .arg(&qrc_rrd)
        .stdout(Stdio::null())
        .status()
        .expect("simulate");
    assert!(st.success());
    std::fs::remove_dir_all(&exp).expect("remove the experiment");
    let o = replay(&[], &qrc_rrd, &dir.join("qrc_out"));
    assert!(o.status.success(), "{}", text(&o));
    let q = json(&dir.join("qrc_out/summary.json"));
    assert!(
        q["reproduces_recording"]["first_differing_step"].is_null(),
        "{}",
        q["reproduces_recording"]
    );
    assert_eq!(q["reproduces_recording"]["steps_compared"], 2000);
    assert!(text(&o).contains("no timing/misses_total series"), "{}", text(&o));

    // not a recording; a controller for another period; a tolerance that is not one
    let junk = dir.join("junk.rrd");
    std::fs::write(&junk, "not a recording").expect("write");
    let o = replay(&[], &junk, &dir.join("junk_out"));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("junk.rrd") && err.contains("not a Rerun recording"),
        "{err}"
    );

    let other_period = config_variant(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("controller_period_s = 0.001", "controller_period_s = 0.002")],
        "",
    );
    let o = replay(
        &["--controller", other_period.to_str().expect("utf-8")],
        &run,
        &dir.join("period_out"),
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("run.controller_period_s"), "{err}");

    let o = replay(&["--tolerance", "speed=1"], &run, &dir.join("tol_out"));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown metric `speed`"));
}

/// Writes, with the PyPI rerun-sdk (another writer than this build's recorder), a recording
/// with what a recorder of wire contract `0` puts in: `run/info` with all its fields,
/// `run/config` (the resolved config) and a few steps of `plant/y`.
const OTHER_CONTRACT_RECORDER: &str = r#"
import sys
import rerun as rr
out, config = sys.argv[1], sys.argv[2]
rec = rr.RecordingStream("acc_hil_testbench")
rec.save(out)
rec.log("run/info", rr.AnyValues(source="simulate", config_file="scenario1_comp1.toml", seed="1",
                                 git_revision="unknown", contract_version="0"), static=True)
rec.log("run/config", rr.TextDocument(open(config).read()), static=True)
for n in range(100):
    rec.set_time("step", sequence=n)
    rec.log("plant/y", rr.Scalars([0.0]))
rec.flush()
"#;

#[test]
fn a_recording_of_another_contract_version_is_refused_in_one_line() {
    let dir = scratch("contract");
    let config = dir.join("resolved.toml");
    std::fs::write(
        &config,
        config_file::resolved_text(&processes::repo("configs/scenario1_comp1.toml")).expect("config"),
    )
    .expect("write");
    let rrd = dir.join("contract0.rrd");
    let st = Command::new(python::python())
        .arg("-c")
        .arg(OTHER_CONTRACT_RECORDER)
        .arg(&rrd)
        .arg(&config)
        .status()
        .expect("python runs");
    assert!(st.success(), "writing the recording: {st}");
    let o = replay(&[], &rrd, &dir.join("out"));
    assert!(!o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("contract0.rrd") && err.contains("run/info.contract_version") && err.contains("wire contract 0"),
        "{err}"
    );
}
