//! Cost of one fuzzy evaluation, firing strengths included.
//!
//! `cargo bench -p controller-rt --bench fuzzy`; `scripts/bench-fuzzy.sh` runs it beside
//! pyfuzzylite on the same rule base.
//!
//! - `fuzzy/spring_model_exact`: the 17-rule spring process model (configs/qrc/spring_model.toml)
//!   with its exact centroid, on 1024 (L, L_dot) samples of a decaying, noisy spring vibration
//!   (so branches vary as in a run).
//! - `fuzzy/spring_model_grid1000`: the same with a 1000-cell midpoint-grid centroid (the
//!   method and default resolution of fuzzylite's `Centroid`), for comparison.
//! - `fuzzy/sugeno_5_rules`: a 5-rule Sugeno system of the shape of the paper's stability
//!   behavior (Q_L terms, linear output functions of position and velocity).

use std::hint::black_box;
use std::path::Path;

use controller_rt::fuzzy::{FuzzySystem, FuzzySystemConfig};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

const SAMPLES: usize = 1024;

/// (L, L_dot) along `L = 0.7 exp(-0.1 t) sin(sqrt(2) t)` over 20 s, plus uniform noise of
/// +-0.03 (about the 0.02-std measurement noise of the paper on a difference of two states).
fn trajectory() -> Vec<[f64; 2]> {
    let mut seed = 12345u64;
    let mut noise = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.06
    };
    let w = 2f64.sqrt();
    (0..SAMPLES)
        .map(|k| {
            let t = 20.0 * k as f64 / SAMPLES as f64;
            let env = 0.7 * (-0.1 * t).exp();
            let l = env * (w * t).sin();
            let l_dot = env * (w * (w * t).cos() - 0.1 * (w * t).sin());
            [l + noise(), l_dot + noise()]
        })
        .collect()
}

fn spring_config() -> FuzzySystemConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/qrc/spring_model.toml");
    FuzzySystemConfig::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn bench_system(c: &mut Criterion, name: &str, system: &FuzzySystem, inputs: &[Vec<f64>]) {
    let mut group = c.benchmark_group("fuzzy");
    group.throughput(Throughput::Elements(1));
    let mut firing = vec![0.0; system.rule_count()];
    let mut i = 0;
    group.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) % inputs.len();
            let y = system.evaluate(black_box(&inputs[i]), &mut firing);
            black_box(&firing);
            y
        })
    });
    group.finish();
}

const SUGENO: &str = r#"
kind = "sugeno"
default_output = 0.0
rules = [
  "if spring_state is compressing_fast then control_output is big_a",
  "if spring_state is compressing_slowly then control_output is small_a",
  "if spring_state is neutral then control_output is zero",
  "if spring_state is stretching_slowly then control_output is small_b",
  "if spring_state is stretching_fast then control_output is big_b",
]
[[inputs]]
name = "spring_state"
universe = [-1.0, 1.0]
terms = [
  { name = "compressing_fast", trapezoid = [-1.0, -1.0, -0.75, -0.5] },
  { name = "compressing_slowly", triangle = [-0.75, -0.5, -0.25] },
  { name = "neutral", triangle = [-0.25, 0.0, 0.25] },
  { name = "stretching_slowly", triangle = [0.25, 0.5, 0.75] },
  { name = "stretching_fast", trapezoid = [0.5, 0.75, 1.0, 1.0] },
]
[[inputs]]
name = "position"
[[inputs]]
name = "velocity"
[output]
name = "control_output"
terms = [
  { name = "big_a", constant = 8.0, coefficients = { position = -1.0, velocity = -3.0 } },
  { name = "small_a", constant = -0.6 },
  { name = "zero", constant = 0.0 },
  { name = "small_b", constant = 0.6 },
  { name = "big_b", constant = -8.0, coefficients = { position = -1.0, velocity = -3.0 } },
]
"#;

fn fuzzy(c: &mut Criterion) {
    let points: Vec<Vec<f64>> = trajectory().iter().map(|p| p.to_vec()).collect();
    let config = spring_config();
    let exact = FuzzySystem::from_config(&config, "").unwrap_or_else(|e| panic!("{e}"));
    bench_system(c, "spring_model_exact", &exact, &points);
    let mut grid_config = config.clone();
    grid_config.centroid_grid_intervals = Some(1000);
    let grid = FuzzySystem::from_config(&grid_config, "").unwrap_or_else(|e| panic!("{e}"));
    bench_system(c, "spring_model_grid1000", &grid, &points);

    let sugeno = FuzzySystem::from_toml_str(SUGENO, "sugeno").unwrap_or_else(|e| panic!("{e}"));
    let mut firing = vec![0.0; 17];
    let sugeno_inputs: Vec<Vec<f64>> = points
        .iter()
        .map(|p| vec![exact.evaluate(p, &mut firing), p[0], p[1]])
        .collect();
    bench_system(c, "sugeno_5_rules", &sugeno, &sugeno_inputs);
}

criterion_group!(benches, fuzzy);
criterion_main!(benches);
