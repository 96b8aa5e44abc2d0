//! The sweep and Monte Carlo machinery against the in-process simulator: a point runs bit for
//! bit as `ClosedLoop` runs the overridden config, grids are cartesian and ordered, range
//! edges match the eigenvalue analysis, and Monte Carlo outcomes recount exactly.

use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use std::path::{Path, PathBuf};
use testbench::reproduction::criterion::BoundedCriterion;
use testbench::reproduction::grid::{Axis, ParameterDistribution};
use testbench::reproduction::montecarlo::{self, MonteCarloSpec};
use testbench::reproduction::runner::{Point, Prepared, RunOptions, ScenarioChoice};
use testbench::reproduction::sweep::{self, EdgeScan, SweepSpec};

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
}

fn load(name: &str) -> RunConfig {
    RunConfig::load(&path(name)).expect("valid config")
}

fn closed_loop_metrics(config: &RunConfig) -> plant_rt::metrics::Metrics {
    ClosedLoop::new(config).expect("builds").run(|_| {}).metrics
}

#[test]
fn a_point_runs_exactly_as_closed_loop_runs_its_config() {
    for (name, overrides) in [
        ("scenario1_comp1.toml", (0.7, 1.2, 0.9, true, 5)),
        ("scenario1_comp3.toml", (0.5, 1.0, 1.0, true, 1)), // unstable: diverges
        ("scenario4_comp1.toml", (1.5, 1.0, 1.1, true, 2)), // saturated step
        ("scenario1_qrc_a_pfi.toml", (1.3, 0.9, 1.0, true, 3)),
        ("scenario1_qrc_b_fsfb.toml", (2.0, 1.0, 1.0, false, 1)),
    ] {
        let config = load(name);
        let p = Prepared::new(config.clone()).expect("builds");
        let (k, m1, m2, noise, seed) = overrides;
        let point = Point {
            k_n_per_m: k,
            m1_kg: m1,
            m2_kg: m2,
            scenario: ScenarioChoice::Config,
            noise,
            seed,
        };
        let reference = closed_loop_metrics(&point.apply(&config));
        let plain = p.run(&point, &RunOptions::default()).expect("runs");
        assert_eq!(plain.metrics, reference, "{name}");
        // Run longer for the stability criterion, with a trace: the metrics are still those
        // of the config's duration.
        let long = p
            .run(
                &point,
                &RunOptions {
                    bounded: Some(BoundedCriterion::default()),
                    trace_every: Some(10),
                    duration_s: None,
                },
            )
            .expect("runs");
        assert_eq!(long.metrics, reference, "{name} (long run)");
        let trace = long.trace.expect("traced");
        assert!(trace.time_s.windows(2).all(|w| w[1] > w[0]));
        assert!(trace.time_s.last().is_some_and(|&t| t <= config.run.duration_s));
    }
}

#[test]
fn an_overridden_scenario_runs_as_the_matching_config() {
    // Scenario 4 on the Scenario 1 config is the Scenario 4 config (step, |u| <= 1).
    let s1 = Prepared::new(load("scenario1_comp1.toml")).expect("builds");
    let point = Point {
        scenario: ScenarioChoice::Step,
        ..Point::of(&s1)
    };
    let via_override = s1.run(&point, &RunOptions::default()).expect("runs").metrics;
    assert_eq!(via_override, closed_loop_metrics(&load("scenario4_comp1.toml")));
}

#[test]
fn a_sweep_is_the_cartesian_grid_in_order() {
    let config = load("scenario1_comp1.toml");
    let mut spec = SweepSpec::at(&config, config.plant.benchmark().expect("a benchmark config"));
    spec.k = Axis::parse("--k", "0.4,1,2").expect("axis");
    spec.m1 = Axis::parse("--m1", "lin:0.9:1.1:2").expect("axis");
    spec.noise = vec![true, false];
    spec.seeds = vec![1, 2];
    let result = sweep::run(&path("scenario1_comp1.toml"), &spec, false).expect("runs");
    assert_eq!(result.points.len(), 3 * 2 * 2 * 2);
    assert!(result.linear);
    let p = &result.points[0];
    assert_eq!(
        (p.point.k_n_per_m, p.point.m1_kg, p.point.noise, p.point.seed),
        (0.4, 0.9, true, 1)
    );
    let p = &result.points[result.points.len() - 1];
    assert_eq!(
        (p.point.k_n_per_m, p.point.m1_kg, p.point.noise, p.point.seed),
        (2.0, 1.1, false, 2)
    );
    for p in &result.points {
        assert_eq!(p.metrics, closed_loop_metrics(&p.point.apply(&config)));
        let e = p.eigen.expect("linear");
        assert_eq!(p.stable, e.stable);
        // k = 0.4 is below Comp1's stable range, 1 and 2 inside it.
        assert_eq!(e.stable, p.point.k_n_per_m > 0.5, "{:?}", p.point);
        assert!(
            p.bounded.is_none(),
            "linear loops are not simulated for stability by default"
        );
    }
    let mut csv = Vec::new();
    sweep::write_csv(&result, &mut csv).expect("csv");
    let text = String::from_utf8(csv).expect("utf8");
    assert_eq!(text.lines().count(), 1 + result.points.len());
    assert!(text.starts_with("k_n_per_m,m1_kg,m2_kg,scenario,noise,seed,t_y_status"));
}

