//! `testbench montecarlo`: stochastic robustness in the sense of Marrison and Stengel. The
//! plant parameters k, m1, m2 are drawn from stated distributions, N samples from one seed;
//! every controller is run on the same samples (common random numbers), and the
//! probabilities of instability, of `t_y > 15 s` and of `|u| > 1` are estimated with Wilson
//! score confidence intervals.
//!
//! Per sample and controller:
//! - **unstable**: a linear loop by its eigenvalues (spectral radius of the sampled loop >= 1,
//!   no simulation needed); QRC by the converging criterion ([`super::criterion`]);
//! - **t_y > 15 s**: `y` not inside its band from 15 s to the end of a run of
//!   `duration_s` (default: the metric horizon, 40 s: just long enough for the metrics);
//! - **|u| > 1**: the largest force on m1 over that run exceeds 1 N.
//!
//! An unstable sample counts as missing both specifications (its response grows without
//! bound), so the probabilities are unconditional.

use super::criterion::BoundedCriterion;
use super::grid::ParameterDistribution;
use super::parallel::par_map;
use super::runner::{Point, Prepared, RunOptions, ScenarioChoice};
use plant_rt::metrics::Settling;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a Monte Carlo run draws and judges.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MonteCarloSpec {
    /// Distribution of k, N/m.
    pub k: ParameterDistribution,
    /// Distribution of m1, kg.
    pub m1: ParameterDistribution,
    /// Distribution of m2, kg.
    pub m2: ParameterDistribution,
    /// Number of samples.
    pub samples: usize,
    /// Seed of the parameter draws (and of each sample's noise seed).
    pub seed: u64,
    /// Noise on or off (`None`: as in each config).
    pub noise: Option<bool>,
    /// Scenario.
    pub scenario: ScenarioChoice,
    /// Length of the metric run, s (`None`: the config's metric horizon).
    pub duration_s: Option<f64>,
    /// The bounded-states criterion for nonlinear controllers.
    pub criterion: BoundedCriterion,
    /// Settling specification, s (paper: 15).
    pub t_y_limit_s: f64,
    /// Effort specification, N (benchmark: 1).
    pub u_limit_n: f64,
    /// Normal quantile of the confidence intervals (1.96: 95 %).
    pub z: f64,
}

impl MonteCarloSpec {
    /// The benchmark's usual draw: k log-uniform on [0.5, 2), m1 = m2 = 1.
    pub fn new(samples: usize, seed: u64) -> Self {
        Self {
            k: ParameterDistribution::LogUniform { low: 0.5, high: 2.0 },
            m1: ParameterDistribution::Fixed { value: 1.0 },
            m2: ParameterDistribution::Fixed { value: 1.0 },
            samples,
            seed,
            noise: None,
            scenario: ScenarioChoice::Config,
            duration_s: None,
            criterion: BoundedCriterion::default(),
            t_y_limit_s: 15.0,
            u_limit_n: 1.0,
            z: 1.96,
        }
    }

    /// The draw of `testbench reproduce`'s stochastic-robustness section: k log-uniform on
    /// [0.5, 2) (the benchmark's range), m1 and m2 uniform on [0.8, 1.2) (+-20 % about the
    /// nominal 1 kg), each config's noise, Scenario 1.
    pub fn reproduction(samples: usize, seed: u64) -> Self {
        Self {
            m1: ParameterDistribution::Uniform { low: 0.8, high: 1.2 },
            m2: ParameterDistribution::Uniform { low: 0.8, high: 1.2 },
            ..Self::new(samples, seed)
        }
    }
}

/// One drawn plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Sample index.
    pub index: usize,
    /// k, N/m.
    pub k_n_per_m: f64,
    /// m1, kg.
    pub m1_kg: f64,
    /// m2, kg.
    pub m2_kg: f64,
    /// Noise seed of this sample.
    pub noise_seed: u64,
}

/// Draws the samples: k, m1, m2 and a noise seed per sample, in this order, from one
/// ChaCha8 stream seeded with `spec.seed`.
pub fn draw(spec: &MonteCarloSpec) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    (0..spec.samples)
        .map(|index| Sample {
            index,
            k_n_per_m: spec.k.sample(&mut rng),
            m1_kg: spec.m1.sample(&mut rng),
            m2_kg: spec.m2.sample(&mut rng),
            noise_seed: rng.next_u64(),
        })
        .collect()
}

