//! The QRC design study and the measurements of issue 3 (docs/qrc.md).
//!
//! ```sh
//! cargo run --release -p controller-rt --example qrc_design_study -- study [--markdown]
//! cargo run --release -p controller-rt --example qrc_design_study -- measure [--markdown]
//! cargo run --release -p controller-rt --example qrc_design_study -- trace CONFIG [K] [SECONDS] [EVERY_S]
//! ```
//!
//! - `study`: every candidate of the design procedure (estimator, spring model, aggregation,
//!   tinyBell, Behavior B's large-error terms), each judged by the paper's own design
//!   objectives, not by its published numbers. Candidates are the committed rule bases with
//!   named changes applied in memory.
//! - `measure`: the committed configs as they are: k-ranges, Scenario 1 metrics, the PFI /
//!   plain Kalman comparison, the LQR comparison, the estimators' noise.
//! - `trace`: a downsampled time series of one run with the spring state and the rules that
//!   fire, for looking at the mechanism.
//!
//! The loop is the testbench's (`plant_rt::SimulatedRig` and `controller_rt::Controller`,
//! the same step protocol as `testbench simulate`), so a run here and `testbench simulate`
//! of the same config give the same metrics.

use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use controller_rt::config::EstimatorConfig;
use controller_rt::fuzzy::{FuzzySystemConfig, SugenoAggregation, TermConfig};
use controller_rt::{Controller, ControllerConfig};
use nalgebra::{Complex, DMatrix};
use plant_rt::metrics::{Metrics, Settling};
use plant_rt::{MetricsConfig, NoiseConfig, PlantConfig, RunSection, Scenario, SimulatedRig, TwoMassSpring};
use serde::Deserialize;

type Res<T> = Result<T, Box<dyn Error>>;

/// The sections of a run config this study needs (the testbench's `RunConfig` lives in the
/// root crate, which depends on this one).
#[derive(Debug, Clone, Deserialize)]
struct RunFile {
    run: RunSection,
    plant: PlantConfig,
    scenario: Scenario,
    #[serde(default)]
    noise: NoiseConfig,
    #[serde(default)]
    metrics: MetricsConfig,
    controller: ControllerConfig,
    #[serde(default, rename = "realtime")]
    _realtime: Option<toml::Value>,
}

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn load_run(name: &str) -> Res<RunFile> {
    let path = configs_dir().join(name);
    // Bases merged (`extends`), rule-base paths relative to the experiment's folder.
    let mut run: RunFile = config_file::load_toml(&path).map_err(|e| e.to_string())?;
    if let ControllerConfig::Qrc(q) = &mut run.controller {
        q.load_rule_bases(&configs_dir())?;
    }
    Ok(run)
}

// ---------------------------------------------------------------------------------------
// Simulation
// ---------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy)]
struct Outcome {
    metrics: Metrics,
    /// Largest `|L|` and `|y - r|` over the tail window.
    tail_l_m: f64,
    tail_y_m: f64,
}

/// One run of `run` with spring constant `k` over `duration_s`; `tail_s` is the window of
/// the tail maxima; `trace` sees every controller sample.
fn simulate(
    run: &RunFile,
    k: f64,
    duration_s: f64,
    tail_s: f64,
    mut trace: impl FnMut(f64, &[f64; 4], f64, &Controller),
) -> Res<Outcome> {
    let mut section = run.run.clone();
    section.duration_s = duration_s;
    let mut plant = run.plant;
    plant.k_n_per_m = k;
    let mut rig = SimulatedRig::new(&section, &plant, run.scenario, &run.noise, run.metrics)?;
    let mut controller = Controller::from_config(&run.controller, section.controller_period_s)?;
    let (mut tail_l, mut tail_y) = (0.0f64, 0.0f64);
    let t_tail = duration_s - tail_s;
    let mut last_finite = 0.0;
    while !rig.finished() {
        let reading = rig.reading();
        let mut u = controller.step(&reading);
        if !u.is_finite() {
            u = last_finite;
        }
        last_finite = u;
        let truth = rig.true_state();
        if truth.time_s >= t_tail {
            tail_l = tail_l.max(truth.spring_length_m.abs());
            tail_y = tail_y.max((truth.state[1] - reading.reference_m).abs());
        }
        trace(truth.time_s, &truth.state, u, &controller);
        rig.advance(u);
    }
    if rig.diverged() {
        tail_l = f64::INFINITY;
        tail_y = f64::INFINITY;
    }
    Ok(Outcome {
        metrics: rig.metrics(),
        tail_l_m: tail_l,
        tail_y_m: tail_y,
    })
}

fn with_seed(run: &RunFile, seed: u64) -> RunFile {
    let mut r = run.clone();
    r.run.seed = seed;
    r
}

/// The paper's vibration criterion: `|L| <= 0.05` from at most 15 s on, to the end of the
/// 40 s horizon of its metrics.
fn l_settles(run: &RunFile, k: f64) -> Res<bool> {
    let o = simulate(run, k, 40.0, 0.0, |_, _, _, _| {})?;
    Ok(o.metrics.t_l.time_s().is_some_and(|t| t <= 15.0))
}

/// Practical stability over a long horizon: over the last 50 s of a 200 s run the response
/// stays inside the paper's settling bands (`|y - r| <= 0.1`, `|L| <= 0.05`).
fn stable(run: &RunFile, k: f64) -> Res<bool> {
    let o = simulate(run, k, 200.0, 50.0, |_, _, _, _| {})?;
    Ok(o.tail_y_m <= 0.1 && o.tail_l_m <= 0.05)
}

/// No growth over a long horizon: over the last 50 s of a 200 s run neither `|y - r|` nor
/// `|L|` exceeds its peak over the first 50 s (a limit cycle counts as bounded).
fn bounded(run: &RunFile, k: f64) -> Res<bool> {
    let (mut head_y, mut head_l) = (0.0f64, 0.0f64);
    let o = simulate(run, k, 200.0, 50.0, |t, x, _, _| {
        if t < 50.0 {
            head_y = head_y.max(x[1].abs());
            head_l = head_l.max((x[1] - x[0]).abs());
        }
    })?;
    Ok(o.tail_y_m <= head_y && o.tail_l_m <= head_l)
}

