//! Seeded measurement noise: zero-mean Gaussian, a new value every noise period, held
//! in between, one independent channel per measured state. `y` is the measurement of
//! `x2`, so it carries the `x2` channel.

use crate::config::NoiseConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Sample-and-hold Gaussian noise on the four measured states.
#[derive(Debug, Clone)]
pub struct MeasurementNoise {
    rng: ChaCha8Rng,
    normal: Option<Normal<f64>>,
    hold_steps: u64,
    steps_into_hold: u64,
    value: [f64; 4],
}

/// A noise source that cannot be built: the `[noise]` field and what was expected.
pub type NoiseError = config_file::FieldError;

impl MeasurementNoise {
    /// Noise for a plant stepped every `step_s`; the noise period must be a whole number of
    /// steps so that every run of the same seed draws the same values at the same times.
    pub fn new(config: &NoiseConfig, step_s: f64, seed: u64) -> Result<Self, NoiseError> {
        let normal = if config.enabled {
            if !(config.std.is_finite() && config.std >= 0.0) {
                return Err(NoiseError::new(
                    "noise.std",
                    format!("expected a finite number >= 0, got {}", config.std),
                ));
            }
            Some(Normal::new(0.0, config.std).map_err(|e| NoiseError::new("noise.std", e.to_string()))?)
        } else {
            None
        };
        let ratio = config.period_s / step_s;
        let hold_steps = ratio.round();
        if !(config.period_s.is_finite() && config.period_s > 0.0)
            || hold_steps < 1.0
            || (ratio - hold_steps).abs() > 1e-9 * ratio
        {
            return Err(NoiseError::new(
                "noise.period_s",
                format!(
                    "expected a positive whole multiple of the plant step {step_s} s, got {}",
                    config.period_s
                ),
            ));
        }
        let mut noise = Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            normal,
            hold_steps: hold_steps as u64,
            steps_into_hold: 0,
            value: [0.0; 4],
        };
        noise.draw();
        Ok(noise)
    }

    fn draw(&mut self) {
        if let Some(normal) = &self.normal {
            for v in &mut self.value {
                *v = normal.sample(&mut self.rng);
            }
        }
    }

    /// The noise on `[x1, x2, x1_dot, x2_dot]` for the current plant step.
    #[inline]
    pub fn current(&self) -> &[f64; 4] {
        &self.value
    }

    /// Moves to the next plant step, drawing new values at each noise period.
    #[inline]
    pub fn advance(&mut self) {
        self.steps_into_hold += 1;
        if self.steps_into_hold == self.hold_steps {
            self.steps_into_hold = 0;
            self.draw();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_held_for_the_period_and_reproducible() {
        let cfg = NoiseConfig::default();
        let mut a = MeasurementNoise::new(&cfg, 0.001, 7).expect("valid");
        let mut b = MeasurementNoise::new(&cfg, 0.001, 7).expect("valid");
        let mut changes = 0;
        let mut last = *a.current();
        let mut sum_sq = 0.0;
        let n = 200_000;
        for _ in 0..n {
            a.advance();
            b.advance();
            assert_eq!(a.current(), b.current());
            if *a.current() != last {
                changes += 1;
                last = *a.current();
            }
            sum_sq += a.current()[1] * a.current()[1];
        }
        assert_eq!(changes, n / 10);
        let std = (sum_sq / n as f64).sqrt();
        assert!((std - 0.02).abs() < 0.001, "std {std}");
    }

    #[test]
    fn period_must_be_a_multiple_of_the_step() {
        let cfg = NoiseConfig {
            enabled: true,
            std: 0.02,
            period_s: 0.0105,
        };
        assert!(MeasurementNoise::new(&cfg, 0.001, 1).is_err());
    }
}
