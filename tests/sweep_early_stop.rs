//! The range searches stop a run once its verdicts are decided (`Prepared::judge`): the
//! verdicts must be exactly those of the full run (`Prepared::run`, the criterion's whole
//! horizon and the config's duration), and the stops must actually happen.

use hil_runtime::run_config::RunConfig;
use std::path::Path;
use testbench::reproduction::criterion::{BoundedCriterion, l_settles_within};
use testbench::reproduction::runner::{Point, Prepared, RunOptions};

fn prepared(name: &str) -> Prepared {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name);
    Prepared::new(RunConfig::load(&path).expect("valid config")).expect("builds")
}

/// How many judged runs stopped early (none of them diverged).
#[derive(Debug, Default)]
struct Early {
    /// Converging search, the full run's envelope growing.
    growing: usize,
    /// Converging search, the full run's envelope sustained (bounded, not converging).
    sustained: usize,
    /// L-only search.
    l: usize,
}

/// Full runs against judged runs at every k.
fn compare(name: &str, ks: &[f64]) -> Early {
    let p = prepared(name);
    let criterion = BoundedCriterion::default();
    let base = Point::of(&p);
    let mut early = Early::default();
    for &k in ks {
        let point = base.with_k(k);
        let full = p
            .run(
                &point,
                &RunOptions {
                    bounded: Some(criterion),
                    ..Default::default()
                },
            )
            .expect("runs");
        let full_converged = full.bounded.as_ref().map(|b| b.converged);
        let full_l = l_settles_within(&full.metrics, 15.0);
        let both = p.judge(&point, Some(&criterion), 15.0).expect("runs");
        assert_eq!(both.converged, full_converged, "{name} k = {k}: converged");
        assert_eq!(both.l_settles, full_l, "{name} k = {k}: L with the criterion");
        let diverged = full.bounded.as_ref().is_some_and(|b| b.diverged_at_s.is_some());
        if !diverged && both.simulated_s < criterion.horizon_s - 1.0 {
            match full.bounded.as_ref().map(|b| b.bounded) {
                Some(true) => early.sustained += 1,
                _ => early.growing += 1,
            }
        }
        let l_only = p.judge(&point, None, 15.0).expect("runs");
        assert_eq!(l_only.converged, None);
        assert_eq!(l_only.l_settles, full_l, "{name} k = {k}: L alone");
        if full.metrics.diverged_at_s.is_none() && l_only.simulated_s < p.config.run.duration_s - 1.0 {
            early.l += 1;
        }
    }
    early
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}

#[test]
fn judged_verdicts_are_those_of_the_full_run_on_qrc() {
    // QRC A (PFI) grows without diverging near the first three k (growth ratios 1.52 to 1.97
    // over the criterion's windows) and oscillates without decaying at 0.4217 and 4.217
    // (ratios 0.996 and 1.03, envelopes 0.8 m and 0.6 m); the others settle, diverge or stay
    // unsettled.
    let ks = [
        0.0133521, 0.0316228, 0.0421697, 0.3, 0.4217, 1.0, 3.0, 4.217, 23.7137, 100.0,
    ];
    let early = compare("scenario1_qrc_a_pfi.toml", &ks);
    assert!(early.growing > 0, "no growing run was stopped early: {early:?}");
    assert!(
        early.sustained > 0,
        "no sustained oscillation was stopped early: {early:?}"
    );
    assert!(early.l > 0, "no unsettled run was stopped early: {early:?}");
    compare("scenario1_qrc_b_pfi.toml", &log_grid(0.02, 200.0, 8));
}

#[test]
fn judged_verdicts_are_those_of_the_full_run_on_linear_loops() {
    // Comp1: unstable below ~0.44 and above ~5.75, slowly growing at large k.
    let early = compare("scenario1_comp1.toml", &log_grid(0.1, 500.0, 16));
    assert!(early.growing > 0 && early.l > 0, "{early:?}");
    compare("scenario1_qrc_stability_fsfb.toml", &[0.005, 0.012, 0.05, 0.3, 2.0]);
}
