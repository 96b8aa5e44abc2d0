//! The paper's section V metrics, accumulated online at every plant step.
//!
//! - Settling (`t_y`, `t_L`): the time after which the signal stays inside its band until
//!   the end of the run (the last exit from the band, seen from the end), with the crossing
//!   interpolated linearly between plant steps. A signal outside its band at the end, or
//!   settling after the horizon, is reported as "above the horizon"; a diverging loop as
//!   "unstable".
//! - `y_max`: the largest `y`; `y_abs_max`: the largest `|y|`.
//! - Effort over the first `effort_window_s` (15 s): the integral of `|u|` (the paper's
//!   "total actuator output", which it compares) and of `u`, with `u` the force acting on m1
//!   (actuator output), integrated by the trapezoidal rule at the plant step.
//! - Step responses: overshoot in percent of the step.

use crate::config::MetricsConfig;
use serde::{Deserialize, Serialize};

/// A settling time as the paper reports it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Settling {
    /// Settled at `time_s` and stayed in the band to the end of the run.
    Settled {
        /// Seconds.
        time_s: f64,
    },
    /// Not settled within the horizon (printed as "> horizon").
    AboveHorizon {
        /// The horizon, seconds.
        horizon_s: f64,
    },
    /// The loop diverged.
    Unstable,
}

impl Settling {
    /// `Some(t)` if settled.
    pub fn time_s(&self) -> Option<f64> {
        match self {
            Settling::Settled { time_s } => Some(*time_s),
            _ => None,
        }
    }
}

impl std::fmt::Display for Settling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Settling::Settled { time_s } => write!(f, "{time_s:.1}"),
            Settling::AboveHorizon { horizon_s } => write!(f, ">{horizon_s:.0}"),
            Settling::Unstable => write!(f, "unstable"),
        }
    }
}

/// Whether `value` is inside the settling band `|value| <= band` (NaN is outside): the one
/// test of the settling metrics, for anyone who decides by it (the range searches' early
/// stop).
#[inline]
pub fn in_band(value: f64, band: f64) -> bool {
    value.abs() <= band
}

#[derive(Debug, Clone, Copy)]
struct BandTracker {
    band: f64,
    inside: bool,
    entered_at_s: f64,
    prev_t: f64,
    prev_abs: f64,
}

impl BandTracker {
    fn new(band: f64) -> Self {
        Self {
            band,
            inside: true,
            entered_at_s: 0.0,
            prev_t: 0.0,
            prev_abs: 0.0,
        }
    }

    #[inline]
    fn start(&mut self, t: f64, value: f64) {
        let a = value.abs();
        self.inside = in_band(value, self.band);
        self.entered_at_s = t;
        self.prev_t = t;
        self.prev_abs = a;
    }

    #[inline]
    fn update(&mut self, t: f64, value: f64) {
        let a = value.abs();
        let inside = in_band(value, self.band);
        if inside && !self.inside {
            let frac = (self.prev_abs - self.band) / (self.prev_abs - a);
            self.entered_at_s = self.prev_t + frac.clamp(0.0, 1.0) * (t - self.prev_t);
        }
        self.inside = inside;
        self.prev_t = t;
        self.prev_abs = a;
    }

    fn result(&self, horizon_s: f64, diverged: bool) -> Settling {
        if diverged {
            Settling::Unstable
        } else if self.inside && self.entered_at_s <= horizon_s {
            Settling::Settled {
                time_s: self.entered_at_s,
            }
        } else {
            Settling::AboveHorizon { horizon_s }
        }
    }
}

/// What the accumulator needs of each plant step.
#[derive(Debug, Clone, Copy)]
pub struct StepSignals {
    /// Time at the end of the step, s.
    pub time_s: f64,
    /// True `y = x2`, m.
    pub y_m: f64,
    /// True spring length `L = x2 - x1`, m.
    pub spring_length_m: f64,
    /// Reference, m.
    pub reference_m: f64,
    /// Force on m1 at the start and the end of the step, N.
    pub force_start_n: f64,
    /// Force on m1 at the end of the step, N.
    pub force_end_n: f64,
    /// Step length, s.
    pub step_s: f64,
}

/// Online metric accumulator.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    config: MetricsConfig,
    y: BandTracker,
    spring: BandTracker,
    y_max: f64,
    y_abs_max: f64,
    u_abs_max: f64,
    effort_abs: f64,
    effort_signed: f64,
    reference_m: f64,
    diverged_at_s: Option<f64>,
    end_s: f64,
}

/// The metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Settling of `y` into `|y - r| <= y_band_m`.
    pub t_y: Settling,
    /// Settling of `L` into `|L| <= spring_band_m`.
    pub t_l: Settling,
    /// Largest `y`, m.
    pub y_max_m: f64,
    /// Largest `|y|`, m.
    pub y_abs_max_m: f64,
    /// Largest `|u|` acting on m1, N.
    pub u_abs_max_n: f64,
    /// Integral of `|u|` over the effort window, N s (the paper's `Sigma u_15`).
    pub effort_abs_n_s: f64,
    /// Integral of `u` over the effort window, N s.
    pub effort_signed_n_s: f64,
    /// Overshoot of a step response, percent of the step (`None` in Scenario 1).
    pub overshoot_percent: Option<f64>,
    /// When the state exceeded the divergence limit, if it did.
    pub diverged_at_s: Option<f64>,
    /// Simulated time covered, s.
    pub simulated_s: f64,
}

