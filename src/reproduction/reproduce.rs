//! `testbench reproduce`: every experiment of the paper's section V, for every controller,
//! in one command, with the measured numbers beside the published ones.
//!
//! Experiments (each a list of independent jobs run on all cores):
//! - Figure 10 ranges: for every controller the stable k-range (eigenvalues for linear
//!   loops, the bounded-states criterion for QRC; linear loops are also judged by the
//!   criterion, as a check of it) and the k-range in which `|L| <= 0.05` after 15 s,
//!   scanned over [0.01, 1000] and bisected;
//! - the Scenario 1 table at k = 0.5, 1, 2;
//! - the response families of Figures 5 to 9 (the paper's k, m1, m2 values and pairings);
//! - the qualitative claims of section V, each decided from these measurements.
//!
//! Every simulated point whose metrics are reported is listed in results.json with its
//! config and overrides, so that it can be rerun with `ClosedLoop` (`tests/reproduce_*.rs`).

use super::compare::{self, RangeComparison};
use super::criterion::BoundedCriterion;
use super::montecarlo::{self, Estimate, MonteCarloSpec};
use super::parallel::par_map;
use super::runner::{Point, Prepared, RunOptions, Trace};
use super::sweep::{self, EdgeScan};
use crate::paper_check::{Published, PublishedImpulse, PublishedRange};
use crate::stability::StableInterval;
use hil_runtime::run_config::RunConfig;
use plant_rt::metrics::Metrics;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How a controller gets the plant state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// Measured (noisy) full state.
    FullState,
    /// Measured output y only (a transfer-function compensator).
    Output,
    /// Output feedback through a plain Kalman filter.
    OutputKalman,
    /// Output feedback through the PFI Kalman filter of eq. (10).
    OutputPfiKalman,
}

impl Feedback {
    /// The label used in docs/paper-results.toml.
    pub fn published_name(self) -> &'static str {
        match self {
            Feedback::FullState => "full_state",
            Feedback::Output => "output",
            Feedback::OutputKalman => "output_kalman",
            Feedback::OutputPfiKalman => "output_pfi_kalman",
        }
    }

    /// A short human label.
    pub fn label(self) -> &'static str {
        match self {
            Feedback::FullState => "full state",
            Feedback::Output => "output",
            Feedback::OutputKalman => "output, Kalman",
            Feedback::OutputPfiKalman => "output, PFI Kalman",
        }
    }
}

/// One controller of the reproduction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerSpec {
    /// Key used in results.json.
    pub key: &'static str,
    /// Label used in the report and the figures.
    pub label: &'static str,
    /// Feedback configuration.
    pub feedback: Feedback,
    /// Scenario 1 config, relative to the configs folder.
    pub scenario1: &'static str,
    /// Scenario 4 config, relative to the configs folder.
    pub scenario4: &'static str,
    /// Controller name in docs/paper-results.toml.
    pub published: &'static str,
}

const fn spec(
    key: &'static str,
    label: &'static str,
    feedback: Feedback,
    scenario1: &'static str,
    scenario4: &'static str,
    published: &'static str,
) -> ControllerSpec {
    ControllerSpec {
        key,
        label,
        feedback,
        scenario1,
        scenario4,
        published,
    }
}

