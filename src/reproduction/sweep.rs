//! `testbench sweep`: one controller config over a cartesian grid of k, m1, m2, noise on/off
//! and seeds, every point's metrics and stability verdict, and optionally the edges of the
//! stable and the L-settling k-ranges found by bisection.
//!
//! Stability of a point: for a linear controller the eigenvalue verdict of the sampled loop
//! (spectral radius < 1, saturation left out); for QRC the bounded-states criterion of
//! [`super::criterion`] on the simulated response. The vibration verdict is `t_L <= 15 s`.

use super::criterion::{BoundedCriterion, BoundedVerdict, l_settles_within};
use super::grid::Axis;
use super::parallel::par_map;
use super::runner::{Point, Prepared, RunOptions, ScenarioChoice};
use crate::stability::StableInterval;
use anyhow::Context;
use plant_rt::metrics::{Metrics, Settling};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What a sweep covers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepSpec {
    /// Spring constants, N/m.
    pub k: Axis,
    /// Masses m1, kg.
    pub m1: Axis,
    /// Masses m2, kg.
    pub m2: Axis,
    /// Scenario of every point.
    pub scenario: ScenarioChoice,
    /// Noise settings (each point runs with every one).
    pub noise: Vec<bool>,
    /// Noise seeds (each point runs with every one).
    pub seeds: Vec<u64>,
    /// Also judge linear loops by simulation (QRC always is).
    pub simulated_stability_for_linear: bool,
    /// The bounded-states criterion.
    pub criterion: BoundedCriterion,
    /// `|L| <= band` from this time on counts as vibration suppressed, s (paper: 15).
    pub l_within_s: f64,
    /// Bisect the k-range edges for every (m1, m2, noise, seed) of the grid.
    pub edges: Option<EdgeScan>,
}

impl SweepSpec {
    /// A sweep of `config`'s own point only (override the fields to widen it); `plant` is its
    /// benchmark plant (`config.plant.require_benchmark`).
    pub fn at(config: &hil_runtime::run_config::RunConfig, plant: &plant_rt::PlantConfig) -> Self {
        Self {
            k: Axis::List {
                values: vec![plant.k_n_per_m],
            },
            m1: Axis::List {
                values: vec![plant.m1_kg],
            },
            m2: Axis::List {
                values: vec![plant.m2_kg],
            },
            scenario: ScenarioChoice::Config,
            noise: vec![config.noise.enabled],
            seeds: vec![config.run.seed],
            simulated_stability_for_linear: false,
            criterion: BoundedCriterion::default(),
            l_within_s: 15.0,
            edges: None,
        }
    }
}

/// The k scan of an edge search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EdgeScan {
    /// Lower scan bound, N/m.
    pub k_low: f64,
    /// Upper scan bound, N/m.
    pub k_high: f64,
    /// Log-spaced grid points before refinement and bisection.
    pub points: usize,
    /// Relative spacing of the refined grid in every cell whose ends differ or are near their
    /// threshold (`stability::SearchResolution`).
    pub fine_step: f64,
}

/// The default [`EdgeScan::fine_step`]: 3 %.
pub const DEFAULT_FINE_STEP: f64 = 0.03;

impl Default for EdgeScan {
    fn default() -> Self {
        Self {
            k_low: 0.01,
            k_high: 1000.0,
            points: 41,
            fine_step: DEFAULT_FINE_STEP,
        }
    }
}

/// A settling time within this many seconds of the vibration criterion's `within_s` counts as
/// near its threshold (the range search refines around it).
pub const L_NEAR_S: f64 = 5.0;

/// The L-settling probe of a full run's metrics.
pub fn l_probe(metrics: &Metrics, within_s: f64) -> crate::stability::Probe {
    crate::stability::Probe {
        pass: l_settles_within(metrics, within_s),
        near: metrics.t_l.time_s().is_some_and(|t| (t - within_s).abs() <= L_NEAR_S),
    }
}

/// The eigenvalue verdict of a linear loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EigenVerdict {
    /// Spectral radius of the sampled closed loop.
    pub spectral_radius: f64,
    /// `spectral_radius < 1`.
    pub stable: bool,
    /// `ln(radius) / T`: growth (> 0) or decay rate of the slowest mode, 1/s.
    pub growth_rate_per_s: f64,
}