impl MetricsAccumulator {
    /// Starts at the initial condition.
    pub fn new(config: MetricsConfig, y0: f64, l0: f64, reference_m: f64) -> Self {
        let mut y = BandTracker::new(config.y_band_m);
        y.start(0.0, y0 - reference_m);
        let mut spring = BandTracker::new(config.spring_band_m);
        spring.start(0.0, l0);
        Self {
            config,
            y,
            spring,
            y_max: y0,
            y_abs_max: y0.abs(),
            u_abs_max: 0.0,
            effort_abs: 0.0,
            effort_signed: 0.0,
            reference_m,
            diverged_at_s: None,
            end_s: 0.0,
        }
    }

    /// Adds one plant step.
    #[inline]
    pub fn update(&mut self, s: &StepSignals) {
        self.y.update(s.time_s, s.y_m - s.reference_m);
        self.spring.update(s.time_s, s.spring_length_m);
        self.y_max = self.y_max.max(s.y_m);
        self.y_abs_max = self.y_abs_max.max(s.y_m.abs());
        self.u_abs_max = self.u_abs_max.max(s.force_end_n.abs()).max(s.force_start_n.abs());
        let start = s.time_s - s.step_s;
        if start < self.config.effort_window_s - 1e-12 {
            let h = s.step_s.min(self.config.effort_window_s - start);
            self.effort_abs += 0.5 * h * (s.force_start_n.abs() + s.force_end_n.abs());
            self.effort_signed += 0.5 * h * (s.force_start_n + s.force_end_n);
        }
        self.reference_m = s.reference_m;
        self.end_s = s.time_s;
    }

    /// Marks the loop as diverged at `t`.
    pub fn diverged(&mut self, time_s: f64) {
        self.diverged_at_s.get_or_insert(time_s);
    }

    /// The metrics so far.
    pub fn finish(&self) -> Metrics {
        let diverged = self.diverged_at_s.is_some();
        let h = self.config.horizon_s;
        let overshoot_percent =
            (self.reference_m != 0.0).then(|| 100.0 * (self.y_max - self.reference_m) / self.reference_m.abs());
        Metrics {
            t_y: self.y.result(h, diverged),
            t_l: self.spring.result(h, diverged),
            y_max_m: self.y_max,
            y_abs_max_m: self.y_abs_max,
            u_abs_max_n: self.u_abs_max,
            effort_abs_n_s: self.effort_abs,
            effort_signed_n_s: self.effort_signed,
            overshoot_percent,
            diverged_at_s: self.diverged_at_s,
            simulated_s: self.end_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(signal: impl Fn(f64) -> f64, duration: f64, h: f64) -> Metrics {
        let cfg = MetricsConfig::default();
        let mut m = MetricsAccumulator::new(cfg, signal(0.0), signal(0.0), 0.0);
        let n = (duration / h).round() as usize;
        for i in 1..=n {
            let t = i as f64 * h;
            m.update(&StepSignals {
                time_s: t,
                y_m: signal(t),
                spring_length_m: signal(t),
                reference_m: 0.0,
                force_start_n: 1.0,
                force_end_n: 1.0,
                step_s: h,
            });
        }
        m.finish()
    }

    #[test]
    fn settling_time_is_interpolated_between_steps() {
        // y = e^{-t/2}: |y| <= 0.1 from t = 2 ln 10 = 4.6052 s; a coarse 0.1 s grid still
        // finds it to well under a step.
        let m = run(|t| (-t / 2.0).exp(), 60.0, 0.1);
        let t = m.t_y.time_s().expect("settles");
        assert!((t - 2.0 * 10f64.ln()).abs() < 2e-3, "{t}");
        // |L| <= 0.05 from 2 ln 20.
        let t = m.t_l.time_s().expect("settles");
        assert!((t - 2.0 * 20f64.ln()).abs() < 2e-3, "{t}");
    }

    #[test]
    fn last_exit_counts_not_first_entry() {
        // A decaying oscillation re-enters the band several times; settling is the last entry.
        let f = |t: f64| (-t / 5.0).exp() * (2.0 * t).cos();
        let m = run(f, 60.0, 1e-3);
        let t = m.t_y.time_s().expect("settles");
        // Brute force: last time |f| > 0.1 on a fine grid.
        let last = (0..600_000)
            .map(|i| i as f64 * 1e-4)
            .filter(|&t| f(t).abs() > 0.1)
            .fold(0.0, f64::max);
        assert!((t - last).abs() < 1e-3, "{t} vs {last}");
    }

    #[test]
    fn never_settling_is_above_the_horizon() {
        let m = run(|t| t.sin(), 60.0, 1e-2);
        assert_eq!(m.t_y, Settling::AboveHorizon { horizon_s: 40.0 });
        // Settling after the horizon is also reported as above it.
        let m = run(|t| if t < 45.0 { 1.0 } else { 0.0 }, 60.0, 1e-2);
        assert_eq!(m.t_y, Settling::AboveHorizon { horizon_s: 40.0 });
    }

    #[test]
    fn effort_integrates_only_the_window() {
        let m = run(|_| 0.0, 60.0, 1e-3);
        assert!((m.effort_abs_n_s - 15.0).abs() < 1e-9);
    }
}