fn all_seeds(run: &RunFile, k: f64, seeds: &[u64], test: fn(&RunFile, f64) -> Res<bool>) -> Res<bool> {
    for &s in seeds {
        if !test(&with_seed(run, s), k)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The k values scanned (log-spaced, with the paper's table values on the grid).
const K_GRID: [f64; 19] = [
    0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0, 2.5, 3.0, 4.0, 10.0, 1000.0,
];

/// The interval of k around k = 1 on which `ok` holds: scanned on [`K_GRID`], the edges
/// then bisected (geometrically) to `rel` if `rel > 0`. `None` if it fails at k = 1.
/// The upper edge is reported as `>= 1000` when the scan end passes.
#[derive(Debug, Clone, Copy)]
struct Range {
    lo: f64,
    hi: f64,
    lo_open: bool,
    hi_open: bool,
}

fn k_range(mut ok: impl FnMut(f64) -> Res<bool>, rel: f64) -> Res<Option<Range>> {
    let i1 = K_GRID.iter().position(|&k| k == 1.0).ok_or("k grid")?;
    if !ok(1.0)? {
        return Ok(None);
    }
    let mut lo = i1;
    while lo > 0 && ok(K_GRID[lo - 1])? {
        lo -= 1;
    }
    let mut hi = i1;
    while hi + 1 < K_GRID.len() && ok(K_GRID[hi + 1])? {
        hi += 1;
    }
    let mut bisect = |mut inside: f64, mut outside: f64| -> Res<f64> {
        while rel > 0.0 && (inside / outside - 1.0).abs() > rel {
            let mid = (inside * outside).sqrt();
            if ok(mid)? {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        Ok(inside)
    };
    let r = Range {
        lo: if lo == 0 {
            K_GRID[0]
        } else {
            bisect(K_GRID[lo], K_GRID[lo - 1])?
        },
        hi: if hi + 1 == K_GRID.len() {
            K_GRID[hi]
        } else {
            bisect(K_GRID[hi], K_GRID[hi + 1])?
        },
        lo_open: lo == 0,
        hi_open: hi + 1 == K_GRID.len(),
    };
    Ok(Some(r))
}

fn fmt_k(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn fmt_range(r: Option<Range>) -> String {
    match r {
        None => "none (fails at k = 1)".into(),
        Some(r) => format!(
            "{}{} - {}{}",
            if r.lo_open { "<= " } else { "" },
            fmt_k(r.lo),
            if r.hi_open { ">= " } else { "" },
            fmt_k(r.hi)
        ),
    }
}

fn fmt_settling(s: Settling) -> String {
    match s {
        Settling::Settled { time_s } => format!("{time_s:.1}"),
        Settling::AboveHorizon { .. } => ">40".into(),
        Settling::Unstable => "unstable".into(),
    }
}

// ---------------------------------------------------------------------------------------
// Candidate designs: named changes of the committed rule bases
// ---------------------------------------------------------------------------------------

/// A spring-model partition: five terms on each input, knots at `+-l/2, +-l` (L) and
/// `+-d0, +-ld/2, +-ld` (L_dot, `d0` the flat core of `zero`). `l`, `ld` are the signal
/// scales at which a term is "large".
#[derive(Debug, Clone, Copy, PartialEq)]
struct SpringPartition {
    l_m: f64,
    ld_m_s: f64,
    ld_dead_m_s: f64,
    /// Where the small L terms peak (default `l / 2`).
    l_small_m: Option<f64>,
}

impl SpringPartition {
    const fn even(l_m: f64, ld_m_s: f64) -> Self {
        Self {
            l_m,
            ld_m_s,
            ld_dead_m_s: 0.0,
            l_small_m: None,
        }
    }
}

/// One candidate: what differs from the committed files.
#[derive(Debug, Clone, Default)]
struct Candidate {
    spring: Option<SpringPartition>,
    /// tinyBell half width at half height, m.
    tiny_bell_m: Option<f64>,
    weighted_sum: Option<bool>,
    k_i: Option<f64>,
    k_f: Option<f64>,
    /// Behavior B: BigNegative / BigPositive shoulders `[from, full]`, m.
    big_error_m: Option<(f64, f64)>,
    /// Pulse signs as printed in eq. (11).
    printed_signs: bool,
}

fn term_mut<'a>(cfg: &'a mut FuzzySystemConfig, input: &str, term: &str) -> Res<&'a mut TermConfig> {
    cfg.inputs
        .iter_mut()
        .find(|i| i.name == input)
        .and_then(|i| i.terms.iter_mut().find(|t| t.name == term))
        .ok_or_else(|| format!("no term {input}.{term}").into())
}

enum Shape {
    Triangle(f64, f64, f64),
    Trapezoid(f64, f64, f64, f64),
    Left(f64, f64),
    Right(f64, f64),
}

fn set(t: &mut TermConfig, shape: Shape) {
    let name = std::mem::take(&mut t.name);
    *t = TermConfig {
        name,
        ..Default::default()
    };
    match shape {
        Shape::Triangle(a, b, c) => t.triangle = Some([a, b, c]),
        Shape::Trapezoid(a, b, c, d) => t.trapezoid = Some([a, b, c, d]),
        Shape::Left(a, b) => t.left_shoulder = Some([a, b]),
        Shape::Right(a, b) => t.right_shoulder = Some([a, b]),
    }
}

fn set_spring(spring: &mut FuzzySystemConfig, p: &SpringPartition) -> Res<()> {
    let b = p.l_m;
    let a = p.l_small_m.unwrap_or(b / 2.0);
    let l = "spring_length_estimate";
    set(term_mut(spring, l, "negative")?, Shape::Left(-b, -a));
    set(term_mut(spring, l, "small_negative")?, Shape::Triangle(-b, -a, 0.0));
    set(term_mut(spring, l, "zero")?, Shape::Triangle(-a, 0.0, a));
    set(term_mut(spring, l, "small_positive")?, Shape::Triangle(0.0, a, b));
    set(term_mut(spring, l, "positive")?, Shape::Right(a, b));
    if let Some(i) = spring.inputs.iter_mut().find(|i| i.name == l) {
        i.universe = Some([-b.max(1.0), b.max(1.0)]);
    }
    let (d0, d2) = (p.ld_dead_m_s, p.ld_m_s);
    let d1 = if d0 > 0.0 { 2.0 * d0 } else { d2 / 2.0 };
    let ld = "delta_spring_length_estimate";
    set(term_mut(spring, ld, "negative")?, Shape::Left(-d2, -d1));
    set(term_mut(spring, ld, "sm_neg")?, Shape::Triangle(-d2, -d1, -d0));
    if d0 > 0.0 {
        set(term_mut(spring, ld, "zero")?, Shape::Trapezoid(-d1, -d0, d0, d1));
    } else {
        set(term_mut(spring, ld, "zero")?, Shape::Triangle(-d1, 0.0, d1));
    }
    set(term_mut(spring, ld, "sm_pos")?, Shape::Triangle(d0, d1, d2));
    set(term_mut(spring, ld, "positive")?, Shape::Right(d1, d2));
    if let Some(i) = spring.inputs.iter_mut().find(|i| i.name == ld) {
        i.universe = Some([-d2.max(1.5), d2.max(1.5)]);
    }
    Ok(())
}

fn apply(c: &Candidate, run: &mut RunFile) -> Res<()> {
    let ControllerConfig::Qrc(q) = &mut run.controller else {
        return Ok(());
    };
    if let Some(p) = &c.spring {
        set_spring(q.spring_model.as_mut().ok_or("spring model not loaded")?, p)?;
    }
    let behaviors = q.behaviors.as_mut().ok_or("behaviors not loaded")?;
    if let Some(sum) = c.weighted_sum {
        behaviors.sugeno_aggregation = if sum {
            SugenoAggregation::WeightedSum
        } else {
            SugenoAggregation::WeightedAverage
        };
    }
    if let Some(h) = c.tiny_bell_m
        && let Ok(t) = term_mut(behaviors, "spring_length", "tinyBell")
        && let Some(bell) = t.bell.as_mut()
    {
        bell.half_width = h;
    }
    if let Some((from, full)) = c.big_error_m {
        if let Ok(t) = term_mut(behaviors, "position_error", "BigNegative") {
            set(t, Shape::Left(-full, -from));
        }
        if let Ok(t) = term_mut(behaviors, "position_error", "BigPositive") {
            set(t, Shape::Right(from, full));
        }
    }
    if c.printed_signs {
        for t in &mut behaviors.output.terms {
            match t.name.as_str() {
                "big_stop_spring_stretching" => t.constant = Some(8.0),
                "small_stop_spring_stretching" | "small_stop_spring_compressing" => t.constant = Some(-0.6),
                "big_stop_spring_compressing" => t.constant = Some(-8.0),
                _ => {}
            }
        }
    }
    if let EstimatorConfig::PfiKalman(p) = &mut q.estimator {
        if let Some(k_i) = c.k_i {
            p.integral_gain_k_i = k_i;
        }
        if let Some(k_f) = c.k_f {
            p.fading_gain_k_f = k_f;
        }
    }
    Ok(())
}

fn candidate_run(c: &Candidate, config: &str) -> Res<RunFile> {
    let mut run = load_run(config)?;
    apply(c, &mut run)?;
    Ok(run)
}

// ---------------------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------------------

struct Table {
    title: String,
    note: String,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(title: &str, note: &str, header: &[&str]) -> Self {
        Self {
            title: title.into(),
            note: note.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    fn print(&self, markdown: bool) {
        let mut s = String::new();
        if markdown {
            let _ = writeln!(s, "#### {}\n", self.title);
            if !self.note.is_empty() {
                let _ = writeln!(s, "{}\n", self.note);
            }
            let _ = writeln!(s, "| {} |", self.header.join(" | "));
            let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
            for r in &self.rows {
                let _ = writeln!(s, "| {} |", r.join(" | "));
            }
        } else {
            let _ = writeln!(s, "== {}", self.title);
            if !self.note.is_empty() {
                let _ = writeln!(s, "   {}", self.note);
            }
            let mut width: Vec<usize> = self.header.iter().map(|h| h.len()).collect();
            for r in &self.rows {
                for (w, c) in width.iter_mut().zip(r) {
                    *w = (*w).max(c.chars().count());
                }
            }
            let line = |cells: &[String]| {
                cells
                    .iter()
                    .zip(&width)
                    .map(|(c, w)| format!("{c:<w$}"))
                    .collect::<Vec<_>>()
                    .join("  ")
            };
            let _ = writeln!(s, "{}", line(&self.header));
            for r in &self.rows {
                let _ = writeln!(s, "{}", line(r));
            }
        }
        println!("{s}");
    }
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let markdown = args.iter().any(|a| a == "--markdown");
    let positional: Vec<&str> = args
        .iter()
        .filter(|a| !a.starts_with("--"))
        .map(|s| s.as_str())
        .collect();
    match positional.first().copied() {
        Some("trace") => trace(&positional[1..]),
        Some("study") => study(positional.get(1).copied(), markdown),
        Some("measure") => measure(markdown),
        _ => Err("usage: qrc_design_study study|measure [--markdown] | trace CONFIG [K] [SECONDS] [EVERY_S]".into()),
    }
}

fn trace(args: &[&str]) -> Res<()> {
    let config = args.first().ok_or("trace CONFIG")?;
    let k: f64 = args.get(1).map_or(Ok(1.0), |s| s.parse())?;
    let duration: f64 = args.get(2).map_or(Ok(40.0), |s| s.parse())?;
    let every: f64 = args.get(3).map_or(Ok(0.1), |s| s.parse())?;
    let run = load_run(config)?;
    let mut next = 0.0;
    let o = simulate(&run, k, duration, 10.0, |t, x, u, c| {
        if t + 1e-9 >= next {
            next += every;
            let i = c.introspection();
            let e = i.estimate.unwrap_or([0.0; 4]);
            let fire: Vec<String> = i
                .rule_firing
                .iter()
                .enumerate()
                .filter(|(_, w)| **w > 0.05)
                .map(|(j, w)| format!("{j}:{w:.2}"))
                .collect();
            println!(
                "{t:6.2} L {:7.3} Ld {:7.3} | est L {:7.3} Ld {:7.3} | y {:7.3} yd {:7.3} | Q {:6.3} u {:7.3} | {}",
                x[1] - x[0],
                x[3] - x[2],
                e[1] - e[0],
                e[3] - e[2],
                x[1],
                x[3],
                i.q_l.unwrap_or(0.0),
                u,
                fire.join(" ")
            );
        }
    })?;
    println!("{:?}\ntail max |L| {:.3}, |y| {:.3}", o.metrics, o.tail_l_m, o.tail_y_m);
    Ok(())
}

const SEEDS: [u64; 3] = [1, 2, 3];

/// tinyBell's half width at half height as a fraction of the spring model's L `zero` (the
/// committed choice, used to scale tinyBell with the partition in S1).
const TINY_BELL_FRACTION: f64 = 0.75;

/// L settles within 15 s for every seed of [`SEEDS`]: the k-range on the grid.
fn l15_range(run: &RunFile) -> Res<Option<Range>> {
    k_range(|k| all_seeds(run, k, &SEEDS, l_settles), 0.0)
}

fn stable_range(run: &RunFile) -> Res<Option<Range>> {
    k_range(|k| stable(run, k), 0.0)
}

fn nominal(run: &RunFile) -> Res<Metrics> {
    Ok(simulate(run, 1.0, run.run.duration_s, 0.0, |_, _, _, _| {})?.metrics)
}

fn filter_response(k_i: Option<f64>, k_f: f64, k: f64) -> Res<(Complex<f64>, f64)> {
    let model = TwoMassSpring::NOMINAL;
    let l = controller_rt::design::kalman_gain_from_noise(&model, [[1.0, 0.0], [0.0, 0.0]], 0.0004)?;
    let a = model.state_matrix();
    let c = model.output_matrix();
    let lm = DMatrix::from_column_slice(4, 1, &l);
    let n = if k_i.is_some() { 5 } else { 4 };
    let mut af = DMatrix::zeros(n, n);
    af.view_mut((0, 0), (4, 4)).copy_from(&(&a - &lm * &c));
    let mut b = DMatrix::zeros(n, 1);
    b.view_mut((0, 0), (4, 1)).copy_from(&lm);
    if let Some(k_i) = k_i {
        af[(2, 4)] = -1.0;
        af[(3, 4)] = 1.0;
        for j in 0..4 {
            af[(4, j)] = -k_i * c[(0, j)];
        }
        af[(4, 4)] = k_f;
        b[(4, 0)] = k_i;
    }
    let mut cl = DMatrix::zeros(1, n);
    cl[(0, 0)] = -1.0;
    cl[(0, 1)] = 1.0;
    let slowest = lti::spectrum::spectral_abscissa(&af)?;
    let sys = lti::ContinuousSystem {
        a: af,
        b,
        c: cl,
        d: DMatrix::zeros(1, 1),
    };
    // A free vibration of the true plant at w = sqrt(2k) moves y = x2 by L / 2 (m1 = m2),
    // so L_hat / L = G_{y -> L_hat}(jw) / 2.
    Ok((
        sys.frequency_response(Complex::new(0.0, (2.0 * k).sqrt())) * 0.5,
        slowest,
    ))
}

/// The k-interval around 1 on which the estimate's phase error stays within `deg`.
fn phase_range(k_i: Option<f64>, k_f: f64, deg: f64) -> Res<(f64, f64)> {
    let ok = |k: f64| -> Res<bool> { Ok(filter_response(k_i, k_f, k)?.0.arg().to_degrees().abs() <= deg) };
    let (mut lo, mut hi) = (1.0f64, 1.0f64);
    while lo > 0.011 && ok(lo / 1.01)? {
        lo /= 1.01;
    }
    while hi < 99.0 && ok(hi * 1.01)? {
        hi *= 1.01;
    }
    Ok((lo, hi))
}

fn study(part: Option<&str>, markdown: bool) -> Res<()> {
    if matches!(part, None | Some("estimator")) {
        study_estimator(markdown)?;
    }
    if matches!(part, None | Some("spring")) {
        study_spring(markdown)?;
    }
    if matches!(part, None | Some("tracking")) {
        study_tracking(markdown)?;
    }
    Ok(())
}

fn study_estimator(markdown: bool) -> Res<()> {
    let mut t = Table::new(
        "E1. Estimator: phase of the spring-length estimate on perturbed plants",
        "Filter on the nominal model, Kalman gain of eq. (14) with V = 0.02^2. `L_hat / L` at the free vibration \
         frequency w = sqrt(2k) (steady state, u = 0): the k-range where |phase error| <= 45 deg and <= 90 deg \
         (beyond 90 deg a pulse timed by the estimate pumps energy), gain at k = 0.5 / 2, and the slowest filter \
         pole (how fast an estimation transient fades).",
        &[
            "filter",
            "K_I",
            "K_F (1/s)",
            "45 deg range",
            "90 deg range",
            "gain k=0.5 / 2",
            "slowest pole (1/s)",
        ],
    );
    let mut cases: Vec<(&str, Option<f64>, f64)> = vec![("plain Kalman", None, 0.0)];
    for k_i in [-20.0, 20.0] {
        for k_f in [-0.1, -0.3, -0.5, -1.0, -3.0, -10.0] {
            cases.push(("PFI", Some(k_i), k_f));
        }
    }
    for (name, k_i, k_f) in cases {
        let r45 = phase_range(k_i, k_f, 45.0)?;
        let r90 = phase_range(k_i, k_f, 90.0)?;
        let (g05, slowest) = filter_response(k_i, k_f, 0.5)?;
        let (g2, _) = filter_response(k_i, k_f, 2.0)?;
        t.rows.push(vec![
            name.into(),
            k_i.map_or("-".into(), |v| format!("{v}")),
            if k_i.is_some() { format!("{k_f}") } else { "-".into() },
            format!("{} - {}", fmt_k(r45.0), fmt_k(r45.1)),
            format!("{} - {}", fmt_k(r90.0), fmt_k(r90.1)),
            format!("{:.2} / {:.2}", g05.norm(), g2.norm()),
            format!("{slowest:.2}"),
        ]);
    }
    t.print(markdown);

    let mut t = Table::new(
        "E2. Estimator in the loop (committed rule bases)",
        "L15: k-range where |L| <= 0.05 m from 15 s on (40 s runs, seeds 1-3 all pass); stable: the last 50 s of a \
         200 s run inside both bands (seed 1). k = 1 columns: QRC A, seed 1.",
        &[
            "estimator",
            "stability alone L15",
            "QRC A L15",
            "QRC A stable",
            "QRC A t_y / t_L / y_max at k=1",
        ],
    );
    let mut cases: Vec<(String, Candidate, &str)> = vec![("plain Kalman".into(), Candidate::default(), "kalman")];
    for k_i in [-20.0, 20.0] {
        for k_f in [-0.1, -0.3, -0.5, -1.0, -3.0] {
            cases.push((
                format!("PFI K_I = {k_i}, K_F = {k_f}"),
                Candidate {
                    k_i: Some(k_i),
                    k_f: Some(k_f),
                    ..Default::default()
                },
                "pfi",
            ));
        }
    }
    for (name, c, fb) in cases {
        let stab = candidate_run(
            &c,
            &format!(
                "scenario1_qrc_stability_{}.toml",
                if fb == "kalman" { "pfi" } else { fb }
            ),
        )?;
        let stab = if fb == "kalman" { swap_to_kalman(stab)? } else { stab };
        let a = candidate_run(&c, &format!("scenario1_qrc_a_{fb}.toml"))?;
        let m = nominal(&a)?;
        t.rows.push(vec![
            name,
            fmt_range(l15_range(&stab)?),
            fmt_range(l15_range(&a)?),
            fmt_range(stable_range(&a)?),
            format!("{} / {} / {:.2}", fmt_settling(m.t_y), fmt_settling(m.t_l), m.y_max_m),
        ]);
    }
    t.print(markdown);
    Ok(())
}

/// The same run with the plain Kalman filter of the PFI filter (same gain, no integral).
fn swap_to_kalman(mut run: RunFile) -> Res<RunFile> {
    if let ControllerConfig::Qrc(q) = &mut run.controller
        && let Some((kalman, _)) = q.estimator.filter()
    {
        q.estimator = EstimatorConfig::Kalman(kalman);
    }
    Ok(run)
}

fn study_spring(markdown: bool) -> Res<()> {
    let mut t = Table::new(
        "S1. Spring process model and pulse signs (stability behavior alone, then QRC A)",
        "Partition `L a / b`: L terms with knots +-a, +-b (zero = triangle [-a, 0, a], small peaks at +-a, large \
         full from +-b); `L_dot d0 / c / e`: L_dot zero flat on |L_dot| <= d0 and gone at c, sm peaks at c, large \
         full from e. `even s_L, s_Ld`: five evenly spaced terms (a = s_L / 2, b = s_L, d0 = 0, c = s_Ld / 2, \
         e = s_Ld), the toolbox default shape scaled to the signal. L15 as in E2.",
        &[
            "spring model",
            "FSFB L15",
            "PFI L15",
            "FSFB t_L k=1",
            "PFI t_L k=1",
            "QRC A PFI L15",
            "QRC A PFI stable",
            "QRC A PFI t_y / t_L / y_max k=1",
            "QRC B PFI t_y / t_L / y_max k=1",
        ],
    );
    let mut cases: Vec<(String, Candidate)> = vec![
        (
            "first version: L 0.05 / 0.15, L_dot 0.05 / 0.1 / 0.4 (dead band)".into(),
            Candidate {
                spring: Some(SpringPartition {
                    l_m: 0.15,
                    ld_m_s: 0.4,
                    ld_dead_m_s: 0.05,
                    l_small_m: Some(0.05),
                }),
                ..Default::default()
            },
        ),
        (
            "first version, pulse signs as printed".into(),
            Candidate {
                spring: Some(SpringPartition {
                    l_m: 0.15,
                    ld_m_s: 0.4,
                    ld_dead_m_s: 0.05,
                    l_small_m: Some(0.05),
                }),
                printed_signs: true,
                ..Default::default()
            },
        ),
    ];
    for s_l in [0.5, 1.0, 2.0] {
        for s_ld in [1.0, 1.5, 2.0, 3.0] {
            cases.push((
                format!("even {s_l}, {s_ld}"),
                Candidate {
                    spring: Some(SpringPartition::even(s_l, s_ld)),
                    tiny_bell_m: Some(TINY_BELL_FRACTION * s_l / 4.0),
                    ..Default::default()
                },
            ));
        }
    }
    cases.push((
        "committed, pulse signs as printed".into(),
        Candidate {
            printed_signs: true,
            ..Default::default()
        },
    ));
    for (name, c) in cases {
        let fsfb = candidate_run(&c, "scenario1_qrc_stability_fsfb.toml")?;
        let pfi = candidate_run(&c, "scenario1_qrc_stability_pfi.toml")?;
        let a = candidate_run(&c, "scenario1_qrc_a_pfi.toml")?;
        let m = nominal(&a)?;
        let mb = nominal(&candidate_run(&c, "scenario1_qrc_b_pfi.toml")?)?;
        t.rows.push(vec![
            name,
            fmt_range(l15_range(&fsfb)?),
            fmt_range(l15_range(&pfi)?),
            fmt_settling(nominal(&fsfb)?.t_l),
            fmt_settling(nominal(&pfi)?.t_l),
            fmt_range(l15_range(&a)?),
            fmt_range(stable_range(&a)?),
            format!("{} / {} / {:.2}", fmt_settling(m.t_y), fmt_settling(m.t_l), m.y_max_m),
            format!(
                "{} / {} / {:.2}",
                fmt_settling(mb.t_y),
                fmt_settling(mb.t_l),
                mb.y_max_m
            ),
        ]);
    }
    t.print(markdown);
    Ok(())
}

fn study_tracking(markdown: bool) -> Res<()> {
    let header = [
        "candidate",
        "FSFB stable",
        "PFI stable",
        "PFI L15",
        "PFI k=1 t_y / t_L / y_max / effort",
        "PFI k=1 mean of seeds 1-3: t_y / y_max",
        "FSFB k=1 t_y / t_L / y_max",
    ];
    let row = |name: String, c: &Candidate, behavior: &str| -> Res<Vec<String>> {
        let fsfb = candidate_run(c, &format!("scenario1_qrc_{behavior}_fsfb.toml"))?;
        let pfi = candidate_run(c, &format!("scenario1_qrc_{behavior}_pfi.toml"))?;
        let mp = nominal(&pfi)?;
        let mf = nominal(&fsfb)?;
        Ok(vec![
            name,
            fmt_range(stable_range(&fsfb)?),
            fmt_range(stable_range(&pfi)?),
            fmt_range(l15_range(&pfi)?),
            format!(
                "{} / {} / {:.2} / {:.2}",
                fmt_settling(mp.t_y),
                fmt_settling(mp.t_l),
                mp.y_max_m,
                mp.effort_abs_n_s
            ),
            {
                let (mut ty, mut ym) = (0.0, 0.0);
                for seed in SEEDS {
                    let m = nominal(&with_seed(&pfi, seed))?;
                    ty += m.t_y.time_s().unwrap_or(40.0) / SEEDS.len() as f64;
                    ym += m.y_max_m / SEEDS.len() as f64;
                }
                format!("{ty:.1} / {ym:.2}")
            },
            format!(
                "{} / {} / {:.2}",
                fmt_settling(mf.t_y),
                fmt_settling(mf.t_l),
                mf.y_max_m
            ),
        ])
    };
    let zero_half_m = zero_half_height_m()?;
    let mut t = Table::new(
        "T1. Tracking Behavior A: aggregation and tinyBell width",
        &format!(
            "tinyBell half width at half height as a fraction of the spring model's `zero` ({zero_half_m:.3} m at \
             half height). Objective (paper): least interference with the stability behavior, i.e. the widest \
             ranges."
        ),
        &header,
    );
    for sum in [false, true] {
        for rho in [0.25, 0.5, 0.75, 1.0] {
            let c = Candidate {
                weighted_sum: Some(sum),
                tiny_bell_m: Some(rho * zero_half_m),
                ..Default::default()
            };
            let name = format!(
                "{}, tinyBell {rho} x zero",
                if sum { "weighted sum" } else { "weighted average" }
            );
            t.rows.push(row(name, &c, "a")?);
        }
    }
    t.print(markdown);
    let mut t = Table::new(
        "T2. Tracking Behavior B: aggregation and the large-error terms",
        "BigNegative / BigPositive shoulders [from, full] in m of position error. Objective (paper): smallest peak \
         and settling time of y at k = 1.",
        &header,
    );
    for sum in [false, true] {
        for big in [(0.1, 0.5), (0.25, 0.5), (0.25, 1.0), (0.5, 1.0), (1.0, 2.0)] {
            let c = Candidate {
                weighted_sum: Some(sum),
                big_error_m: Some(big),
                ..Default::default()
            };
            let name = format!(
                "{}, Big from {} full {}",
                if sum { "weighted sum" } else { "weighted average" },
                big.0,
                big.1
            );
            t.rows.push(row(name, &c, "b")?);
        }
    }
    t.print(markdown);
    Ok(())
}

/// Half width at half height of the committed spring model's `zero` term of L.
fn zero_half_height_m() -> Res<f64> {
    let run = load_run("scenario1_qrc_a_pfi.toml")?;
    let ControllerConfig::Qrc(q) = &run.controller else {
        return Err("not a qrc config".into());
    };
    let mut spring = q.spring_model.clone().ok_or("spring model not loaded")?;
    let t = term_mut(&mut spring, "spring_length_estimate", "zero")?;
    let [a, b, c] = t.triangle.ok_or("L zero is expected to be a triangle")?;
    Ok(0.25 * ((b - a) + (c - b)))
}

/// The published figures (docs/paper-results.toml, a copy of the shared file).
struct Paper(toml::Table);

impl Paper {
    fn load() -> Res<Self> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/paper-results.toml");
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self(
            toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?,
        ))
    }

    fn range(&self, controller: &str, feedback: &str, kind: &str) -> String {
        let found = self.0.get("k_range").and_then(|v| v.as_array()).and_then(|a| {
            a.iter().find(|r| {
                r.get("controller").and_then(|v| v.as_str()) == Some(controller)
                    && r.get("feedback").and_then(|v| v.as_str()) == Some(feedback)
                    && r.get("kind").and_then(|v| v.as_str()) == Some(kind)
            })
        });
        let num = |r: &toml::Value, f: &str| r.get(f).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
        match found.and_then(|r| Some((num(r, "k_min")?, num(r, "k_max")?))) {
            Some((a, b)) => format!("{} - {}", fmt_k(a), fmt_k(b)),
            None => "-".into(),
        }
    }

    /// `t_y / t_L / y_max / effort` of the Scenario 1 table.
    fn impulse(&self, controller: &str, k: f64) -> String {
        let found = self.0.get("impulse").and_then(|v| v.as_array()).and_then(|a| {
            a.iter().find(|r| {
                r.get("controller").and_then(|v| v.as_str()) == Some(controller)
                    && r.get("k")
                        .and_then(|v| v.as_float())
                        .is_some_and(|v| (v - k).abs() < 1e-9)
            })
        });
        let Some(r) = found else { return "-".into() };
        let cell = |f: &str| {
            let censored = r.get(format!("{f}_censored")).is_some();
            match r.get(f).and_then(|v| v.as_float()) {
                Some(v) if censored => format!(">{v:.0}"),
                Some(v) => format!("{v}"),
                None => "-".into(),
            }
        };
        format!(
            "{} / {} / {} / {}",
            cell("t_y"),
            cell("t_L"),
            cell("y_max"),
            cell("u_sum")
        )
    }
}

/// Edges bisected to 2 %.
const MEASURE_REL: f64 = 0.02;

fn measure(markdown: bool) -> Res<()> {
    let paper = Paper::load()?;
    // M1: k-ranges.
    let mut t = Table::new(
        "M1. k-ranges of the committed configs (seed 1), beside the paper",
        "L15: |L| <= 0.05 m from at most 15 s on to the end of a 40 s run. Stable: the last 50 s of a 200 s run \
         inside |y| <= 0.1 m and |L| <= 0.05 m. Bounded: over the last 50 s of a 200 s run neither |y| nor |L| \
         exceeds its peak over the first 50 s (limit cycles count). Scanned on a log grid from 0.05 to 1000 \
         around k = 1, edges bisected to 2 %. `kalman`: the same configs with the plain Kalman filter (no \
         integral).",
        &[
            "controller",
            "feedback",
            "L15 measured",
            "L15 paper",
            "stable measured",
            "stable paper",
            "bounded measured",
        ],
    );
    let rows: [(&str, &str, &str, &str, bool); 9] = [
        ("stability behavior", "stability", "fsfb", "full_state", false),
        ("stability behavior", "stability", "pfi", "output_pfi_kalman", false),
        ("stability behavior", "stability", "kalman", "", false),
        ("QRC A", "a", "fsfb", "full_state", true),
        ("QRC A", "a", "pfi", "output_pfi_kalman", true),
        ("QRC A", "a", "kalman", "", true),
        ("QRC B", "b", "fsfb", "full_state", true),
        ("QRC B", "b", "pfi", "output_pfi_kalman", true),
        ("QRC B", "b", "kalman", "", true),
    ];
    for (title, key, fb, paper_fb, stab) in rows {
        let run = if fb == "kalman" && key == "stability" {
            swap_to_kalman(load_run("scenario1_qrc_stability_pfi.toml")?)?
        } else {
            load_run(&format!("scenario1_qrc_{key}_{fb}.toml"))?
        };
        let paper_key = match key {
            "stability" => "stability_behavior_only",
            "a" => "qrc_a",
            _ => "qrc_b",
        };
        t.rows.push(vec![
            title.into(),
            fb.into(),
            fmt_range(k_range(|k| l_settles(&run, k), MEASURE_REL)?),
            paper.range(paper_key, paper_fb, "L_settles_15s"),
            if stab {
                fmt_range(k_range(|k| stable(&run, k), MEASURE_REL)?)
            } else {
                "-".into()
            },
            if stab {
                paper.range(paper_key, paper_fb, "stable")
            } else {
                "-".into()
            },
            if stab {
                fmt_range(k_range(|k| bounded(&run, k), MEASURE_REL)?)
            } else {
                "-".into()
            },
        ]);
    }
    let lqr = load_run("scenario1_lqr.toml")?;
    t.rows.push(vec![
        "LQR (computed gain, configs/scenario1_lqr.toml)".into(),
        "fsfb".into(),
        fmt_range(k_range(|k| l_settles(&lqr, k), MEASURE_REL)?),
        paper.range("lqr", "full_state", "L_settles_15s"),
        fmt_range(k_range(|k| stable(&lqr, k), MEASURE_REL)?),
        paper.range("lqr", "full_state", "stable"),
        fmt_range(k_range(|k| bounded(&lqr, k), MEASURE_REL)?),
    ]);
    t.print(markdown);

    // M2: Scenario 1 metrics.
    let mut t = Table::new(
        "M2. Scenario 1 at k = 0.5, 1, 2 (seed 1): t_y / t_L / y_max / effort",
        "t_y: |y| <= 0.1 m for good, t_L: |L| <= 0.05 m for good (s, 40 s horizon); y_max (m); effort: integral \
         of |u| over 15 s (N s). The paper tabulates output feedback (PFI) only.",
        &["controller", "k", "FSFB", "PFI", "plain Kalman", "paper (PFI)"],
    );
    for (title, key, paper_key) in [("QRC A", "a", "qrc_a"), ("QRC B", "b", "qrc_b")] {
        for k in [0.5, 1.0, 2.0] {
            let mut row = vec![title.to_string(), format!("{k}")];
            for fb in ["fsfb", "pfi", "kalman"] {
                let run = load_run(&format!("scenario1_qrc_{key}_{fb}.toml"))?;
                let m = simulate(&run, k, run.run.duration_s, 0.0, |_, _, _, _| {})?.metrics;
                row.push(format!(
                    "{} / {} / {:.2} / {:.2}",
                    fmt_settling(m.t_y),
                    fmt_settling(m.t_l),
                    m.y_max_m,
                    m.effort_abs_n_s
                ));
            }
            row.push(paper.impulse(paper_key, k));
            t.rows.push(row);
        }
    }
    t.print(markdown);

    // M3: vibration suppression against LQR at comparable effort.
    let mut t = Table::new(
        "M3. Vibration suppression: stability behavior and QRC B against LQR, full-state feedback (seed 1)",
        "Per k: t_L (s) / effort (N s, integral of |u| over 15 s) / peak |u| (N).",
        &["k", "stability behavior", "QRC B", "LQR"],
    );
    let stab = load_run("scenario1_qrc_stability_fsfb.toml")?;
    let qrc_b = load_run("scenario1_qrc_b_fsfb.toml")?;
    for k in [0.5, 1.0, 2.0, 3.0, 4.0] {
        let mut row = vec![format!("{k}")];
        for run in [&stab, &qrc_b, &lqr] {
            let m = simulate(run, k, 40.0, 0.0, |_, _, _, _| {})?.metrics;
            row.push(format!(
                "{} / {:.2} / {:.2}",
                fmt_settling(m.t_l),
                m.effort_abs_n_s,
                m.u_abs_max_n
            ));
        }
        t.rows.push(row);
    }
    t.print(markdown);

    // M3b: an LQR family, for "comparable effort".
    let mut t = Table::new(
        "M3b. LQR family J = integral(y^2 + R u^2), full-state feedback with the same noise (seed 1)",
        "configs/scenario1_lqr.toml is R = 1; smaller R is a more aggressive LQR. Effort and peak |u| at k = 1.",
        &[
            "R",
            "effort k=1 (N s)",
            "peak abs(u) k=1 (N)",
            "t_L k=1",
            "L15 range",
            "stable range",
        ],
    );
    for r in [1.0, 0.3, 0.1, 0.03, 0.01] {
        let mut run = lqr.clone();
        if let ControllerConfig::StateFeedback(c) = &mut run.controller
            && let Some(w) = c.gain.lqr.as_mut()
        {
            w.r = r;
        }
        let m = simulate(&run, 1.0, 40.0, 0.0, |_, _, _, _| {})?.metrics;
        t.rows.push(vec![
            format!("{r}"),
            format!("{:.2}", m.effort_abs_n_s),
            format!("{:.2}", m.u_abs_max_n),
            fmt_settling(m.t_l),
            fmt_range(k_range(|k| l_settles(&run, k), MEASURE_REL)?),
            fmt_range(k_range(|k| stable(&run, k), MEASURE_REL)?),
        ]);
    }
    t.print(markdown);

    // M4: estimator noise.
    let mut t = Table::new(
        "M4. Noise of the spring signals the spring model sees, plant at rest",
        "Plant at rest, u = 0, the paper's measurement noise (std 0.02, held 10 ms), 400 s after a 20 s \
         transient. FSFB: the difference of two measured states.",
        &["source", "std of L (m)", "std of L_dot (m/s)", "max abs(L_dot) (m/s)"],
    );
    let noise = NoiseConfig::default();
    let fsfb = 0.02 * 2f64.sqrt();
    t.rows.push(vec![
        "full-state feedback (measured states)".into(),
        format!("{fsfb:.4}"),
        format!("{fsfb:.4}"),
        "-".into(),
    ]);
    for (name, config) in [
        ("PFI Kalman (committed)", "scenario1_qrc_b_pfi.toml"),
        ("plain Kalman", "scenario1_qrc_b_kalman.toml"),
    ] {
        let run = load_run(config)?;
        let ControllerConfig::Qrc(q) = &run.controller else {
            return Err("not a qrc config".into());
        };
        let (kalman, pfi) = q.estimator.filter().ok_or("no filter")?;
        let mut f = controller_rt::estimator::KalmanEstimator::new(&q.model, &kalman, pfi.as_ref(), 0.001)?;
        let mut n = plant_rt::MeasurementNoise::new(&noise, 0.001, 7)?;
        let (mut s_l, mut s_ld, mut count, mut max_ld) = (0.0, 0.0, 0.0, 0.0f64);
        for i in 0..420_000 {
            f.update(0.0, n.current()[1]);
            n.advance();
            if i >= 20_000 {
                let e = f.estimate();
                let (l, ld) = (e[1] - e[0], e[3] - e[2]);
                s_l += l * l;
                s_ld += ld * ld;
                count += 1.0;
                max_ld = max_ld.max(ld.abs());
            }
        }
        t.rows.push(vec![
            name.into(),
            format!("{:.4}", (s_l / count).sqrt()),
            format!("{:.4}", (s_ld / count).sqrt()),
            format!("{max_ld:.3}"),
        ]);
    }
    t.print(markdown);

    // M5: the Kalman gain.
    let mut t = Table::new(
        "M5. Kalman gain from the noise description of eq. (14)",
        "Process noise Q on [control channel, disturbance channel], measurement noise V on y, the project's \
         Riccati solver (controller_rt::design::kalman_gain_from_noise).",
        &["Q", "V", "gain [x1, x2, x1_dot, x2_dot]"],
    );
    t.rows.push(vec![
        "printed".into(),
        "-".into(),
        "41.3051 6.4508 29.1938 20.8062".into(),
    ]);
    for (q, v) in [
        ([[1.0, 0.0], [0.0, 0.0]], 0.01),
        ([[1.0, 0.0], [0.0, 0.0]], 0.0004),
        ([[0.0, 0.0], [0.0, 1.0]], 0.0004),
    ] {
        let l = controller_rt::design::kalman_gain_from_noise(&TwoMassSpring::NOMINAL, q, v)?;
        t.rows.push(vec![
            format!("diag({}, {})", q[0][0], q[1][1]),
            format!("{v}"),
            format!("{:.4} {:.4} {:.4} {:.4}", l[0], l[1], l[2], l[3]),
        ]);
    }
    t.print(markdown);
    Ok(())
}
