//! Measured numbers beside published ones: how they are printed and when they agree. Shared
//! by `testbench paper-check` (docs/linear-references.md) and `testbench reproduce`.
//!
//! Agreement: a settling time within 10 % (of `max(published, 1 s)`), or the same censored
//! verdict (`>40`, `inf`); a value within 10 % (of `max(|published|, 0.1)`); a range edge
//! within 10 % of the published edge, or both at the scan bound where the paper's edge is
//! the top of its scan (1000).

use crate::stability::StableInterval;
use plant_rt::metrics::Settling;
use serde::Serialize;

/// Stable intervals as text (`none` when empty).
pub fn intervals_text(iv: &[StableInterval]) -> String {
    if iv.is_empty() {
        "none".into()
    } else {
        iv.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" and ")
    }
}

/// A published settling time as printed: `inf`, `>40`, the number, or `-`.
pub fn published_settling(value: Option<f64>, censored: &Option<String>, unstable: bool) -> String {
    if unstable {
        return "inf".into();
    }
    match (value, censored.as_deref()) {
        (Some(v), Some("above")) => format!(">{v:.0}"),
        (Some(v), _) => format!("{v}"),
        _ => "-".into(),
    }
}

/// `agrees`, `differs`, or empty when nothing was published.
pub fn settling_agreement(
    ours: &Settling,
    value: Option<f64>,
    censored: &Option<String>,
    unstable: bool,
) -> &'static str {
    match (ours, unstable, value, censored.as_deref()) {
        (Settling::Unstable, true, _, _) => "agrees",
        (Settling::AboveHorizon { .. }, false, Some(_), Some("above")) => "agrees",
        (Settling::Settled { time_s }, false, Some(v), None) if (time_s - v).abs() <= 0.1 * v.max(1.0) => "agrees",
        (_, _, None, _) if !unstable => "",
        _ => "differs",
    }
}

/// `agrees` (within 10 %), `differs`, or empty when nothing was published.
pub fn value_agreement(ours: f64, theirs: Option<f64>) -> &'static str {
    match theirs {
        Some(t) if (ours - t).abs() <= 0.1 * t.abs().max(0.1) => "agrees",
        Some(_) => "differs",
        None => "",
    }
}

/// The spread of one metric over N noise seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Seeds.
    pub n: usize,
    /// Mean over the seeds with a finite value (settled, stable), NaN if none.
    pub mean: f64,
    /// Smallest value (+inf if none is finite).
    pub min: f64,
    /// Largest value (+inf if any seed did not settle or was unstable).
    pub max: f64,
    /// Seeds whose settling time is above the horizon (`>40`).
    pub above_horizon: usize,
    /// Seeds that were unstable.
    pub unstable: usize,
}

impl Spread {
    fn of(values: &[f64], above_horizon: usize, unstable: usize) -> Self {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let n = values.len();
        let mean = if finite.is_empty() {
            f64::NAN
        } else {
            finite.iter().sum::<f64>() / finite.len() as f64
        };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self {
            n,
            mean,
            min,
            max: if n == 0 { f64::NAN } else { max },
            above_horizon,
            unstable,
        }
    }

    /// The spread of settling times (`>40` and unstable count as +inf).
    pub fn of_settling(values: &[Settling]) -> Self {
        let times: Vec<f64> = values.iter().map(|s| s.time_s().unwrap_or(f64::INFINITY)).collect();
        let above = values
            .iter()
            .filter(|s| matches!(s, Settling::AboveHorizon { .. }))
            .count();
        let unstable = values.iter().filter(|s| matches!(s, Settling::Unstable)).count();
        Self::of(&times, above, unstable)
    }

    /// The spread of values of the stable seeds (`None` for an unstable seed, left out).
    pub fn of_values(values: &[Option<f64>]) -> Self {
        let unstable = values.iter().filter(|v| v.is_none()).count();
        let finite: Vec<f64> = values.iter().flatten().copied().collect();
        Self {
            n: values.len(),
            ..Self::of(&finite, 0, unstable)
        }
    }