/// One evaluated grid point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The overrides.
    pub point: Point,
    /// The paper's metrics over the config's duration.
    pub metrics: Metrics,
    /// `t_L <= l_within_s`.
    pub l_settles: bool,
    /// Linear loops: the eigenvalue verdict.
    pub eigen: Option<EigenVerdict>,
    /// The simulated verdict, converging and bounded (QRC, or linear on request).
    pub bounded: Option<BoundedVerdict>,
    /// The verdict used: eigenvalues when there are, the converging criterion otherwise.
    pub stable: bool,
    /// Non-finite commands replaced by the last finite one.
    pub non_finite_commands: u64,
}

/// The k-ranges of one (m1, m2, noise, seed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepEdges {
    /// m1, kg.
    pub m1_kg: f64,
    /// m2, kg.
    pub m2_kg: f64,
    /// Noise on.
    pub noise: bool,
    /// Seed.
    pub seed: u64,
    /// Stable k intervals.
    pub stable: Vec<StableInterval>,
    /// How stability was judged.
    pub stable_by: String,
    /// A linear loop's stable intervals by the bounded-states criterion (with
    /// `--simulated-stability`).
    pub stable_simulated: Option<Vec<StableInterval>>,
    /// k intervals with `t_L <= l_within_s`.
    pub l_settles: Vec<StableInterval>,
}

/// A whole sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    /// The config file.
    pub config_file: String,
    /// Its display name.
    pub name: String,
    /// Whether the controller is linear (eigenvalue verdicts).
    pub linear: bool,
    /// What was swept.
    pub spec: SweepSpec,
    /// Every grid point, in grid order (k fastest, then m1, m2, noise, seed).
    pub points: Vec<SweepPoint>,
    /// Range edges, if asked for.
    pub edges: Vec<SweepEdges>,
}

/// The eigenvalue verdict of a point, if the controller is linear.
pub fn eigen_verdict(prepared: &Prepared, point: &Point) -> Option<EigenVerdict> {
    let r = prepared.spectral_radius(point)?;
    Some(EigenVerdict {
        spectral_radius: r,
        stable: r < 1.0,
        growth_rate_per_s: r.ln() / prepared.config.run.controller_period_s,
    })
}

/// Evaluates one point: metrics, vibration verdict, eigenvalue and/or bounded-states verdict.
pub fn evaluate(prepared: &Prepared, point: &Point, spec: &SweepSpec) -> anyhow::Result<SweepPoint> {
    let eigen = eigen_verdict(prepared, point);
    let judge = eigen.is_none() || spec.simulated_stability_for_linear;
    let options = RunOptions {
        bounded: judge.then_some(spec.criterion),
        ..Default::default()
    };
    let run = prepared
        .run(point, &options)
        .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    let stable = match (&eigen, &run.bounded) {
        (Some(e), _) => e.stable,
        (None, Some(b)) => b.converged,
        (None, None) => false,
    };
    Ok(SweepPoint {
        point: *point,
        l_settles: l_settles_within(&run.metrics, spec.l_within_s),
        metrics: run.metrics,
        eigen,
        bounded: run.bounded,
        stable,
        non_finite_commands: run.non_finite_commands,
    })
}

/// The k-ranges around one point (its k is scanned, everything else kept).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KRanges {
    /// Stable k intervals: eigenvalues for a linear loop, the converging criterion for QRC.
    pub stable: Vec<StableInterval>,
    /// A linear loop's stable intervals by the converging criterion, when asked for.
    pub stable_simulated: Option<Vec<StableInterval>>,
    /// k intervals with `|L| <= band` from `within_s` on.
    pub l_settles: Vec<StableInterval>,
}

/// Relative resolution of simulated range edges: a simulated k is snapped to a log grid of
/// this relative spacing (3 significant digits), so that the last bisection steps, finer
/// than that, reuse a simulation instead of running a new one.
pub const SIMULATED_EDGE_RESOLUTION: f64 = 1e-3;

/// What a range search cost.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SearchStats {
    /// Simulations run.
    pub runs: u64,
    /// Simulated time of those runs, s (the runs stop once their verdicts are decided).
    pub simulated_s: f64,
    /// Of those runs, the ones at a k that had already been simulated (for the other
    /// verdict, or by the other search at the same moment). The refined points are judged
    /// once for both searches, so only a bisection step the two searches share repeats.
    pub repeated: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Memo {
    converged: Option<bool>,
    l_settles: Option<bool>,
    stable_probe: Option<crate::stability::Probe>,
    l_probe: Option<crate::stability::Probe>,
}

