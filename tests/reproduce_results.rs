//! `testbench reproduce`: results.json checked against the in-process simulator (points rerun
//! with `ClosedLoop`, compared exactly), ranges against the eigenvalue analysis, the report's
//! contents, and the committed docs/reproduction against the current configs.

use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use std::path::{Path, PathBuf};
use testbench::reproduction::reproduce::{self, ReproduceOptions};
use testbench::reproduction::runner::Point;
use testbench::reproduction::sweep::EdgeScan;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn options(only: &[&str]) -> ReproduceOptions {
    let mut o = ReproduceOptions::new(root().join("configs"), root().join("docs/paper-results.toml"));
    o.only = only.iter().map(|s| s.to_string()).collect();
    o.quick = true;
    // Three seeds keep the tests short; the committed reproduction uses TABLE_SEEDS.
    o.seeds = 3;
    o
}

/// What of a config the in-process simulator reads: `[realtime]`, `[[faults]]` and
/// `[supervision]` only shape a `testbench run` over IPC (a new `[realtime]` default must not
/// stop every committed point from being checked).
fn in_process_part(mut config: serde_json::Value) -> serde_json::Value {
    if let Some(m) = config.as_object_mut() {
        for key in ["realtime", "faults", "supervision"] {
            m.remove(key);
        }
    }
    config
}

/// Reruns the points of a results.json whose config still loads to the value recorded there;
/// returns how many were checked.
fn rerun_points(results: &serde_json::Value, configs_dir: &Path, every: usize) -> usize {
    let stored = results["configs"].as_object().expect("configs map");
    let mut checked = 0;
    for (i, p) in results["points"].as_array().expect("points").iter().enumerate() {
        if i % every != 0 {
            continue;
        }
        let file = p["config"].as_str().expect("config file");
        let config = RunConfig::load(&configs_dir.join(file)).expect("loads");
        if in_process_part(serde_json::to_value(&config).expect("serializes")) != in_process_part(stored[file].clone())
        {
            eprintln!("{file} changed since results.json was written: point {i} not rerun");
            continue;
        }
        let point: Point = serde_json::from_value(p["point"].clone()).expect("point");
        let rerun = ClosedLoop::new(&point.apply(&config))
            .expect("builds")
            .run(|_| {})
            .metrics;
        let metrics: plant_rt::metrics::Metrics = serde_json::from_value(p["metrics"].clone()).expect("metrics");
        assert_eq!(rerun, metrics, "point {i}: {p}");
        checked += 1;
    }
    checked
}

#[test]
fn results_json_reruns_exactly_with_the_in_process_simulator() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut o = options(&["comp1", "qrc_b_pfi"]);
    o.ranges = false;
    let r = reproduce::run(&o, "test").expect("runs");
    let files = reproduce::write(&r, dir.path()).expect("writes");
    for f in [
        "report.md",
        "results.json",
        "fig6.svg",
        "fig6.png",
        "fig8.svg",
        "fig8.png",
        "fig9.png",
    ] {
        assert!(files.contains(&dir.path().join(f)), "{f} not written: {files:?}");
        assert!(
            std::fs::metadata(dir.path().join(f)).expect("exists").len() > 1000,
            "{f} is empty"
        );
    }
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("results.json")).expect("read")).expect("json");
    // table 2 x 3, fig6 B only x 2, fig8 a-d 2 x 2 x 4, fig9 2 (the families of absent
    // controllers are left out): 26 points, and the seeds and the noiseless run of each of the
    // 2 x 3 published table entries.
    let n = 26 + 2 * 3 * (o.seeds as usize + 1);
    assert_eq!(results["points"].as_array().expect("points").len(), n);
    let checked = rerun_points(&results, &root().join("configs"), 3);
    assert_eq!(checked, n.div_ceil(3));
    // The table carries the published Comp1 and QRC B cells with a verdict for each.
    let comp1 = r.table_row("comp1", 1.0).expect("row");
    assert_eq!(comp1.published.as_ref().and_then(|p| p.t_y), Some(14.4));
    assert!(comp1.verdicts.iter().all(|v| v == "agrees" || v == "differs"));
    let b = r.table_row("qrc_b_pfi", 0.5).expect("row");
    assert_eq!(
        b.published.as_ref().and_then(|p| p.t_y_censored.clone()).as_deref(),
        Some("above")
    );
}

