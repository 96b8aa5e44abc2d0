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
