//! One simulated point of a sweep, a Monte Carlo sample or a reproduction experiment: a
//! config with its plant parameters, scenario, noise and seed overridden, run in lockstep.
//!
//! The loop is the one of [`hil_runtime::closed_loop::ClosedLoop::run`] (same rig, same step
//! protocol, same handling of non-finite commands); the controller is built once per config
//! and cloned fresh for every point. A point may run longer than the config's duration (for
//! the bounded-states criterion); its metrics are then taken at the config's duration, so
//! they are bit for bit those of a `ClosedLoop` run of the overridden config (tested in
//! `tests/sweep_runner.rs`).

use super::criterion::{BoundedCriterion, BoundedVerdict, EnvelopeTracker, l_settles_within};
use controller_rt::{Controller, LinearModel};
use hil_runtime::closed_loop::BuildError;
use hil_runtime::run_config::RunConfig;
use plant_rt::metrics::Metrics;
use plant_rt::rig::TrueState;
use plant_rt::{PlantConfig, Scenario, SimulatedRig, TwoMassSpring};
use serde::{Deserialize, Serialize};

/// Which of the benchmark's scenarios a point runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScenarioChoice {
    /// As in the config.
    Config,
    /// Scenario 1: unit impulse on m2 (actuator as in the config).
    Impulse,
    /// Scenario 4: unit reference step with `|u| <= 1` (the limit is added when the config
    /// has none).
    Step,
}

/// The overrides of one point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Spring constant, N/m.
    pub k_n_per_m: f64,
    /// Mass m1, kg.
    pub m1_kg: f64,
    /// Mass m2, kg.
    pub m2_kg: f64,
    /// Scenario.
    pub scenario: ScenarioChoice,
    /// Measurement noise on or off.
    pub noise: bool,
    /// Noise seed.
    pub seed: u64,
}

impl Point {
    /// The prepared config's own point: its plant, scenario, noise switch and seed.
    pub fn of(prepared: &Prepared) -> Self {
        let (plant, config) = (&prepared.plant, &prepared.config);
        Self {
            k_n_per_m: plant.k_n_per_m,
            m1_kg: plant.m1_kg,
            m2_kg: plant.m2_kg,
            scenario: ScenarioChoice::Config,
            noise: config.noise.enabled,
            seed: config.run.seed,
        }
    }

    /// The same point with another spring constant.
    pub fn with_k(mut self, k: f64) -> Self {
        self.k_n_per_m = k;
        self
    }

    /// The plant parameters.
    pub fn plant(&self) -> TwoMassSpring {
        TwoMassSpring {
            m1_kg: self.m1_kg,
            m2_kg: self.m2_kg,
            k_n_per_m: self.k_n_per_m,
        }
    }

    /// The benchmark plant `base` at this point: its k, m1, m2, and for the step scenario an
    /// actuator saturated at 1 N unless `base` has a limit.
    pub fn plant_config(&self, base: &PlantConfig) -> PlantConfig {
        let mut p = base.with_parameters(self.plant());
        if self.scenario == ScenarioChoice::Step {
            p.actuator.saturation_n.get_or_insert(1.0);
        }
        p
    }

    /// `config` with this point's overrides applied.
    pub fn apply(&self, config: &RunConfig) -> RunConfig {
        let mut c = config.clone();
        if let Some(p) = c.plant.benchmark_mut() {
            *p = self.plant_config(p);
        }
        c.noise.enabled = self.noise;
        c.run.seed = self.seed;
        match self.scenario {
            ScenarioChoice::Config => {}
            ScenarioChoice::Impulse => c.scenario = Scenario::ImpulseOnM2 { impulse_n_s: 1.0 },
            // (its saturated actuator: `plant_config`)
            ScenarioChoice::Step => c.scenario = Scenario::ReferenceStep { reference_m: 1.0 },
        }
        c
    }
}

/// What a point records beside its metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    /// Also judge boundedness over the criterion's horizon.
    pub bounded: Option<BoundedCriterion>,
    /// Record every n-th controller sample for plots.
    pub trace_every: Option<u64>,
    /// Metrics over this duration instead of the config's `run.duration_s`.
    pub duration_s: Option<f64>,
}

/// A recorded, decimated time series for plots.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Trace {
    /// Time, s.
    pub time_s: Vec<f64>,
    /// `y = x2`, m.
    pub y_m: Vec<f64>,
    /// Spring length `L = x2 - x1`, m.
    pub spring_length_m: Vec<f64>,
    /// Force acting on m1, N.
    pub u_n: Vec<f64>,
    /// Running integral of `|u|` (trapezoidal at the controller period), N s.
    pub cumulative_abs_u_n_s: Vec<f64>,
}

/// What one point produced.
#[derive(Debug, Clone, PartialEq)]
pub struct PointRun {
    /// The paper's metrics over the config's duration (or `RunOptions::duration_s`).
    pub metrics: Metrics,
    /// The bounded-states verdict, if asked for.
    pub bounded: Option<BoundedVerdict>,
    /// The decimated time series, if asked for.
    pub trace: Option<Trace>,
    /// Commands that were not finite and were replaced by the last finite one.
    pub non_finite_commands: u64,
    /// Simulated time of the whole run, s: past the metrics' duration when the
    /// bounded-states criterion's horizon is longer, shorter at a divergence.
    pub simulated_s: f64,
}