/// What one sample gave for one controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleOutcome {
    /// The sample.
    pub sample: Sample,
    /// Spectral radius (linear controllers).
    pub spectral_radius: Option<f64>,
    /// Unstable by the verdict of the controller's kind.
    pub unstable: bool,
    /// Settling of y (not simulated for an unstable linear loop).
    pub t_y: Option<Settling>,
    /// Largest |u| on m1, N (not simulated for an unstable linear loop).
    pub u_abs_max_n: Option<f64>,
    /// Missed the settling specification.
    pub t_y_exceeds: bool,
    /// Missed the effort specification.
    pub u_exceeds: bool,
    /// Simulated time, s (0 for an unstable linear loop: judged without a run; not
    /// written: it is a cost, as the wall times).
    #[serde(skip)]
    pub simulated_s: f64,
}

/// A probability estimate with its Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Samples with the event.
    pub count: usize,
    /// Samples.
    pub samples: usize,
    /// `count / samples`.
    pub p: f64,
    /// Lower end of the Wilson interval.
    pub low: f64,
    /// Upper end of the Wilson interval.
    pub high: f64,
}

/// The Wilson score interval of `count` events in `n` trials at normal quantile `z`.
pub fn wilson(count: usize, n: usize, z: f64) -> Estimate {
    if n == 0 {
        return Estimate {
            count,
            samples: n,
            p: f64::NAN,
            low: 0.0,
            high: 1.0,
        };
    }
    let nf = n as f64;
    let p = count as f64 / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let center = (p + z2 / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Estimate {
        count,
        samples: n,
        p,
        low: (center - half).max(0.0),
        high: (center + half).min(1.0),
    }
}

/// One controller's estimates.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerEstimates {
    /// The config file.
    pub config_file: String,
    /// Its display name.
    pub name: String,
    /// How instability was judged.
    pub stability_by: String,
    /// P(unstable).
    pub p_unstable: Estimate,
    /// P(t_y > limit).
    pub p_t_y_exceeds: Estimate,
    /// P(|u| > limit).
    pub p_u_exceeds: Estimate,
    /// Wall time of this controller's samples, s.
    pub wall_s: f64,
    /// Every sample's outcome.
    #[serde(skip)]
    pub outcomes: Vec<SampleOutcome>,
}

/// A whole Monte Carlo run.
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarloResult {
    /// What was drawn and judged.
    pub spec: MonteCarloSpec,
    /// One entry per controller config.
    pub controllers: Vec<ControllerEstimates>,
}

/// Evaluates one sample for one prepared controller.
pub fn evaluate(prepared: &Prepared, sample: &Sample, spec: &MonteCarloSpec) -> anyhow::Result<SampleOutcome> {
    let config = &prepared.config;
    let point = Point {
        k_n_per_m: sample.k_n_per_m,
        m1_kg: sample.m1_kg,
        m2_kg: sample.m2_kg,
        scenario: spec.scenario,
        noise: spec.noise.unwrap_or(config.noise.enabled),
        seed: sample.noise_seed,
    };
    let duration_s = Some(spec.duration_s.unwrap_or(config.metrics.horizon_s));
    let radius = prepared.spectral_radius(&point);
    let bounded = match radius {
        Some(r) if r >= 1.0 || !r.is_finite() => {
            return Ok(SampleOutcome {
                sample: *sample,
                spectral_radius: radius,
                unstable: true,
                t_y: None,
                u_abs_max_n: None,
                t_y_exceeds: true,
                u_exceeds: true,
                simulated_s: 0.0,
            });
        }
        Some(_) => None,
        None => Some(spec.criterion),
    };
    let run = prepared
        .run(
            &point,
            &RunOptions {
                bounded,
                trace_every: None,
                duration_s,
            },
        )
        .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    let unstable = run.bounded.as_ref().is_some_and(|b| !b.converged);
    let simulated_s = run.simulated_s;
    let m = run.metrics;
    Ok(SampleOutcome {
        sample: *sample,
        spectral_radius: radius,
        unstable,
        t_y: Some(m.t_y),
        u_abs_max_n: Some(m.u_abs_max_n),
        t_y_exceeds: unstable || !m.t_y.time_s().is_some_and(|t| t <= spec.t_y_limit_s),
        u_exceeds: unstable || m.u_abs_max_n > spec.u_limit_n || m.u_abs_max_n.is_nan(),
        simulated_s,
    })
}

