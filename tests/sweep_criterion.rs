//! The converging criterion (how QRC stability is decided by simulation) checked against the
//! eigenvalue verdict on linear loops, where the truth is known: stable and unstable loops
//! over a k grid, and a slowly growing and a slowly decaying loop near a stability edge.

use hil_runtime::run_config::RunConfig;
use std::path::Path;
use testbench::reproduction::criterion::{BoundedCriterion, Boundedness};
use testbench::reproduction::runner::{Point, Prepared, RunOptions};
use testbench::stability::stable_intervals;

fn prepared(name: &str) -> Prepared {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name);
    Prepared::new(RunConfig::load(&path).expect("valid config")).expect("builds")
}

/// Growth rate of the slowest mode of the sampled loop, 1/s (> 0: unstable).
fn growth_rate(p: &Prepared, point: &Point) -> f64 {
    p.spectral_radius(point).expect("linear").ln() / p.config.run.controller_period_s
}

fn judge(p: &Prepared, point: &Point) -> testbench::reproduction::criterion::BoundedVerdict {
    p.run(
        point,
        &RunOptions {
            bounded: Some(BoundedCriterion::default()),
            ..Default::default()
        },
    )
    .expect("runs")
    .bounded
    .expect("judged")
}

#[test]
fn the_criterion_agrees_with_the_eigenvalues_on_linear_loops() {
    let c = BoundedCriterion::default();
    let resolved = c.resolved_growth_rate_per_s().max(c.resolved_decay_rate_per_s());
    let (mut stable_seen, mut unstable_seen) = (0, 0);
    for name in [
        "scenario1_comp1.toml",
        "scenario1_comp3.toml",
        "scenario1_ly.toml",
        "scenario1_lqg.toml",
    ] {
        let p = prepared(name);
        for i in 0..11 {
            let k = 0.05 * 10f64.powf(3.0 * i as f64 / 10.0);
            let point = Point::of(&p).with_k(k);
            let s = growth_rate(&p, &point);
            if s.abs() < 2.0 * resolved {
                // Too slow to see within the horizon: the stated blind band.
                continue;
            }
            let v = judge(&p, &point);
            if s < 0.0 {
                stable_seen += 1;
                assert!(v.converged, "{name} k={k}: eigen-stable (growth {s:.4}/s) judged {v:?}");
            } else {
                unstable_seen += 1;
                assert!(
                    !v.converged && !v.bounded,
                    "{name} k={k}: eigen-unstable (growth {s:.4}/s) judged {v:?}"
                );
            }
        }
    }
    assert!(
        stable_seen >= 10 && unstable_seen >= 10,
        "{stable_seen} stable, {unstable_seen} unstable"
    );
}

/// The k between `inside` and `outside` of an edge at which the growth rate is `target`.
fn k_with_growth(p: &Prepared, mut a: f64, mut b: f64, target: f64) -> f64 {
    let base = Point::of(p);
    let f = |k: f64| growth_rate(p, &base.with_k(k)) - target;
    assert!(
        f(a).signum() != f(b).signum(),
        "target {target} not bracketed by [{a}, {b}]"
    );
    for _ in 0..60 {
        let m = (a * b).sqrt();
        if f(m).signum() == f(a).signum() {
            a = m;
        } else {
            b = m;
        }
    }
    (a * b).sqrt()
}

#[test]
fn slowly_growing_and_slowly_decaying_loops_are_told_apart() {
    let resolved = BoundedCriterion::default().resolved_growth_rate_per_s();
    // Comp1's lower stability edge (about k = 0.44): just below it the loop grows slowly,
    // just above it decays slowly.
    let p = prepared("scenario1_comp1.toml");
    let base = Point::of(&p);
    let edges = stable_intervals(|k| growth_rate(&p, &base.with_k(k)) < 0.0, 0.05, 50.0, 31);
    let low = edges.first().expect("Comp1 has a stable range").low;
    for noise in [true, false] {
        let point = |k: f64| Point {
            noise,
            ..base.with_k(k)
        };
        let growing = k_with_growth(&p, low / 1.5, low, 2.0 * resolved);
        let v = judge(&p, &point(growing));
        assert_eq!(v.reason, Boundedness::Growing, "k={growing} noise={noise}: {v:?}");
        let decaying = k_with_growth(&p, low, low * 1.5, -resolved);
        let v = judge(&p, &point(decaying));
        assert!(v.converged, "k={decaying} noise={noise}: {v:?}");
        // It is seen to decay, not only to end below the floor.
        assert!(v.growth_ratio < 1.0, "k={decaying} noise={noise}: {v:?}");
    }
}

#[test]
fn a_fast_divergence_is_diverged_not_merely_growing() {
    let p = prepared("scenario1_pid.toml");
    let v = judge(&p, &Point::of(&p));
    assert!(growth_rate(&p, &Point::of(&p)) > 0.0);
    assert_eq!(v.reason, Boundedness::Diverged, "{v:?}");
    assert!(v.diverged_at_s.is_some_and(|t| t < 120.0));
}