    /// `mean [min, max]`, with `>40` for seeds that did not settle.
    pub fn text(&self, digits: usize) -> String {
        let num = |v: f64| {
            if v.is_finite() {
                format!("{v:.digits$}")
            } else if self.unstable > 0 && self.above_horizon == 0 {
                "inf".into()
            } else {
                ">40".into()
            }
        };
        let mut out = if self.mean.is_finite() {
            format!("{} [{}, {}]", num(self.mean), num(self.min), num(self.max))
        } else {
            num(self.max)
        };
        let missing = self.above_horizon + self.unstable;
        if missing > 0 && missing < self.n && self.mean.is_finite() {
            let what = if self.unstable > 0 {
                "unsettled or unstable"
            } else {
                ">40"
            };
            let _ = std::fmt::Write::write_fmt(&mut out, format_args!(", {missing} of {} {what}", self.n));
        }
        out
    }
}

/// A published settling time against the seeds' spread: `agrees` if it lies within
/// `[min - tol, max + tol]` (tol = 10 % of `max(published, 1 s)`, the single-run tolerance),
/// a published `>40` if any seed is above the horizon, a published `inf` if any seed is
/// unstable; empty when nothing was published.
pub fn spread_settling_agreement(
    spread: &Spread,
    value: Option<f64>,
    censored: &Option<String>,
    unstable: bool,
) -> &'static str {
    let verdict = |ok: bool| if ok { "agrees" } else { "differs" };
    if unstable {
        return verdict(spread.unstable > 0);
    }
    match (value, censored.as_deref()) {
        (Some(_), Some("above")) => verdict(spread.above_horizon > 0),
        (Some(v), None) => {
            let tol = 0.1 * v.max(1.0);
            verdict(spread.min - tol <= v && v <= spread.max + tol)
        }
        _ => "",
    }
}

/// A published value against the seeds' spread: `agrees` if it lies within
/// `[min - tol, max + tol]` (tol = 10 % of `max(|published|, 0.1)`); empty when nothing was
/// published.
pub fn spread_value_agreement(spread: &Spread, theirs: Option<f64>) -> &'static str {
    match theirs {
        Some(t) => {
            let tol = 0.1 * t.abs().max(0.1);
            if spread.min - tol <= t && t <= spread.max + tol {
                "agrees"
            } else {
                "differs"
            }
        }
        None => "",
    }
}

/// How a measured k-range compares with a published one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RangeComparison {
    /// The measured interval compared: the one containing the nominal k, else the widest.
    pub measured: Option<StableInterval>,
    /// Lower edge within 10 %.
    pub low_agrees: bool,
    /// Upper edge within 10 % (or both at the top of the scan).
    pub high_agrees: bool,
    /// Measured lower edge over published.
    pub low_ratio: f64,
    /// Measured upper edge over published.
    pub high_ratio: f64,
}

impl RangeComparison {
    /// `agrees` when both edges agree.
    pub fn verdict(&self) -> &'static str {
        if self.low_agrees && self.high_agrees {
            "agrees"
        } else {
            "differs"
        }
    }
}

/// The interval that contains `nominal_k`, or else the widest (in decades).
pub fn headline_interval(intervals: &[StableInterval], nominal_k: f64) -> Option<StableInterval> {
    intervals
        .iter()
        .find(|i| i.low <= nominal_k && nominal_k <= i.high)
        .or_else(|| {
            intervals
                .iter()
                .max_by(|a, b| (a.high / a.low).total_cmp(&(b.high / b.low)))
        })
        .copied()
}