/// Runs the Monte Carlo for every config.
pub fn run(configs: &[PathBuf], spec: &MonteCarloSpec, progress: bool) -> anyhow::Result<MonteCarloResult> {
    run_samples(configs, spec, |_| true, progress)
}

/// Runs the samples `select` picks (by [`Sample::index`]) for every config; every sample is
/// drawn as in the whole run and evaluated on its own, so its outcome is the whole run's.
/// The estimates are those of the selected samples.
pub fn run_samples(
    configs: &[PathBuf],
    spec: &MonteCarloSpec,
    select: impl Fn(usize) -> bool,
    progress: bool,
) -> anyhow::Result<MonteCarloResult> {
    spec.criterion
        .validate()
        .map_err(|e| anyhow::anyhow!("stability criterion: {e}"))?;
    if !(spec.t_y_limit_s.is_finite() && spec.u_limit_n.is_finite() && spec.z.is_finite() && spec.z > 0.0) {
        anyhow::bail!("the specification limits and z must be finite (z > 0)");
    }
    let samples: Vec<Sample> = draw(spec).into_iter().filter(|s| select(s.index)).collect();
    let mut controllers = Vec::new();
    for path in configs {
        controllers.push(run_one(path, &samples, spec, progress)?);
    }
    Ok(MonteCarloResult {
        spec: spec.clone(),
        controllers,
    })
}

fn run_one(
    path: &Path,
    samples: &[Sample],
    spec: &MonteCarloSpec,
    progress: bool,
) -> anyhow::Result<ControllerEstimates> {
    let config = hil_runtime::run_config::RunConfig::load(path)?;
    let name = config.display_name();
    let prepared =
        Prepared::new(config).map_err(|e| anyhow::anyhow!("{}: {}: {}", path.display(), e.field, e.message))?;
    let started = std::time::Instant::now();
    let label = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let outcomes = par_map(samples, &label, progress, |s| evaluate(&prepared, s, spec))
        .into_iter()
        .collect::<anyhow::Result<Vec<_>>>()?;
    let wall_s = started.elapsed().as_secs_f64();
    let [p_unstable, p_t_y_exceeds, p_u_exceeds] = estimates(&outcomes, spec.z);
    Ok(ControllerEstimates {
        config_file: path.display().to_string(),
        name,
        stability_by: if prepared.linear_model().is_some() {
            "eigenvalues of the sampled loop".into()
        } else {
            "converging over the criterion's horizon".into()
        },
        p_unstable,
        p_t_y_exceeds,
        p_u_exceeds,
        wall_s,
        outcomes,
    })
}

/// P(unstable), P(t_y > limit) and P(|u| > limit) of some outcomes, Wilson intervals at `z`.
pub fn estimates(outcomes: &[SampleOutcome], z: f64) -> [Estimate; 3] {
    let n = outcomes.len();
    let count = |f: fn(&SampleOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    [
        wilson(count(|o| o.unstable), n, z),
        wilson(count(|o| o.t_y_exceeds), n, z),
        wilson(count(|o| o.u_exceeds), n, z),
    ]
}

#[derive(Debug, Default, Serialize)]
struct CsvRow<'a> {
    config_file: &'a str,
    index: usize,
    k_n_per_m: f64,
    m1_kg: f64,
    m2_kg: f64,
    noise_seed: u64,
    spectral_radius: Option<f64>,
    unstable: bool,
    t_y_status: Option<&'static str>,
    t_y_s: Option<f64>,
    u_abs_max_n: Option<f64>,
    t_y_exceeds: bool,
    u_exceeds: bool,
}

/// Writes every sample's outcome, one row per (controller, sample).
pub fn write_csv(result: &MonteCarloResult, mut out: impl std::io::Write) -> anyhow::Result<()> {
    out.write_all(MonteCarloPieces::of(result)?.csv().as_bytes())?;
    out.flush()?;
    Ok(())
}

fn csv_row<'a>(config_file: &'a str, o: &SampleOutcome) -> CsvRow<'a> {
    CsvRow {
        config_file,
        index: o.sample.index,
        k_n_per_m: o.sample.k_n_per_m,
        m1_kg: o.sample.m1_kg,
        m2_kg: o.sample.m2_kg,
        noise_seed: o.sample.noise_seed,
        spectral_radius: o.spectral_radius,
        unstable: o.unstable,
        t_y_status: o.t_y.as_ref().map(super::sweep::settling_status),
        t_y_s: o.t_y.and_then(|t| t.time_s()),
        u_abs_max_n: o.u_abs_max_n,
        t_y_exceeds: o.t_y_exceeds,
        u_exceeds: o.u_exceeds,
    }
}