#[test]
fn sweep_edges_match_the_eigenvalue_analysis() {
    let config = load("scenario1_comp3.toml");
    let mut spec = SweepSpec::at(&config, config.plant.benchmark().expect("a benchmark config"));
    spec.edges = Some(EdgeScan {
        k_low: 0.1,
        k_high: 100.0,
        points: 13,
        ..EdgeScan::default()
    });
    let result = sweep::run(&path("scenario1_comp3.toml"), &spec, false).expect("runs");
    let edges = &result.edges[0];
    let analysed = testbench::stability::analyse(&config).expect("linear");
    let reference = &analysed.ranges[0].intervals[0];
    let ours = edges
        .stable
        .iter()
        .find(|i| i.low < 1.0 && i.high > 1.0)
        .expect("stable around k = 1");
    assert!(
        (ours.low / reference.low - 1.0).abs() < 1e-3,
        "{ours:?} vs {reference:?}"
    );
    assert!(
        (ours.high / reference.high - 1.0).abs() < 1e-3,
        "{ours:?} vs {reference:?}"
    );
    // Where L settles within 15 s the loop is stable.
    let l = edges
        .l_settles
        .iter()
        .find(|i| i.low < 2.0 && i.high > 2.0)
        .expect("settles at k = 2");
    assert!(l.low >= ours.low && l.high <= ours.high, "{l:?} outside {ours:?}");
}

#[test]
fn montecarlo_outcomes_recount_and_the_instability_probability_is_right() {
    // Comp3 is unstable below k = 0.920: with k log-uniform on [0.5, 2) the probability of
    // instability is ln(0.920 / 0.5) / ln 4 = 0.440.
    let mut spec = MonteCarloSpec::new(200, 11);
    spec.k = ParameterDistribution::parse("--k", "loguniform:0.5:2").expect("distribution");
    let result = montecarlo::run(&[path("scenario1_comp3.toml")], &spec, false).expect("runs");
    let c = &result.controllers[0];
    assert_eq!(c.outcomes.len(), 200);
    let edge = testbench::stability::analyse(&load("scenario1_comp3.toml"))
        .expect("linear")
        .ranges[0]
        .intervals[0]
        .low;
    let expected = (edge / 0.5).ln() / 4f64.ln();
    assert!(
        c.p_unstable.low <= expected && expected <= c.p_unstable.high,
        "{expected} outside {:?}",
        c.p_unstable
    );
    for o in &c.outcomes {
        assert_eq!(o.unstable, o.sample.k_n_per_m < edge, "{o:?}");
    }
    // Three stable samples rerun with ClosedLoop over the metric horizon.
    let config = load("scenario1_comp3.toml");
    for o in c.outcomes.iter().filter(|o| !o.unstable).take(3) {
        let mut cfg = config.clone();
        cfg.plant.benchmark_mut().expect("a benchmark config").k_n_per_m = o.sample.k_n_per_m;
        cfg.run.seed = o.sample.noise_seed;
        cfg.run.duration_s = cfg.metrics.horizon_s;
        let m = closed_loop_metrics(&cfg);
        assert_eq!(o.t_y, Some(m.t_y));
        assert_eq!(o.t_y_exceeds, !m.t_y.time_s().is_some_and(|t| t <= 15.0));
        assert_eq!(o.u_exceeds, m.u_abs_max_n > 1.0);
    }
    let recount = c.outcomes.iter().filter(|o| o.t_y_exceeds).count();
    assert_eq!(c.p_t_y_exceeds.count, recount);
}

#[test]
fn montecarlo_judges_qrc_by_simulation() {
    let mut spec = MonteCarloSpec::new(4, 2);
    spec.k = ParameterDistribution::parse("--k", "uniform:0.8:1.2").expect("distribution");
    spec.criterion.horizon_s = 80.0;
    spec.criterion.window_s = 10.0;
    let result = montecarlo::run(&[path("scenario1_qrc_b_fsfb.toml")], &spec, false).expect("runs");
    let c = &result.controllers[0];
    assert!(c.stability_by.contains("converging"));
    assert!(
        c.outcomes
            .iter()
            .all(|o| o.spectral_radius.is_none() && o.t_y.is_some())
    );
}