/// Every controller of section V (and Ly's and a PID for reference).
pub const CONTROLLERS: [ControllerSpec; 16] = [
    spec(
        "ly",
        "Ly (5)",
        Feedback::Output,
        "scenario1_ly.toml",
        "scenario4_ly.toml",
        "ly",
    ),
    spec(
        "comp1",
        "Comp1 (6), corrected",
        Feedback::Output,
        "scenario1_comp1.toml",
        "scenario4_comp1.toml",
        "comp1",
    ),
    spec(
        "comp3",
        "Comp3 (7)",
        Feedback::Output,
        "scenario1_comp3.toml",
        "scenario4_comp3.toml",
        "comp3",
    ),
    spec(
        "lqr",
        "LQR",
        Feedback::FullState,
        "scenario1_lqr.toml",
        "scenario4_lqr.toml",
        "lqr",
    ),
    spec(
        "lqg",
        "LQG, Kalman",
        Feedback::OutputKalman,
        "scenario1_lqg.toml",
        "scenario4_lqg.toml",
        "lqg",
    ),
    spec(
        "lqg_pfi",
        "LQG, PFI Kalman",
        Feedback::OutputPfiKalman,
        "scenario1_lqg_pfi.toml",
        "scenario4_lqg_pfi.toml",
        "lqg",
    ),
    spec(
        "lqg_pfi_printed_filter",
        "LQG, PFI Kalman (variant: K_I = -20, K_F = -0.1)",
        Feedback::OutputPfiKalman,
        "scenario1_lqg_pfi_printed_filter.toml",
        "scenario4_lqg_pfi_printed_filter.toml",
        "lqg",
    ),
    spec(
        "pid",
        "PID",
        Feedback::Output,
        "scenario1_pid.toml",
        "scenario4_pid.toml",
        "pid",
    ),
    spec(
        "stability_fsfb",
        "Stability behavior, FSFB",
        Feedback::FullState,
        "scenario1_qrc_stability_fsfb.toml",
        "scenario4_qrc_stability_fsfb.toml",
        "stability_behavior_only",
    ),
    spec(
        "stability_pfi",
        "Stability behavior, PFI",
        Feedback::OutputPfiKalman,
        "scenario1_qrc_stability_pfi.toml",
        "scenario4_qrc_stability_pfi.toml",
        "stability_behavior_only",
    ),
    spec(
        "qrc_a_fsfb",
        "QRC A, FSFB",
        Feedback::FullState,
        "scenario1_qrc_a_fsfb.toml",
        "scenario4_qrc_a_fsfb.toml",
        "qrc_a",
    ),
    spec(
        "qrc_a_pfi",
        "QRC A, PFI",
        Feedback::OutputPfiKalman,
        "scenario1_qrc_a_pfi.toml",
        "scenario4_qrc_a_pfi.toml",
        "qrc_a",
    ),
    spec(
        "qrc_a_kalman",
        "QRC A, Kalman",
        Feedback::OutputKalman,
        "scenario1_qrc_a_kalman.toml",
        "scenario4_qrc_a_kalman.toml",
        "qrc_a",
    ),
    spec(
        "qrc_b_fsfb",
        "QRC B, FSFB",
        Feedback::FullState,
        "scenario1_qrc_b_fsfb.toml",
        "scenario4_qrc_b_fsfb.toml",
        "qrc_b",
    ),
    spec(
        "qrc_b_pfi",
        "QRC B, PFI",
        Feedback::OutputPfiKalman,
        "scenario1_qrc_b_pfi.toml",
        "scenario4_qrc_b_pfi.toml",
        "qrc_b",
    ),
    spec(
        "qrc_b_kalman",
        "QRC B, Kalman",
        Feedback::OutputKalman,
        "scenario1_qrc_b_kalman.toml",
        "scenario4_qrc_b_kalman.toml",
        "qrc_b",
    ),
];

/// The k values of the paper's table.
pub const TABLE_K: [f64; 3] = [0.5, 1.0, 2.0];

/// Which plant parameter a family varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Varied {
    /// Spring constant.
    K,
    /// Mass m1.
    M1,
    /// Mass m2.
    M2,
}

impl Varied {
    /// Short name with unit.
    pub fn label(self) -> &'static str {
        match self {
            Varied::K => "k",
            Varied::M1 => "m1",
            Varied::M2 => "m2",
        }
    }
}

/// A family of responses: two (or more) controllers, one parameter varied.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilySpec {
    /// Figure and panel group, e.g. `fig8b`.
    pub id: &'static str,
    /// Paper figure number.
    pub figure: u32,
    /// What the paper's figure shows.
    pub caption: &'static str,
    /// Controller keys, first drawn black, second orange.
    pub controllers: Vec<&'static str>,
    /// Scenario 4 (step) instead of Scenario 1.
    pub step: bool,
    /// The varied parameter.
    pub varied: Varied,
    /// Its values.
    pub values: Vec<f64>,
}

fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step + 1e-9).floor() as usize;
    (0..=n)
        .map(|i| ((from + step * i as f64) * 1e6).round() / 1e6)
        .collect()
}

