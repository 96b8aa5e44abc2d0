//! The paper checked against itself: every printed linear compensator and gain is analysed
//! on the nominal plant, its stable ranges and Scenario 1 metrics are put beside the
//! published figures, and printed coefficients that cannot produce the published behaviour
//! are searched for a single explainable correction.
//!
//! Everything here is computed; `testbench paper-check` regenerates
//! `docs/linear-references.md` from it.

use crate::reproduction::compare::{
    intervals_text as intervals, published_settling, settling_agreement as agreement, value_agreement as close,
};
use crate::stability::{self, Parameter, StableInterval};
use controller_rt::ControllerConfig;
use controller_rt::config::{PidConfig, PlantState};
use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use plant_rt::PlantConfig;
use plant_rt::metrics::{Metrics, Settling};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The published figures (a copy of `shared/paper-results.toml`).
#[derive(Debug, Clone, Deserialize)]
pub struct Published {
    /// Scenario 1 metrics tables.
    pub impulse: Vec<PublishedImpulse>,
    /// Ranges of k.
    pub k_range: Vec<PublishedRange>,
}

/// One published Scenario 1 cell group.
#[derive(Debug, Clone, Deserialize)]
pub struct PublishedImpulse {
    /// Controller key.
    pub controller: String,
    /// Feedback configuration.
    pub feedback: Option<String>,
    /// Spring constant.
    pub k: f64,
    /// Settling time of y.
    pub t_y: Option<f64>,
    /// `"above"` if printed as `>t_y`.
    pub t_y_censored: Option<String>,
    /// Settling time of L.
    #[serde(rename = "t_L")]
    pub t_l: Option<f64>,
    /// `"above"` if printed as `>t_L`.
    #[serde(rename = "t_L_censored")]
    pub t_l_censored: Option<String>,
    /// Peak of y.
    pub y_max: Option<f64>,
    /// Total actuator output over 15 s.
    pub u_sum: Option<f64>,
    /// Printed as infinite.
    pub unstable: Option<bool>,
    /// Footnote.
    pub note: Option<String>,
}

/// One published k-range.
#[derive(Debug, Clone, Deserialize)]
pub struct PublishedRange {
    /// Controller key.
    pub controller: String,
    /// Feedback configuration.
    pub feedback: String,
    /// `stable` or `L_settles_15s`.
    pub kind: String,
    /// Lower edge.
    pub k_min: f64,
    /// Upper edge.
    pub k_max: f64,
}

impl Published {
    /// Loads the published figures.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.message()))
    }

    fn impulse(&self, controller: &str, k: f64) -> Option<&PublishedImpulse> {
        self.impulse
            .iter()
            .find(|p| p.controller == controller && (p.k - k).abs() < 1e-9)
    }

    fn range(&self, controller: &str, kind: &str) -> Option<&PublishedRange> {
        self.k_range
            .iter()
            .find(|p| p.controller == controller && p.kind == kind)
    }
}

/// The linear references checked, with the config each one runs from.
pub const LINEAR_REFERENCES: [(&str, &str, &str); 8] = [
    ("ly", "scenario1_ly.toml", "Ly 2nd-order compensator, eq. (5)"),
    ("comp1", "scenario1_comp1.toml", "Comp1, eq. (6), corrected"),
    (
        "comp1_printed",
        "scenario1_comp1_printed.toml",
        "Comp1, eq. (6), as printed",
    ),
    ("comp3", "scenario1_comp3.toml", "Comp3, eq. (7)"),
    ("lqr", "scenario1_lqr.toml", "LQR, gain computed (Q = C'C, R = 0.19)"),
    ("lqr_printed", "scenario1_lqr_printed.toml", "LQR, printed K_LQR"),
    (
        "lqg",
        "scenario1_lqg.toml",
        "LQG: computed LQR + Kalman (printed noise, V = 0.02^2)",
    ),
    ("pid", "scenario1_pid.toml", "PID (an example; none stabilizes)"),
];