/// The stable and the L-settling k-ranges around `point`, each scanned on `scan`'s log grid
/// and bisected (`stability::stable_intervals`). A simulated k is snapped to
/// [`SIMULATED_EDGE_RESOLUTION`] and simulated at most once per verdict it is asked for
/// (memoized): the grid points are simulated once for both verdicts (their metrics are
/// taken at the config's duration, so they are those of a run of the config), a bisection
/// step of the L-settling search runs only the config's duration, one of the stable search
/// the criterion's horizon, and each stops once its verdict is decided
/// ([`Prepared::judge`]). The refined points of both searches, known once the grid is, are
/// judged next, once each (converging where the stable search refines them: that run gives
/// the L verdict too). Eigenvalue verdicts are not snapped. The grid points, the refined
/// points and then all edges of the searches run on every core; each edge's bisection is
/// sequential, so the intervals are those of the sequential search.
pub fn k_ranges(
    prepared: &Prepared,
    point: &Point,
    criterion: &BoundedCriterion,
    within_s: f64,
    scan: &EdgeScan,
    simulate_linear: bool,
) -> KRanges {
    k_ranges_with_stats(prepared, point, criterion, within_s, scan, simulate_linear).0
}

/// [`k_ranges`] and what it cost.
pub fn k_ranges_with_stats(
    prepared: &Prepared,
    point: &Point,
    criterion: &BoundedCriterion,
    within_s: f64,
    scan: &EdgeScan,
    simulate_linear: bool,
) -> (KRanges, SearchStats) {
    use crate::stability::{Probe, Refinement, SearchResolution, eigen_probe, find_intervals};
    use rayon::prelude::*;
    let linear = prepared.linear_model().is_some();
    let simulate = !linear || simulate_linear;
    let memo: Mutex<HashMap<i64, Memo>> = Mutex::new(HashMap::new());
    let stats: Mutex<SearchStats> = Mutex::new(SearchStats::default());
    let step = SIMULATED_EDGE_RESOLUTION.ln_1p();
    let index_of = |k: f64| (k.ln() / step).round() as i64;
    let lookup = |index: i64| {
        memo.lock()
            .map(|m| m.get(&index).copied().unwrap_or_default())
            .unwrap_or_default()
    };
    let count = |simulated_s: f64| {
        if let Ok(mut s) = stats.lock() {
            s.runs += 1;
            s.simulated_s += simulated_s;
        }
    };
    // Merged under the lock: another thread may have stored a verdict for this k since it
    // was read, and it must not be overwritten with `None`.
    let store = |index: i64, found: Memo| match memo.lock() {
        Ok(mut m) => {
            if m.contains_key(&index)
                && let Ok(mut s) = stats.lock()
            {
                s.repeated += 1;
            }
            let e = m.entry(index).or_default();
            e.converged = e.converged.or(found.converged);
            e.l_settles = e.l_settles.or(found.l_settles);
            e.stable_probe = e.stable_probe.or(found.stable_probe);
            e.l_probe = e.l_probe.or(found.l_probe);
            *e
        }
        Err(_) => found,
    };
    // A full run (no early stop) at a grid point: both verdicts with their margins.
    let probe_run = |k: f64| -> Memo {
        let index = index_of(k);
        let known = lookup(index);
        if known.l_probe.is_some() && (!simulate || known.stable_probe.is_some()) {
            return known;
        }
        let k = (index as f64 * step).exp();
        let options = RunOptions {
            bounded: simulate.then_some(*criterion),
            ..Default::default()
        };
        let found = match prepared.run(&point.with_k(k), &options) {
            Ok(run) => {
                count(run.simulated_s);
                let l = l_probe(&run.metrics, within_s);
                let stable = run.bounded.as_ref().map(|v| Probe {
                    pass: v.converged,
                    near: v.near_threshold(criterion),
                });
                Memo {
                    converged: stable.map(|p| p.pass),
                    l_settles: Some(l.pass),
                    stable_probe: stable,
                    l_probe: Some(l),
                }
            }
            Err(_) => Memo {
                converged: Some(false),
                l_settles: Some(false),
                stable_probe: Some(Probe::default()),
                l_probe: Some(Probe::default()),
            },
        };
        store(index, found)
    };
    // A judged run (stopped once decided) at a refined point or a bisection step.
    // `converging`: the stable search's verdict is wanted (and the L one comes with it).
    let verdicts = |k: f64, converging: bool| -> Memo {
        let index = index_of(k);
        let known = lookup(index);
        if known.l_settles.is_some() && (!converging || known.converged.is_some()) {
            return known;
        }
        let k = (index as f64 * step).exp();
        let found = match prepared.judge(&point.with_k(k), converging.then_some(criterion), within_s) {
            Ok(v) => {
                count(v.simulated_s);
                Memo {
                    converged: v.converged,
                    l_settles: Some(v.l_settles),
                    ..Default::default()
                }
            }
            Err(_) => Memo {
                converged: Some(false),
                l_settles: Some(false),
                ..Default::default()
            },
        };
        store(index, found)
    };
    let resolution = SearchResolution {
        points: scan.points,
        fine_step: scan.fine_step,
    };
    // Both searches' refined points follow from the grid's verdicts: judge each once, for
    // every verdict it will be asked for. A point both searches refine is judged converging
    // (that run gives the L verdict too); left to the two searches, the L search could judge
    // it first and the stable search run it again.
    // The L search's grid runs every grid point once, for both verdicts, on every core
    // (`probe_run`); the stable search's grid reads them.
    let l_search = Refinement::new(
        |k| probe_run(k).l_probe.unwrap_or_default(),
        scan.k_low,
        scan.k_high,
        resolution,
    );
    let stable_search = simulate.then(|| {
        Refinement::new(
            |k| probe_run(k).stable_probe.unwrap_or_default(),
            scan.k_low,
            scan.k_high,
            resolution,
        )
    });
    let mut wanted: BTreeMap<i64, (f64, bool)> = BTreeMap::new();
    for &k in stable_search.iter().flat_map(Refinement::fine) {
        wanted.insert(index_of(k), (k, true));
    }
    for &k in l_search.fine() {
        wanted.entry(index_of(k)).or_insert((k, false));
    }
    wanted.into_par_iter().for_each(|(_, (k, converging))| {
        verdicts(k, converging);
    });
    let period_s = prepared.config.run.controller_period_s;
    let ((l_settles, simulated), eigen) = rayon::join(
        || {
            rayon::join(
                || l_search.intervals(|k| verdicts(k, false).l_settles.unwrap_or(false)),
                || stable_search.map(|s| s.intervals(|k| verdicts(k, true).converged.unwrap_or(false))),
            )
        },
        || {
            linear.then(|| {
                let radius = |k: f64| prepared.spectral_radius(&point.with_k(k));
                find_intervals(
                    |k| eigen_probe(radius(k), period_s),
                    |k| radius(k).is_some_and(|r| r < 1.0),
                    scan.k_low,
                    scan.k_high,
                    SearchResolution {
                        points: scan.points,
                        fine_step: 0.005,
                    },
                )
            })
        },
    );
    let stats = stats.into_inner().unwrap_or_default();
    let ranges = match eigen {
        Some(stable) => KRanges {
            stable,
            stable_simulated: simulated,
            l_settles,
        },
        None => KRanges {
            stable: simulated.unwrap_or_default(),
            stable_simulated: None,
            l_settles,
        },
    };
    (ranges, stats)
}

