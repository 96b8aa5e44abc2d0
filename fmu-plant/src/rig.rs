//! [`FmuRig`]: an FMU behind the step protocol, with the benchmark's noise, scenario and
//! metrics. One `doStep` per plant step (`[run].plant_step_s`), the command held over the
//! controller period, the metrics updated after every step, exactly as
//! [`plant_rt::SimulatedRig`] does for the native plant.

use crate::config::FmuPlantConfig;
use crate::fmu::{Causality, Description, Instance, Unpacked};
use crate::{FmuError, python};
use plant_rt::config::{MetricsConfig, NoiseConfig, RunSection};
use plant_rt::metrics::{Metrics, MetricsAccumulator, StepSignals};
use plant_rt::rig::{Rig, RigError, TrueState};
use plant_rt::{MeasurementNoise, Scenario, SensorReading};
use std::path::Path;

/// Where each mapped output sits in the value buffer read after every step.
#[derive(Debug, Clone, PartialEq)]
struct Mapping {
    input: u32,
    /// Value references of the outputs read after every step, each once: those recorded by
    /// name (`outputs.record`, by default every real output), then the mapped ones.
    outputs: Vec<u32>,
    /// Their names, in the same order.
    names: Vec<String>,
    /// Where the mapped outputs (`y`, `state`, `spring_length`, `force`) sit in `outputs`,
    /// each once, and their value references: read after every internal step, since the
    /// metrics and the divergence check need them; the others only once per sample.
    mapped: Vec<usize>,
    mapped_vrs: Vec<u32>,
    y: usize,
    state: Option<[usize; 4]>,
    spring_length: Option<usize>,
    force: Option<usize>,
    start_values: Vec<(u32, f64)>,
    impulse: Option<u32>,
}

const OUTPUTS: &[Causality] = &[Causality::Output];
const SETTABLE: &[Causality] = &[Causality::Parameter, Causality::Input, Causality::Local];

impl Mapping {
    fn resolve(d: &Description, cfg: &FmuPlantConfig, scenario: Scenario) -> Result<Self, FmuError> {
        let input = d.real("plant.input", &cfg.input, &[Causality::Input])?;
        // Read after every step: the outputs recorded by name (by default every real output
        // of the FMU, in modelDescription order), then the mapped ones not among them.
        let mut names: Vec<String> = match &cfg.outputs.record {
            Some(list) => {
                for name in list {
                    d.real("plant.outputs.record", name, OUTPUTS)?;
                }
                let mut unique: Vec<String> = Vec::with_capacity(list.len());
                for name in list {
                    if !unique.contains(name) {
                        unique.push(name.clone());
                    }
                }
                unique
            }
            None => d
                .variables
                .iter()
                .filter(|v| v.is_real && v.causality == Causality::Output)
                .map(|v| v.name.clone())
                .collect(),
        };
        let mapped = cfg.outputs.all();
        for name in &mapped {
            d.real(&field_of(cfg, name), name, OUTPUTS)?;
            if !names.iter().any(|n| n == name) {
                names.push(name.to_string());
            }
        }
        let mut outputs = Vec::with_capacity(names.len());
        for name in &names {
            outputs.push(d.real("plant.outputs.record", name, OUTPUTS)?);
        }
        let at = |name: &str| names.iter().position(|n| n == name).unwrap_or(0);
        // `all()` names each mapped output once.
        let mapped_at: Vec<usize> = mapped.iter().map(|n| at(n)).collect();
        let mapped_vrs = mapped_at.iter().map(|&i| outputs[i]).collect();
        let state = cfg
            .outputs
            .state
            .as_ref()
            .map(|s| [at(&s[0]), at(&s[1]), at(&s[2]), at(&s[3])]);
        let mut start_values = Vec::with_capacity(cfg.start_values.len());
        for (name, value) in &cfg.start_values {
            let field = format!("plant.start_values.{name}");
            if !value.is_finite() {
                return Err(FmuError::new(field, format!("expected a finite number, got {value}")));
            }
            start_values.push((d.real(&field, name, SETTABLE)?, *value));
        }
        let impulse_n_s = scenario.initial_impulse_n_s();
        let impulse = match &cfg.impulse_parameter {
            Some(p) => Some(d.real("plant.impulse_parameter", p, &[Causality::Parameter])?),
            None if impulse_n_s != 0.0 => {
                return Err(FmuError::new(
                    "plant.impulse_parameter",
                    format!(
                        "the scenario applies an impulse of {impulse_n_s} N.s at t = 0: expected the name of the FMU parameter that receives it"
                    ),
                ));
            }
            None => None,
        };
        Ok(Self {
            input,
            outputs,
            y: at(&cfg.outputs.y),
            state,
            spring_length: cfg.outputs.spring_length.as_deref().map(at),
            force: cfg.outputs.force.as_deref().map(at),
            names,
            mapped: mapped_at,
            mapped_vrs,
            start_values,
            impulse,
        })
    }
}