/// Compares measured intervals with a published `[low, high]`; `scan_high` is the top of
/// the measured scan (a published edge at or above it agrees with a measured edge there).
pub fn compare_range(
    intervals: &[StableInterval],
    low: f64,
    high: f64,
    nominal_k: f64,
    scan_high: f64,
) -> RangeComparison {
    let measured = headline_interval(intervals, nominal_k);
    let within = |ours: f64, theirs: f64| (ours / theirs - 1.0).abs() <= 0.1;
    match measured {
        None => RangeComparison {
            measured: None,
            low_agrees: false,
            high_agrees: false,
            low_ratio: f64::NAN,
            high_ratio: f64::NAN,
        },
        Some(m) => RangeComparison {
            measured: Some(m),
            low_agrees: within(m.low, low),
            high_agrees: within(m.high, high) || (m.high_is_scan_bound && high >= scan_high),
            low_ratio: m.low / low,
            high_ratio: m.high / high,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(low: f64, high: f64, top: bool) -> StableInterval {
        StableInterval {
            low,
            high,
            low_is_scan_bound: false,
            high_is_scan_bound: top,
        }
    }

    #[test]
    fn settling_and_values_agree_within_ten_percent() {
        assert_eq!(
            settling_agreement(&Settling::Settled { time_s: 14.0 }, Some(14.4), &None, false),
            "agrees"
        );
        assert_eq!(
            settling_agreement(&Settling::Settled { time_s: 12.0 }, Some(14.4), &None, false),
            "differs"
        );
        let above = Some("above".to_string());
        assert_eq!(
            settling_agreement(&Settling::AboveHorizon { horizon_s: 40.0 }, Some(40.0), &above, false),
            "agrees"
        );
        assert_eq!(settling_agreement(&Settling::Unstable, None, &None, true), "agrees");
        assert_eq!(value_agreement(2.05, Some(2.1)), "agrees");
        assert_eq!(value_agreement(2.5, Some(2.1)), "differs");
        assert_eq!(value_agreement(2.5, None), "");
    }

    /// Comp3's t_y at k = 1: one seed gives 15.5 s against the published 10.3 ("differs"),
    /// but over the seeds the spread reaches down to the published value, so it agrees; a
    /// spread that stays away from it differs.
    #[test]
    fn a_published_value_inside_the_seed_spread_agrees_though_one_seed_differs() {
        let settled = |t: f64| Settling::Settled { time_s: t };
        assert_eq!(settling_agreement(&settled(15.5), Some(10.3), &None, false), "differs");
        let seeds: Vec<Settling> = [15.5, 9.8, 10.6, 14.9, 12.2, 16.1].map(settled).to_vec();
        let spread = Spread::of_settling(&seeds);
        assert_eq!(spread.n, 6);
        assert!((spread.min - 9.8).abs() < 1e-12 && (spread.max - 16.1).abs() < 1e-12);
        assert_eq!(spread_settling_agreement(&spread, Some(10.3), &None, false), "agrees");
        let far = Spread::of_settling(&[15.5, 15.9, 16.4].map(settled));
        assert_eq!(spread_settling_agreement(&far, Some(10.3), &None, false), "differs");
        // A published >40 agrees if some seed does not settle; inf if some seed is unstable.
        let mixed = Spread::of_settling(&[settled(30.0), Settling::AboveHorizon { horizon_s: 40.0 }]);
        let above = Some("above".to_string());
        assert_eq!(spread_settling_agreement(&mixed, Some(40.0), &above, false), "agrees");
        assert_eq!(spread_settling_agreement(&mixed, Some(28.0), &None, false), "agrees");
        assert_eq!(spread_settling_agreement(&far, Some(40.0), &above, false), "differs");
        assert_eq!(spread_settling_agreement(&mixed, None, &None, true), "differs");
        // Values: the spread of the stable seeds, with the 10 % tolerance.
        let y = Spread::of_values(&[Some(0.95), Some(1.09), None]);
        assert_eq!((y.n, y.unstable), (3, 1));
        assert_eq!(spread_value_agreement(&y, Some(0.87)), "agrees");
        assert_eq!(spread_value_agreement(&y, Some(0.80)), "differs");
    }

    #[test]
    fn ranges_compare_the_interval_around_the_nominal_k() {
        let measured = [iv(0.02, 0.05, false), iv(0.45, 5.8, false)];
        let c = compare_range(&measured, 0.5, 5.5, 1.0, 1000.0);
        assert_eq!(c.measured, Some(measured[1]));
        assert_eq!(c.verdict(), "agrees");
        let c = compare_range(&measured, 0.2, 5.5, 1.0, 1000.0);
        assert!(!c.low_agrees && c.high_agrees);
        let top = [iv(0.21, 1000.0, true)];
        assert_eq!(compare_range(&top, 0.2, 1000.0, 1.0, 1000.0).verdict(), "agrees");
        assert_eq!(compare_range(&[], 0.2, 1000.0, 1.0, 1000.0).verdict(), "differs");
    }
}
