//! Every config in configs/ loads, validates and runs; bad configs are refused with one line
//! naming the file, the field and what was expected.

use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use std::path::{Path, PathBuf};

fn run_configs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("configs/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_config_loads_and_runs() {
    let files = run_configs();
    assert!(
        files.len() >= 16,
        "expected one config per paper experiment, found {}",
        files.len()
    );
    for f in files {
        let mut cfg = RunConfig::load(&f).unwrap_or_else(|e| panic!("{e}"));
        cfg.run.duration_s = 2.0;
        let outcome = ClosedLoop::new(&cfg).expect("builds").run(|_| {});
        assert!(outcome.controller_steps > 0, "{}", f.display());
    }
}

fn error_of(text: &str) -> String {
    match RunConfig::parse(text, "bad.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const GOOD: &str = r#"
[run]
duration_s = 10.0
[plant]
m1_kg = 1.0
m2_kg = 1.0
k_n_per_m = 1.0
[scenario]
kind = "impulse_on_m2"
[controller]
kind = "transfer_function"
sign = "plus"
[controller.transfer_function]
numerator = [5.3697, -1.3702, -0.17375]
denominator = [1.0, 3.6767, 4.8840]
"#;

#[test]
fn the_reference_config_is_good() {
    RunConfig::parse(GOOD, "good.toml").expect("valid");
}

#[test]
fn bad_configs_get_one_line_naming_file_and_field() {
    let cases: &[(&str, &str, &str)] = &[
        ("m1_kg = 1.0", "m1_kg = -1.0", "plant.m1_kg"),
        ("m1_kg = 1.0", "m1_kg = \"heavy\"", "plant.m1_kg"),
        ("duration_s = 10.0", "duration_s = 10.0\nperiod = 3", "run"),
        (
            "duration_s = 10.0",
            "duration_s = 10.0\nplant_step_s = 0.0",
            "run.plant_step_s",
        ),
        (
            "duration_s = 10.0",
            "duration_s = 10.0\ncontroller_period_s = 0.0015",
            "run.controller_period_s",
        ),
        ("kind = \"impulse_on_m2\"", "kind = \"earthquake\"", "scenario"),
        ("sign = \"plus\"", "sign = \"sideways\"", "controller"),
        (
            "denominator = [1.0, 3.6767, 4.8840]",
            "denominator = [0.0]",
            "controller.transfer_function",
        ),
        (
            "denominator = [1.0, 3.6767, 4.8840]",
            "denominator = [1.0]",
            "controller.transfer_function",
        ),
        (
            "k_n_per_m = 1.0",
            "k_n_per_m = 1.0\n[plant.actuator]\nsaturation_n = 0.0",
            "plant.actuator.saturation_n",
        ),
        ("[run]", "[run\n", "line"),
    ];
    for (from, to, field) in cases {
        let text = GOOD.replacen(from, to, 1);
        let msg = error_of(&text);
        assert!(!msg.contains('\n'), "not one line: {msg}");
        assert!(msg.starts_with("bad.toml: "), "no file: {msg}");
        assert!(msg.contains(field), "field {field} not named: {msg}");
    }
}

#[test]
fn a_missing_file_is_named() {
    let e = RunConfig::load(Path::new("/nonexistent/x.toml")).expect_err("missing");
    assert!(e.to_string().contains("/nonexistent/x.toml"));
}

#[test]
fn syntax_errors_name_the_right_line() {
    let text = GOOD.replacen("duration_s = 10.0", "duration_s = 10.0\nbogus = = 3", 1);
    let line = text.lines().position(|l| l.starts_with("bogus")).expect("inserted") + 1;
    let msg = error_of(&text);
    assert!(msg.contains(&format!("line {line}")), "expected line {line}: {msg}");
}

/// A QRC run config in a temp dir whose behaviors rule base is `configs/qrc/behaviors_a.toml`
/// with `from` replaced by `to`; returns the loader's error.
fn error_of_rule_base(dir: &Path, from: &str, to: &str) -> (String, String) {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let behaviors = std::fs::read_to_string(repo.join("configs/qrc/behaviors_a.toml")).expect("rule base");
    assert!(behaviors.contains(from), "{from}");
    std::fs::create_dir_all(dir.join("qrc")).expect("dir");
    let rules = dir.join("qrc/behaviors_bad.toml");
    std::fs::write(&rules, behaviors.replacen(from, to, 1)).expect("write rule base");
    std::fs::copy(
        repo.join("configs/qrc/spring_model.toml"),
        dir.join("qrc/spring_model.toml"),
    )
    .expect("copy");
    // resolved, rule bases named absolutely; then the behaviors one pointed at the bad copy
    let run = config_file::standalone_text(&repo.join("configs/scenario1_qrc_a_kalman.toml")).expect("run config");
    let behaviors_a = format!("{:?}", repo.join("configs/qrc/behaviors_a.toml"));
    assert!(run.contains(&behaviors_a), "{run}");
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, run.replace(&behaviors_a, "\"qrc/behaviors_bad.toml\"")).expect("write");
    let e = RunConfig::load(&cfg).expect_err(to).to_string();
    (e, rules.display().to_string())
}

#[test]
fn rule_base_errors_name_the_rule_base_file_its_field_and_what_was_expected() {
    let dir = tempfile::tempdir().expect("temp dir");
    // the third rule's output term does not exist
    let (e, rules) = error_of_rule_base(
        dir.path(),
        "then (control_output is zero)\"",
        "then (control_output is nothing)\"",
    );
    assert!(!e.contains('\n'), "not one line: {e}");
    assert!(
        e.contains(&format!(
            "controller.behaviors_file: {rules}: rules[2]: unknown term `nothing` of output"
        )),
        "rule base, its field and the unknown term not named: {e}"
    );
    assert!(e.contains("terms: "), "the known terms not listed: {e}");
    // a triangle whose points are not ordered (the second input term of the first input)
    let (e, rules) = error_of_rule_base(
        dir.path(),
        "triangle = [-0.75, -0.4, 0.0]",
        "triangle = [0.0, -0.4, -0.75]",
    );
    assert!(!e.contains('\n'), "not one line: {e}");
    assert!(
        e.contains(&format!(
            "{rules}: inputs[0].terms[1].triangle: expected [a, b, c] with a <= b <= c and a < c, got [0, -0.4, -0.75]"
        )),
        "rule base, its field and the expected order not named: {e}"
    );
    assert!(
        e.starts_with(&format!(
            "{}: controller.behaviors_file: ",
            dir.path().join("run.toml").display()
        )),
        "{e}"
    );
}

#[test]
fn a_rule_base_that_does_not_fit_the_controller_is_named_by_its_file_and_field() {
    let dir = tempfile::tempdir().expect("temp dir");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    // A consistent rule base (every rule renamed along) with an input QRC does not provide.
    let behaviors = std::fs::read_to_string(repo.join("configs/qrc/behaviors_a.toml")).expect("rule base");
    assert!(behaviors.contains("name = \"spring_state\""));
    std::fs::create_dir_all(dir.path().join("qrc")).expect("dir");
    std::fs::write(
        dir.path().join("qrc/behaviors_a.toml"),
        behaviors.replace("spring_state", "spring_mood"),
    )
    .expect("write rule base");
    std::fs::copy(
        repo.join("configs/qrc/spring_model.toml"),
        dir.path().join("qrc/spring_model.toml"),
    )
    .expect("copy");
    // the run config resolved, its rule bases named relative to it (the copies above)
    let cfg = dir.path().join("run.toml");
    let run = config_file::resolved_text(&repo.join("configs/scenario1_qrc_a_kalman.toml")).expect("run config");
    assert!(run.contains("\"qrc/behaviors_a.toml\""), "{run}");
    std::fs::write(&cfg, run).expect("write run config");
    let e = RunConfig::load(&cfg)
        .expect_err("an input QRC does not provide")
        .to_string();
    assert!(!e.contains('\n'), "not one line: {e}");
    assert!(
        e.starts_with(&format!(
            "{}: controller.behaviors_file: qrc/behaviors_a.toml: inputs[0]: input \"spring_mood\": expected one of ",
            cfg.display()
        )),
        "run config, rule base file, its field and what was expected: {e}"
    );
}