/// The families of Figures 5 to 9, with the paper's values.
pub fn families(quick: bool) -> Vec<FamilySpec> {
    let thin = |v: Vec<f64>| {
        if quick { vec![v[0], v[v.len() - 1]] } else { v }
    };
    vec![
        FamilySpec {
            id: "fig5",
            figure: 5,
            caption: "Stability behavior alone, FSFB (black) and PFI Kalman (orange): spring length L and actuator output u after a unit impulse on m2, k = 0.5 to 3.0 in steps of 0.5",
            controllers: vec!["stability_fsfb", "stability_pfi"],
            step: false,
            varied: Varied::K,
            values: thin(steps(0.5, 3.0, 0.5)),
        },
        FamilySpec {
            id: "fig6",
            figure: 6,
            caption: "QRC A (black) and QRC B (orange), PFI Kalman: y and L after a unit impulse on m2, k = 0.6 to 2.0 in steps of 0.4",
            controllers: vec!["qrc_a_pfi", "qrc_b_pfi"],
            step: false,
            varied: Varied::K,
            values: thin(steps(0.6, 2.0, 0.4)),
        },
        FamilySpec {
            id: "fig7",
            figure: 7,
            caption: "QRC B, FSFB (black) and LQR (orange): y, L, u for k = 1, 2, 3, 4 and the cumulative |u| for k = 0.5 to 4.5 in steps of 0.5, unit impulse on m2",
            controllers: vec!["qrc_b_fsfb", "lqr"],
            step: false,
            varied: Varied::K,
            values: thin(steps(0.5, 4.5, 0.5)),
        },
        FamilySpec {
            id: "fig8a",
            figure: 8,
            caption: "QRC B, PFI Kalman (black) and Comp1 (orange): y after a unit impulse on m2, k = 0.6 to 2.0 in steps of 0.2",
            controllers: vec!["qrc_b_pfi", "comp1"],
            step: false,
            varied: Varied::K,
            values: thin(steps(0.6, 2.0, 0.2)),
        },
        FamilySpec {
            id: "fig8b",
            figure: 8,
            caption: "QRC B, PFI Kalman (black) and Comp1 (orange): y after a unit impulse on m2, m1 = 0.6 to 2.0 in steps of 0.2",
            controllers: vec!["qrc_b_pfi", "comp1"],
            step: false,
            varied: Varied::M1,
            values: thin(steps(0.6, 2.0, 0.2)),
        },
        FamilySpec {
            id: "fig8c",
            figure: 8,
            caption: "QRC B, PFI Kalman (black) and Comp1 (orange): y after a unit impulse on m2, m2 = 0.8 to 2.0 in steps of 0.2",
            controllers: vec!["qrc_b_pfi", "comp1"],
            step: false,
            varied: Varied::M2,
            values: thin(steps(0.8, 2.0, 0.2)),
        },
        FamilySpec {
            id: "fig8d",
            figure: 8,
            caption: "QRC B, PFI Kalman (black) and Comp1 (orange): tracking of a unit step (Scenario 4, |u| <= 1), k = 0.6 to 2.0 in steps of 0.2",
            controllers: vec!["qrc_b_pfi", "comp1"],
            step: true,
            varied: Varied::K,
            values: thin(steps(0.6, 2.0, 0.2)),
        },
        FamilySpec {
            id: "fig9",
            figure: 9,
            caption: "Nominal plant (m1 = m2 = k = 1): y and L after a unit impulse on m2 for QRC A, QRC B (PFI Kalman), Comp1 and Comp3",
            controllers: vec!["qrc_a_pfi", "qrc_b_pfi", "comp1", "comp3"],
            step: false,
            varied: Varied::K,
            values: vec![1.0],
        },
    ]
}

/// Options of a reproduction.
#[derive(Debug, Clone)]
pub struct ReproduceOptions {
    /// Folder of the run configs.
    pub configs_dir: PathBuf,
    /// The published figures (docs/paper-results.toml).
    pub published: PathBuf,
    /// Only these controller keys (all when empty).
    pub only: Vec<String>,
    /// Compute the Figure 10 ranges.
    pub ranges: bool,
    /// Two values per family instead of the paper's full families (for tests).
    pub quick: bool,
    /// The k scan of the ranges.
    pub scan: EdgeScan,
    /// The bounded-states criterion.
    pub criterion: BoundedCriterion,
    /// Record every n-th controller sample for the figures.
    pub trace_every: u64,
    /// Show progress bars.
    pub progress: bool,
    /// The stochastic-robustness section (`None`: left out).
    pub montecarlo: Option<MonteCarloSpec>,
    /// Noise seeds (1..=N) of every table entry with a published value; its verdicts are
    /// judged against their spread, with the noiseless run beside it.
    pub seeds: u64,
}

/// Seeds of every published table entry by default.
pub const TABLE_SEEDS: u64 = 20;

/// Samples of the Monte Carlo section by default: 40 per controller fit the 30 s budget of
/// the whole reproduction on two cores (a fuzzy sample is a 120 s run for the criterion).
pub const MONTECARLO_SAMPLES: usize = 40;

/// Seed of the Monte Carlo section's draws by default (the committed results').
pub const MONTECARLO_SEED: u64 = 1;

impl ReproduceOptions {
    /// The full reproduction from `configs_dir` and `published`.
    pub fn new(configs_dir: impl Into<PathBuf>, published: impl Into<PathBuf>) -> Self {
        Self {
            configs_dir: configs_dir.into(),
            published: published.into(),
            only: Vec::new(),
            ranges: true,
            quick: false,
            scan: EdgeScan::default(),
            criterion: BoundedCriterion::default(),
            trace_every: 50,
            progress: false,
            montecarlo: Some(MonteCarloSpec::reproduction(MONTECARLO_SAMPLES, MONTECARLO_SEED)),
            seeds: TABLE_SEEDS,
        }
    }
}

/// A simulated point whose metrics are reported.
#[derive(Debug, Clone, Serialize)]
pub struct PointRecord {
    /// Controller key.
    pub controller: String,
    /// Config file, relative to the configs folder.
    pub config: String,
    /// The overrides.
    pub point: Point,
    /// The metrics (over the config's duration).
    pub metrics: Metrics,
    /// Where it is used: `table`, or a family id.
    pub used_in: String,
    /// The decimated trace for the figures.
    #[serde(skip)]
    pub trace: Option<Trace>,
}

