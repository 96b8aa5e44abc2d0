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
        assert!(summary["outcome"]["metrics"]["t_y"]["status"].is_string());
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
    let text = std::fs::read_to_string(config("scenario1_ly.toml"))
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