/// The work of a sweep, in the order the unsharded run evaluates it: every grid point (k
/// fastest, then m1, m2, noise, seed) and, with `spec.edges`, one edge search per (m1, m2,
/// noise, seed) of the grid (its k is the config's).
pub fn work(spec: &SweepSpec, config_k: f64) -> (Vec<Point>, Vec<Point>) {
    let mut points = Vec::new();
    let mut combos = Vec::new();
    for &seed in &spec.seeds {
        for &noise in &spec.noise {
            for m2 in spec.m2.values() {
                for m1 in spec.m1.values() {
                    let base = Point {
                        k_n_per_m: config_k,
                        m1_kg: m1,
                        m2_kg: m2,
                        scenario: spec.scenario,
                        noise,
                        seed,
                    };
                    if spec.edges.is_some() {
                        combos.push(base);
                    }
                    for k in spec.k.values() {
                        points.push(base.with_k(k));
                    }
                }
            }
        }
    }
    (points, combos)
}

/// Some of a sweep's work items, evaluated: those `select` picks, each with its number in
/// [`work`]'s order (grid point `i` is item `i`, edge search `j` is item
/// `total_points + j`).
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// The config file as given.
    pub config_file: String,
    /// Its display name.
    pub name: String,
    /// Whether the controller is linear.
    pub linear: bool,
    /// What was swept.
    pub spec: SweepSpec,
    /// Grid points of the whole sweep.
    pub total_points: usize,
    /// Edge searches of the whole sweep.
    pub total_edges: usize,
    /// The selected grid points, by number.
    pub points: Vec<(usize, SweepPoint)>,
    /// The selected edge searches, by number among the edge searches.
    pub edges: Vec<(usize, SweepEdges)>,
}

impl SweepRun {
    /// Work items of the whole sweep.
    pub fn items(&self) -> usize {
        self.total_points + self.total_edges
    }
}

