//! The ACC benchmark plant as an FMI 3.0 co-simulation FMU.
//!
//! The model is `plant_rt::Plant` itself (the exact zero-order-hold step, actuator lag and
//! saturation), so the FMU steps bit for bit like the native plant. Variables, with units
//! (declared types in the modelDescription):
//!
//! | variable | causality | unit | meaning |
//! |---|---|---|---|
//! | `u` | input | N | force command on m1, held over each step |
//! | `m1`, `m2` | parameter | kg | masses |
//! | `k` | parameter | N/m | spring constant |
//! | `lag_bandwidth` | parameter | rad/s | actuator lag `w / (s + w)`; 0 = ideal actuator |
//! | `saturation` | parameter | N | command limit; 0 = none |
//! | `impulse_m2` | parameter | N.s | impulse on m2 at t = 0 (Scenario 1) |
//! | `step` | parameter | s | internal fixed step; `doStep` takes whole multiples of it |
//! | `x1`, `x2` | output | m | positions (`x2` is the benchmark's measured `y`) |
//! | `v1`, `v2` | output | m/s | velocities |
//! | `spring_length` | output | m | `L = x2 - x1` |
//! | `force` | output | N | force acting on m1 (actuator output) |
//!
//! Packed by `testbench export-fmu OUT.fmu` ([`export`]).

pub mod export;

use fmi::fmi3::{Fmi3Error, Fmi3Res};
use fmi_export::FmuModel;
use fmi_export::fmi3::{CSDoStepResult, Context, DefaultLoggingCategory, UserModel};
use plant_rt::{ActuatorConfig, Plant, TwoMassSpring};

/// The benchmark plant behind the FMI 3.0 API.
#[derive(FmuModel, Default, Debug)]
#[model(
    description = "ACC robust control benchmark: two masses, one spring, actuator lag and saturation",
    model_exchange = false,
    co_simulation = true,
    user_model = false
)]
pub struct BenchmarkPlant {
    /// Force command on m1, N
    #[variable(causality = Input, variability = Continuous, start = 0.0)]
    u: f64,
    /// Mass of the actuated body, kg
    #[variable(causality = Parameter, variability = Fixed, start = 1.0, initial = Exact)]
    m1: f64,
    /// Mass of the sensed body, kg
    #[variable(causality = Parameter, variability = Fixed, start = 1.0, initial = Exact)]
    m2: f64,
    /// Spring constant, N/m
    #[variable(causality = Parameter, variability = Fixed, start = 1.0, initial = Exact)]
    k: f64,
    /// Actuator lag bandwidth w of w/(s+w), rad/s; 0 is an ideal actuator
    #[variable(causality = Parameter, variability = Fixed, start = 0.0, initial = Exact)]
    lag_bandwidth: f64,
    /// Command limit |u| <= saturation, N; 0 is no limit
    #[variable(causality = Parameter, variability = Fixed, start = 0.0, initial = Exact)]
    saturation: f64,
    /// Impulse on m2 at t = 0, N.s
    #[variable(causality = Parameter, variability = Fixed, start = 0.0, initial = Exact)]
    impulse_m2: f64,
    /// Internal fixed step, s: doStep takes whole multiples of it
    #[variable(causality = Parameter, variability = Fixed, start = 0.001, initial = Exact)]
    step: f64,
    /// Position of m1, m
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    x1: f64,
    /// Position of m2 (the measured y), m
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    x2: f64,
    /// Velocity of m1, m/s
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    v1: f64,
    /// Velocity of m2, m/s
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    v2: f64,
    /// Spring length L = x2 - x1, m
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    spring_length: f64,
    /// Force acting on m1 (actuator output), N
    #[variable(causality = Output, variability = Continuous, initial = Calculated)]
    force: f64,

    plant: Option<Plant>,
}