/// Published ranges of one kind beside the measured ones.
#[derive(Debug, Clone, Serialize)]
pub struct RangeResult {
    /// Measured intervals.
    pub measured: Vec<StableInterval>,
    /// How they were judged.
    pub judged_by: String,
    /// The published `[k_min, k_max]`, if any.
    pub published: Option<[f64; 2]>,
    /// The comparison, if published.
    pub comparison: Option<RangeComparison>,
}

/// One controller's Figure 10 ranges.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRanges {
    /// Controller key.
    pub controller: String,
    /// The actuator of its Scenario 1 config, e.g. `40/(s+40)` or `ideal`.
    pub actuator: String,
    /// Stable range.
    pub stable: RangeResult,
    /// For linear loops: the stable range by the bounded-states criterion (a check of it).
    pub stable_simulated: Option<RangeResult>,
    /// `|L| <= 0.05` after 15 s.
    pub l_settles: RangeResult,
    /// The simulated stable intervals without measurement noise (published simulated ranges).
    pub stable_noiseless: Option<Vec<StableInterval>>,
    /// The `|L| <= 0.05` after 15 s intervals without measurement noise (published ranges).
    pub l_settles_noiseless: Option<Vec<StableInterval>>,
}

/// One cell group of the Scenario 1 table.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Controller key.
    pub controller: String,
    /// k.
    pub k: f64,
    /// Measured.
    pub metrics: Metrics,
    /// Published.
    pub published: Option<PublishedCells>,
    /// Verdicts of t_y, t_L, y_max, Σ|u|15 (empty string: not published): against the
    /// seeds' spread when there are seeds, else against this one run.
    pub verdicts: [String; 4],
    /// The spread over the noise seeds (entries with a published value).
    pub seeds: Option<TableSpread>,
    /// The same entry without measurement noise.
    pub noiseless: Option<Metrics>,
}

/// The spread of a table entry's metrics over N noise seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TableSpread {
    /// Seeds 1..=n.
    pub n: u64,
    /// Settling time of y.
    pub t_y: compare::Spread,
    /// Settling time of L.
    pub t_l: compare::Spread,
    /// Peak of y.
    pub y_max: compare::Spread,
    /// Integral of |u| over 15 s.
    pub effort: compare::Spread,
}

impl TableSpread {
    /// The spread of `runs` (one per seed).
    pub fn of(runs: &[&Metrics]) -> Self {
        let stable = |m: &Metrics| !matches!(m.t_y, plant_rt::metrics::Settling::Unstable);
        Self {
            n: runs.len() as u64,
            t_y: compare::Spread::of_settling(&runs.iter().map(|m| m.t_y).collect::<Vec<_>>()),
            t_l: compare::Spread::of_settling(&runs.iter().map(|m| m.t_l).collect::<Vec<_>>()),
            y_max: compare::Spread::of_values(&runs.iter().map(|m| stable(m).then_some(m.y_max_m)).collect::<Vec<_>>()),
            effort: compare::Spread::of_values(
                &runs
                    .iter()
                    .map(|m| stable(m).then_some(m.effort_abs_n_s))
                    .collect::<Vec<_>>(),
            ),
        }
    }
}

/// The published cells of one table entry (from docs/paper-results.toml).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedCells {
    /// Settling time of y, s.
    pub t_y: Option<f64>,
    /// `above` if printed as `>t_y`.
    pub t_y_censored: Option<String>,
    /// Settling time of L, s.
    pub t_l: Option<f64>,
    /// `above` if printed as `>t_L`.
    pub t_l_censored: Option<String>,
    /// Peak of y, m.
    pub y_max: Option<f64>,
    /// Total actuator output over 15 s, N s.
    pub u_sum: Option<f64>,
    /// Printed as infinite.
    pub unstable: bool,
    /// Footnote.
    pub note: Option<String>,
}

impl From<&PublishedImpulse> for PublishedCells {
    fn from(p: &PublishedImpulse) -> Self {
        Self {
            t_y: p.t_y,
            t_y_censored: p.t_y_censored.clone(),
            t_l: p.t_l,
            t_l_censored: p.t_l_censored.clone(),
            y_max: p.y_max,
            u_sum: p.u_sum,
            unstable: p.unstable.unwrap_or(false),
            note: p.note.clone(),
        }
    }
}

/// A qualitative claim of the paper, decided from the measurements.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// Where the paper says it.
    pub section: &'static str,
    /// What the paper says.
    pub statement: &'static str,
    /// The measured quantities it was decided from.
    pub measured: String,
    /// `holds`, `does not hold`, or `not evaluated` (controllers left out).
    pub verdict: &'static str,
}

