//! The in-process closed loop, stepped in lockstep.
//!
//! The step protocol is the one the real-time processes follow (docs/architecture.md):
//! at controller sample `n` (time `t_n = n T`) the plant publishes a sensor reading of its
//! state at `t_n`; the controller answers with a command; the plant holds that command over
//! `[t_n, t_{n+1})`, integrating `T / h` plant steps, and publishes reading `n + 1`. The
//! controller's computation time is hidden in the period (the plant's simulated time runs
//! one period behind the wall clock), so results do not depend on timing.

use crate::config::RunConfig;
use crate::metrics::{Metrics, MetricsAccumulator, StepSignals};
use controller_rt::Controller;
use plant_rt::{MeasurementNoise, Plant, SensorReading};
use serde::Serialize;

/// A build error: the config field and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildError {
    /// Dotted config path.
    pub field: String,
    /// What was expected.
    pub message: String,
}

/// One controller sample of a run: what was measured, commanded and true.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Controller sample index.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Reference for y, m.
    pub reference_m: f64,
    /// Measured y (with noise), m.
    pub y_measured_m: f64,
    /// True `[x1, x2, x1_dot, x2_dot]`, m and m/s.
    pub state: [f64; 4],
    /// True spring length `L = x2 - x1`, m.
    pub spring_length_m: f64,
    /// Command of the controller for this sample, N.
    pub u_command_n: f64,
    /// Force acting on m1 at the sample time, N (actuator output).
    pub u_applied_n: f64,
}

/// What a run produced.
#[derive(Debug, Clone, Serialize)]
pub struct RunOutcome {
    /// The paper's metrics.
    pub metrics: Metrics,
    /// Controller samples run.
    pub controller_steps: u64,
    /// Plant steps run.
    pub plant_steps: u64,
    /// Commands that were not finite and were replaced by the last finite one.
    pub non_finite_commands: u64,
}

/// Plant, noise and controller of one run.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    config: RunConfig,
    plant: Plant,
    noise: MeasurementNoise,
    controller: Controller,
    steps_per_control: u64,
}

impl ClosedLoop {
    /// Builds every part of a config.
    pub fn new(config: &RunConfig) -> Result<Self, BuildError> {
        let plant = Plant::new(
            config.plant.parameters(),
            config.plant.actuator,
            config.run.plant_step_s,
        )
        .map_err(|e| match e {
            plant_rt::plant::PlantError::Parameter { field, message } => BuildError {
                field: field.into(),
                message,
            },
        })?;
        let noise =
            MeasurementNoise::new(&config.noise, config.run.plant_step_s, config.run.seed).map_err(|e| match e {
                plant_rt::noise::NoiseError::Field { field, message } => BuildError {
                    field: field.into(),
                    message,
                },
            })?;
        let controller =
            Controller::from_config(&config.controller, config.run.controller_period_s).map_err(|e| BuildError {
                field: e.field,
                message: e.message,
            })?;
        let steps_per_control = config.steps_per_control().map_err(|m| BuildError {
            field: "run.controller_period_s".into(),
            message: m,
        })?;
        Ok(Self {
            config: config.clone(),
            plant,
            noise,
            controller,
            steps_per_control,
        })
    }

    /// The plant (for analysis).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The controller (for analysis).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Runs the whole scenario, calling `record` with every controller sample.
    pub fn run(mut self, mut record: impl FnMut(&Sample)) -> RunOutcome {
        let cfg = &self.config;
        let h = cfg.run.plant_step_s;
        let period = cfg.run.controller_period_s;
        let controller_steps = (cfg.run.duration_s / period).round() as u64;
        let limit = cfg.metrics.divergence_limit;
        let scenario = cfg.scenario;
        self.plant.apply_impulse_on_m2(scenario.initial_impulse_n_s());
        let x0 = *self.plant.state();
        let mut metrics = MetricsAccumulator::new(cfg.metrics, x0[1], x0[1] - x0[0], scenario.reference_m(0.0));
        let mut last_finite = 0.0;
        let mut non_finite = 0;
        let mut plant_steps = 0u64;
        let mut done = 0;
        let lagged = self.plant.actuator().lag_bandwidth_rad_s.is_some();
        'outer: for n in 0..controller_steps {
            let t = n as f64 * period;
            let x = *self.plant.state();
            let e = self.noise.current();
            let reading = SensorReading {
                step: n,
                time_s: t,
                y_m: x[1] + e[1],
                state_measured: [x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3]],
                reference_m: scenario.reference_m(t),
            };
            let mut u = self.controller.step(&reading);
            if !u.is_finite() {
                non_finite += 1;
                u = last_finite;
            }
            last_finite = u;
            record(&Sample {
                step: n,
                time_s: t,
                reference_m: reading.reference_m,
                y_measured_m: reading.y_m,
                state: [x[0], x[1], x[2], x[3]],
                spring_length_m: x[1] - x[0],
                u_command_n: u,
                u_applied_n: self.plant.applied_force_n(),
            });
            for i in 0..self.steps_per_control {
                // Force over the step: the lag output moves, an ideal actuator holds the command.
                let force_start = if lagged {
                    self.plant.applied_force_n()
                } else {
                    self.plant.saturate(u)
                };
                self.plant.step(u);
                self.noise.advance();
                plant_steps += 1;
                let xs = self.plant.state();
                let ts = t + (i + 1) as f64 * h;
                metrics.update(&StepSignals {
                    time_s: ts,
                    y_m: xs[1],
                    spring_length_m: xs[1] - xs[0],
                    reference_m: scenario.reference_m(ts),
                    force_start_n: force_start,
                    force_end_n: self.plant.applied_force_n(),
                    step_s: h,
                });
                if xs.iter().any(|v| v.is_nan() || v.abs() > limit) {
                    metrics.diverged(ts);
                    done = n + 1;
                    break 'outer;
                }
            }
            done = n + 1;
        }
        RunOutcome {
            metrics: metrics.finish(),
            controller_steps: done,
            plant_steps,
            non_finite_commands: non_finite,
        }
    }
}