/// The k values of the paper's table.
pub const TABLE_K: [f64; 3] = [0.5, 1.0, 2.0];

/// One controller's row of the check.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceCheck {
    /// Key (config stem without the scenario prefix).
    pub key: String,
    /// Description.
    pub title: String,
    /// Config file.
    pub config: String,
    /// Nominal spectral radius.
    pub spectral_radius: f64,
    /// Nominal closed-loop poles (continuous equivalents), slowest first.
    pub poles: Vec<[f64; 2]>,
    /// Stable ranges of k, m1, m2.
    pub ranges: Vec<(Parameter, Vec<StableInterval>)>,
    /// Interval of k where |L| <= 0.05 from 15 s on (simulated, with noise).
    pub l_settles_15s: Vec<StableInterval>,
    /// Scenario 1 metrics at the table's k values.
    pub metrics: Vec<(f64, Metrics)>,
}

fn with_k(config: &RunConfig, k: f64) -> RunConfig {
    let mut c = config.clone();
    if let Some(p) = c.plant.benchmark_mut() {
        p.k_n_per_m = k;
    }
    c
}

/// Runs a config and returns its metrics.
pub fn metrics_of(config: &RunConfig) -> anyhow::Result<Metrics> {
    let lp = ClosedLoop::new(config).map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    Ok(lp.run(|_| {}).metrics)
}

/// The k-interval(s) on which the simulated spring length settles into its band within
/// 15 s: `t_L <= 15 s` with the run's noise. Scanned on a log grid over [0.01, 1000] and
/// bisected like the stability ranges.
pub fn l_settling_range(config: &RunConfig, within_s: f64, points: usize) -> Vec<StableInterval> {
    let mut c = config.clone();
    c.run.duration_s = c.run.duration_s.max(within_s + 20.0);
    stability::stable_intervals(
        |k| {
            metrics_of(&with_k(&c, k))
                .ok()
                .and_then(|m| m.t_l.time_s())
                .is_some_and(|t| t <= within_s)
        },
        0.01,
        1000.0,
        points,
    )
}

/// Checks one linear reference.
pub fn check_reference(key: &str, title: &str, path: &Path) -> anyhow::Result<ReferenceCheck> {
    let config = RunConfig::load(path)?;
    let report = stability::analyse(&config).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut metrics = Vec::new();
    for k in TABLE_K {
        metrics.push((k, metrics_of(&with_k(&config, k))?));
    }
    let l_settles_15s = if report.ranges.first().is_some_and(|r| !r.intervals.is_empty()) {
        l_settling_range(&config, 15.0, 61)
    } else {
        Vec::new()
    };
    Ok(ReferenceCheck {
        key: key.into(),
        title: title.into(),
        config: path.display().to_string(),
        spectral_radius: report.spectral_radius,
        poles: report.poles,
        ranges: report.ranges.into_iter().map(|r| (r.parameter, r.intervals)).collect(),
        l_settles_15s,
        metrics,
    })
}

/// A candidate single-change correction of a printed controller.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// What was changed.
    pub change: String,
    /// Stable k intervals of the changed controller.
    pub k_intervals: Vec<StableInterval>,
    /// Scenario 1 metrics at k = 1 (with noise) if the nominal loop is stable.
    pub nominal: Option<Metrics>,
}

