//! The fixed-step plant: exact zero-order-hold discretization, actuator lag and saturation.

use crate::config::ActuatorConfig;
use crate::model::TwoMassSpring;
use nalgebra::DMatrix;

/// Size of the step-time state: `[x1, x2, x1_dot, x2_dot, actuator_force]`. Without an
/// actuator lag the last entry stays zero and the command acts on m1 directly.
pub const PLANT_STATES: usize = 5;

/// A plant that cannot be built: the parameter's config field and what was expected.
pub type PlantError = config_file::FieldError;

/// The benchmark plant stepped at a fixed period with the command held over each step
/// (zero-order hold). The transition matrices come from the matrix exponential of the
/// continuous model, so a step is exact for any step size, never Euler.
#[derive(Debug, Clone)]
pub struct Plant {
    params: TwoMassSpring,
    actuator: ActuatorConfig,
    step_s: f64,
    transition: [[f64; PLANT_STATES]; PLANT_STATES],
    from_command: [f64; PLANT_STATES],
    state: [f64; PLANT_STATES],
    applied_command: f64,
}

fn positive(field: &'static str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PlantError::new(field, format!("expected a finite number > 0, got {v}")))
    }
}

impl Plant {
    /// A plant at rest with the given parameters, actuator and step size.
    pub fn new(params: TwoMassSpring, actuator: ActuatorConfig, step_s: f64) -> Result<Self, PlantError> {
        let mut plant = Self {
            params,
            actuator,
            step_s,
            transition: [[0.0; PLANT_STATES]; PLANT_STATES],
            from_command: [0.0; PLANT_STATES],
            state: [0.0; PLANT_STATES],
            applied_command: 0.0,
        };
        plant.rebuild()?;
        Ok(plant)
    }

    /// Changes the physical parameters and recomputes the discretization; the state is kept.
    pub fn set_parameters(&mut self, params: TwoMassSpring) -> Result<(), PlantError> {
        let old = self.params;
        self.params = params;
        if let Err(e) = self.rebuild() {
            self.params = old;
            return Err(e);
        }
        Ok(())
    }

    fn rebuild(&mut self) -> Result<(), PlantError> {
        positive("plant.m1_kg", self.params.m1_kg)?;
        positive("plant.m2_kg", self.params.m2_kg)?;
        positive("plant.k_n_per_m", self.params.k_n_per_m)?;
        positive("run.plant_step_s", self.step_s)?;
        if let Some(w) = self.actuator.lag_bandwidth_rad_s {
            positive("plant.actuator.lag_bandwidth_rad_s", w)?;
        }
        if let Some(s) = self.actuator.saturation_n {
            positive("plant.actuator.saturation_n", s)?;
        }
        let (a, b) = self.continuous();
        let (ad, bd) = lti::state_space::zoh_matrices(&a, &b, self.step_s);
        let n = a.nrows();
        self.transition = [[0.0; PLANT_STATES]; PLANT_STATES];
        self.from_command = [0.0; PLANT_STATES];
        for i in 0..n {
            for j in 0..n {
                self.transition[i][j] = ad[(i, j)];
            }
            self.from_command[i] = bd[(i, 0)];
        }
        Ok(())
    }

    /// Continuous `(A, B)` from the command to the step-time state (4 states without an
    /// actuator lag, 5 with it).
    pub fn continuous(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let a4 = self.params.state_matrix();
        let b4 = self.params.control_matrix();
        match self.actuator.lag_bandwidth_rad_s {
            None => (a4, b4),
            Some(w) => {
                let mut a = DMatrix::zeros(5, 5);
                a.view_mut((0, 0), (4, 4)).copy_from(&a4);
                a[(2, 4)] = 1.0 / self.params.m1_kg;
                a[(4, 4)] = -w;
                let mut b = DMatrix::zeros(5, 1);
                b[(4, 0)] = w;
                (a, b)
            }
        }
    }

    /// The plant parameters.
    pub fn parameters(&self) -> TwoMassSpring {
        self.params
    }

    /// The actuator model.
    pub fn actuator(&self) -> ActuatorConfig {
        self.actuator
    }

    /// Step size in seconds.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Step-time state `[x1, x2, x1_dot, x2_dot, actuator_force]`.
    pub fn state(&self) -> &[f64; PLANT_STATES] {
        &self.state
    }

    /// Overwrites the state (initial conditions, impulses).
    pub fn set_state(&mut self, state: [f64; PLANT_STATES]) {
        self.state = state;
    }

    /// Applies an impulse of `impulse_n_s` newton-seconds to m2: an instant change of its
    /// velocity by `impulse / m2` (the exact response to a Dirac disturbance `w`).
    pub fn apply_impulse_on_m2(&mut self, impulse_n_s: f64) {
        self.state[3] += impulse_n_s / self.params.m2_kg;
    }

    /// Spring length `L = x2 - x1`, metres.
    pub fn spring_length_m(&self) -> f64 {
        self.state[1] - self.state[0]
    }