/// A config ready to run many points: the controller is built once.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The config as loaded.
    pub config: RunConfig,
    /// Its benchmark plant (a sweep over k, m1, m2 has no other).
    plant: PlantConfig,
    controller: Controller,
    linear: Option<LinearModel>,
}

impl Prepared {
    /// Builds the controller of `config`.
    pub fn new(config: RunConfig) -> Result<Self, BuildError> {
        let plant = *config.plant.require_benchmark("a sweep over k, m1, m2")?;
        let controller = Controller::from_config(&config.controller, config.run.controller_period_s)?;
        let linear = controller.linear_model();
        Ok(Self {
            config,
            plant,
            controller,
            linear,
        })
    }

    /// The config's benchmark plant.
    pub fn plant(&self) -> &PlantConfig {
        &self.plant
    }

    /// The linear model of the controller (`None` for QRC).
    pub fn linear_model(&self) -> Option<&LinearModel> {
        self.linear.as_ref()
    }

    /// Spectral radius of the sampled linear loop at this point's plant (`None` for a
    /// nonlinear controller or a plant that cannot be built). Saturation is left out, as
    /// in `testbench stability`.
    pub fn spectral_radius(&self, point: &Point) -> Option<f64> {
        let model = self.linear.as_ref()?;
        crate::stability::spectral_radius(&point.apply(&self.config), model, &point.plant_config(&self.plant))
    }

    /// The rig of `point` (whose config is `config`), with `run_duration_s` simulated.
    fn rig(&self, config: &RunConfig, point: &Point, run_duration_s: f64) -> Result<SimulatedRig, BuildError> {
        let mut run = config.run.clone();
        run.duration_s = run_duration_s;
        SimulatedRig::new(
            &run,
            &point.plant_config(&self.plant),
            config.scenario,
            &config.noise,
            config.metrics,
        )
    }

    /// The opening of [`Self::run`] and [`Self::judge`]: the point's config, its metrics
    /// over `duration_s` (default: the config's duration), the rig of the whole run (as long
    /// as the criterion's horizon when that is longer) and the envelope tracker of the
    /// criterion, if any.
    fn open(
        &self,
        point: &Point,
        duration_s: Option<f64>,
        criterion: Option<&BoundedCriterion>,
    ) -> Result<Opening, BuildError> {
        let config = point.apply(&self.config);
        let metrics_duration_s = duration_s.unwrap_or(config.run.duration_s);
        let period_s = config.run.controller_period_s;
        let metrics_samples = (metrics_duration_s / period_s).round() as u64;
        let run_duration_s = match criterion {
            Some(b) => b.horizon_s.max(metrics_duration_s),
            None => metrics_duration_s,
        };
        let rig = self.rig(&config, point, run_duration_s)?;
        let envelope = criterion.map(|b| EnvelopeTracker::new(*b, point.plant(), config.scenario.reference_m(0.0)));
        Ok(Opening {
            config,
            metrics_duration_s,
            period_s,
            metrics_samples,
            rig,
            envelope,
        })
    }

    /// The lockstep loop of every point (the one of `ClosedLoop::run`): `observe` sees the
    /// true state at each controller sample before the command is applied and returns
    /// `false` to stop the run there. The metrics are captured once `metrics_samples`
    /// samples have been answered (or at the end of the run). Returns the rig, those metrics
    /// and the number of non-finite commands.
    #[inline(always)]
    fn simulate(
        &self,
        rig: &mut SimulatedRig,
        metrics_samples: u64,
        mut observe: impl FnMut(&TrueState) -> bool,
    ) -> (Option<Metrics>, u64) {
        let mut controller = self.controller.clone();
        let mut last_finite = 0.0;
        let mut non_finite = 0;
        let mut metrics = None;
        while !rig.finished() {
            let reading = rig.reading();
            let truth = rig.true_state();
            let mut u = controller.step(&reading);
            if !u.is_finite() {
                non_finite += 1;
                u = last_finite;
            }
            last_finite = u;
            if !observe(&truth) {
                break;
            }
            rig.advance(u);
            if rig.sample() == metrics_samples {
                metrics = Some(rig.metrics());
                // Only a divergence's time is read from the rig's metrics after this.
                rig.freeze_metrics();
            }
        }
        (metrics, non_finite)
    }