fn field_of(cfg: &FmuPlantConfig, name: &str) -> String {
    let o = &cfg.outputs;
    if o.y == name {
        "plant.outputs.y".into()
    } else if o.state.as_ref().is_some_and(|s| s.iter().any(|n| n == name)) {
        "plant.outputs.state".into()
    } else if o.spring_length.as_deref() == Some(name) {
        "plant.outputs.spring_length".into()
    } else {
        "plant.outputs.force".into()
    }
}

/// Opens the FMU of `cfg` and checks the config against its modelDescription (variables,
/// causalities, co-simulation, the platform binary) without instantiating it: what the
/// launcher validates before it starts any process. Returns the names of the outputs the rig
/// will read and publish ([`Rig::output_names`]).
pub fn check(cfg: &FmuPlantConfig, scenario: Scenario, unpack_into: &Path) -> Result<Vec<String>, FmuError> {
    let unpacked = Unpacked::open(&cfg.fmu_file, unpack_into)?;
    Ok(check_unpacked(&unpacked, cfg, scenario)?.names)
}

fn check_unpacked(u: &Unpacked, cfg: &FmuPlantConfig, scenario: Scenario) -> Result<Mapping, FmuError> {
    let d = u.description();
    if !d.co_simulation {
        return Err(FmuError::new(
            "plant.fmu_file",
            format!(
                "{}: expected a co-simulation FMU, {:?} has no CoSimulation interface (model exchange only)",
                cfg.fmu_file.display(),
                d.model_name
            ),
        ));
    }
    if cfg.python.is_none() && python::is_pythonfmu(d.generation_tool.as_deref()) {
        return Err(FmuError::new(
            "plant.python",
            "this FMU was written with pythonfmu: expected the Python interpreter it runs on (the one with pythonfmu installed)",
        ));
    }
    u.binary()?;
    Mapping::resolve(d, cfg, scenario)
}

/// An FMU as the plant of one run.
pub struct FmuRig {
    // Field order is drop order: the instance is freed before its folder is removed.
    instance: Box<Instance>,
    unpacked: Unpacked,
    map: Mapping,
    values: Vec<f64>,
    /// The mapped outputs as read after an internal step (scattered into `values`).
    mapped_values: Vec<f64>,
    noise: MeasurementNoise,
    scenario: Scenario,
    metrics: MetricsAccumulator,
    metrics_config: MetricsConfig,
    plant_step_s: f64,
    steps_per_control: u64,
    controller_period_s: f64,
    total_samples: u64,
    sample: u64,
    plant_steps: u64,
    held_n: f64,
    diverged: bool,
    fault: Option<String>,
}

impl std::fmt::Debug for FmuRig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuRig")
            .field("model", &self.unpacked.description().model_name)
            .field("sample", &self.sample)
            .finish_non_exhaustive()
    }
}

fn init_failed(e: crate::fmu::CallError) -> FmuError {
    FmuError::new("plant.fmu_file", format!("the FMU refused its initialization: {}", e.0))
}

