//! The simulated rig: the plant, its sensors (noise), the scenario and the metrics behind
//! the testbench's step protocol. The in-process loop and the plant-rt process both drive
//! this one type, which is why a lockstep IPC run reproduces an in-process run bit for bit.
//!
//! Protocol, per controller sample `n` at `t_n = n T`:
//! 1. [`SimulatedRig::reading`] gives sensor sample `n` (state at `t_n` plus noise);
//! 2. the controller answers with a command;
//! 3. [`SimulatedRig::advance`] holds that command over `[t_n, t_{n+1})` (`T / h` exact
//!    plant steps, metrics updated at every plant step) and moves to sample `n + 1`.

use crate::SensorReading;
use crate::config::{MetricsConfig, NoiseConfig, PlantConfig, RunSection};
use crate::metrics::{Metrics, MetricsAccumulator, StepSignals};
use crate::noise::MeasurementNoise;
use crate::plant::Plant;
use crate::scenario::Scenario;

/// A rig that cannot be built: the config field and what was expected.
pub type RigError = config_file::FieldError;

/// The true state at a controller sample, for recording (never shown to a controller).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    /// Sample index.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// `[x1, x2, x1_dot, x2_dot]`.
    pub state: [f64; 4],
    /// `L = x2 - x1`, m.
    pub spring_length_m: f64,
    /// Force acting on m1 now, N.
    pub u_applied_n: f64,
    /// Command held over the previous period after saturation, N.
    pub u_held_n: f64,
}

/// One settled controller sample of a run: what was measured, commanded and true. The one
/// record of a step that every loop (in-process, lockstep, real time) writes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepRecord {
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
    /// Command held over `[t_n, t_{n+1})` (the controller's answer, or the miss policy's), N.
    pub u_command_n: f64,
    /// Force acting on m1 at the sample time, N (actuator output).
    pub u_applied_n: f64,
}

impl StepRecord {
    /// The record of sample `reading` with true state `truth`, answered with `u_command_n`.
    pub fn new(reading: &SensorReading, truth: &TrueState, u_command_n: f64) -> Self {
        Self {
            step: reading.step,
            time_s: reading.time_s,
            reference_m: reading.reference_m,
            y_measured_m: reading.y_m,
            state: truth.state,
            spring_length_m: truth.spring_length_m,
            u_command_n,
            u_applied_n: truth.u_applied_n,
        }
    }
}

/// The plant side of the step protocol: what the loops (in-process, lockstep and real-time)
/// ask of a plant, whatever it is made of. [`SimulatedRig`] is the benchmark's; another plant
/// (an FMU, a rig adapter in process) implements the same five steps and runs in the same
/// loops. Implementations must not allocate, lock or do I/O in [`Rig::advance`]: it runs
/// once per controller period on the real-time path.
pub trait Rig {
    /// Controller samples in the run.
    fn total_samples(&self) -> u64;
    /// Sensor sample `n` (the current one): the state at `t_n` plus the noise of that instant.
    fn reading(&self) -> SensorReading;
    /// The true state at the current sample, for recording (never shown to a controller).
    fn true_state(&self) -> TrueState;
    /// Holds `command_n` (finite: the caller applies its miss policy first) over one
    /// controller period and moves to the next sample.
    fn advance(&mut self, command_n: f64);
    /// True once every sample has been answered or the plant diverged.
    fn finished(&self) -> bool;
    /// True if the state left the divergence limit.
    fn diverged(&self) -> bool;
    /// The paper's metrics so far.
    fn metrics(&self) -> Metrics;
    /// Why the plant itself stopped, if it failed (an FMU whose `doStep` returned an error):
    /// the run ends at once with this reason. The native plant never fails.
    fn fault(&self) -> Option<&str> {
        None
    }
    /// What the plant is, for the recording: an FMU's model name.
    fn plant_name(&self) -> &str {
        "acc_benchmark"
    }
    /// Names of the plant's own outputs beyond [`TrueState`] (an FMU's output variables), in
    /// the order of [`Rig::outputs`]. The native plant has none: its true state is all there is.
    fn output_names(&self) -> &[String] {
        &[]
    }
    /// True values (no noise) of [`Rig::output_names`] at the current sample.
    fn outputs(&self) -> &[f64] {
        &[]
    }
}