/// Variable name to unit, for the modelDescription's declared types.
pub const UNITS: &[(&str, &str)] = &[
    ("u", "N"),
    ("m1", "kg"),
    ("m2", "kg"),
    ("k", "N/m"),
    ("lag_bandwidth", "rad/s"),
    ("saturation", "N"),
    ("impulse_m2", "N.s"),
    ("step", "s"),
    ("x1", "m"),
    ("x2", "m"),
    ("v1", "m/s"),
    ("v2", "m/s"),
    ("spring_length", "m"),
    ("force", "N"),
];

impl BenchmarkPlant {
    fn build(&self) -> Result<Plant, String> {
        let positive_or_none = |v: f64| (v > 0.0).then_some(v);
        let actuator = ActuatorConfig {
            lag_bandwidth_rad_s: positive_or_none(self.lag_bandwidth),
            saturation_n: positive_or_none(self.saturation),
        };
        let params = TwoMassSpring {
            m1_kg: self.m1,
            m2_kg: self.m2,
            k_n_per_m: self.k,
        };
        let mut plant = Plant::new(params, actuator, self.step).map_err(|e| e.to_string())?;
        if !self.impulse_m2.is_finite() {
            return Err(format!("impulse_m2: expected a finite number, got {}", self.impulse_m2));
        }
        plant.apply_impulse_on_m2(self.impulse_m2);
        Ok(plant)
    }

    fn publish(&mut self) {
        if let Some(p) = &self.plant {
            let x = p.state();
            self.x1 = x[0];
            self.x2 = x[1];
            self.v1 = x[2];
            self.v2 = x[3];
            self.spring_length = p.spring_length_m();
            // The force over the coming step: the lag's output, or the saturated command
            // that an ideal actuator applies at once (direct feedthrough of u).
            self.force = if p.actuator().lag_bandwidth_rad_s.is_some() {
                p.applied_force_n()
            } else {
                p.saturate(self.u)
            };
        }
    }
}

impl UserModel for BenchmarkPlant {
    type LoggingCategory = DefaultLoggingCategory;

    fn configurate(&mut self, context: &dyn Context<Self>) -> Result<(), Fmi3Error> {
        match self.build() {
            Ok(p) => {
                self.plant = Some(p);
                self.publish();
                Ok(())
            }
            Err(message) => {
                context.log(
                    Fmi3Error::Error.into(),
                    DefaultLoggingCategory::default(),
                    format_args!("{message}"),
                );
                Err(Fmi3Error::Error)
            }
        }
    }

    fn calculate_values(&mut self, _context: &dyn Context<Self>) -> Result<Fmi3Res, Fmi3Error> {
        self.publish();
        Ok(Fmi3Res::OK)
    }

    fn do_step(
        &mut self,
        context: &mut dyn Context<Self>,
        current_communication_point: f64,
        communication_step_size: f64,
        _no_set_fmu_state_prior_to_current_point: bool,
    ) -> Result<CSDoStepResult, Fmi3Error> {
        let u = self.u;
        let Some(plant) = self.plant.as_mut() else {
            return Err(Fmi3Error::Error);
        };
        let ratio = communication_step_size / plant.step_s();
        let steps = ratio.round();
        if !u.is_finite() || !ratio.is_finite() || steps < 1.0 || (ratio - steps).abs() > 1e-9 * ratio {
            context.log(
                Fmi3Error::Error.into(),
                DefaultLoggingCategory::default(),
                format_args!(
                    "doStep: expected a finite u and a step that is a whole multiple of step = {} s, got u = {u}, h = {communication_step_size} s",
                    plant.step_s()
                ),
            );
            return Err(Fmi3Error::Error);
        }
        for _ in 0..steps as u64 {
            plant.step(u);
        }
        self.publish();
        let end = current_communication_point + communication_step_size;
        context.set_time(end);
        Ok(CSDoStepResult::completed(end))
    }
}

fmi_export::export_fmu!(BenchmarkPlant);