impl FmuRig {
    /// Unpacks the FMU into a new folder under `unpack_into`, instantiates it, sets the start
    /// values (and the scenario's impulse), initializes it at t = 0 and reads its outputs.
    pub fn new(
        run: &RunSection,
        cfg: &FmuPlantConfig,
        scenario: Scenario,
        noise: &NoiseConfig,
        metrics: MetricsConfig,
        unpack_into: &Path,
    ) -> Result<Self, RigError> {
        let steps_per_control = run
            .steps_per_control()
            .map_err(|message| RigError::new("run.controller_period_s", message))?;
        if let Some(p) = &cfg.python {
            python::prepare(p)?;
        }
        let unpacked = Unpacked::open(&cfg.fmu_file, unpack_into)?;
        let map = check_unpacked(&unpacked, cfg, scenario)?;
        let mut instance = Box::new(unpacked.instantiate("plant")?);
        for &(vr, v) in &map.start_values {
            instance.set_reals(&[vr], &[v]).map_err(init_failed)?;
        }
        if let Some(vr) = map.impulse {
            instance
                .set_reals(&[vr], &[scenario.initial_impulse_n_s()])
                .map_err(init_failed)?;
        }
        instance.initialize().map_err(init_failed)?;
        instance.set_reals(&[map.input], &[0.0]).map_err(init_failed)?;
        let mut values = vec![0.0; map.outputs.len()];
        instance.get_reals(&map.outputs, &mut values).map_err(init_failed)?;
        let noise = MeasurementNoise::new(noise, run.plant_step_s, run.seed)?;
        let y0 = values[map.y];
        let l0 = map.spring_length.map_or(0.0, |i| values[i]);
        let acc = MetricsAccumulator::new(metrics, y0, l0, scenario.reference_m(0.0));
        Ok(Self {
            instance,
            unpacked,
            mapped_values: vec![0.0; map.mapped.len()],
            map,
            values,
            noise,
            scenario,
            metrics: acc,
            metrics_config: metrics,
            plant_step_s: run.plant_step_s,
            steps_per_control,
            controller_period_s: run.controller_period_s,
            total_samples: (run.duration_s / run.controller_period_s).round() as u64,
            sample: 0,
            plant_steps: 0,
            held_n: 0.0,
            diverged: false,
            fault: None,
        })
    }

    /// Index of the current controller sample.
    pub fn sample(&self) -> u64 {
        self.sample
    }

    /// `doStep`s taken so far (plant steps).
    pub fn plant_steps(&self) -> u64 {
        self.plant_steps
    }

    fn time_s(&self) -> f64 {
        self.sample as f64 * self.controller_period_s
    }

    /// The true state: the mapped `state`, or, without one, `y` in the `x2` slot (the
    /// benchmark's `y` is `x2`) and zeros, so that the time series and the recording carry the
    /// true `y` of any FMU.
    fn state(&self) -> [f64; 4] {
        match self.map.state {
            Some(i) => [
                self.values[i[0]],
                self.values[i[1]],
                self.values[i[2]],
                self.values[i[3]],
            ],
            None => [0.0, self.values[self.map.y], 0.0, 0.0],
        }
    }

    fn force_now(&mut self, command_n: f64) -> Result<f64, crate::fmu::CallError> {
        match self.map.force {
            Some(i) => {
                let mut f = [0.0];
                self.instance.get_reals(&self.map.outputs[i..=i], &mut f)?;
                Ok(f[0])
            }
            None => Ok(command_n),
        }
    }

    fn step_once(&mut self, command_n: f64, t: f64) -> Result<f64, crate::fmu::CallError> {
        let force_start = self.force_now(command_n)?;
        self.instance.do_step(t, self.plant_step_s)?;
        self.instance.get_reals(&self.map.mapped_vrs, &mut self.mapped_values)?;
        for (&i, &v) in self.map.mapped.iter().zip(&self.mapped_values) {
            self.values[i] = v;
        }
        Ok(force_start)
    }
}