/// One sample's outcome for one controller: its verdicts (counted into the estimates) and
/// its `montecarlo.csv` row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutcomePiece {
    /// [`Sample::index`].
    pub index: usize,
    /// [`SampleOutcome::unstable`].
    pub unstable: bool,
    /// [`SampleOutcome::t_y_exceeds`].
    pub t_y_exceeds: bool,
    /// [`SampleOutcome::u_exceeds`].
    pub u_exceeds: bool,
    /// The CSV row.
    pub csv: String,
}

/// One controller's pieces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerPieces {
    /// The config file.
    pub config_file: String,
    /// Its display name.
    pub name: String,
    /// How instability was judged.
    pub stability_by: String,
    /// Wall time of the samples held, s (a merge adds the shards' up).
    pub wall_s: f64,
    /// The samples held, in order.
    pub outcomes: Vec<OutcomePiece>,
}

impl ControllerPieces {
    /// The estimates over the samples held (as [`estimates`] computes them).
    pub fn estimates(&self, z: f64) -> ControllerEstimates {
        let n = self.outcomes.len();
        let count = |f: fn(&OutcomePiece) -> bool| self.outcomes.iter().filter(|o| f(o)).count();
        ControllerEstimates {
            config_file: self.config_file.clone(),
            name: self.name.clone(),
            stability_by: self.stability_by.clone(),
            p_unstable: wilson(count(|o| o.unstable), n, z),
            p_t_y_exceeds: wilson(count(|o| o.t_y_exceeds), n, z),
            p_u_exceeds: wilson(count(|o| o.u_exceeds), n, z),
            wall_s: self.wall_s,
            outcomes: Vec::new(),
        }
    }
}

/// A Monte Carlo run's output files as pieces: `montecarlo.json` and `montecarlo.csv` are
/// assembled from them, for an unsharded run from all its samples, for a merge from every
/// shard's (a shard file holds its own pieces), so the two are the same bytes (but for the
/// wall times, which a merge adds up; [`super::shard`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloPieces {
    /// Pretty JSON of the [`MonteCarloSpec`].
    pub spec_json: String,
    /// Samples of the whole run.
    pub samples: usize,
    /// The spec's z (the estimates are computed from the counts).
    pub z: f64,
    /// The spec's t_y limit, s (for the summary).
    pub t_y_limit_s: f64,
    /// The spec's u limit, N (for the summary).
    pub u_limit_n: f64,
    /// The summary's first line.
    pub title: String,
    /// The header of `montecarlo.csv`.
    pub csv_header: String,
    /// One per config, in order.
    pub controllers: Vec<ControllerPieces>,
}