    /// Force acting on m1 now, newtons: the actuator output with a lag model, otherwise the
    /// saturated command being held.
    pub fn applied_force_n(&self) -> f64 {
        if self.actuator.lag_bandwidth_rad_s.is_some() {
            self.state[4]
        } else {
            self.applied_command
        }
    }

    /// The command after saturation, as held over the last step.
    pub fn applied_command_n(&self) -> f64 {
        self.applied_command
    }

    /// Saturates a command to the actuator limit.
    #[inline]
    pub fn saturate(&self, command_n: f64) -> f64 {
        match self.actuator.saturation_n {
            Some(limit) => command_n.clamp(-limit, limit),
            None => command_n,
        }
    }

    /// Advances one step with `command_n` held (after saturation). The caller guarantees a
    /// finite command (the loops enforce their miss policy before calling this).
    #[inline]
    pub fn step(&mut self, command_n: f64) {
        let u = self.saturate(command_n);
        self.applied_command = u;
        let x = self.state;
        let mut next = [0.0; PLANT_STATES];
        for (i, slot) in next.iter_mut().enumerate() {
            let row = &self.transition[i];
            let mut acc = self.from_command[i] * u;
            for j in 0..PLANT_STATES {
                acc += row[j] * x[j];
            }
            *slot = acc;
        }
        self.state = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant(k: f64, step_s: f64) -> Plant {
        Plant::new(
            TwoMassSpring {
                m1_kg: 1.0,
                m2_kg: 1.0,
                k_n_per_m: k,
            },
            ActuatorConfig::default(),
            step_s,
        )
        .expect("valid")
    }

    #[test]
    fn free_response_matches_the_analytic_modes() {
        // Impulse on m2 of the free plant: the centre of mass moves at p/(m1+m2) (rigid-body
        // mode) and the spring rings at w = sqrt(2k): L(t) = (v0 / w) sin(w t).
        let k = 1.7;
        let mut p = plant(k, 0.001);
        p.apply_impulse_on_m2(1.0);
        let w = (2.0 * k).sqrt();
        for n in 1..=20_000 {
            p.step(0.0);
            let t = n as f64 * 0.001;
            let x = p.state();
            let centre = 0.5 * (x[0] + x[1]);
            assert!((centre - 0.5 * t).abs() < 1e-9, "rigid-body mode at t={t}");
            let l = x[1] - x[0];
            assert!((l - (1.0 / w) * (w * t).sin()).abs() < 1e-9, "flexible mode at t={t}");
        }
    }

    #[test]
    fn undamped_spring_conserves_energy_for_any_step() {
        for step in [1e-4, 1e-3, 0.05, 0.3] {
            let mut p = plant(2.0, step);
            p.set_state([0.1, -0.2, 0.3, 0.05, 0.0]);
            let energy = |p: &Plant| {
                let x = nalgebra::DVector::from_row_slice(&p.state()[..4]);
                p.parameters().energy_j(&x)
            };
            let e0 = energy(&p);
            for _ in 0..5000 {
                p.step(0.0);
            }
            assert!((energy(&p) - e0).abs() < 1e-9 * e0.max(1.0), "step {step}");
        }
    }

    #[test]
    fn constant_force_accelerates_the_centre_of_mass() {
        // Momentum grows by F t, whatever the spring does.
        let mut p = plant(1.0, 0.01);
        for _ in 0..1000 {
            p.step(0.5);
        }
        let x = p.state();
        assert!((x[2] + x[3] - 0.5 * 10.0).abs() < 1e-9);
    }

    #[test]
    fn actuator_lag_reaches_the_command_with_its_time_constant() {
        let mut p = Plant::new(
            TwoMassSpring::NOMINAL,
            ActuatorConfig {
                lag_bandwidth_rad_s: Some(40.0),
                saturation_n: Some(1.0),
            },
            0.001,
        )
        .expect("valid");
        for _ in 0..25 {
            p.step(5.0); // saturated to 1
        }
        // After one time constant (25 ms) the lag output is 1 - e^-1 of the saturated command.
        assert!((p.applied_force_n() - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
        assert_eq!(p.applied_command_n(), 1.0);
    }

    #[test]
    fn bad_parameters_are_refused_and_the_old_ones_kept() {
        let mut p = plant(1.0, 0.001);
        let err = p.set_parameters(TwoMassSpring {
            m1_kg: -1.0,
            m2_kg: 1.0,
            k_n_per_m: 1.0,
        });
        assert!(matches!(
            err,
            Err(PlantError { field, .. }) if field == "plant.m1_kg"
        ));
        assert_eq!(
            p.parameters(),
            TwoMassSpring {
                m1_kg: 1.0,
                m2_kg: 1.0,
                k_n_per_m: 1.0
            }
        );
        assert!(Plant::new(TwoMassSpring::NOMINAL, ActuatorConfig::default(), 0.0).is_err());
    }
}
