//! The in-process closed loop against an independent computation of the same loop, and its
//! determinism.

use hil_runtime::closed_loop::{ClosedLoop, Sample};
use hil_runtime::run_config::RunConfig;
use nalgebra::DVector;
use std::path::Path;
use testbench::stability::closed_loop_matrix;

fn load(name: &str) -> RunConfig {
    RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).expect("valid")
}

fn samples(cfg: &RunConfig) -> Vec<Sample> {
    let mut out = Vec::new();
    ClosedLoop::new(cfg).expect("builds").run(|s| out.push(*s));
    out
}

/// Without noise the simulated loop (compiled step code) must follow the closed-loop matrix
/// of the stability analysis (nalgebra, built separately) from the impulse initial state.
#[test]
fn noise_free_run_follows_the_closed_loop_matrix() {
    for name in [
        "scenario1_comp1.toml",
        "scenario1_ly.toml",
        "scenario1_lqg.toml",
        "scenario1_lqr.toml",
    ] {
        let mut cfg = load(name);
        cfg.noise.enabled = false;
        cfg.run.duration_s = 20.0;
        let lp = ClosedLoop::new(&cfg).expect("builds");
        let model = lp.controller().linear_model().expect("linear controller");
        let acl = closed_loop_matrix(
            lp.plant().expect("the benchmark plant"),
            &model,
            cfg.run.controller_period_s,
        );
        let run = samples(&cfg);
        let mut x = DVector::zeros(acl.nrows());
        x[3] = 1.0; // impulse on m2
        for s in &run {
            for i in 0..4 {
                assert!(
                    (s.state[i] - x[i]).abs() < 1e-9,
                    "{name} step {} state {i}: {} vs {}",
                    s.step,
                    s.state[i],
                    x[i]
                );
            }
            x = &acl * x;
        }
    }
}

#[test]
fn same_seed_same_samples_other_seed_other_noise() {
    let cfg = load("scenario1_comp3.toml");
    let a = samples(&cfg);
    let b = samples(&cfg);
    assert!(
        a.iter()
            .zip(&b)
            .all(|(x, y)| x.y_measured_m.to_bits() == y.y_measured_m.to_bits()
                && x.u_command_n.to_bits() == y.u_command_n.to_bits())
    );
    let mut other = cfg.clone();
    other.run.seed += 1;
    let c = samples(&other);
    assert!(a.iter().zip(&c).any(|(x, y)| x.y_measured_m != y.y_measured_m));
}

#[test]
fn controller_may_run_slower_than_the_plant() {
    let mut cfg = load("scenario1_comp1.toml");
    cfg.noise.enabled = false;
    cfg.run.controller_period_s = 0.005;
    let out = ClosedLoop::new(&cfg).expect("builds").run(|_| {});
    assert_eq!(out.plant_steps, 5 * out.controller_steps);
    // Comp1 at 200 Hz still settles close to the 1 kHz result.
    let t = out.metrics.t_y.time_s().expect("settles");
    assert!((t - 14.2).abs() < 1.0, "{t}");
}

#[test]
fn unstable_loop_is_reported_unstable() {
    let mut cfg = load("scenario1_comp1_printed.toml");
    cfg.run.duration_s = 200.0;
    let out = ClosedLoop::new(&cfg).expect("builds").run(|_| {});
    assert_eq!(out.metrics.t_y, plant_rt::metrics::Settling::Unstable);
    assert!(out.metrics.diverged_at_s.is_some());
}
