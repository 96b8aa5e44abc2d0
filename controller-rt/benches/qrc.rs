//! Cost of one QRC controller step: PFI Kalman estimate, spring process model (17 Mamdani
//! rules, exact centroid), behavior rule base (Sugeno), estimator update, with every rule's
//! firing strength recorded (the introspection the controller always keeps).
//!
//! `cargo bench -p controller-rt --bench qrc`
//!
//! - `qrc/step_b_pfi`: QRC B (10 behavior rules) on the PFI filter, configs/scenario1_qrc_b_pfi.toml;
//! - `qrc/step_a_pfi`: QRC A (8 behavior rules), configs/scenario1_qrc_a_pfi.toml;
//! - `qrc/step_b_pfi_with_introspection_read`: QRC B, and the introspection (estimate, Q_L,
//!   27 firing strengths) copied out after every step, as a telemetry writer would.
//!
//! The sensor readings replay 4096 samples of a noisy, decaying vibration (a Scenario 1
//! response shape), so the fuzzy branches vary as in a run.

use std::hint::black_box;
use std::path::Path;

use controller_rt::{Controller, ControllerConfig};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use plant_rt::SensorReading;

const SAMPLES: usize = 4096;

/// `[controller]` of a run config, with its rule bases loaded.
fn controller(config: &str) -> Controller {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let path = dir.join(config);
    // Bases merged (`extends`), rule-base paths relative to the experiment's folder.
    let value = config_file::resolve(&path).unwrap_or_else(|e| panic!("{e}")).table();
    let section = value
        .get("controller")
        .cloned()
        .unwrap_or_else(|| panic!("no [controller]"));
    let mut config: ControllerConfig = section.try_into().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if let ControllerConfig::Qrc(q) = &mut config {
        q.load_rule_bases(&dir).unwrap_or_else(|e| panic!("{e}"));
    }
    Controller::from_config(&config, 0.001).unwrap_or_else(|e| panic!("{e}"))
}

/// Readings of `x2 = 0.5 t e^(-0.15 t) + 0.35 e^(-0.2 t) sin(sqrt(2) t)` (and the other
/// states alike) plus a deterministic pseudo-noise of about the paper's 0.02.
fn readings() -> Vec<SensorReading> {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.07
    };
    let w = 2f64.sqrt();
    (0..SAMPLES)
        .map(|n| {
            let t = 12.0 * n as f64 / SAMPLES as f64;
            let rigid = 0.5 * t * (-0.15 * t).exp();
            let l = 0.7 * (-0.2 * t).exp() * (w * t).sin();
            let x = [rigid - l / 2.0, rigid + l / 2.0, 0.0, 0.0];
            let state_measured = [x[0] + noise(), x[1] + noise(), noise(), noise()];
            SensorReading {
                step: n as u64,
                time_s: t,
                y_m: state_measured[1],
                state_measured,
                reference_m: 0.0,
            }
        })
        .collect()
}

fn bench_step(c: &mut Criterion, name: &str, config: &str, read_introspection: bool) {
    let mut ctrl = controller(config);
    let inputs = readings();
    let mut group = c.benchmark_group("qrc");
    group.throughput(Throughput::Elements(1));
    let mut i = 0;
    let mut sink = [0.0f64; 64];
    group.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) % inputs.len();
            if i == 0 {
                ctrl.reset();
            }
            let u = ctrl.step(black_box(&inputs[i]));
            if read_introspection {
                let intro = ctrl.introspection();
                let n = intro.rule_firing.len().min(sink.len());
                sink[..n].copy_from_slice(&intro.rule_firing[..n]);
                black_box((&sink, intro.q_l, intro.estimate));
            }
            u
        })
    });
    group.finish();
}

fn qrc(c: &mut Criterion) {
    bench_step(c, "step_b_pfi", "scenario1_qrc_b_pfi.toml", false);
    bench_step(c, "step_a_pfi", "scenario1_qrc_a_pfi.toml", false);
    bench_step(
        c,
        "step_b_pfi_with_introspection_read",
        "scenario1_qrc_b_pfi.toml",
        true,
    );
}

criterion_group!(benches, qrc);
criterion_main!(benches);