/// Runs the work items of a sweep of `config_file` that `select` picks (by their number,
/// see [`SweepRun`]); each item is evaluated as in the unsharded run.
pub fn run_items(
    config_file: &Path,
    spec: &SweepSpec,
    select: impl Fn(usize) -> bool,
    progress: bool,
) -> anyhow::Result<SweepRun> {
    let config = hil_runtime::run_config::RunConfig::load(config_file)?;
    spec.criterion
        .validate()
        .map_err(|e| anyhow::anyhow!("stability criterion: {e}"))?;
    let name = config.display_name();
    let prepared =
        Prepared::new(config).map_err(|e| anyhow::anyhow!("{}: {}: {}", config_file.display(), e.field, e.message))?;
    let linear = prepared.linear_model().is_some();
    let (points, combos) = work(spec, prepared.plant().k_n_per_m);
    let (total_points, total_edges) = (points.len(), combos.len());
    let points: Vec<(usize, Point)> = points.into_iter().enumerate().filter(|(i, _)| select(*i)).collect();
    let combos: Vec<(usize, Point)> = combos
        .into_iter()
        .enumerate()
        .filter(|(j, _)| select(total_points + j))
        .collect();
    let evaluated = par_map(&points, "sweep", progress, |(i, p)| {
        evaluate(&prepared, p, spec).map(|e| (*i, e))
    });
    let points = evaluated.into_iter().collect::<anyhow::Result<Vec<_>>>()?;
    let edges = match &spec.edges {
        None => Vec::new(),
        Some(scan) => {
            let ranges = par_map(&combos, "edges", progress, |(_, p)| {
                k_ranges(
                    &prepared,
                    p,
                    &spec.criterion,
                    spec.l_within_s,
                    scan,
                    spec.simulated_stability_for_linear,
                )
            });
            combos
                .iter()
                .zip(ranges)
                .map(|((j, c), r)| {
                    (
                        *j,
                        SweepEdges {
                            m1_kg: c.m1_kg,
                            m2_kg: c.m2_kg,
                            noise: c.noise,
                            seed: c.seed,
                            stable: r.stable,
                            stable_by: if linear { "eigenvalues" } else { "converging" }.into(),
                            stable_simulated: r.stable_simulated,
                            l_settles: r.l_settles,
                        },
                    )
                })
                .collect()
        }
    };
    Ok(SweepRun {
        config_file: config_file.display().to_string(),
        name,
        linear,
        spec: spec.clone(),
        total_points,
        total_edges,
        points,
        edges,
    })
}

/// Runs a sweep of `config_file`.
pub fn run(config_file: &Path, spec: &SweepSpec, progress: bool) -> anyhow::Result<SweepResult> {
    let run = run_items(config_file, spec, |_| true, progress)?;
    Ok(SweepResult {
        config_file: run.config_file,
        name: run.name,
        linear: run.linear,
        spec: run.spec,
        points: run.points.into_iter().map(|(_, p)| p).collect(),
        edges: run.edges.into_iter().map(|(_, e)| e).collect(),
    })
}

/// The summary line of an edge search.
pub fn edge_line(e: &SweepEdges) -> String {
    format!(
        "m1 = {}, m2 = {}, noise {}, seed {}: stable k in {} ({}); |L| settles for k in {}",
        e.m1_kg,
        e.m2_kg,
        if e.noise { "on" } else { "off" },
        e.seed,
        super::compare::intervals_text(&e.stable),
        e.stable_by,
        super::compare::intervals_text(&e.l_settles)
    )
}

/// One grid point's output: its JSON (pretty, as in `sweep.json`'s `points`) and its CSV
/// row, and its verdicts for the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPiece {
    /// Number of the point in grid order.
    pub index: usize,
    /// Pretty JSON of the [`SweepPoint`].
    pub json: String,
    /// Its `sweep.csv` row.
    pub csv: String,
    /// [`SweepPoint::stable`].
    pub stable: bool,
    /// [`SweepPoint::l_settles`].
    pub l_settles: bool,
}

/// One edge search's output: its JSON (as in `sweep.json`'s `edges`) and summary line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgePiece {
    /// Number of the search among the edge searches.
    pub index: usize,
    /// Pretty JSON of the [`SweepEdges`].
    pub json: String,
    /// [`edge_line`].
    pub line: String,
}

