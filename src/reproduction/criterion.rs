//! When a simulated loop counts as stable: the criteria the sweeps, the Monte Carlo and the
//! reproduction use for controllers without an eigenvalue test (QRC), and check against the
//! eigenvalue verdict on linear loops (`tests/sweep_criterion.rs`).
//!
//! **Vibration suppressed** (the paper's Figure 10 "L-settling" range): `|L| <= 0.05` from
//! 15 s to the end of the run, i.e. `t_L <= 15 s` with the run's noise and duration.
//!
//! **Converging** (what "stable" means in the reproduction: the response converges, as a
//! control engineer reads "stable"), and the weaker **bounded states**, both over a horizon
//! `T` (default 120 s) with the run's noise:
//! 1. no divergence: every state stays finite and within `metrics.divergence_limit`;
//! 2. no growth of the response envelope. The envelope signal is a norm of the state in the
//!    plant's modal coordinates, so that an oscillation of constant amplitude gives a nearly
//!    constant value whatever its phase:
//!    `a(t) = sqrt((x_c - r)^2 + v_c^2 + L^2 + (L_dot / w_s)^2)`, with `x_c`, `v_c` the
//!    position and velocity of the centre of mass, `L = x2 - x1`, and `w_s = sqrt(k (1/m1 +
//!    1/m2))` the spring's natural frequency of the simulated plant. Its peaks `p_1 .. p_W`
//!    are taken over the last `W` windows of length `D` (default 4 windows of 15 s, covering
//!    the second half of the horizon). The loop is **settled** if `p_W <= floor` (default
//!    0.1 m, the y band, twice the noise-driven level of every stable reference loop),
//!    **decaying** if `p_W <= decay_limit * p_1` (default 0.9), **sustained** (a limit cycle,
//!    an undamped oscillation or a decay too slow to see) if `p_W <= growth_limit * p_1`
//!    (default 1.5), and **growing** otherwise.
//!
//! The loop **converges** (is stable) iff it is settled or decaying; it is **bounded** iff it
//! is settled, decaying or sustained. Only "converging" is called stable in the reports; the
//! bounded verdict is kept and always named as such (it counts limit cycles as stable).
//!
//! What it resolves: an exponential mode `e^(s t)` whose amplitude is above the floor is
//! called growing iff `s > ln(growth_limit) / ((W - 1) D)` = 0.009 1/s with the defaults,
//! and a constant-velocity drift of the masses is called growing (its ratio is
//! `T / (T - (W - 1) D)` = 1.6). Slower growth, or growth that stays under the floor for the
//! whole horizon, is not seen: that is the price of deciding by simulation. A mode above the
//! floor is called converging iff it decays faster than `ln(1 / decay_limit) / ((W - 1) D)`
//! = 0.0023 1/s (a time constant under 430 s); slower decays count as not converging.

use plant_rt::TwoMassSpring;
use serde::{Deserialize, Serialize};

/// The most windows the envelope tracker holds.
pub const MAX_WINDOWS: usize = 16;

/// The parameters of the bounded-states criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundedCriterion {
    /// Simulated horizon, s.
    pub horizon_s: f64,
    /// Number of envelope windows at the end of the horizon (2..=16).
    pub windows: usize,
    /// Length of each window, s.
    pub window_s: f64,
    /// Largest allowed ratio of the last window's peak to the first's (bounded).
    pub growth_limit: f64,
    /// Largest ratio of the last window's peak to the first's that counts as decaying
    /// (converging), below 1.
    #[serde(default = "default_decay_limit")]
    pub decay_limit: f64,
    /// Envelope below which the loop counts as settled, in the units of `a(t)` (m).
    pub floor: f64,
}

impl Default for BoundedCriterion {
    fn default() -> Self {
        Self {
            horizon_s: 120.0,
            windows: 4,
            window_s: 15.0,
            growth_limit: 1.5,
            decay_limit: DEFAULT_DECAY_LIMIT,
            floor: 0.1,
        }
    }
}

/// The default [`BoundedCriterion::decay_limit`].
pub const DEFAULT_DECAY_LIMIT: f64 = 0.9;

fn default_decay_limit() -> f64 {
    DEFAULT_DECAY_LIMIT
}