#[test]
fn ranges_are_bisected_and_linear_ones_match_the_eigenvalue_analysis() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut o = options(&["comp1"]);
    o.scan = EdgeScan {
        k_low: 0.1,
        k_high: 100.0,
        points: 13,
        ..EdgeScan::default()
    };
    let r = reproduce::run(&o, "test").expect("runs");
    let ranges = r.ranges_of("comp1").expect("ranges");
    let analysed =
        testbench::stability::analyse(&RunConfig::load(&root().join("configs/scenario1_comp1.toml")).expect("loads"))
            .expect("linear");
    let reference = analysed.ranges[0].intervals[0];
    let ours = ranges.stable.measured[0];
    assert!((ours.low / reference.low - 1.0).abs() < 1e-3 && (ours.high / reference.high - 1.0).abs() < 1e-3);
    // The simulated criterion brackets the same edges as the eigenvalues around k = 1, within
    // its stated resolution (slowly growing modes near an edge are not seen).
    let sim = ranges.stable_simulated.as_ref().expect("checked by simulation");
    let around = sim
        .measured
        .iter()
        .find(|i| i.low < 1.0 && i.high > 1.0)
        .expect("stable at 1");
    assert!((around.low / ours.low - 1.0).abs() < 0.1, "{around:?} vs {ours:?}");
    assert!((around.high / ours.high - 1.0).abs() < 0.1, "{around:?} vs {ours:?}");
    let cmp = ranges.stable.comparison.expect("published [0.5, 5.5]");
    assert!(cmp.measured.is_some());
    assert_eq!(ranges.stable.published, Some([0.5, 5.5]));
    reproduce::write(&r, dir.path()).expect("writes");
    let report = std::fs::read_to_string(dir.path().join("report.md")).expect("report");
    assert!(report.contains("fig10.svg") && dir.path().join("fig10.png").exists());
    assert!(report.contains("[0.5, 5.5]"), "published range beside the measured one");
}

#[test]
fn the_report_links_the_corrections_and_puts_published_beside_measured() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("docs-like");
    let mut o = options(&["comp3"]);
    o.ranges = false;
    let r = reproduce::run(&o, "testbench reproduce --test").expect("runs");
    reproduce::write(&r, &out).expect("writes");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(report.contains("Generated by `testbench reproduce --test`"));
    for doc in ["paper-corrections.md", "qrc.md", "linear-references.md"] {
        let link = testbench::reproduction::report::relative_link(&out, &root().join("docs").join(doc));
        assert!(report.contains(&format!("]({link})")), "no link to {doc} ({link})");
    }
    // Comp3 at k = 0.5 is published as unstable ("inf"); the measurement agrees.
    let row = r.table_row("comp3", 0.5).expect("row");
    assert!(row.published.as_ref().is_some_and(|p| p.unstable));
    assert_eq!(row.verdicts[0], "agrees");
    // Judged over the seeds: every seed unstable, beside the published "inf", in the one
    // fidelity table.
    let seeds = row.seeds.expect("seeds of a published entry");
    assert_eq!((seeds.n, seeds.t_y.unstable), (o.seeds, o.seeds as usize));
    assert!(row.noiseless.is_some());
    assert!(
        report.contains("| Comp3 (7), k = 0.5: t_y | inf | inf | unstable | agrees |"),
        "{report}"
    );
    assert!(
        r.claims.iter().any(|c| c.verdict == "not evaluated"),
        "claims needing absent controllers"
    );
}

#[test]
fn the_committed_reproduction_matches_the_simulator_where_its_configs_are_unchanged() {
    let committed = root().join("docs/reproduction/results.json");
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&committed).expect("docs/reproduction/results.json is committed"))
            .expect("json");
    let checked = rerun_points(&results, &root().join("configs"), 7);
    eprintln!("{checked} committed points rerun");
    // The first points are the linear references' table rows, whose configs are settled.
    assert!(
        checked >= 1,
        "no committed point is fresh: regenerate docs/reproduction"
    );
    for f in [
        "report.md",
        "fig5.svg",
        "fig7.png",
        "fig8.svg",
        "fig10.svg",
        "fig10.png",
    ] {
        assert!(
            root().join("docs/reproduction").join(f).exists(),
            "{f} is not committed"
        );
    }
}

#[test]
fn the_monte_carlo_section_is_what_testbench_montecarlo_finds_on_the_same_draw() {
    use testbench::reproduction::montecarlo::{self, MonteCarloSpec};
    let mut o = options(&["comp1", "qrc_b_fsfb"]);
    o.ranges = false;
    let spec = MonteCarloSpec::reproduction(6, 3);
    o.montecarlo = Some(spec.clone());
    let r = reproduce::run(&o, "test").expect("runs");
    let section = r.montecarlo.as_ref().expect("a Monte Carlo section");
    assert_eq!(section.controllers.len(), 2);
    for (key, file) in [
        ("comp1", "scenario1_comp1.toml"),
        ("qrc_b_fsfb", "scenario1_qrc_b_fsfb.toml"),
    ] {
        let direct = montecarlo::run(&[root().join("configs").join(file)], &spec, false).expect("runs");
        let d = &direct.controllers[0];
        let row = section
            .controllers
            .iter()
            .find(|c| c.controller == key)
            .expect("row of the controller");
        assert_eq!(row.p_unstable, d.p_unstable, "{key}");
        assert_eq!(row.p_t_y_exceeds, d.p_t_y_exceeds, "{key}");
        assert_eq!(row.p_u_exceeds, d.p_u_exceeds, "{key}");
        assert_eq!(row.p_unstable.samples, 6);
    }
    let dir = tempfile::tempdir().expect("temp dir");
    reproduce::write(&r, dir.path()).expect("writes");
    let report = std::fs::read_to_string(dir.path().join("report.md")).expect("report");
    assert!(report.contains("## Stochastic robustness (Monte Carlo)"));
    assert!(report.contains("log-uniform on [0.5, 2)") && report.contains("uniform on [0.8, 1.2)"));
}