/// Every single change of one printed transfer-function coefficient (sign flip, decimal
/// point moved one place either way) and of the feedback sign, keeping those that make the
/// nominal loop stable.
pub fn transfer_function_candidates(config: &RunConfig) -> anyhow::Result<Vec<Candidate>> {
    let ControllerConfig::TransferFunction(tf) = &config.controller else {
        anyhow::bail!("not a transfer-function controller");
    };
    let spec = &tf.transfer_function;
    let (Some(gain), Some(num), Some(den)) = (spec.gain, &spec.numerator_factors, &spec.denominator_factors) else {
        anyhow::bail!("the candidate search needs the factor form (gain, numerator_factors, denominator_factors)");
    };
    let mut variants: Vec<(String, RunConfig)> = Vec::new();
    let mut push = |label: String, f: &dyn Fn(&mut controller_rt::config::TransferFunctionConfig)| {
        let mut c = config.clone();
        if let ControllerConfig::TransferFunction(t) = &mut c.controller {
            f(t);
        }
        variants.push((label, c));
    };
    let factor_label = |v: &[f64]| {
        let terms: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
        format!("[{}]", terms.join(", "))
    };
    let changes: [(&str, f64); 3] = [("sign flipped", -1.0), ("x10", 10.0), ("x0.1", 0.1)];
    for sign in [
        controller_rt::config::FeedbackSign::Plus,
        controller_rt::config::FeedbackSign::Minus,
    ] {
        let sign_label = match sign {
            controller_rt::config::FeedbackSign::Plus => "u = +T e",
            controller_rt::config::FeedbackSign::Minus => "u = -T e",
        };
        push(format!("as printed, {sign_label}"), &|t| t.sign = sign);
        for (what, factor) in changes {
            push(format!("gain {gain} {what}, {sign_label}"), &|t| {
                t.sign = sign;
                t.transfer_function.gain = Some(gain * factor);
            });
            for (i, f) in num.iter().enumerate() {
                for j in 1..f.len() {
                    push(
                        format!(
                            "numerator factor {} coefficient {} {what}, {sign_label}",
                            factor_label(f),
                            f[j]
                        ),
                        &|t| {
                            t.sign = sign;
                            if let Some(n) = &mut t.transfer_function.numerator_factors {
                                n[i][j] *= factor;
                            }
                        },
                    );
                }
            }
            for (i, f) in den.iter().enumerate() {
                for j in 1..f.len() {
                    push(
                        format!(
                            "denominator factor {} coefficient {} {what}, {sign_label}",
                            factor_label(f),
                            f[j]
                        ),
                        &|t| {
                            t.sign = sign;
                            if let Some(d) = &mut t.transfer_function.denominator_factors {
                                d[i][j] *= factor;
                            }
                        },
                    );
                }
            }
        }
    }
    evaluate_candidates(variants)
}

fn evaluate_candidates(variants: Vec<(String, RunConfig)>) -> anyhow::Result<Vec<Candidate>> {
    let mut out = Vec::new();
    for (change, c) in variants {
        let Ok(report) = stability::analyse(&c) else {
            continue;
        };
        if !report.stable {
            continue;
        }
        let k_intervals = report
            .ranges
            .into_iter()
            .next()
            .map(|r| r.intervals)
            .unwrap_or_default();
        out.push(Candidate {
            change,
            k_intervals,
            nominal: Some(metrics_of(&c)?),
        });
    }
    Ok(out)
}

/// Every reordering of a printed state-feedback gain (which state each element multiplies)
/// and every single sign flip, keeping those that make the nominal loop stable.
pub fn state_gain_candidates(config: &RunConfig) -> anyhow::Result<Vec<Candidate>> {
    let ControllerConfig::StateFeedback(sf) = &config.controller else {
        anyhow::bail!("not a state-feedback controller");
    };
    let Some(printed) = sf.gain.printed else {
        anyhow::bail!("no printed gain");
    };
    use PlantState::*;
    let states = [X1, X2, X1Dot, X2Dot];
    let names = ["x1", "x2", "x1_dot", "x2_dot"];
    let mut variants = Vec::new();
    for perm in permutations4() {
        let order = perm.map(|i| states[i]);
        let mut c = config.clone();
        if let ControllerConfig::StateFeedback(s) = &mut c.controller {
            s.gain.printed_state_order = Some(order);
        }
        let label = perm.map(|i| names[i]).join(", ");
        variants.push((format!("printed elements multiply [{label}]"), c));
    }
    for i in 0..4 {
        let mut c = config.clone();
        if let ControllerConfig::StateFeedback(s) = &mut c.controller {
            let mut g = printed;
            g[i] = -g[i];
            s.gain.printed = Some(g);
        }
        variants.push((format!("sign of element {} ({}) flipped", i + 1, printed[i]), c));
    }
    evaluate_candidates(variants)
}