impl BoundedCriterion {
    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(2..=MAX_WINDOWS).contains(&self.windows) {
            return Err(format!("windows: expected 2..={MAX_WINDOWS}, got {}", self.windows));
        }
        for (name, v) in [
            ("horizon_s", self.horizon_s),
            ("window_s", self.window_s),
            ("growth_limit", self.growth_limit),
            ("floor", self.floor),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name}: expected a finite number > 0, got {v}"));
            }
        }
        if !(self.decay_limit.is_finite() && self.decay_limit > 0.0 && self.decay_limit < 1.0) {
            return Err(format!(
                "decay_limit: expected a number in (0, 1), got {}",
                self.decay_limit
            ));
        }
        if self.windows as f64 * self.window_s > self.horizon_s {
            return Err(format!(
                "window_s: {} windows of {} s do not fit in the horizon of {} s",
                self.windows, self.window_s, self.horizon_s
            ));
        }
        Ok(())
    }

    /// The slowest exponential growth rate the criterion calls growing, 1/s.
    pub fn resolved_growth_rate_per_s(&self) -> f64 {
        self.growth_limit.ln() / ((self.windows - 1) as f64 * self.window_s)
    }

    /// The slowest exponential decay rate (above the floor) the criterion calls converging,
    /// 1/s.
    pub fn resolved_decay_rate_per_s(&self) -> f64 {
        (1.0 / self.decay_limit).ln() / ((self.windows - 1) as f64 * self.window_s)
    }

    /// One line naming the converging criterion with its parameters, for reports.
    pub fn describe_converging(&self) -> String {
        format!(
            "converging: over {} s with noise, the envelope ends below {} m or its peak falls to at most x{} from the first to the last of {} windows of {} s (decay faster than {:.4} 1/s)",
            self.horizon_s,
            self.floor,
            self.decay_limit,
            self.windows,
            self.window_s,
            self.resolved_decay_rate_per_s()
        )
    }
}

/// Why a loop was judged as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundedness {
    /// The envelope ended below the floor.
    Settled,
    /// Above the floor, and the envelope fell by at least the decay limit.
    Decaying,
    /// Above the floor, neither decaying nor growing (a limit cycle, an undamped oscillation,
    /// a decay too slow to see): bounded but not converging.
    NotGrowing,
    /// The envelope grew by more than the growth limit.
    Growing,
    /// A state left the divergence limit (or became non-finite).
    Diverged,
}

/// The verdict of the bounded-states criterion for one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundedVerdict {
    /// Converging (stable): settled or decaying.
    pub converged: bool,
    /// Bounded (settled, decaying or not growing): the weaker verdict, named as such.
    pub bounded: bool,
    /// Why.
    pub reason: Boundedness,
    /// Envelope peak of each window, oldest first (m); empty if diverged before them.
    pub window_peaks: Vec<f64>,
    /// `p_W / p_1` (NaN if diverged before the windows).
    pub growth_ratio: f64,
    /// When the state left the divergence limit, s.
    pub diverged_at_s: Option<f64>,
}

/// The envelope ratio band around `decay_limit` (a factor each way) and the floor band (a
/// factor each way) within which a converging verdict counts as near its threshold.
pub const NEAR_FACTOR: f64 = 1.25;

impl BoundedVerdict {
    /// Whether the converging verdict is close to its threshold: the last window's peak
    /// within x1.25 of the floor, or, above the floor (where the ratio decides), the growth
    /// ratio within x1.25 of the decay limit (an undamped oscillation, ratio 1, is near). A
    /// loop settled below the floor by more than that factor is not near whatever its ratio:
    /// its noise-driven (or dead-band) residual keeps the ratio about 1, but the verdict
    /// "settled" does not depend on it. A diverged run is not near.
    pub fn near_threshold(&self, criterion: &BoundedCriterion) -> bool {
        if self.reason == Boundedness::Diverged {
            return false;
        }
        let last = self.window_peaks.last().copied().unwrap_or(f64::NAN);
        let within = |v: f64, t: f64| v >= t / NEAR_FACTOR && v <= t * NEAR_FACTOR;
        within(last, criterion.floor) || (last > criterion.floor && within(self.growth_ratio, criterion.decay_limit))
    }
}

/// Accumulates the envelope peaks at every controller sample (no allocation).
#[derive(Debug, Clone, Copy)]
pub struct EnvelopeTracker {
    criterion: BoundedCriterion,
    start_s: f64,
    m1_share: f64,
    m2_share: f64,
    inv_spring_frequency_s: f64,
    reference_m: f64,
    peaks: [f64; MAX_WINDOWS],
    seen: [bool; MAX_WINDOWS],
}