/// Plant, noise, scenario and metrics of one run.
#[derive(Debug, Clone)]
pub struct SimulatedRig {
    plant: Plant,
    noise: MeasurementNoise,
    scenario: Scenario,
    metrics: MetricsAccumulator,
    metrics_config: MetricsConfig,
    steps_per_control: u64,
    controller_period_s: f64,
    total_samples: u64,
    sample: u64,
    plant_steps: u64,
    diverged: bool,
    /// The metrics no longer accumulate ([`Self::freeze_metrics`]).
    metrics_frozen: bool,
}

impl SimulatedRig {
    /// Builds the rig and applies the scenario's initial condition.
    pub fn new(
        run: &RunSection,
        plant: &PlantConfig,
        scenario: Scenario,
        noise: &NoiseConfig,
        metrics: MetricsConfig,
    ) -> Result<Self, RigError> {
        let steps_per_control = run
            .steps_per_control()
            .map_err(|message| RigError::new("run.controller_period_s", message))?;
        let mut p = Plant::new(plant.parameters(), plant.actuator, run.plant_step_s)?;
        let noise = MeasurementNoise::new(noise, run.plant_step_s, run.seed)?;
        p.apply_impulse_on_m2(scenario.initial_impulse_n_s());
        let x0 = *p.state();
        let acc = MetricsAccumulator::new(metrics, x0[1], x0[1] - x0[0], scenario.reference_m(0.0));
        Ok(Self {
            plant: p,
            noise,
            scenario,
            metrics: acc,
            metrics_config: metrics,
            steps_per_control,
            controller_period_s: run.controller_period_s,
            total_samples: (run.duration_s / run.controller_period_s).round() as u64,
            sample: 0,
            metrics_frozen: false,
            plant_steps: 0,
            diverged: false,
        })
    }

    /// The plant (for analysis).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Index of the current controller sample.
    pub fn sample(&self) -> u64 {
        self.sample
    }

    /// Controller samples in the run.
    pub fn total_samples(&self) -> u64 {
        self.total_samples
    }

    /// Plant steps integrated so far.
    pub fn plant_steps(&self) -> u64 {
        self.plant_steps
    }

    /// True once every sample has been answered or the loop diverged.
    pub fn finished(&self) -> bool {
        self.diverged || self.sample >= self.total_samples
    }

    /// True if the state exceeded the divergence limit.
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// Simulated time of the current sample, s.
    pub fn time_s(&self) -> f64 {
        self.sample as f64 * self.controller_period_s
    }

    /// Sensor sample `n`: the state at `t_n` plus the noise of that instant.
    #[inline]
    pub fn reading(&self) -> SensorReading {
        let x = self.plant.state();
        let e = self.noise.current();
        let t = self.time_s();
        SensorReading {
            step: self.sample,
            time_s: t,
            y_m: x[1] + e[1],
            state_measured: [x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3]],
            reference_m: self.scenario.reference_m(t),
        }
    }

    /// The true state at the current sample.
    pub fn true_state(&self) -> TrueState {
        let x = self.plant.state();
        TrueState {
            step: self.sample,
            time_s: self.time_s(),
            state: [x[0], x[1], x[2], x[3]],
            spring_length_m: x[1] - x[0],
            u_applied_n: self.plant.applied_force_n(),
            u_held_n: self.plant.applied_command_n(),
        }
    }

    /// Holds `command_n` (must be finite: the caller applies its miss policy first) over
    /// one controller period and moves to the next sample.
    #[inline]
    pub fn advance(&mut self, command_n: f64) {
        let h = self.plant.step_s();
        let t = self.time_s();
        let lagged = self.plant.actuator().lag_bandwidth_rad_s.is_some();
        let limit = self.metrics_config.divergence_limit;
        for i in 0..self.steps_per_control {
            // Force over the step: the lag output moves, an ideal actuator holds the command.
            let force_start = if lagged {
                self.plant.applied_force_n()
            } else {
                self.plant.saturate(command_n)
            };
            self.plant.step(command_n);
            self.noise.advance();
            self.plant_steps += 1;
            let xs = self.plant.state();
            let ts = t + (i + 1) as f64 * h;
            if !self.metrics_frozen {
                self.metrics.update(&StepSignals {
                    time_s: ts,
                    y_m: xs[1],
                    spring_length_m: xs[1] - xs[0],
                    reference_m: self.scenario.reference_m(ts),
                    force_start_n: force_start,
                    force_end_n: self.plant.applied_force_n(),
                    step_s: h,
                });
            }
            if xs.iter().any(|v| v.is_nan() || v.abs() > limit) {
                self.metrics.diverged(ts);
                self.diverged = true;
                break;
            }
        }
        self.sample += 1;
    }

    /// The metrics so far.
    pub fn metrics(&self) -> Metrics {
        self.metrics.finish()
    }

    /// Stops accumulating the metrics: from now on [`Self::metrics`] are those of the
    /// samples so far, except that a later divergence is still recorded (its time in
    /// `diverged_at_s`, and [`Self::diverged`]). For a run that goes on past its metrics'
    /// duration for another criterion, which then need not pay for them.
    pub fn freeze_metrics(&mut self) {
        self.metrics_frozen = true;
    }
}