fn permutations4() -> Vec<[usize; 4]> {
    let mut out = Vec::new();
    for a in 0..4 {
        for b in 0..4 {
            for c in 0..4 {
                for d in 0..4 {
                    let p = [a, b, c, d];
                    let mut seen = [false; 4];
                    p.iter().for_each(|&i| seen[i] = true);
                    if seen.iter().all(|&s| s) {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}

/// Result of the PID search.
#[derive(Debug, Clone, Serialize)]
pub struct PidSearch {
    /// Gain sets tried.
    pub samples: usize,
    /// How many made the nominal loop stable.
    pub stabilizing: usize,
    /// Smallest spectral radius found (1 is the stability edge).
    pub best_spectral_radius: f64,
    /// The gains that came closest.
    pub best: PidConfig,
    /// Whether the plant had the 40 rad/s actuator lag.
    pub with_actuator_lag: bool,
}

/// The benchmark plant of a reference config (`file` names it in the error).
fn benchmark_of(config: &RunConfig, file: &str) -> anyhow::Result<PlantConfig> {
    config
        .plant
        .require_benchmark("the paper check")
        .copied()
        .map_err(|e| anyhow::anyhow!("{file}: {}: {}", e.field, e.message))
}

/// Random search over PID gains: magnitudes log-uniform in [1e-3, 1e3] with random signs,
/// derivative filter time constant log-uniform in [1e-3, 1] s, seeded.
/// `plant` is `base`'s benchmark plant; its actuator is replaced (a 40 rad/s lag or none, no
/// saturation).
pub fn pid_search(
    base: &RunConfig,
    plant: &PlantConfig,
    samples: usize,
    seed: u64,
    with_actuator_lag: bool,
) -> PidSearch {
    let mut config = base.clone();
    let mut plant = *plant;
    plant.actuator.lag_bandwidth_rad_s = with_actuator_lag.then_some(40.0);
    plant.actuator.saturation_n = None;
    if let Some(p) = config.plant.benchmark_mut() {
        *p = plant;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let exponent = Uniform::new(-3.0f64, 3.0).ok();
    let filter_exp = Uniform::new(-3.0f64, 0.0).ok();
    let coin = Uniform::new(0.0f64, 1.0).ok();
    let mut best = f64::INFINITY;
    let mut best_cfg = PidConfig {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
        derivative_filter_s: 0.1,
        discretization: lti::Discretization::Zoh,
        output_limit_n: None,
    };
    let mut stabilizing = 0;
    let (Some(exponent), Some(filter_exp), Some(coin)) = (exponent, filter_exp, coin) else {
        return PidSearch {
            samples: 0,
            stabilizing: 0,
            best_spectral_radius: f64::NAN,
            best: best_cfg,
            with_actuator_lag,
        };
    };
    let draw = |rng: &mut ChaCha8Rng| {
        let sign = if coin.sample(rng) < 0.5 { -1.0 } else { 1.0 };
        sign * 10f64.powf(exponent.sample(rng))
    };
    for _ in 0..samples {
        let pid = PidConfig {
            kp: draw(&mut rng),
            ki: draw(&mut rng),
            kd: draw(&mut rng),
            derivative_filter_s: 10f64.powf(filter_exp.sample(&mut rng)),
            discretization: lti::Discretization::Zoh,
            output_limit_n: None,
        };
        config.controller = ControllerConfig::Pid(pid);
        let Ok(controller) = controller_rt::Controller::from_config(&config.controller, config.run.controller_period_s)
        else {
            continue;
        };
        let Some(model) = controller.linear_model() else {
            continue;
        };
        if let Some(r) = stability::spectral_radius(&config, &model, &plant) {
            if r < 1.0 {
                stabilizing += 1;
            }
            if r < best {
                best = r;
                best_cfg = pid;
            }
        }
    }
    PidSearch {
        samples,
        stabilizing,
        best_spectral_radius: best,
        best: best_cfg,
        with_actuator_lag,
    }
}

/// Everything the report shows.
#[derive(Debug, Clone, Serialize)]
pub struct PaperCheck {
    /// One row per linear reference.
    pub references: Vec<ReferenceCheck>,
    /// Single-change candidates for the printed Comp1.
    pub comp1_candidates: Vec<Candidate>,
    /// Reorderings and sign flips of the printed LQR gain.
    pub lqr_candidates: Vec<Candidate>,
    /// PID searches without and with the actuator lag.
    pub pid: Vec<PidSearch>,
    /// Marginal edges: Comp3's upper m1 edge, continuous and sampled.
    pub marginal: Vec<(String, stability::EdgeSensitivity)>,
}

/// Runs the whole check from the configs in `config_dir`.
pub fn run(config_dir: &Path, pid_samples: usize) -> anyhow::Result<PaperCheck> {
    let path = |f: &str| -> PathBuf { config_dir.join(f) };
    let mut references = Vec::new();
    for (key, file, title) in LINEAR_REFERENCES {
        references.push(check_reference(key, title, &path(file))?);
    }
    let comp1_candidates = transfer_function_candidates(&RunConfig::load(&path("scenario1_comp1_printed.toml"))?)?;
    let lqr_candidates = state_gain_candidates(&RunConfig::load(&path("scenario1_lqr_printed.toml"))?)?;
    let pid_base = RunConfig::load(&path("scenario1_pid.toml"))?;
    let pid_plant = benchmark_of(&pid_base, "scenario1_pid.toml")?;
    let pid = vec![
        pid_search(&pid_base, &pid_plant, pid_samples, 1, false),
        pid_search(&pid_base, &pid_plant, pid_samples, 2, true),
    ];
    let comp3 = RunConfig::load(&path("scenario1_comp3.toml"))?;
    let marginal = stability::edge_sensitivity(
        &comp3,
        &benchmark_of(&comp3, "scenario1_comp3.toml")?,
        Parameter::M1,
        5.0,
        40.0,
        &[0.00025, 0.0005, 0.001, 0.002],
        &[5.0, 8.0, 12.0, 15.0],
    )
    .map(|e| vec![("Comp3, eq. (7): upper m1 edge".to_string(), e)])
    .unwrap_or_default();
    Ok(PaperCheck {
        references,
        comp1_candidates,
        lqr_candidates,
        pid,
        marginal,
    })
}

/// Renders the check as Markdown (docs/linear-references.md).
pub fn render(check: &PaperCheck, published: &Published, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's linear references, checked against the paper\n");
    let _ = writeln!(
        s,
        "Generated by `{command}`; do not edit by hand. Every number below is computed by this project \
         from the configs in `configs/`; the published figures come from `docs/paper-results.toml` \
         (a copy of `shared/paper-results.toml`). Why each correction was chosen: \
         [paper-corrections.md](paper-corrections.md).\n"
    );
    let _ = writeln!(
        s,
        "Stability is that of the sampled loop as simulated (1 ms, exact plant discretization, ZOH \
         controller discretization); ranges are bisected to 3 significant digits; `<=0.0100` or \
         `>=1000` means the range reaches the scan bound. \"Agrees\" means within 10 % (metrics) or \
         the same qualitative verdict.\n"
    );
    let _ = writeln!(s, "## Stable ranges\n");
    let _ = writeln!(
        s,
        "| controller | nominal spectral radius | stable k | published stable k | stable m1 | stable m2 | k with t_L <= 15 s | published |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in &check.references {
        let get = |p: Parameter| {
            r.ranges
                .iter()
                .find(|(q, _)| *q == p)
                .map(|(_, iv)| intervals(iv))
                .unwrap_or_default()
        };
        let pub_key = match r.key.as_str() {
            "comp1" | "comp1_printed" => "comp1",
            "lqr" | "lqr_printed" => "lqr",
            other => other,
        };
        let ps = published
            .range(pub_key, "stable")
            .map(|p| format!("[{}, {}] ({})", p.k_min, p.k_max, p.feedback))
            .unwrap_or_else(|| "-".into());
        let pl = published
            .range(pub_key, "L_settles_15s")
            .map(|p| format!("[{}, {}]", p.k_min, p.k_max))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "| {} | {:.6} | {} | {} | {} | {} | {} | {} |",
            r.title,
            r.spectral_radius,
            get(Parameter::K),
            ps,
            get(Parameter::M1),
            get(Parameter::M2),
            intervals(&r.l_settles_15s),
            pl
        );
    }
    if !check.marginal.is_empty() {
        let _ = writeln!(s, "\n## Marginal edges: how much the sampling moves them\n");
        let _ = writeln!(
            s,
            "Where the slowest closed-loop mode stays close to zero over a wide band, an edge's position is set \
             by small effects such as the 1 ms sampling, and three significant figures of the sampled edge are \
             spurious. The edge of the continuous-time loop (plant with actuator lag and T(s), no sampling) beside \
             the loop sampled at other periods (the controller rediscretized by ZOH at each), and the slowest \
             mode's rate (1/s, 1 ms loop) over the band below the edge:\n"
        );
        let _ = writeln!(
            s,
            "| edge | continuous | sampled: period -> edge | slowest mode over the band (1 ms) |"
        );
        let _ = writeln!(s, "|---|---|---|---|");
        for (title, e) in &check.marginal {
            let sampled: Vec<String> = e
                .sampled
                .iter()
                .map(|(t, v)| format!("{} ms -> {v:.2}", t * 1000.0))
                .collect();
            let band: Vec<String> = e
                .band
                .iter()
                .map(|(v, rate)| format!("{} = {v}: {rate:.1e}", e.parameter.name()))
                .collect();
            let _ = writeln!(
                s,
                "| {title} | {:.2} | {} | {} |",
                e.continuous,
                sampled.join(", "),
                band.join(", ")
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Nominal closed-loop poles (continuous equivalents, 1/s; the five slowest)\n"
    );
    for r in &check.references {
        let poles: Vec<String> = r
            .poles
            .iter()
            .filter(|p| p[1] >= 0.0)
            .take(5)
            .map(|p| {
                if p[1] == 0.0 {
                    format!("{:.4}", p[0])
                } else {
                    format!("{:.4} ± {:.4}j", p[0], p[1])
                }
            })
            .collect();
        let _ = writeln!(s, "- {}: {}", r.title, poles.join(", "));
    }
    let _ = writeln!(
        s,
        "\n## Scenario 1 metrics at k = 0.5, 1, 2 (noise on, seed of the config)\n"
    );
    let _ = writeln!(
        s,
        "`t_y`, `t_L` in s (`>40`: not settled within the 40 s horizon), `y_max` in m, `Σu15` = integral of |u| over \
         the first 15 s in N s (the integral of u is about -1 N s for every stable loop: the impulse's momentum). \
         Published values in parentheses.\n"
    );
    let _ = writeln!(
        s,
        "| controller | k | t_y | t_L | y_max | Σ\\|u\\|15 | ∫u 15 | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in &check.references {
        for (k, m) in &r.metrics {
            let p = published.impulse(if r.key == "comp1_printed" { "comp1" } else { &r.key }, *k);
            let fmt_p = |v: String| if p.is_some() { format!(" ({v})") } else { String::new() };
            let unstable = p.and_then(|p| p.unstable).unwrap_or(false);
            let mut verdicts = Vec::new();
            if let Some(p) = p {
                verdicts.push(agreement(&m.t_y, p.t_y, &p.t_y_censored, unstable));
                if !unstable {
                    verdicts.push(agreement(&m.t_l, p.t_l, &p.t_l_censored, false));
                    verdicts.push(close(m.y_max_m, p.y_max));
                    verdicts.push(close(m.effort_abs_n_s, p.u_sum));
                }
            }
            let verdict = if verdicts.is_empty() {
                "no published figure".to_string()
            } else if verdicts.iter().all(|v| *v == "agrees" || v.is_empty()) {
                "agrees".to_string()
            } else {
                format!(
                    "differs in {} of {}",
                    verdicts.iter().filter(|v| **v == "differs").count(),
                    verdicts.len()
                )
            };
            let stable = !matches!(m.t_y, Settling::Unstable);
            let _ = writeln!(
                s,
                "| {} | {} | {}{} | {}{} | {}{} | {}{} | {} | {} |",
                r.title,
                k,
                m.t_y,
                fmt_p(
                    p.map(|p| published_settling(p.t_y, &p.t_y_censored, unstable))
                        .unwrap_or_default()
                ),
                m.t_l,
                fmt_p(
                    p.map(|p| published_settling(p.t_l, &p.t_l_censored, unstable))
                        .unwrap_or_default()
                ),
                if stable {
                    format!("{:.2}", m.y_max_m)
                } else {
                    "-".into()
                },
                fmt_p(p.and_then(|p| p.y_max).map(|v| format!("{v}")).unwrap_or("-".into())),
                if stable {
                    format!("{:.2}", m.effort_abs_n_s)
                } else {
                    "-".into()
                },
                fmt_p(p.and_then(|p| p.u_sum).map(|v| format!("{v}")).unwrap_or("-".into())),
                if stable {
                    format!("{:.2}", m.effort_signed_n_s)
                } else {
                    "-".into()
                },
                verdict
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Comp1 as printed: every single-coefficient change that stabilizes the nominal loop\n"
    );
    let _ = writeln!(
        s,
        "Changes tried: the feedback sign, and for the gain and every factor coefficient a sign flip or the decimal \
         point moved one place ({} variants in all). Published: stable for k in [0.5, 5.5]; at k = 1 t_y = 14.4 s, \
         t_L = 14.5 s, y_max = 2.1, Σu15 = 2.8.\n",
        2 * (1 + 3 * 9)
    );
    render_candidates(&mut s, &check.comp1_candidates);
    let _ = writeln!(
        s,
        "\n## LQR as printed: every reordering and single sign flip that stabilizes the nominal loop\n"
    );
    let _ = writeln!(
        s,
        "Published: stable for k in [1, 4], |L| settles within 15 s for k in [0.5, 1.6] (the two claims contradict \
         each other at k = 0.5).\n"
    );
    render_candidates(&mut s, &check.lqr_candidates);
    let _ = writeln!(s, "\n## PID\n");
    for p in &check.pid {
        let _ = writeln!(
            s,
            "- {} random gain sets (|kp|, |ki|, |kd| log-uniform in [1e-3, 1e3], random signs, derivative filter in \
             [1e-3, 1] s), plant {}: **{} stabilize the nominal loop**; the closest has spectral radius {:.6} \
             (kp = {:.4}, ki = {:.4}, kd = {:.4}, filter {:.4} s).",
            p.samples,
            if p.with_actuator_lag {
                "with the 40 rad/s actuator lag"
            } else {
                "without actuator"
            },
            p.stabilizing,
            p.best_spectral_radius,
            p.best.kp,
            p.best.ki,
            p.best.kd,
            p.best.derivative_filter_s
        );
    }
    s
}

fn render_candidates(s: &mut String, candidates: &[Candidate]) {
    if candidates.is_empty() {
        let _ = writeln!(s, "None.");
        return;
    }
    let _ = writeln!(
        s,
        "| change | stable k | t_y at k = 1 | t_L at k = 1 | y_max | Σ\\|u\\|15 |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for c in candidates {
        let (ty, tl, ym, u) = match &c.nominal {
            Some(m) => (
                m.t_y.to_string(),
                m.t_l.to_string(),
                format!("{:.2}", m.y_max_m),
                format!("{:.2}", m.effort_abs_n_s),
            ),
            None => ("-".into(), "-".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            c.change,
            intervals(&c.k_intervals),
            ty,
            tl,
            ym,
            u
        );
    }
}