impl EnvelopeTracker {
    /// A tracker for a plant with parameters `plant`, reference `reference_m`.
    pub fn new(criterion: BoundedCriterion, plant: TwoMassSpring, reference_m: f64) -> Self {
        let total = plant.m1_kg + plant.m2_kg;
        let w = (plant.k_n_per_m * (1.0 / plant.m1_kg + 1.0 / plant.m2_kg)).sqrt();
        let windows = criterion.windows.clamp(2, MAX_WINDOWS);
        Self {
            criterion: BoundedCriterion { windows, ..criterion },
            start_s: criterion.horizon_s - windows as f64 * criterion.window_s,
            m1_share: plant.m1_kg / total,
            m2_share: plant.m2_kg / total,
            inv_spring_frequency_s: if w.is_finite() && w > 0.0 { 1.0 / w } else { 1.0 },
            reference_m,
            peaks: [0.0; MAX_WINDOWS],
            seen: [false; MAX_WINDOWS],
        }
    }

    /// The envelope signal `a` of a state `[x1, x2, x1_dot, x2_dot]`.
    #[inline]
    pub fn amplitude(&self, state: &[f64; 4]) -> f64 {
        let xc = self.m1_share * state[0] + self.m2_share * state[1] - self.reference_m;
        let vc = self.m1_share * state[2] + self.m2_share * state[3];
        let l = state[1] - state[0];
        let l_dot = (state[3] - state[2]) * self.inv_spring_frequency_s;
        (xc * xc + vc * vc + l * l + l_dot * l_dot).sqrt()
    }

    /// Adds the state at time `t_s`.
    #[inline]
    pub fn sample(&mut self, t_s: f64, state: &[f64; 4]) {
        if t_s < self.start_s {
            return;
        }
        let i = (((t_s - self.start_s) / self.criterion.window_s) as usize).min(self.criterion.windows - 1);
        let a = self.amplitude(state);
        // A NaN makes the comparison false; divergence is judged separately.
        if a > self.peaks[i] || !self.seen[i] {
            self.peaks[i] = a;
        }
        self.seen[i] = true;
    }

    /// Whether the verdict is already "not converging" whatever comes later: the last window
    /// has begun and its peak so far exceeds both the floor and `decay_limit` times the first
    /// window's (final) peak. Peaks only grow, so [`Self::verdict`] can then only say
    /// sustained, growing or diverged, none of which converges.
    #[inline]
    pub fn cannot_converge(&self) -> bool {
        let last = self.criterion.windows - 1;
        if !(self.seen[0] && self.seen[last]) {
            return false;
        }
        !matches!(
            self.classify(self.peaks[0], self.peaks[last]),
            Boundedness::Settled | Boundedness::Decaying
        )
    }

    /// Settled, not growing or growing, by the first and the last window's peaks: the one
    /// test of [`Self::verdict`] and [`Self::cannot_converge`], so that an early stop can
    /// never disagree with the verdict of the whole run. The peaks are those of states within
    /// the divergence limit (the rig stops at a divergence before the tracker sees it).
    #[inline]
    fn classify(&self, first_peak: f64, last_peak: f64) -> Boundedness {
        if last_peak <= self.criterion.floor {
            Boundedness::Settled
        } else if last_peak <= self.criterion.decay_limit * first_peak {
            Boundedness::Decaying
        } else if last_peak <= self.criterion.growth_limit * first_peak {
            Boundedness::NotGrowing
        } else {
            Boundedness::Growing
        }
    }

    /// The verdict, given whether the rig saw a divergence.
    pub fn verdict(&self, diverged: bool, diverged_at_s: Option<f64>) -> BoundedVerdict {
        let n = self.criterion.windows;
        let window_peaks: Vec<f64> = (0..n).filter(|&i| self.seen[i]).map(|i| self.peaks[i]).collect();
        let complete = window_peaks.len() == n;
        let growth_ratio = if complete {
            window_peaks[n - 1] / window_peaks[0]
        } else {
            f64::NAN
        };
        let reason = if diverged || !complete || window_peaks.iter().any(|p| !p.is_finite()) {
            Boundedness::Diverged
        } else {
            self.classify(window_peaks[0], window_peaks[n - 1])
        };
        BoundedVerdict {
            converged: matches!(reason, Boundedness::Settled | Boundedness::Decaying),
            bounded: matches!(
                reason,
                Boundedness::Settled | Boundedness::Decaying | Boundedness::NotGrowing
            ),
            reason,
            window_peaks,
            growth_ratio,
            diverged_at_s,
        }
    }
}