impl MonteCarloPieces {
    /// The pieces of a run (of all samples or some: [`run_samples`]).
    pub fn of(result: &MonteCarloResult) -> anyhow::Result<Self> {
        let spec = &result.spec;
        let controllers = result
            .controllers
            .iter()
            .map(|c| {
                let outcomes = c
                    .outcomes
                    .iter()
                    .map(|o| {
                        Ok(OutcomePiece {
                            index: o.sample.index,
                            unstable: o.unstable,
                            t_y_exceeds: o.t_y_exceeds,
                            u_exceeds: o.u_exceeds,
                            csv: super::shard::csv_record(&csv_row(&c.config_file, o))?,
                        })
                    })
                    .collect::<anyhow::Result<Vec<_>>>()?;
                Ok(ControllerPieces {
                    config_file: c.config_file.clone(),
                    name: c.name.clone(),
                    stability_by: c.stability_by.clone(),
                    wall_s: c.wall_s,
                    outcomes,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            spec_json: super::shard::pretty::value(spec)?,
            samples: spec.samples,
            z: spec.z,
            t_y_limit_s: spec.t_y_limit_s,
            u_limit_n: spec.u_limit_n,
            title: format!(
                "{} samples: k {}, m1 {}, m2 {} (seed {}); 95 % Wilson intervals at z = {}",
                spec.samples,
                spec.k.describe(),
                spec.m1.describe(),
                spec.m2.describe(),
                spec.seed,
                spec.z
            ),
            csv_header: super::shard::csv_header::<CsvRow>()?,
            controllers,
        })
    }

    /// What every shard of a run has in common, as JSON text: the spec and the controllers.
    pub fn head_text(&self) -> anyhow::Result<String> {
        use super::shard::pretty::{array, object, value};
        let controllers = self
            .controllers
            .iter()
            .map(|c| {
                object(&[
                    ("config_file", value(&c.config_file)?),
                    ("name", value(&c.name)?),
                    ("stability_by", value(&c.stability_by)?),
                ])
            })
            .collect::<serde_json::Result<Vec<_>>>()?;
        Ok(object(&[
            ("spec", self.spec_json.clone()),
            ("samples", value(&self.samples)?),
            ("z", value(&self.z)?),
            ("controllers", array(&controllers)),
        ])?)
    }

    /// The samples held (those of the first controller; [`Self::check`]: every one holds
    /// the same).
    pub fn items(&self) -> Vec<usize> {
        self.controllers
            .first()
            .map(|c| c.outcomes.iter().map(|o| o.index).collect())
            .unwrap_or_default()
    }

    /// Checks that the pieces can be those of a run (for a shard file read back).
    pub fn check(&self, path: &Path) -> anyhow::Result<()> {
        let p = path.display();
        let items = self.items();
        if self.controllers.is_empty() {
            anyhow::bail!("{p}: malformed shard file: no controllers");
        }
        if self
            .controllers
            .iter()
            .any(|c| !c.outcomes.iter().map(|o| o.index).eq(items.iter().copied()))
        {
            anyhow::bail!("{p}: malformed shard file: its controllers do not hold the same samples");
        }
        if self
            .controllers
            .iter()
            .flat_map(|c| &c.outcomes)
            .any(|o| !o.csv.ends_with('\n'))
            || !self.csv_header.ends_with('\n')
        {
            anyhow::bail!("{p}: malformed shard file: a CSV row that is not one line");
        }
        if !(self.z.is_finite() && self.z > 0.0) {
            anyhow::bail!(
                "{p}: malformed shard file: z = {}, expected a finite number > 0",
                self.z
            );
        }
        Ok(())
    }

    /// The pieces of every shard of one run, as one: outcomes back in sample order, wall
    /// times added up. The shards must be those of one job ([`super::shard::collect`]).
    pub fn merge(parts: Vec<Self>) -> anyhow::Result<Self> {
        let mut parts = parts.into_iter();
        let Some(mut all) = parts.next() else {
            anyhow::bail!("merge: no shards");
        };
        for p in parts {
            if p.controllers.len() != all.controllers.len() {
                anyhow::bail!("merge: the shards do not hold the same controllers");
            }
            for (a, b) in all.controllers.iter_mut().zip(p.controllers) {
                a.wall_s += b.wall_s;
                a.outcomes.extend(b.outcomes);
            }
        }
        for c in &mut all.controllers {
            c.outcomes.sort_by_key(|o| o.index);
            if !c.outcomes.iter().map(|o| o.index).eq(0..all.samples) {
                anyhow::bail!("merge: the shards do not hold each of the {} samples once", all.samples);
            }
        }
        Ok(all)
    }

    /// `montecarlo.json`.
    pub fn json(&self) -> anyhow::Result<String> {
        use super::shard::pretty::{array, object, value};
        let controllers = self
            .controllers
            .iter()
            .map(|c| value(&c.estimates(self.z)))
            .collect::<serde_json::Result<Vec<_>>>()?;
        Ok(object(&[("spec", self.spec_json.clone()), ("controllers", array(&controllers))])? + "\n")
    }

    /// `montecarlo.csv`.
    pub fn csv(&self) -> String {
        super::shard::csv_text(
            &self.csv_header,
            self.controllers
                .iter()
                .flat_map(|c| c.outcomes.iter().map(|o| o.csv.as_str())),
        )
    }

    /// Writes `out/montecarlo.json` and `out/montecarlo.csv`; returns their paths.
    pub fn write(&self, out: &Path) -> anyhow::Result<(PathBuf, PathBuf)> {
        use anyhow::Context;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let json = out.join("montecarlo.json");
        std::fs::write(&json, self.json()?).with_context(|| format!("writing {}", json.display()))?;
        let csv_path = out.join("montecarlo.csv");
        std::fs::write(&csv_path, self.csv()).with_context(|| format!("writing {}", csv_path.display()))?;
        Ok((json, csv_path))
    }

    /// The summary of a merged run: the title and each controller's estimates.
    pub fn summary_lines(&self) -> Vec<String> {
        let percent = |e: &Estimate| format!("{:.2} % [{:.2}, {:.2}]", 100.0 * e.p, 100.0 * e.low, 100.0 * e.high);
        let mut lines = vec![self.title.clone()];
        for c in &self.controllers {
            let e = c.estimates(self.z);
            lines.push(format!("{} ({})", e.name, e.config_file));
            lines.push(format!(
                "  P(unstable)     = {}   ({})",
                percent(&e.p_unstable),
                e.stability_by
            ));
            lines.push(format!(
                "  P(t_y > {} s)   = {}",
                self.t_y_limit_s,
                percent(&e.p_t_y_exceeds)
            ));
            lines.push(format!(
                "  P(|u| > {} N)    = {}",
                self.u_limit_n,
                percent(&e.p_u_exceeds)
            ));
            lines.push(format!("  {:.3} s wall in all shards", e.wall_s));
        }
        lines
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_computed_values() {
        // 8 of 10 at z = 1.96: centre (0.8 + 0.19208) / 1.38416 = 0.716738, half-width
        // 1.96 / 1.38416 * sqrt(0.016 + 0.009604) = 0.226581.
        let e = wilson(8, 10, 1.96);
        assert!((e.low - 0.490157).abs() < 1e-5, "{e:?}");
        assert!((e.high - 0.943319).abs() < 1e-5, "{e:?}");
        // No events: the interval still has width (the rule of three's cousin).
        let e = wilson(0, 100, 1.96);
        assert_eq!(e.low, 0.0);
        assert!((e.high - 0.036994).abs() < 1e-5, "{e:?}");
    }

    #[test]
    fn draws_are_reproducible_and_seeded() {
        let spec = MonteCarloSpec::new(50, 9);
        assert_eq!(draw(&spec), draw(&spec));
        let other = draw(&MonteCarloSpec::new(50, 10));
        assert_ne!(draw(&spec)[0].k_n_per_m, other[0].k_n_per_m);
        assert!(
            draw(&spec)
                .iter()
                .all(|s| (0.5..2.0).contains(&s.k_n_per_m) && s.m1_kg == 1.0)
        );
    }

    fn config(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
    }

    #[test]
    fn pieces_assemble_to_the_files_of_a_whole_run_and_shards_merge_back() {
        let mut spec = MonteCarloSpec::new(5, 3);
        spec.duration_s = Some(20.0);
        let configs = [config("scenario1_comp1.toml"), config("scenario1_comp3.toml")];
        let result = run(&configs, &spec, false).expect("run");
        let whole = MonteCarloPieces::of(&result).expect("pieces");
        assert_eq!(
            whole.json().expect("json"),
            serde_json::to_string_pretty(&result).expect("json") + "\n"
        );
        let mut w = csv::Writer::from_writer(Vec::new());
        for c in &result.controllers {
            for o in &c.outcomes {
                w.serialize(csv_row(&c.config_file, o)).expect("csv");
            }
        }
        assert_eq!(
            whole.csv(),
            String::from_utf8(w.into_inner().expect("csv")).expect("utf-8")
        );

        // The shards of a run are the whole run's samples, outcome for outcome.
        let shard = crate::reproduction::shard::Shard { index: 2, count: 3 };
        let part = run_samples(&configs, &spec, |i| shard.holds(i), false).expect("shard");
        let part = MonteCarloPieces::of(&part).expect("pieces");
        assert_eq!(part.items(), vec![1, 4]);
        for (a, b) in part.controllers.iter().zip(&whole.controllers) {
            let held: Vec<_> = b.outcomes.iter().filter(|o| shard.holds(o.index)).cloned().collect();
            assert_eq!(a.outcomes, held);
        }

        // Split three ways (wall time all in the first) and merged in any order: the whole.
        let split = |index: usize| {
            let s = crate::reproduction::shard::Shard { index, count: 3 };
            let mut p = whole.clone();
            for c in &mut p.controllers {
                c.outcomes.retain(|o| s.holds(o.index));
                if index != 1 {
                    c.wall_s = 0.0;
                }
            }
            p
        };
        assert_eq!(
            MonteCarloPieces::merge(vec![split(2), split(3), split(1)]).expect("merge"),
            whole
        );
        assert!(MonteCarloPieces::merge(vec![split(1), split(3)]).is_err());
    }
}