/// One controller's stochastic robustness.
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarloRow {
    /// Controller key.
    pub controller: String,
    /// How instability was judged.
    pub stability_by: String,
    /// P(unstable).
    pub p_unstable: Estimate,
    /// P(t_y > limit).
    pub p_t_y_exceeds: Estimate,
    /// P(|u| > limit).
    pub p_u_exceeds: Estimate,
}

/// The stochastic-robustness section: every controller on the same drawn plants.
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarloSection {
    /// What was drawn and judged.
    pub spec: MonteCarloSpec,
    /// One row per controller.
    pub controllers: Vec<MonteCarloRow>,
}

/// Everything a reproduction measured.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    /// The command line that made it.
    pub command: String,
    /// Folder of the configs (as given).
    pub configs_dir: String,
    /// The published figures (as given).
    pub published: String,
    /// Every config used, as loaded (with its rule bases), by file name: a rerun is valid
    /// only while a config still loads to the same value.
    pub configs: BTreeMap<String, serde_json::Value>,
    /// The controllers.
    pub controllers: Vec<ControllerSpec>,
    /// The bounded-states criterion.
    pub criterion: BoundedCriterion,
    /// The k scan of the ranges.
    pub scan: EdgeScan,
    /// Noise seeds of the published table entries (1..=seeds).
    pub seeds: u64,
    /// Figure 10 ranges.
    pub ranges: Vec<ControllerRanges>,
    /// The Scenario 1 table.
    pub table: Vec<TableRow>,
    /// The families.
    pub families: Vec<FamilySpec>,
    /// The claims.
    pub claims: Vec<Claim>,
    /// The stochastic-robustness section.
    pub montecarlo: Option<MonteCarloSection>,
    /// Every reported simulated point.
    pub points: Vec<PointRecord>,
    /// Wall time of the simulations, s (not written: the committed report stays the same
    /// from run to run).
    #[serde(skip)]
    pub wall_s: f64,
    /// What each experiment cost (not written, as `wall_s`).
    #[serde(skip)]
    pub timings: Vec<Timing>,
}

impl Reproduction {
    /// The controller spec of a key.
    pub fn controller(&self, key: &str) -> Option<&ControllerSpec> {
        self.controllers.iter().find(|c| c.key == key)
    }

    /// The ranges of a key.
    pub fn ranges_of(&self, key: &str) -> Option<&ControllerRanges> {
        self.ranges.iter().find(|r| r.controller == key)
    }

    /// The table row of a key at k.
    pub fn table_row(&self, key: &str, k: f64) -> Option<&TableRow> {
        self.table
            .iter()
            .find(|r| r.controller == key && (r.k - k).abs() < 1e-9)
    }

    /// The points of a family and controller, in the family's value order.
    pub fn family_points(&self, family: &str, key: &str) -> Vec<&PointRecord> {
        self.points
            .iter()
            .filter(|p| p.used_in == family && p.controller == key)
            .collect()
    }
}

/// The published impulse row of a controller at k.
pub fn published_impulse<'a>(published: &'a Published, c: &ControllerSpec, k: f64) -> Option<&'a PublishedImpulse> {
    published.impulse.iter().find(|p| {
        p.controller == c.published
            && (p.k - k).abs() < 1e-9
            && p.feedback.as_deref().is_none_or(|f| f == c.feedback.published_name())
    })
}

/// The published range of a controller.
pub fn published_range<'a>(published: &'a Published, c: &ControllerSpec, kind: &str) -> Option<&'a PublishedRange> {
    published
        .k_range
        .iter()
        .find(|p| p.controller == c.published && p.feedback == c.feedback.published_name() && p.kind == kind)
}

enum Job<'a> {
    /// The range searches of a controller, with the config's noise (`true`) or without.
    Ranges(usize, bool),
    Sample {
        controller: usize,
        sample: &'a montecarlo::Sample,
        spec: &'a MonteCarloSpec,
    },
    Run {
        controller: usize,
        step: bool,
        point: Point,
        used_in: String,
    },
}

enum JobResult {
    Ranges(sweep::KRanges, sweep::SearchStats),
    Sample(montecarlo::SampleOutcome),
    Run(Box<super::runner::PointRun>),
}

/// What one experiment cost (for `--timings`; not written into the report).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// `ranges <controller>` or `<used_in> <controller>`.
    pub experiment: String,
    /// Jobs.
    pub jobs: u64,
    /// Simulations.
    pub runs: u64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Sum of the jobs' wall times, s (jobs of one experiment may overlap).
    pub job_wall_s: f64,
}

struct Loaded {
    spec: ControllerSpec,
    scenario1: Prepared,
    scenario4: Prepared,
}

fn load(dir: &Path, file: &str) -> anyhow::Result<Prepared> {
    let path = dir.join(file);
    let config = RunConfig::load(&path)?;
    Prepared::new(config).map_err(|e| anyhow::anyhow!("{}: {}: {}", path.display(), e.field, e.message))
}