/// A sweep's output files as pieces: `sweep.json` and `sweep.csv` are assembled from them,
/// for an unsharded run from all its points, for a merge from the points of every shard
/// (a shard file holds its own pieces), so the two are the same bytes
/// ([`super::shard`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPieces {
    /// The config file as given.
    pub config_file: String,
    /// Its display name.
    pub name: String,
    /// Whether the controller is linear.
    pub linear: bool,
    /// Pretty JSON of the [`SweepSpec`].
    pub spec_json: String,
    /// `spec.l_within_s` (for the summary).
    pub l_within_s: f64,
    /// Grid points of the whole sweep.
    pub total_points: usize,
    /// Edge searches of the whole sweep.
    pub total_edges: usize,
    /// The header of `sweep.csv`.
    pub csv_header: String,
    /// The points held, in grid order.
    pub points: Vec<PointPiece>,
    /// The edge searches held, in order.
    pub edges: Vec<EdgePiece>,
}

impl SweepPieces {
    /// The pieces of the items of `run`.
    pub fn of(run: &SweepRun) -> anyhow::Result<Self> {
        let points = run
            .points
            .iter()
            .map(|(index, p)| {
                Ok(PointPiece {
                    index: *index,
                    json: super::shard::pretty::value(p)?,
                    csv: super::shard::csv_record(&csv_row(p))?,
                    stable: p.stable,
                    l_settles: p.l_settles,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let edges = run
            .edges
            .iter()
            .map(|(index, e)| {
                Ok(EdgePiece {
                    index: *index,
                    json: super::shard::pretty::value(e)?,
                    line: edge_line(e),
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            config_file: run.config_file.clone(),
            name: run.name.clone(),
            linear: run.linear,
            spec_json: super::shard::pretty::value(&run.spec)?,
            l_within_s: run.spec.l_within_s,
            total_points: run.total_points,
            total_edges: run.total_edges,
            csv_header: super::shard::csv_header::<CsvRow>()?,
            points,
            edges,
        })
    }

    /// The pieces of a whole (unsharded) sweep.
    pub fn of_result(result: &SweepResult) -> anyhow::Result<Self> {
        Self::of(&SweepRun {
            config_file: result.config_file.clone(),
            name: result.name.clone(),
            linear: result.linear,
            spec: result.spec.clone(),
            total_points: result.points.len(),
            total_edges: result.edges.len(),
            points: result.points.iter().cloned().enumerate().collect(),
            edges: result.edges.iter().cloned().enumerate().collect(),
        })
    }

    fn head_fields(&self) -> anyhow::Result<Vec<(&'static str, String)>> {
        use super::shard::pretty::value;
        Ok(vec![
            ("config_file", value(&self.config_file)?),
            ("name", value(&self.name)?),
            ("linear", value(&self.linear)?),
            ("spec", self.spec_json.clone()),
        ])
    }

    /// The head of `sweep.json` (everything but the points and edges) as JSON text: what
    /// every shard of a sweep has in common.
    pub fn head_text(&self) -> anyhow::Result<String> {
        Ok(super::shard::pretty::object(&self.head_fields()?)?)
    }

    /// The work items held, numbered as in [`SweepRun`].
    pub fn items(&self) -> Vec<usize> {
        self.points
            .iter()
            .map(|p| p.index)
            .chain(self.edges.iter().map(|e| self.total_points + e.index))
            .collect()
    }

    /// Checks that the pieces can be those of a sweep (for a shard file read back).
    pub fn check(&self, path: &Path) -> anyhow::Result<()> {
        let p = path.display();
        if self.edges.iter().any(|e| e.index >= self.total_edges) {
            anyhow::bail!(
                "{p}: malformed shard file: an edge search numbered beyond its {} searches",
                self.total_edges
            );
        }
        if self.points.iter().any(|x| !x.csv.ends_with('\n')) || !self.csv_header.ends_with('\n') {
            anyhow::bail!("{p}: malformed shard file: a CSV row that is not one line");
        }
        Ok(())
    }

    /// The pieces of every shard of one sweep, as one (shard order does not matter: items are
    /// put back in their order). The shards must be those of one job ([`super::shard::collect`]).
    pub fn merge(parts: Vec<Self>) -> anyhow::Result<Self> {
        let mut parts = parts.into_iter();
        let Some(mut all) = parts.next() else {
            anyhow::bail!("merge: no shards");
        };
        for p in parts {
            all.points.extend(p.points);
            all.edges.extend(p.edges);
        }
        all.points.sort_by_key(|p| p.index);
        all.edges.sort_by_key(|e| e.index);
        let complete = all.points.iter().map(|p| p.index).eq(0..all.total_points)
            && all.edges.iter().map(|e| e.index).eq(0..all.total_edges);
        if !complete {
            anyhow::bail!(
                "merge: the shards do not hold each of the {} points and {} edge searches once",
                all.total_points,
                all.total_edges
            );
        }
        Ok(all)
    }

    /// `sweep.json`.
    pub fn json(&self) -> anyhow::Result<String> {
        use super::shard::pretty::{array, object};
        let points: Vec<&str> = self.points.iter().map(|p| p.json.as_str()).collect();
        let edges: Vec<&str> = self.edges.iter().map(|e| e.json.as_str()).collect();
        let mut fields = self.head_fields()?;
        fields.push(("points", array(&points)));
        fields.push(("edges", array(&edges)));
        Ok(object(&fields)? + "\n")
    }

    /// `sweep.csv`.
    pub fn csv(&self) -> String {
        super::shard::csv_text(&self.csv_header, self.points.iter().map(|p| p.csv.as_str()))
    }

    /// Writes `out/sweep.csv` and `out/sweep.json`; returns their paths.
    pub fn write(&self, out: &Path) -> anyhow::Result<(PathBuf, PathBuf)> {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let csv_path = out.join("sweep.csv");
        std::fs::write(&csv_path, self.csv()).with_context(|| format!("writing {}", csv_path.display()))?;
        let json_path = out.join("sweep.json");
        std::fs::write(&json_path, self.json()?).with_context(|| format!("writing {}", json_path.display()))?;
        Ok((csv_path, json_path))
    }

    /// Grid points held, stable ones, ones whose |L| settles.
    pub fn counts(&self) -> (usize, usize, usize) {
        (
            self.points.len(),
            self.points.iter().filter(|p| p.stable).count(),
            self.points.iter().filter(|p| p.l_settles).count(),
        )
    }
}

/// One CSV row of a sweep point (flat; empty cells for what does not apply).
#[derive(Debug, Default, Serialize)]
struct CsvRow<'a> {
    k_n_per_m: f64,
    m1_kg: f64,
    m2_kg: f64,
    scenario: &'a str,
    noise: bool,
    seed: u64,
    t_y_status: &'static str,
    t_y_s: Option<f64>,
    t_l_status: &'static str,
    t_l_s: Option<f64>,
    y_max_m: f64,
    y_abs_max_m: f64,
    u_abs_max_n: f64,
    effort_abs_n_s: f64,
    effort_signed_n_s: f64,
    overshoot_percent: Option<f64>,
    diverged_at_s: Option<f64>,
    l_settles: bool,
    spectral_radius: Option<f64>,
    eigen_stable: Option<bool>,
    growth_rate_per_s: Option<f64>,
    bounded: Option<bool>,
    bounded_reason: Option<&'static str>,
    growth_ratio: Option<f64>,
    stable: bool,
}

/// `settled`, `above_horizon` or `unstable`.
pub fn settling_status(s: &Settling) -> &'static str {
    match s {
        Settling::Settled { .. } => "settled",
        Settling::AboveHorizon { .. } => "above_horizon",
        Settling::Unstable => "unstable",
    }
}

fn reason_name(r: super::criterion::Boundedness) -> &'static str {
    use super::criterion::Boundedness::*;
    match r {
        Settled => "settled",
        Decaying => "decaying",
        NotGrowing => "not_growing",
        Growing => "growing",
        Diverged => "diverged",
    }
}

/// Writes the points as CSV.
pub fn write_csv(result: &SweepResult, mut out: impl std::io::Write) -> anyhow::Result<()> {
    out.write_all(SweepPieces::of_result(result)?.csv().as_bytes())?;
    out.flush()?;
    Ok(())
}

fn csv_row(p: &SweepPoint) -> CsvRow<'static> {
    let m = &p.metrics;
    let scenario = match p.point.scenario {
        ScenarioChoice::Config => "config",
        ScenarioChoice::Impulse => "impulse",
        ScenarioChoice::Step => "step",
    };
    CsvRow {
        k_n_per_m: p.point.k_n_per_m,
        m1_kg: p.point.m1_kg,
        m2_kg: p.point.m2_kg,
        scenario,
        noise: p.point.noise,
        seed: p.point.seed,
        t_y_status: settling_status(&m.t_y),
        t_y_s: m.t_y.time_s(),
        t_l_status: settling_status(&m.t_l),
        t_l_s: m.t_l.time_s(),
        y_max_m: m.y_max_m,
        y_abs_max_m: m.y_abs_max_m,
        u_abs_max_n: m.u_abs_max_n,
        effort_abs_n_s: m.effort_abs_n_s,
        effort_signed_n_s: m.effort_signed_n_s,
        overshoot_percent: m.overshoot_percent,
        diverged_at_s: m.diverged_at_s,
        l_settles: p.l_settles,
        spectral_radius: p.eigen.map(|e| e.spectral_radius),
        eigen_stable: p.eigen.map(|e| e.stable),
        growth_rate_per_s: p.eigen.map(|e| e.growth_rate_per_s),
        bounded: p.bounded.as_ref().map(|b| b.bounded),
        bounded_reason: p.bounded.as_ref().map(|b| reason_name(b.reason)),
        growth_ratio: p.bounded.as_ref().map(|b| b.growth_ratio),
        stable: p.stable,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduction::shard::Shard;

    fn config(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
    }

    fn small_sweep() -> SweepResult {
        let path = config("scenario1_ly.toml");
        let c = hil_runtime::run_config::RunConfig::load(&path).expect("config");
        let mut spec = SweepSpec::at(&c, c.plant.benchmark().expect("a benchmark config"));
        spec.k = Axis::List { values: vec![0.2, 1.0] };
        spec.m2 = Axis::List { values: vec![1.0, 1.2] };
        spec.edges = Some(EdgeScan {
            k_low: 2.0,
            k_high: 4.0,
            points: 2,
            ..EdgeScan::default()
        });
        let mut result = run(&path, &spec, false).expect("sweep");
        // Numbers JSON cannot hold (written as null) and CSV writes as NaN, inf.
        result.points[0].metrics.y_max_m = f64::NAN;
        result.points[1].metrics.u_abs_max_n = f64::INFINITY;
        result
    }

    /// What `testbench sweep` wrote before the output was assembled from pieces.
    fn csv_by_writer(result: &SweepResult) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        for p in &result.points {
            w.serialize(csv_row(p)).expect("csv");
        }
        String::from_utf8(w.into_inner().expect("csv")).expect("utf-8")
    }

    #[test]
    fn pieces_assemble_to_the_files_of_a_whole_sweep_and_shards_merge_back() {
        let result = small_sweep();
        let whole = SweepPieces::of_result(&result).expect("pieces");
        assert_eq!(
            whole.json().expect("json"),
            serde_json::to_string_pretty(&result).expect("json") + "\n"
        );
        assert_eq!(whole.csv(), csv_by_writer(&result));
        assert_eq!(whole.items(), (0..6).collect::<Vec<_>>());

        // Three shards of it, as `--shard I/3` would hold them, merged in any order.
        let part = |index: usize| {
            let s = Shard { index, count: 3 };
            let mut p = whole.clone();
            p.points.retain(|x| s.holds(x.index));
            p.edges.retain(|e| s.holds(whole.total_points + e.index));
            p
        };
        assert_eq!(part(1).items(), vec![0, 3]);
        assert_eq!(part(2).items(), vec![1, 4]);
        assert_eq!(part(3).items(), vec![2, 5]);
        let merged = SweepPieces::merge(vec![part(3), part(1), part(2)]).expect("merge");
        assert_eq!(merged, whole);
        assert!(SweepPieces::merge(vec![part(1), part(2)]).is_err());
        assert!(SweepPieces::merge(vec![part(1), part(1), part(2), part(3)]).is_err());
    }

    /// The L-settling and the converging search of a noisy LQG loop refine the same cells:
    /// each refined point is simulated once, for both verdicts. Left to the two searches side
    /// by side, the L search judged such points first and the converging search ran them
    /// again.
    #[test]
    fn refined_points_both_searches_need_are_simulated_once() {
        let c = hil_runtime::run_config::RunConfig::load(&config("scenario1_lqg.toml")).expect("config");
        let prepared = Prepared::new(c).expect("builds");
        let scan = EdgeScan {
            k_low: 0.1,
            k_high: 100.0,
            points: 7,
            ..EdgeScan::default()
        };
        let (ranges, stats) = k_ranges_with_stats(
            &prepared,
            &Point::of(&prepared),
            &BoundedCriterion::default(),
            15.0,
            &scan,
            true,
        );
        // Not vacuous: both searches found an edge inside the scan, so both refined cells.
        let inner = |v: &[StableInterval]| v.iter().any(|i| !(i.low_is_scan_bound && i.high_is_scan_bound));
        assert!(inner(&ranges.l_settles), "{:?}", ranges.l_settles);
        assert!(
            ranges.stable_simulated.as_deref().is_some_and(inner),
            "{:?}",
            ranges.stable_simulated
        );
        assert!(stats.runs > 2 * scan.points as u64, "{stats:?}");
        assert_eq!(stats.repeated, 0, "{stats:?}");
    }
}