impl Rig for FmuRig {
    fn total_samples(&self) -> u64 {
        self.total_samples
    }

    fn reading(&self) -> SensorReading {
        let e = self.noise.current();
        let x = self.state();
        let t = self.time_s();
        SensorReading {
            step: self.sample,
            time_s: t,
            y_m: self.values[self.map.y] + e[1],
            state_measured: if self.map.state.is_some() {
                [x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3]]
            } else {
                [0.0, x[1] + e[1], 0.0, 0.0]
            },
            reference_m: self.scenario.reference_m(t),
        }
    }

    fn true_state(&self) -> TrueState {
        TrueState {
            step: self.sample,
            time_s: self.time_s(),
            state: self.state(),
            spring_length_m: self.map.spring_length.map_or(0.0, |i| self.values[i]),
            u_applied_n: self.map.force.map_or(self.held_n, |i| self.values[i]),
            u_held_n: self.held_n,
        }
    }

    fn advance(&mut self, command_n: f64) {
        if self.finished() {
            return;
        }
        let h = self.plant_step_s;
        let t = self.time_s();
        let limit = self.metrics_config.divergence_limit;
        self.held_n = command_n;
        if let Err(e) = self.instance.set_reals(&[self.map.input], &[command_n]) {
            self.fault = Some(format!("t = {t} s: {}", e.0));
            return;
        }
        for i in 0..self.steps_per_control {
            let ts_start = t + i as f64 * h;
            let force_start = match self.step_once(command_n, ts_start) {
                Ok(f) => f,
                Err(e) => {
                    self.fault = Some(format!("t = {ts_start} s: {}", e.0));
                    return;
                }
            };
            self.noise.advance();
            self.plant_steps += 1;
            let ts = t + (i + 1) as f64 * h;
            let force_end = self.map.force.map_or(command_n, |k| self.values[k]);
            self.metrics.update(&StepSignals {
                time_s: ts,
                y_m: self.values[self.map.y],
                spring_length_m: self.map.spring_length.map_or(0.0, |k| self.values[k]),
                reference_m: self.scenario.reference_m(ts),
                force_start_n: force_start,
                force_end_n: force_end,
                step_s: h,
            });
            if let Some(&i) = self.map.mapped.iter().find(|&&i| self.values[i].is_nan()) {
                // Not a plant state the loop can judge: refused like any sample that is not
                // a number, and the run ends (a NaN sensor reading would reach the controller).
                // Outputs that are only recorded are recorded as they are.
                self.fault = Some(format!(
                    "t = {ts} s: the FMU's output {:?} is not a number",
                    self.map.names[i]
                ));
                return;
            }
            if self.map.mapped.iter().any(|&i| self.values[i].abs() > limit) {
                self.metrics.diverged(ts);
                self.diverged = true;
                break;
            }
        }
        // The outputs that are only recorded, once per sample.
        if self.map.mapped.len() < self.map.outputs.len()
            && let Err(e) = self.instance.get_reals(&self.map.outputs, &mut self.values)
        {
            self.fault = Some(format!("t = {} s: {}", self.time_s(), e.0));
            return;
        }
        self.sample += 1;
    }

    fn finished(&self) -> bool {
        self.diverged || self.fault.is_some() || self.sample >= self.total_samples
    }

    fn diverged(&self) -> bool {
        self.diverged
    }

    fn metrics(&self) -> Metrics {
        self.metrics.finish()
    }

    fn fault(&self) -> Option<&str> {
        self.fault.as_deref()
    }

    fn plant_name(&self) -> &str {
        &self.unpacked.description().model_name
    }

    fn output_names(&self) -> &[String] {
        &self.map.names
    }

    fn outputs(&self) -> &[f64] {
        &self.values
    }
}

impl Drop for FmuRig {
    fn drop(&mut self) {
        self.instance.terminate();
    }
}