/// Runs the reproduction.
pub fn run(options: &ReproduceOptions, command: &str) -> anyhow::Result<Reproduction> {
    options
        .criterion
        .validate()
        .map_err(|e| anyhow::anyhow!("stability criterion: {e}"))?;
    let published = Published::load(&options.published)?;
    let selected: Vec<ControllerSpec> = CONTROLLERS
        .iter()
        .filter(|c| options.only.is_empty() || options.only.iter().any(|o| o == c.key))
        .copied()
        .collect();
    if let Some(unknown) = options
        .only
        .iter()
        .find(|o| !CONTROLLERS.iter().any(|c| c.key == o.as_str()))
    {
        let keys: Vec<&str> = CONTROLLERS.iter().map(|c| c.key).collect();
        anyhow::bail!(
            "--only: unknown controller {unknown:?}; expected one of {}",
            keys.join(", ")
        );
    }
    let mut loaded = Vec::new();
    let mut configs = BTreeMap::new();
    for c in &selected {
        let s1 = load(&options.configs_dir, c.scenario1)?;
        let s4 = load(&options.configs_dir, c.scenario4)?;
        configs.insert(c.scenario1.to_string(), serde_json::to_value(&s1.config)?);
        configs.insert(c.scenario4.to_string(), serde_json::to_value(&s4.config)?);
        loaded.push(Loaded {
            spec: *c,
            scenario1: s1,
            scenario4: s4,
        });
    }
    let index = |key: &str| loaded.iter().position(|l| l.spec.key == key);
    // The fuzzy (QRC) loops' jobs are the long ones (range searches; 120 s Monte Carlo runs
    // where a linear loop needs its eigenvalues and 40 s): first, so that the cheap ones
    // fill in behind.
    let mut long_first: Vec<usize> = (0..loaded.len()).collect();
    long_first.sort_by_key(|&i| loaded[i].scenario1.linear_model().is_some());
    let samples = options.montecarlo.as_ref().map(montecarlo::draw).unwrap_or_default();
    let mut jobs = Vec::new();
    if options.ranges {
        jobs.extend(long_first.iter().map(|&i| Job::Ranges(i, true)));
        // Without noise, beside every published range that noise can move (a simulated one).
        jobs.extend(long_first.iter().filter_map(|&i| {
            let c = &loaded[i].spec;
            let l = published_range(&published, c, "L_settles_15s").is_some();
            let s = published_range(&published, c, "stable").is_some() && loaded[i].scenario1.linear_model().is_none();
            (l || s).then_some(Job::Ranges(i, false))
        }));
    }
    if let Some(spec) = &options.montecarlo {
        spec.criterion
            .validate()
            .map_err(|e| anyhow::anyhow!("Monte Carlo stability criterion: {e}"))?;
        for &i in &long_first {
            jobs.extend(samples.iter().map(|sample| Job::Sample {
                controller: i,
                sample,
                spec,
            }));
        }
    }
    for (i, l) in loaded.iter().enumerate() {
        for k in TABLE_K {
            let point = Point::of(&l.scenario1).with_k(k);
            jobs.push(Job::Run {
                controller: i,
                step: false,
                point,
                used_in: "table".into(),
            });
            if published_impulse(&published, &l.spec, k).is_some() && options.seeds > 0 {
                for seed in 1..=options.seeds {
                    jobs.push(Job::Run {
                        controller: i,
                        step: false,
                        point: Point { seed, ..point },
                        used_in: "table_seeds".into(),
                    });
                }
                jobs.push(Job::Run {
                    controller: i,
                    step: false,
                    point: Point { noise: false, ..point },
                    used_in: "table_noiseless".into(),
                });
            }
        }
    }
    let families: Vec<FamilySpec> = families(options.quick)
        .into_iter()
        .filter(|f| f.controllers.iter().any(|c| index(c).is_some()))
        .collect();
    for f in &families {
        for key in &f.controllers {
            let Some(i) = index(key) else { continue };
            let prepared = if f.step {
                &loaded[i].scenario4
            } else {
                &loaded[i].scenario1
            };
            for &v in &f.values {
                let mut point = Point::of(prepared);
                match f.varied {
                    Varied::K => point.k_n_per_m = v,
                    Varied::M1 => point.m1_kg = v,
                    Varied::M2 => point.m2_kg = v,
                }
                jobs.push(Job::Run {
                    controller: i,
                    step: f.step,
                    point,
                    used_in: f.id.into(),
                });
            }
        }
    }
    let started = std::time::Instant::now();
    let scan = options.scan;
    let criterion = options.criterion;
    let trace = RunOptions {
        trace_every: Some(options.trace_every.max(1)),
        ..Default::default()
    };
    let results = par_map(
        &jobs,
        "reproduce",
        options.progress,
        |job| -> anyhow::Result<(JobResult, f64)> {
            let job_started = std::time::Instant::now();
            let result = match job {
                Job::Ranges(i, noise) => {
                    let p = &loaded[*i].scenario1;
                    let point = Point {
                        noise: *noise && p.config.noise.enabled,
                        ..Point::of(p)
                    };
                    let (r, stats) = sweep::k_ranges_with_stats(p, &point, &criterion, 15.0, &scan, *noise);
                    JobResult::Ranges(r, stats)
                }
                Job::Sample {
                    controller,
                    sample,
                    spec,
                } => {
                    let l = &loaded[*controller];
                    let outcome = montecarlo::evaluate(&l.scenario1, sample, spec)
                        .map_err(|e| anyhow::anyhow!("{}: {e}", l.spec.key))?;
                    JobResult::Sample(outcome)
                }
                Job::Run {
                    controller,
                    step,
                    point,
                    ..
                } => {
                    let l = &loaded[*controller];
                    let p = if *step { &l.scenario4 } else { &l.scenario1 };
                    let run = p
                        .run(point, &trace)
                        .map_err(|e| anyhow::anyhow!("{}: {}: {}", l.spec.key, e.field, e.message))?;
                    JobResult::Run(Box::new(run))
                }
            };
            Ok((result, job_started.elapsed().as_secs_f64()))
        },
    );
    let wall_s = started.elapsed().as_secs_f64();
    let mut ranges_found = BTreeMap::new();
    let mut ranges_noiseless = BTreeMap::new();
    let mut points = Vec::new();
    let mut timings: Vec<Timing> = Vec::new();
    let mut time = |experiment: String, runs: u64, simulated_s: f64, wall_s: f64| match timings
        .iter_mut()
        .find(|t| t.experiment == experiment)
    {
        Some(t) => {
            t.jobs += 1;
            t.runs += runs;
            t.simulated_s += simulated_s;
            t.job_wall_s += wall_s;
        }
        None => timings.push(Timing {
            experiment,
            jobs: 1,
            runs,
            simulated_s,
            job_wall_s: wall_s,
        }),
    };
    let mut outcomes: BTreeMap<usize, Vec<montecarlo::SampleOutcome>> = BTreeMap::new();
    for (job, result) in jobs.iter().zip(results) {
        let (result, job_wall_s) = result?;
        match (job, result) {
            (Job::Sample { controller, .. }, JobResult::Sample(o)) => {
                time(
                    format!("montecarlo {}", loaded[*controller].spec.key),
                    u64::from(o.t_y.is_some()),
                    o.simulated_s,
                    job_wall_s,
                );
                outcomes.entry(*controller).or_default().push(o);
            }
            (Job::Ranges(i, noise), JobResult::Ranges(r, stats)) => {
                time(
                    format!(
                        "ranges{} {}",
                        if *noise { "" } else { " noiseless" },
                        loaded[*i].spec.key
                    ),
                    stats.runs,
                    stats.simulated_s,
                    job_wall_s,
                );
                if *noise {
                    ranges_found.insert(*i, r);
                } else {
                    ranges_noiseless.insert(*i, r);
                }
            }
            (
                Job::Run {
                    controller,
                    step,
                    point,
                    used_in,
                },
                JobResult::Run(run),
            ) => {
                let l = &loaded[*controller];
                time(
                    format!("{used_in} {}", l.spec.key),
                    1,
                    run.metrics.simulated_s,
                    job_wall_s,
                );
                points.push(PointRecord {
                    controller: l.spec.key.into(),
                    config: if *step { l.spec.scenario4 } else { l.spec.scenario1 }.into(),
                    point: *point,
                    metrics: run.metrics,
                    used_in: used_in.clone(),
                    trace: run.trace,
                });
            }
            _ => anyhow::bail!("internal error: a job returned the wrong kind of result"),
        }
    }
    let range_result = |c: &ControllerSpec, measured: Vec<StableInterval>, kind: &str, by: &str, nominal: f64| {
        let p = published_range(&published, c, kind);
        RangeResult {
            comparison: p.map(|p| compare::compare_range(&measured, p.k_min, p.k_max, nominal, scan.k_high)),
            published: p.map(|p| [p.k_min, p.k_max]),
            measured,
            judged_by: by.into(),
        }
    };
    let mut ranges = Vec::new();
    for (i, l) in loaded.iter().enumerate() {
        let bench = l.scenario1.plant();
        let nominal = bench.k_n_per_m;
        let linear = l.scenario1.linear_model().is_some();
        let Some(found) = ranges_found.remove(&i) else {
            continue;
        };
        let (s, sim, lr) = (found.stable, found.stable_simulated, found.l_settles);
        let quiet = ranges_noiseless.remove(&i);
        let actuator = match bench.actuator.lag_bandwidth_rad_s {
            Some(w) => format!("{w}/(s+{w})"),
            None => "ideal".into(),
        };
        ranges.push(ControllerRanges {
            controller: l.spec.key.into(),
            actuator,
            stable: range_result(
                &l.spec,
                s,
                "stable",
                if linear { "eigenvalues" } else { "converging" },
                nominal,
            ),
            stable_simulated: sim.map(|r| range_result(&l.spec, r, "stable", "converging", nominal)),
            l_settles: range_result(&l.spec, lr, "L_settles_15s", "|L| <= 0.05 after 15 s", nominal),
            stable_noiseless: quiet.as_ref().filter(|_| !linear).map(|q| q.stable.clone()),
            l_settles_noiseless: quiet.map(|q| q.l_settles),
        });
    }
    let table = points
        .iter()
        .filter(|p| p.used_in == "table")
        .filter_map(|p| {
            let c = selected.iter().find(|c| c.key == p.controller)?;
            let k = p.point.k_n_per_m;
            let pubd = published_impulse(&published, c, k);
            let same = |q: &&PointRecord| q.controller == p.controller && (q.point.k_n_per_m - k).abs() < 1e-9;
            let seed_runs: Vec<&Metrics> = points
                .iter()
                .filter(|q| q.used_in == "table_seeds" && same(q))
                .map(|q| &q.metrics)
                .collect();
            let seeds = (!seed_runs.is_empty()).then(|| TableSpread::of(&seed_runs));
            let noiseless = points
                .iter()
                .find(|q| q.used_in == "table_noiseless" && same(q))
                .map(|q| q.metrics);
            let verdicts = match (pubd, &seeds) {
                (None, _) => Default::default(),
                (Some(pr), Some(sp)) => {
                    let unstable = pr.unstable.unwrap_or(false);
                    [
                        compare::spread_settling_agreement(&sp.t_y, pr.t_y, &pr.t_y_censored, unstable).to_string(),
                        if unstable {
                            String::new()
                        } else {
                            compare::spread_settling_agreement(&sp.t_l, pr.t_l, &pr.t_l_censored, false).to_string()
                        },
                        if unstable {
                            String::new()
                        } else {
                            compare::spread_value_agreement(&sp.y_max, pr.y_max).to_string()
                        },
                        if unstable {
                            String::new()
                        } else {
                            compare::spread_value_agreement(&sp.effort, pr.u_sum).to_string()
                        },
                    ]
                }
                (Some(pr), None) => {
                    let unstable = pr.unstable.unwrap_or(false);
                    let m = &p.metrics;
                    [
                        compare::settling_agreement(&m.t_y, pr.t_y, &pr.t_y_censored, unstable).to_string(),
                        if unstable {
                            String::new()
                        } else {
                            compare::settling_agreement(&m.t_l, pr.t_l, &pr.t_l_censored, false).to_string()
                        },
                        if unstable {
                            String::new()
                        } else {
                            compare::value_agreement(m.y_max_m, pr.y_max).to_string()
                        },
                        if unstable {
                            String::new()
                        } else {
                            compare::value_agreement(m.effort_abs_n_s, pr.u_sum).to_string()
                        },
                    ]
                }
            };
            Some(TableRow {
                controller: p.controller.clone(),
                k,
                metrics: p.metrics,
                published: pubd.map(PublishedCells::from),
                verdicts,
                seeds,
                noiseless,
            })
        })
        .collect();
    let montecarlo = options.montecarlo.as_ref().map(|spec| MonteCarloSection {
        spec: spec.clone(),
        controllers: outcomes
            .iter()
            .map(|(&i, o)| {
                let [p_unstable, p_t_y_exceeds, p_u_exceeds] = montecarlo::estimates(o, spec.z);
                MonteCarloRow {
                    controller: loaded[i].spec.key.into(),
                    stability_by: if loaded[i].scenario1.linear_model().is_some() {
                        "eigenvalues".into()
                    } else {
                        "converging".into()
                    },
                    p_unstable,
                    p_t_y_exceeds,
                    p_u_exceeds,
                }
            })
            .collect(),
    });
    let mut reproduction = Reproduction {
        command: command.into(),
        configs_dir: options.configs_dir.display().to_string(),
        published: options.published.display().to_string(),
        configs,
        controllers: selected,
        criterion,
        scan,
        seeds: options.seeds,
        ranges,
        table,
        families,
        claims: Vec::new(),
        montecarlo,
        points,
        wall_s,
        timings,
    };
    reproduction.claims = super::claims::evaluate(&reproduction);
    Ok(reproduction)
}

/// Writes report.md, results.json and the figures into `out`.
pub fn write(reproduction: &Reproduction, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("creating {}: {e}", out.display()))?;
    let mut written = super::plots::draw_all(reproduction, out)?;
    let json = out.join("results.json");
    std::fs::write(&json, serde_json::to_string_pretty(reproduction)? + "\n")
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", json.display()))?;
    written.push(json);
    let md = out.join("report.md");
    std::fs::write(&md, super::report::render(reproduction, out))
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", md.display()))?;
    written.push(md);
    Ok(written)
}
