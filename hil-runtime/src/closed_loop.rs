//! The in-process closed loop, stepped in lockstep: a rig ([`AnyRig`]) and a controller.
//!
//! The step protocol is the rig's (see `plant_rt::rig`), the same one the real-time
//! processes follow, so an in-process run and a lockstep IPC run of the same config and
//! seed produce the same samples bit for bit.

use crate::plant_model::AnyRig;
use crate::run_config::RunConfig;
use controller_rt::Controller;
use plant_rt::metrics::Metrics;
use plant_rt::rig::Rig;
use serde::Serialize;

/// A build error: the config field and what was expected.
pub type BuildError = config_file::FieldError;

/// One controller sample of a run: the step record every loop writes
/// ([`plant_rt::rig::StepRecord`]).
pub type Sample = plant_rt::rig::StepRecord;

/// One step of [`ClosedLoop::run_observed`].
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// The sample, as [`ClosedLoop::run`] gives it.
    pub sample: Sample,
    /// What the controller read (measured y, measured states, reference).
    pub reading: &'a plant_rt::SensorReading,
    /// The controller after its step.
    pub controller: &'a Controller,
    /// Wall time of the controller's step, ns.
    pub execution_ns: u64,
    /// The plant's named outputs at the sample ([`Rig::outputs`]; none for the native plant).
    pub outputs: &'a [f64],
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
    /// Why the plant itself failed and ended the run early (an FMU's `doStep` error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_fault: Option<String>,
}

/// Rig and controller of one run.
#[derive(Debug)]
pub struct ClosedLoop {
    rig: AnyRig,
    controller: Controller,
}

impl ClosedLoop {
    /// Builds every part of a config (an FMU plant unpacked under `$TMPDIR/acc-hil-fmu`).
    pub fn new(config: &RunConfig) -> Result<Self, BuildError> {
        Self::with_rig(config, config.rig()?)
    }

    /// Builds the controller of a config around `rig`.
    pub fn with_rig(config: &RunConfig, rig: AnyRig) -> Result<Self, BuildError> {
        let controller = Controller::from_config(&config.controller, config.run.controller_period_s)?;
        Ok(Self { rig, controller })
    }

    /// The benchmark plant (for analysis), `None` for an FMU plant.
    pub fn plant(&self) -> Option<&plant_rt::Plant> {
        self.rig.benchmark_plant()
    }

    /// The rig.
    pub fn rig(&self) -> &AnyRig {
        &self.rig
    }

    /// The controller (for analysis).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Runs the whole scenario, calling `record` with every controller sample.
    pub fn run(self, mut record: impl FnMut(&Sample)) -> RunOutcome {
        self.drive(false, |step| record(&step.sample))
    }

    /// [`Self::run`], handing the callback each step with the reading the controller got,
    /// the controller after its step (for [`Controller::introspection`]) and the step's
    /// execution time: the same samples bit for bit, for recorders.
    pub fn run_observed(self, observe: impl FnMut(&StepView<'_>)) -> RunOutcome {
        self.drive(true, observe)
    }

    fn drive(mut self, timed: bool, mut each: impl FnMut(&StepView<'_>)) -> RunOutcome {
        let mut last_finite = 0.0;
        let mut non_finite = 0;
        while !self.rig.finished() {
            let reading = self.rig.reading();
            let truth = self.rig.true_state();
            let started = timed.then(std::time::Instant::now);
            let mut u = self.controller.step(&reading);
            let execution_ns = started.map_or(0, |t| u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX));
            if !u.is_finite() {
                non_finite += 1;
                u = last_finite;
            }
            last_finite = u;
            each(&StepView {
                sample: Sample::new(&reading, &truth, u),
                reading: &reading,
                controller: &self.controller,
                execution_ns,
                outputs: self.rig.outputs(),
            });
            self.rig.advance(u);
        }
        RunOutcome {
            metrics: self.rig.metrics(),
            controller_steps: self.rig.sample(),
            plant_steps: self.rig.plant_steps(),
            non_finite_commands: non_finite,
            plant_fault: self.rig.fault().map(str::to_string),
        }
    }
}
