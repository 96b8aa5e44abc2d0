//! The paper's claims about the QRC controller that docs/qrc.md reports as reproduced,
//! asserted on the committed configs (a few runs at chosen k, not whole scans; the scans are
//! `cargo run --release -p controller-rt --example qrc_design_study -- measure`).
//!
//! Criteria as in docs/qrc.md: "L settles" is `|L| <= 0.05 m` from at most 15 s on to the
//! end of a 40 s run; "stable" is the last 50 s of a 200 s run inside `|y| <= 0.1 m` and
//! `|L| <= 0.05 m`.

use std::path::Path;

use controller_rt::ControllerConfig;
use controller_rt::config::EstimatorConfig;
use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use plant_rt::metrics::Metrics;

fn load(name: &str) -> RunConfig {
    RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).expect("valid config")
}

fn at(config: &RunConfig, k: f64, duration_s: f64) -> RunConfig {
    let mut c = config.clone();
    c.plant.benchmark_mut().expect("a benchmark config").k_n_per_m = k;
    c.run.duration_s = duration_s;
    c
}

fn metrics(config: &RunConfig, k: f64) -> Metrics {
    ClosedLoop::new(&at(config, k, 40.0))
        .expect("builds")
        .run(|_| {})
        .metrics
}

fn l_settles(config: &RunConfig, k: f64) -> bool {
    metrics(config, k).t_l.time_s().is_some_and(|t| t <= 15.0)
}

fn stable(config: &RunConfig, k: f64) -> bool {
    let (mut tail_y, mut tail_l) = (0.0f64, 0.0f64);
    let outcome = ClosedLoop::new(&at(config, k, 200.0)).expect("builds").run(|s| {
        if s.time_s >= 150.0 {
            tail_y = tail_y.max((s.state[1] - s.reference_m).abs());
            tail_l = tail_l.max(s.spring_length_m.abs());
        }
    });
    outcome.metrics.diverged_at_s.is_none() && tail_y <= 0.1 && tail_l <= 0.05
}

/// The same config with the plain Kalman filter of its PFI filter (same gain, no integral).
fn with_plain_kalman(config: &RunConfig) -> RunConfig {
    let mut c = config.clone();
    if let ControllerConfig::Qrc(q) = &mut c.controller
        && let Some((kalman, _)) = q.estimator.filter()
    {
        q.estimator = EstimatorConfig::Kalman(kalman);
    }
    c
}

#[test]
fn the_physical_pulse_signs_suppress_vibration_and_the_printed_ones_do_not() {
    let physical = load("scenario1_qrc_stability_fsfb.toml");
    let printed = load("scenario1_qrc_stability_printed_signs_fsfb.toml");
    let m = metrics(&physical, 1.0);
    assert!(m.t_l.time_s().is_some_and(|t| t <= 5.0), "{m:?}");
    let p = metrics(&printed, 1.0);
    assert!(p.t_l.time_s().is_none(), "printed signs settled L: {p:?}");
}

#[test]
fn the_stability_behavior_suppresses_vibration_over_a_wider_k_range_than_lqr_at_comparable_effort() {
    // LQR J = integral(y^2 + u^2 / R) with R = 0.3: about the effort of QRC B and more than
    // the stability behavior's, and it settles L within 15 s only for k in about 0.4 - 1.35.
    let stability = load("scenario1_qrc_stability_fsfb.toml");
    let mut lqr = load("scenario1_lqr.toml");
    if let ControllerConfig::StateFeedback(c) = &mut lqr.controller {
        c.gain.lqr.as_mut().expect("an LQR design").r = 0.3;
    }
    let (ms, ml) = (metrics(&stability, 1.0), metrics(&lqr, 1.0));
    assert!(ms.effort_abs_n_s < ml.effort_abs_n_s, "{ms:?} {ml:?}");
    assert!(l_settles(&lqr, 1.0));
    for k in [0.3, 2.5, 10.0] {
        assert!(l_settles(&stability, k), "stability behavior at k = {k}");
        assert!(!l_settles(&lqr, k), "LQR at k = {k}");
    }
}

#[test]
fn qrc_a_is_more_robust_than_qrc_b() {
    // output feedback: L settles for A but not for B near the upper edge of A's range;
    // full-state feedback: A stays stable below B's lower edge
    let (a, b) = (load("scenario1_qrc_a_pfi.toml"), load("scenario1_qrc_b_pfi.toml"));
    assert!(l_settles(&a, 2.1) && !l_settles(&b, 2.1));
    let (a, b) = (load("scenario1_qrc_a_fsfb.toml"), load("scenario1_qrc_b_fsfb.toml"));
    assert!(stable(&a, 0.4) && !stable(&b, 0.4));
}

#[test]
fn qrc_b_settles_y_faster_and_with_a_lower_peak_than_qrc_a_at_k_1() {
    for feedback in ["fsfb", "pfi"] {
        let a = metrics(&load(&format!("scenario1_qrc_a_{feedback}.toml")), 1.0);
        let b = metrics(&load(&format!("scenario1_qrc_b_{feedback}.toml")), 1.0);
        let (ta, tb) = (
            a.t_y.time_s().expect("A settles y"),
            b.t_y.time_s().expect("B settles y"),
        );
        assert!(tb < ta, "{feedback}: B {tb} s, A {ta} s");
        assert!(
            b.y_max_m < a.y_max_m,
            "{feedback}: B {} m, A {} m",
            b.y_max_m,
            a.y_max_m
        );
    }
}

#[test]
fn the_pfi_filter_widens_the_range_over_the_plain_kalman_filter() {
    // the paper: "doubles"; measured: about 1.45 times the width (docs/qrc.md)
    let stability = load("scenario1_qrc_stability_pfi.toml");
    assert!(l_settles(&stability, 2.2) && !l_settles(&with_plain_kalman(&stability), 2.2));
    let a = load("scenario1_qrc_a_pfi.toml");
    assert!(stable(&a, 2.6) && !stable(&with_plain_kalman(&a), 2.6));
}

#[test]
fn the_stability_behavior_with_pfi_settles_l_across_the_published_range() {
    // the paper: 0.4 <= k <= 2.3 (output feedback); measured 0.35 - 2.62
    let stability = load("scenario1_qrc_stability_pfi.toml");
    for k in [0.45, 1.0, 2.2] {
        assert!(l_settles(&stability, k), "k = {k}");
    }
    assert!(!l_settles(&stability, 3.5));
}
