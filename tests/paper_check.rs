//! The paper self-check's findings, asserted (fast subsets of `testbench paper-check`).

use hil_runtime::run_config::RunConfig;
use std::path::Path;
use testbench::paper_check;

fn load(name: &str) -> RunConfig {
    RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).expect("valid")
}

#[test]
fn printed_comp1_is_unstable_and_only_the_057_zero_reproduces_the_paper() {
    let printed = load("scenario1_comp1_printed.toml");
    let report = testbench::stability::analyse(&printed).expect("analysable");
    assert!(!report.stable);
    assert!(
        report.ranges[0].intervals.is_empty(),
        "printed Comp1 stable somewhere in k"
    );
    let candidates = paper_check::transfer_function_candidates(&printed).expect("factor form");
    // The candidates that reproduce the published k = 1 row (t_y 14.4, t_L 14.5, y_max 2.1).
    let matching: Vec<_> = candidates
        .iter()
        .filter(|c| {
            c.nominal.as_ref().is_some_and(|m| {
                m.t_y.time_s().is_some_and(|t| (t - 14.4).abs() < 1.0)
                    && m.t_l.time_s().is_some_and(|t| (t - 14.5).abs() < 1.0)
                    && (m.y_max_m - 2.1).abs() < 0.1
            })
        })
        .collect();
    assert_eq!(matching.len(), 1, "{matching:#?}");
    assert!(matching[0].change.contains("5.7 x0.1"), "{}", matching[0].change);
    let k = &matching[0].k_intervals[0];
    assert!((0.40..0.50).contains(&k.low) && (5.0..6.0).contains(&k.high), "{k:?}");
}

#[test]
fn corrected_comp1_matches_the_published_table() {
    let config = load("scenario1_comp1.toml");
    let published = [(0.5, 26.9, 1.8, 2.6), (1.0, 14.4, 2.1, 2.8), (2.0, 14.3, 2.0, 2.7)];
    for (k, t_y, y_max, u_sum) in published {
        let mut c = config.clone();
        c.plant.benchmark_mut().expect("a benchmark config").k_n_per_m = k;
        let m = paper_check::metrics_of(&c).expect("runs");
        let t = m.t_y.time_s().expect("settles");
        assert!((t - t_y).abs() < 0.05 * t_y, "k={k}: t_y {t} vs {t_y}");
        assert!(
            (m.y_max_m - y_max).abs() < 0.05 * y_max,
            "k={k}: y_max {} vs {y_max}",
            m.y_max_m
        );
        assert!(
            (m.effort_abs_n_s - u_sum).abs() < 0.05 * u_sum,
            "k={k}: effort {} vs {u_sum}",
            m.effort_abs_n_s
        );
    }
}

#[test]
fn no_pid_stabilizes_the_benchmark() {
    let base = load("scenario1_pid.toml");
    for lag in [false, true] {
        let plant = *base.plant.benchmark().expect("a benchmark config");
        let search = paper_check::pid_search(&base, &plant, 2_000, 11, lag);
        assert_eq!(search.samples, 2_000);
        assert_eq!(search.stabilizing, 0, "{search:?}");
        assert!(search.best_spectral_radius >= 1.0);
    }
}

#[test]
fn comp3_as_printed_matches_the_papers_stability_claims() {
    let report = testbench::stability::analyse(&load("scenario1_comp3.toml")).expect("analysable");
    let k = &report.ranges[0].intervals[0];
    // Unstable at k = 0.5 ("inf" in the table), stable at k = 0.95 (the footnote) and 1, 2.
    assert!(k.low > 0.5 && k.low < 0.95 && k.high > 2.0, "{k:?}");
}

#[test]
fn published_figures_copy_is_the_shared_one() {
    let ours = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/paper-results.toml");
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/paper-results.toml");
    let ours = std::fs::read_to_string(ours).expect("docs/paper-results.toml");
    if let Ok(shared) = std::fs::read_to_string(shared) {
        assert_eq!(
            ours, shared,
            "docs/paper-results.toml drifted from shared/paper-results.toml"
        );
    }
    let parsed = paper_check::Published::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/paper-results.toml"))
        .expect("parses");
    assert!(parsed.impulse.len() >= 12 && parsed.k_range.len() >= 12);
}

/// Comp3's upper m1 edge is marginal: the slowest mode's rate stays within 1e-3 1/s of zero
/// over a wide band below it, so the edge moves with the sampling. The continuous-time edge
/// and the sampled ones are reported (docs/linear-references.md, "Marginal edges") instead of
/// three significant figures of one of them.
#[test]
fn comp3_upper_m1_edge_is_marginal_and_moves_with_the_sampling() {
    use testbench::stability::{Parameter, edge_sensitivity};
    let config = load("scenario1_comp3.toml");
    let e = edge_sensitivity(
        &config,
        config.plant.benchmark().expect("a benchmark config"),
        Parameter::M1,
        5.0,
        40.0,
        &[0.00025, 0.0005, 0.001, 0.002],
        &[5.0, 8.0, 12.0, 15.0],
    )
    .expect("an edge in [5, 40] for every loop");
    eprintln!("{e:?}");
    assert!(e.band.iter().all(|&(_, rate)| rate < 0.0 && rate > -1e-3), "{e:?}");
    let at_1ms = e.sampled.iter().find(|(t, _)| *t == 0.001).expect("1 ms").1;
    // The edge of the sampled loop differs from the continuous one by more than the third
    // significant figure: quoting 17.0 would be spurious.
    assert!((at_1ms / e.continuous - 1.0).abs() > 0.005, "{e:?}");
}
