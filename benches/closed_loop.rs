//! Step costs of the closed-loop core: plant step, controller steps, whole runs.
//!
//! `cargo bench --bench closed_loop`; figures in docs/BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use std::hint::black_box;
use std::path::Path;

fn load(name: &str) -> RunConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name);
    match RunConfig::load(&path) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    }
}

fn steps(c: &mut Criterion) {
    let config = load("scenario1_comp1.toml");
    let lp = ClosedLoop::new(&config).expect("builds");
    let mut plant = lp.plant().expect("the benchmark plant").clone();
    c.bench_function("plant_step", |b| b.iter(|| plant.step(black_box(0.1))));
    for name in [
        "scenario1_ly.toml",
        "scenario1_comp1.toml",
        "scenario1_lqr.toml",
        "scenario1_lqg.toml",
    ] {
        let cfg = load(name);
        let mut controller =
            controller_rt::Controller::from_config(&cfg.controller, cfg.run.controller_period_s).expect("builds");
        let reading = plant_rt::SensorReading {
            step: 0,
            time_s: 0.0,
            y_m: 0.01,
            state_measured: [0.0, 0.01, 0.0, 0.1],
            reference_m: 0.0,
        };
        c.bench_function(&format!("controller_step/{}", name.trim_end_matches(".toml")), |b| {
            b.iter(|| controller.step(black_box(&reading)))
        });
    }
}

fn runs(c: &mut Criterion) {
    let mut group = c.benchmark_group("scenario1_60s_1khz");
    for name in ["scenario1_comp1.toml", "scenario1_lqg.toml"] {
        let config = load(name);
        group.throughput(Throughput::Elements(60_000));
        group.bench_function(name.trim_end_matches(".toml"), |b| {
            b.iter(|| ClosedLoop::new(black_box(&config)).expect("builds").run(|_| {}))
        });
    }
    group.finish();
}

criterion_group!(benches, steps, runs);
criterion_main!(benches);