impl Rig for SimulatedRig {
    fn total_samples(&self) -> u64 {
        SimulatedRig::total_samples(self)
    }
    #[inline]
    fn reading(&self) -> SensorReading {
        SimulatedRig::reading(self)
    }
    fn true_state(&self) -> TrueState {
        SimulatedRig::true_state(self)
    }
    #[inline]
    fn advance(&mut self, command_n: f64) {
        SimulatedRig::advance(self, command_n)
    }
    fn finished(&self) -> bool {
        SimulatedRig::finished(self)
    }
    fn diverged(&self) -> bool {
        SimulatedRig::diverged(self)
    }
    fn metrics(&self) -> Metrics {
        SimulatedRig::metrics(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ActuatorConfig, NoiseConfig, PlantConfig, RunSection};

    fn rig(duration_s: f64, divergence_limit: f64) -> SimulatedRig {
        let run = RunSection {
            name: None,
            duration_s,
            plant_step_s: 0.001,
            controller_period_s: 0.001,
            seed: 3,
        };
        let plant = PlantConfig {
            m1_kg: 1.0,
            m2_kg: 1.0,
            k_n_per_m: 1.0,
            actuator: ActuatorConfig::default(),
        };
        let metrics = MetricsConfig {
            divergence_limit,
            ..MetricsConfig::default()
        };
        SimulatedRig::new(
            &run,
            &plant,
            Scenario::ImpulseOnM2 { impulse_n_s: 1.0 },
            &NoiseConfig::default(),
            metrics,
        )
        .expect("builds")
    }

    #[test]
    fn frozen_metrics_stay_those_of_the_freeze_and_still_record_a_divergence() {
        // A constant push: the masses drift away and pass the 50 m limit after about 10 s.
        let mut live = rig(20.0, 50.0);
        let mut frozen = rig(20.0, 50.0);
        for _ in 0..3000 {
            live.advance(1.0);
            frozen.advance(1.0);
        }
        let at_freeze = frozen.metrics();
        assert_eq!(at_freeze, live.metrics());
        frozen.freeze_metrics();
        while !frozen.finished() && !frozen.diverged() {
            live.advance(1.0);
            frozen.advance(1.0);
        }
        assert!(frozen.diverged() && live.diverged(), "the drift diverges within 20 s");
        let diverged_at = live.metrics().diverged_at_s;
        assert!(diverged_at.is_some_and(|t| t > 3.0));
        let after = frozen.metrics();
        assert_eq!(after.diverged_at_s, diverged_at, "the divergence is recorded");
        // What the samples accumulate stays as at the freeze (t_y and t_L now read
        // "unstable", as they do for any diverged run).
        let accumulated = |m: &Metrics| {
            [
                m.y_max_m,
                m.y_abs_max_m,
                m.u_abs_max_n,
                m.effort_abs_n_s,
                m.effort_signed_n_s,
                m.simulated_s,
            ]
        };
        assert_eq!(accumulated(&after), accumulated(&at_freeze), "nothing else moved");
        assert_ne!(
            live.metrics().y_abs_max_m,
            at_freeze.y_abs_max_m,
            "the live metrics did"
        );
    }
}
