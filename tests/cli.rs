//! The `testbench` binary as a user runs it.

use std::path::Path;
use std::process::Command;

fn testbench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
}

fn config(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn simulate_is_reproducible_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("testbench-cli-{}", std::process::id()));
    let mut outputs = Vec::new();
    for run in ["a", "b"] {
        let out = dir.join(run);
        let status = testbench()
            .args(["simulate", &config("scenario1_lqg.toml"), "--out"])
            .arg(&out)
            .status()
            .expect("runs");
        assert!(status.success());
        outputs.push(std::fs::read(out.join("timeseries.csv")).expect("written"));
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("written")).expect("json");
        assert!(summary["metrics"]["t_y"]["status"].is_string());
    }
    assert_eq!(outputs[0], outputs[1]);
    assert_eq!(outputs[0].iter().filter(|&&b| b == b'\n').count(), 60_001);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stability_json_names_the_ranges() {
    let out = testbench()
        .args(["stability", "--json", &config("scenario1_comp3.toml")])
        .output()
        .expect("runs");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let k = &v["ranges"][0];
    assert_eq!(k["parameter"], "k");
    let low = k["intervals"][0]["low"].as_f64().expect("number");
    assert!((0.9..0.95).contains(&low), "{low}");
}

#[test]
fn a_bad_config_fails_with_one_line() {
    let dir = std::env::temp_dir().join(format!("testbench-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bad = dir.join("bad.toml");
    let text = config_file::standalone_text(config("scenario1_ly.toml").as_ref())
        .expect("read")
        .replace("m2_kg = 1.0", "m2_kg = -2.0");
    std::fs::write(&bad, text).expect("write");
    let out = testbench().args(["simulate"]).arg(&bad).output().expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("plant.m2_kg") && err.contains("> 0"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// plant-rt and controller-rt start the same way: a bad instance name or a bad config ends
/// either with status 1 and one line `<program>: error: ...` naming what is wrong, before any
/// iceoryx2 node exists; both take the launcher's loop options.
#[test]
fn the_process_executables_refuse_bad_starts_with_one_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bad = dir.path().join("bad.toml");
    let text = config_file::standalone_text(config("scenario1_comp1.toml").as_ref())
        .expect("read")
        .replace("duration_s = 60.0", "duration_s = \"long\"");
    std::fs::write(&bad, text).expect("write");
    let good = config("scenario1_comp1.toml");
    for (program, exe) in [
        ("plant-rt", env!("CARGO_BIN_EXE_plant-rt")),
        ("controller-rt", env!("CARGO_BIN_EXE_controller-rt")),
    ] {
        let help = Command::new(exe).arg("--help").output().expect("runs");
        let help = String::from_utf8_lossy(&help.stdout);
        for option in ["--instance", "--config", "--mode", "--wait", "--rt", "--out", "--cpu"] {
            assert!(help.contains(option), "{program} --help lacks {option}");
        }
        let cases: [(&[&str], &Path, &str); 3] = [
            (
                &["--instance", "bad name"],
                Path::new(&good),
                "instance name \"bad name\"",
            ),
            (&["--instance", "cli_bad_config"], &bad, "bad.toml: run.duration_s"),
            (
                &["--instance", "cli_no_config"],
                Path::new("/nonexistent/x.toml"),
                "/nonexistent/x.toml: (file)",
            ),
        ];
        for (args, cfg, needle) in cases {
            let out = Command::new(exe)
                .args(args)
                .arg("--config")
                .arg(cfg)
                .output()
                .expect("runs");
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{program} {args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{program} {args:?}: {err}");
            assert!(
                err.starts_with(&format!("{program}: error: ")),
                "{program} {args:?}: {err}"
            );
            assert!(err.contains(needle), "{program} {args:?}: {needle} not named: {err}");
        }
    }
}