/// The paper's vibration criterion: `|L| <= band` from `within_s` to the end of the run.
pub fn l_settles_within(metrics: &plant_rt::metrics::Metrics, within_s: f64) -> bool {
    metrics.t_l.time_s().is_some_and(|t| t <= within_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tracker() -> EnvelopeTracker {
        EnvelopeTracker::new(BoundedCriterion::default(), TwoMassSpring::NOMINAL, 0.0)
    }

    /// A pure spring oscillation `L = A cos(w t)` about a resting centre of mass.
    fn spring_state(a: f64, t: f64) -> [f64; 4] {
        let w = 2f64.sqrt();
        let l = a * (w * t).cos();
        let l_dot = -a * w * (w * t).sin();
        [-l / 2.0, l / 2.0, -l_dot / 2.0, l_dot / 2.0]
    }

    #[test]
    fn the_envelope_of_a_constant_oscillation_does_not_depend_on_its_phase() {
        let e = tracker();
        for i in 0..100 {
            let a = e.amplitude(&spring_state(0.3, i as f64 * 0.037));
            assert!((a - 0.3).abs() < 1e-12, "{a}");
        }
    }

    fn judge(signal: impl Fn(f64) -> [f64; 4]) -> BoundedVerdict {
        let mut e = tracker();
        for i in 0..=120_000 {
            let t = i as f64 * 1e-3;
            e.sample(t, &signal(t));
        }
        e.verdict(false, None)
    }

    #[test]
    fn growth_decay_floor_and_drift_are_told_apart() {
        assert_eq!(
            judge(|t| spring_state(0.5 * (0.02 * t).exp(), t)).reason,
            Boundedness::Growing
        );
        assert_eq!(
            judge(|t| spring_state(0.5 * (-0.005 * t).exp(), t)).reason,
            Boundedness::Decaying
        );
        assert_eq!(
            judge(|t| spring_state(0.5 * (-0.001 * t).exp(), t)).reason,
            Boundedness::NotGrowing
        );
        assert_eq!(judge(|t| spring_state(0.5, t)).reason, Boundedness::NotGrowing);
        assert_eq!(
            judge(|t| spring_state(0.01 * (0.001 * t).exp(), t)).reason,
            Boundedness::Settled
        );
        // Both masses drifting at 0.1 m/s.
        assert_eq!(judge(|t| [0.1 * t, 0.1 * t, 0.1, 0.1]).reason, Boundedness::Growing);
        let v = tracker().verdict(true, Some(3.0));
        assert!(!v.bounded && v.reason == Boundedness::Diverged);
    }

    /// An undamped oscillation (the spring swinging at 0.5 m for ever, like QRC A with the
    /// plain Kalman filter at k = 3 - 10) is bounded but not stable: it never converges.
    #[test]
    fn an_undamped_oscillation_is_judged_unstable() {
        let v = judge(|t| spring_state(0.5, t));
        assert!(v.bounded, "{v:?}");
        assert!(!v.converged, "an undamped oscillation judged stable: {v:?}");
        // A limit cycle of the masses' positions too (y swinging by 3 m about the reference).
        let v = judge(|t| {
            let w = 0.7f64;
            let x = 3.0 * (w * t).sin();
            [x, x, 3.0 * w * (w * t).cos(), 3.0 * w * (w * t).cos()]
        });
        assert!(v.bounded && !v.converged, "{v:?}");
        // A decaying one is stable, a settled one too.
        assert!(judge(|t| spring_state(0.5 * (-0.02 * t).exp(), t)).converged);
        assert!(judge(|t| spring_state(0.01, t)).converged);
    }

    /// Near the threshold: an undamped oscillation above the floor, a residual at the floor;
    /// not near: a loop settled well below the floor (its ratio, about 1, does not decide),
    /// a fast decay, a divergence.
    #[test]
    fn only_verdicts_a_small_change_could_flip_count_as_near() {
        let c = BoundedCriterion::default();
        assert!(judge(|t| spring_state(0.5, t)).near_threshold(&c));
        assert!(judge(|t| spring_state(0.1, t)).near_threshold(&c));
        let settled = judge(|t| spring_state(0.04, t));
        assert!(
            settled.converged && (settled.growth_ratio - 1.0).abs() < 0.05,
            "{settled:?}"
        );
        assert!(!settled.near_threshold(&c), "{settled:?}");
        assert!(!judge(|t| spring_state(5.0 * (-0.01 * t).exp(), t)).near_threshold(&c));
        assert!(!tracker().verdict(true, Some(3.0)).near_threshold(&c));
    }

    #[test]
    fn the_stated_resolution_matches_the_defaults() {
        let c = BoundedCriterion::default();
        assert!((c.resolved_growth_rate_per_s() - 1.5f64.ln() / 45.0).abs() < 1e-12);
        assert!(c.validate().is_ok());
        assert!(BoundedCriterion { windows: 20, ..c }.validate().is_err());
        assert!(BoundedCriterion { window_s: 40.0, ..c }.validate().is_err());
        assert!((c.resolved_decay_rate_per_s() - (1.0f64 / 0.9).ln() / 45.0).abs() < 1e-12);
        assert!(BoundedCriterion { decay_limit: 1.0, ..c }.validate().is_err());
    }
}
