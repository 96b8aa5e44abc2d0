//! `testbench sweep` and `testbench montecarlo` as a user runs them (small grids).

use std::path::{Path, PathBuf};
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

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn out_dir(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn sweep_writes_csv_and_json_for_every_point() {
    let dir = tmp();
    let out = out_dir(&dir, "sweep");
    let run = testbench()
        .args([
            "sweep",
            &config("scenario1_ly.toml"),
            "--k",
            "log:0.2:5:3",
            "--m2",
            "1,1.2",
            "--seeds",
            "1,2",
        ])
        .args(["--noise", "both", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("24 points"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("csv written");
    assert_eq!(csv.lines().count(), 25);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("json written")).expect("json");
    let points = json["points"].as_array().expect("points");
    assert_eq!(points.len(), 24);
    // k = 0.2 is below Ly's stable range (0.406), 1.0 and 5.0 are inside it.
    for p in points {
        let k = p["point"]["k_n_per_m"].as_f64().expect("k");
        assert_eq!(p["stable"].as_bool(), Some(k > 0.406), "{p}");
        assert!(p["eigen"]["spectral_radius"].is_number());
    }
}

#[test]
fn sweep_of_a_qrc_config_judges_by_simulation_and_finds_edges() {
    let dir = tmp();
    let out = out_dir(&dir, "qrc");
    let run = testbench()
        .args([
            "sweep",
            &config("scenario1_qrc_b_fsfb.toml"),
            "--k",
            "1",
            "--edges",
            "--edge-scan",
            "0.3:3:4",
        ])
        .args(["--horizon-s", "60", "--window-s", "10", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("json written")).expect("json");
    let p = &json["points"][0];
    assert!(p["eigen"].is_null());
    assert!(p["bounded"]["reason"].is_string(), "{p}");
    assert_eq!(json["edges"][0]["stable_by"], "converging");
    assert_eq!(json["spec"]["criterion"]["horizon_s"], 60.0);
}

#[test]
fn montecarlo_prints_intervals_and_writes_every_sample() {
    let dir = tmp();
    let out = out_dir(&dir, "mc");
    let run = testbench()
        .args([
            "montecarlo",
            &config("scenario1_comp1.toml"),
            &config("scenario1_comp3.toml"),
        ])
        .args([
            "--k",
            "loguniform:0.5:2",
            "--m1",
            "uniform:0.9:1.1",
            "--samples",
            "30",
            "--seed",
            "4",
        ])
        .args(["--duration-s", "20", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(stdout.matches("P(unstable)").count(), 2, "{stdout}");
    let csv = std::fs::read_to_string(out.join("montecarlo.csv")).expect("csv written");
    assert_eq!(csv.lines().count(), 1 + 2 * 30);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("montecarlo.json")).expect("json")).expect("json");
    let c = &json["controllers"][0];
    let (p, lo, hi) = (
        c["p_t_y_exceeds"]["p"].as_f64().expect("p"),
        c["p_t_y_exceeds"]["low"].as_f64().expect("low"),
        c["p_t_y_exceeds"]["high"].as_f64().expect("high"),
    );
    assert!(lo <= p && p <= hi && hi - lo > 0.0);
}

#[test]
fn bad_options_fail_with_one_line_naming_the_option() {
    for (args, option) in [
        (vec!["sweep", "CONFIG", "--k", "log:0:1:3"], "--k"),
        (vec!["sweep", "CONFIG", "--m1", "lin:1:2"], "--m1"),
        (vec!["montecarlo", "CONFIG", "--k", "gamma:1:2"], "--k"),
        (vec!["montecarlo", "CONFIG", "--m2", "uniform:2:1"], "--m2"),
        (
            vec!["sweep", "CONFIG", "--edges", "--edge-scan", "1:0.5:3"],
            "--edge-scan",
        ),
        (vec!["sweep", "CONFIG", "--window-s", "100"], "--window-s"),
    ] {
        let cfg = config("scenario1_comp1.toml");
        let args: Vec<&str> = args
            .iter()
            .map(|a| if *a == "CONFIG" { cfg.as_str() } else { a })
            .collect();
        let run = testbench().args(&args).output().expect("runs");
        assert!(!run.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(option), "{args:?}: {stderr}");
    }
}