    /// Runs one point.
    pub fn run(&self, point: &Point, options: &RunOptions) -> Result<PointRun, BuildError> {
        let Opening {
            metrics_duration_s,
            period_s,
            metrics_samples,
            mut rig,
            mut envelope,
            ..
        } = self.open(point, options.duration_s, options.bounded.as_ref())?;
        let total = rig.total_samples();
        let every = options.trace_every.unwrap_or(0);
        let mut trace = options.trace_every.map(|n| {
            let cap = (total / n.max(1)) as usize + 2;
            Trace {
                time_s: Vec::with_capacity(cap),
                y_m: Vec::with_capacity(cap),
                spring_length_m: Vec::with_capacity(cap),
                u_n: Vec::with_capacity(cap),
                cumulative_abs_u_n_s: Vec::with_capacity(cap),
            }
        });
        let mut cumulative = 0.0;
        let mut last_abs_u: Option<f64> = None;
        let (metrics, non_finite) = self.simulate(&mut rig, metrics_samples, |truth| {
            if let Some(e) = envelope.as_mut() {
                e.sample(truth.time_s, &truth.state);
            }
            if let Some(t) = trace.as_mut() {
                let a = truth.u_applied_n.abs();
                if let Some(prev) = last_abs_u {
                    cumulative += 0.5 * period_s * (prev + a);
                }
                last_abs_u = Some(a);
                if truth.step.is_multiple_of(every.max(1)) && truth.time_s <= metrics_duration_s {
                    t.time_s.push(truth.time_s);
                    t.y_m.push(truth.state[1]);
                    t.spring_length_m.push(truth.spring_length_m);
                    t.u_n.push(truth.u_applied_n);
                    t.cumulative_abs_u_n_s.push(cumulative);
                }
            }
            true
        });
        let metrics = metrics.unwrap_or_else(|| rig.metrics());
        let bounded = envelope.map(|e| e.verdict(rig.diverged(), rig.metrics().diverged_at_s));
        Ok(PointRun {
            metrics,
            bounded,
            trace,
            non_finite_commands: non_finite,
            simulated_s: rig.time_s(),
        })
    }

    /// The two verdicts of a range search at one point, with the run stopped as soon as the
    /// verdicts asked for are decided; they are exactly those of [`Self::run`]
    /// (`tests/sweep_early_stop.rs`):
    /// - `converged` (when `criterion` is given): the converging (stable) verdict over the
    ///   criterion's horizon. The run stops once the last window's envelope peak exceeds
    ///   both the floor and `decay_limit` times the first window's peak (peaks only grow, so
    ///   the verdict can only be sustained, growing or diverged from then on, none of them
    ///   converging), or at a divergence; otherwise it runs the whole horizon. The bounded
    ///   verdict is not judged: a sustained oscillation is decided at the first peak of the
    ///   last window, where telling it from growth would take the whole window.
    /// - `l_settles`: `t_L <= l_within_s` over the config's duration. Without a criterion the
    ///   run stops at the first controller sample later than `l_within_s` plus one period
    ///   with `|L|` outside its band: any later entry into the band is later than
    ///   `l_within_s`, so `t_L` cannot be `<= l_within_s`. With a criterion the verdict is
    ///   read from the metrics at the config's duration, as in `run`.
    pub fn judge(
        &self,
        point: &Point,
        criterion: Option<&BoundedCriterion>,
        l_within_s: f64,
    ) -> Result<Verdicts, BuildError> {
        let Opening {
            config,
            period_s,
            metrics_samples,
            mut rig,
            mut envelope,
            ..
        } = self.open(point, None, criterion)?;
        let band = config.metrics.spring_band_m;
        let l_decided_after_s = l_within_s + period_s;
        let mut stopped_not_converging = false;
        let mut stopped_unsettled = false;
        let (metrics, _) = self.simulate(&mut rig, metrics_samples, |truth| match envelope.as_mut() {
            Some(e) => {
                e.sample(truth.time_s, &truth.state);
                if truth.step >= metrics_samples && e.cannot_converge() {
                    stopped_not_converging = true;
                    return false;
                }
                true
            }
            None => {
                // Outside the band as the metrics see it.
                let inside = plant_rt::metrics::in_band(truth.spring_length_m, band);
                if truth.time_s > l_decided_after_s && !inside {
                    stopped_unsettled = true;
                    return false;
                }
                true
            }
        });
        let l_settles = !stopped_unsettled && l_settles_within(&metrics.unwrap_or_else(|| rig.metrics()), l_within_s);
        let verdict = envelope.map(|e| e.verdict(rig.diverged(), None));
        let converged = verdict.as_ref().map(|v| !stopped_not_converging && v.converged);
        Ok(Verdicts {
            converged,
            l_settles,
            simulated_s: rig.time_s(),
        })
    }
}

/// A point ready to simulate (see [`Prepared::open`]).
struct Opening {
    /// The config with the point's overrides.
    config: RunConfig,
    /// Duration of the metrics, s.
    metrics_duration_s: f64,
    /// Controller period, s.
    period_s: f64,
    /// Controller samples after which the metrics are taken.
    metrics_samples: u64,
    /// The rig of the whole run.
    rig: SimulatedRig,
    /// The bounded-states envelope, when a criterion was given.
    envelope: Option<EnvelopeTracker>,
}

/// What [`Prepared::judge`] decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdicts {
    /// Converging, the stable verdict (when a criterion was given).
    pub converged: Option<bool>,
    /// `t_L <= l_within_s`.
    pub l_settles: bool,
    /// Simulated time until the verdicts were decided, s (ordered, not bitwise: for stats).
    pub simulated_s: f64,
}
