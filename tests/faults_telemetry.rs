//! controller-rt's telemetry with real processes: the estimate, Q_L and rule firings of the
//! controller's own introspection, every step (NaN and no rules for a linear controller).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wire_contract::ports;
use wire_contract::{ControllerTelemetry, GroundTruth, MAX_RULES, Stream};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs plant-rt and controller-rt in lockstep for `duration` on `config` and returns every
/// telemetry sample (the test holds the ground-truth subscriber the plant waits for).
fn telemetry_of(config: &str, test: &str) -> (Vec<ControllerTelemetry>, serde_json::Value) {
    let inst = format!("ft_{test}_{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("faults-telemetry-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    // resolved, rule bases named absolutely: the copy loads from the temp folder
    let mut text = config_file::standalone_text(&repo(config)).expect("config");
    text = text.replace("duration_s = 60.0", "duration_s = 2.0");
    let cfg = dir.join("config.toml");
    std::fs::write(&cfg, text).expect("config copy");
    let got = record_telemetry(&inst, &dir, &cfg);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("controller.json")).expect("report")).expect("json");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = wire_contract::instance::remove_leftovers(&inst);
    (got, report)
}

fn record_telemetry(inst: &str, dir: &Path, cfg: &Path) -> Vec<ControllerTelemetry> {
    let inst = inst.to_string();
    // A recorder: plant-rt --await-recorder waits for a ground_truth subscriber of a node
    // named `monitor`.
    let node = ports::create_node(&inst, ports::NODE_MONITOR).expect("node");
    let tel_service = ports::open_stream::<ControllerTelemetry>(&node, &inst, Stream::Telemetry).expect("service");
    let tel = ports::subscriber(&tel_service, &inst, Stream::Telemetry, 4096).expect("sub");
    let truth_service = ports::open_stream::<GroundTruth>(&node, &inst, Stream::GroundTruth).expect("service");
    let _truth = ports::subscriber(&truth_service, &inst, Stream::GroundTruth, 16).expect("sub");
    let mut controller = Command::new(env!("CARGO_BIN_EXE_controller-rt"))
        .args(["--instance", &inst, "--mode", "lockstep", "--out"])
        .arg(dir)
        .arg("--config")
        .arg(cfg)
        .stdout(Stdio::null())
        .spawn()
        .expect("controller-rt");
    let mut plant = Command::new(env!("CARGO_BIN_EXE_plant-rt"))
        .args([
            "--instance",
            &inst,
            "--mode",
            "lockstep",
            "--await-recorder",
            "--config",
        ])
        .arg(cfg)
        .stdout(Stdio::null())
        .spawn()
        .expect("plant-rt");
    let mut got = Vec::new();
    let until = Instant::now() + Duration::from_secs(120);
    loop {
        while let Some(s) = tel.receive().expect("receive") {
            got.push(*s.payload());
        }
        if plant.try_wait().expect("wait").is_some() || Instant::now() > until {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(plant.wait().expect("plant").success());
    assert!(controller.wait().expect("controller").success());
    while let Some(s) = tel.receive().expect("receive") {
        got.push(*s.payload());
    }
    got
}

#[test]
fn qrc_telemetry_carries_estimate_q_l_and_rule_firings() {
    let (t, report) = telemetry_of("configs/scenario1_qrc_a_kalman.toml", "qrc");
    assert_eq!(t.len(), 2000, "one telemetry sample per step");
    let names = report["rule_names"].as_array().expect("rule names");
    let rules = names.len().min(MAX_RULES);
    assert!(rules > 0);
    assert!(names[0].as_str().is_some_and(|n| n.starts_with("spring/")), "{names:?}");
    let mut q_l_values = std::collections::BTreeSet::new();
    let mut active = 0usize;
    for s in &t {
        assert_eq!(s.rule_count as usize, rules);
        assert!(s.estimate.iter().all(|v| v.is_finite()), "step {}", s.sequence);
        assert!(s.q_l.is_finite() && (-1.0..=1.0).contains(&s.q_l), "q_l {}", s.q_l);
        q_l_values.insert(s.q_l.to_bits());
        assert!(s.rule_firing[..rules].iter().all(|f| (0.0..=1.0).contains(f)));
        assert!(s.rule_firing[rules..].iter().all(|f| *f == 0.0));
        active += s.rule_firing[..rules].iter().filter(|f| **f > 0.0).count();
    }
    assert!(q_l_values.len() > 10, "Q_L moves during an impulse response");
    assert!(active > t.len(), "rules fire");
    // The estimate tracks the plant: after the impulse x2 moves.
    assert!(t.iter().any(|s| s.estimate[1].abs() > 0.1));
}

#[test]
fn linear_telemetry_has_no_estimate_q_l_or_rules_and_lqg_has_an_estimate() {
    let (t, report) = telemetry_of("configs/scenario1_comp1.toml", "comp1");
    assert_eq!(t.len(), 2000);
    assert!(report["rule_names"].as_array().is_some_and(|a| a.is_empty()));
    assert!(
        t.iter()
            .all(|s| s.rule_count == 0 && s.q_l.is_nan() && s.estimate.iter().all(|v| v.is_nan()))
    );
    let (t, _) = telemetry_of("configs/scenario1_lqg.toml", "lqg");
    assert_eq!(t.len(), 2000);
    assert!(
        t.iter()
            .all(|s| s.rule_count == 0 && s.q_l.is_nan() && s.estimate.iter().all(|v| v.is_finite()))
    );
}
