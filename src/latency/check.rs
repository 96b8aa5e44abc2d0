//! `testbench latency --check FILE`: thresholds a run is held against, each absolute or as a
//! ratio to the floor measured in the same run (docs/latency.md).
//!
//! ```toml
//! [misses]             # the loop's deadline misses
//! max_ratio_to_floor = 1.0   # <= the floor's wake-ups beyond the deadline
//! [wakeup_p999]        # the plant's wake-up error, p99.9
//! max_ratio_to_floor = 1.5   # <= 1.5 x the floor's p99.9
//! [round_trip_p99]     # the loop's round trip, p99
//! max_ratio_to_floor = 1.5   # <= 1.5 x the bare ping-pong's p99
//! max_us = 500.0             # and <= 500 us
//! ```
//!
//! Quantities: `misses`; `wakeup_p50`, `wakeup_p99`, `wakeup_p999`, `wakeup_max`;
//! `round_trip_p50`, `round_trip_p99`, `round_trip_p999`, `round_trip_max`. The floor of the
//! wake-up error is the host's (cyclictest), the floor of the round trip the bare ping-pong.
//! A ratio is judged on the median over the rounds (each round compares neighbours in time),
//! an absolute value on the worst round; misses are summed over the rounds.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// A limit on a latency percentile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyLimit {
    /// Largest allowed value, us.
    pub max_us: Option<f64>,
    /// Largest allowed ratio loop / floor.
    pub max_ratio_to_floor: Option<f64>,
}

/// A limit on the misses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MissLimit {
    /// Largest allowed count.
    pub max: Option<u64>,
    /// Largest allowed ratio to the floor's wake-ups beyond the deadline (rounded up).
    pub max_ratio_to_floor: Option<f64>,
}

/// A check file. Unknown quantities are refused.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Check {
    /// The loop's deadline misses.
    pub misses: Option<MissLimit>,
    /// Plant wake-up error, p50.
    pub wakeup_p50: Option<LatencyLimit>,
    /// Plant wake-up error, p99.
    pub wakeup_p99: Option<LatencyLimit>,
    /// Plant wake-up error, p99.9.
    pub wakeup_p999: Option<LatencyLimit>,
    /// Plant wake-up error, largest.
    pub wakeup_max: Option<LatencyLimit>,
    /// Loop round trip, p50.
    pub round_trip_p50: Option<LatencyLimit>,
    /// Loop round trip, p99.
    pub round_trip_p99: Option<LatencyLimit>,
    /// Loop round trip, p99.9.
    pub round_trip_p999: Option<LatencyLimit>,
    /// Loop round trip, largest.
    pub round_trip_max: Option<LatencyLimit>,
}

/// What the check reads of a run, per quantity: the worst round's value (us) and the median
/// ratio over the rounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observed {
    /// The worst round's value, us.
    pub worst_us: f64,
    /// The median over the rounds of loop / floor.
    pub median_ratio: f64,
}

/// The run's values the check reads.
pub trait Measured {
    /// `(loop misses, floor wake-ups beyond the deadline)`, summed over the rounds.
    fn misses(&self) -> (u64, u64);
    /// The quantity `name` (`wakeup_p99`, `round_trip_max`, ...); `None` if the run has none
    /// (no wake-up error without ticks).
    fn latency(&self, name: &str) -> Option<Observed>;
}

/// One threshold's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// `misses` or the quantity, with `(absolute)` or `(ratio to floor)`.
    pub name: String,
    /// The run's value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// Held.
    pub ok: bool,
}

impl Check {
    /// Reads a check file; one line naming the file and the field on error.
    pub fn load(path: &Path) -> Result<Self, config_file::ConfigFileError> {
        let c: Check = config_file::load_toml(path)?;
        c.validate().map_err(|e| e.in_file(path.display().to_string()))?;
        Ok(c)
    }

    fn latency_limits(&self) -> [(&'static str, Option<LatencyLimit>); 8] {
        [
            ("wakeup_p50", self.wakeup_p50),
            ("wakeup_p99", self.wakeup_p99),
            ("wakeup_p999", self.wakeup_p999),
            ("wakeup_max", self.wakeup_max),
            ("round_trip_p50", self.round_trip_p50),
            ("round_trip_p99", self.round_trip_p99),
            ("round_trip_p999", self.round_trip_p999),
            ("round_trip_max", self.round_trip_max),
        ]
    }

    /// Every limit is a finite number >= 0, and every section sets one.
    pub fn validate(&self) -> Result<(), config_file::FieldError> {
        let bad = |field: String, v: f64| {
            (!(v.is_finite() && v >= 0.0))
                .then(|| config_file::FieldError::new(field, format!("expected a finite number >= 0, got {v}")))
        };
        if let Some(m) = self.misses {
            if m.max.is_none() && m.max_ratio_to_floor.is_none() {
                return Err(config_file::FieldError::new(
                    "misses",
                    "expected `max` or `max_ratio_to_floor`",
                ));
            }
            if let Some(e) = m
                .max_ratio_to_floor
                .and_then(|v| bad("misses.max_ratio_to_floor".into(), v))
            {
                return Err(e);
            }
        }
        for (name, limit) in self.latency_limits() {
            let Some(l) = limit else { continue };
            if l.max_us.is_none() && l.max_ratio_to_floor.is_none() {
                return Err(config_file::FieldError::new(
                    name,
                    "expected `max_us` or `max_ratio_to_floor`",
                ));
            }
            for (key, v) in [("max_us", l.max_us), ("max_ratio_to_floor", l.max_ratio_to_floor)] {
                if let Some(e) = v.and_then(|v| bad(format!("{name}.{key}"), v)) {
                    return Err(e);
                }
            }
        }
        Ok(())
    }

    /// Every threshold's verdict on a run.
    pub fn judge(&self, run: &impl Measured) -> Vec<Verdict> {
        let mut out = Vec::new();
        if let Some(m) = self.misses {
            let (misses, floor) = run.misses();
            if let Some(max) = m.max {
                out.push(Verdict {
                    name: "misses (absolute)".into(),
                    value: misses as f64,
                    limit: max as f64,
                    ok: misses <= max,
                });
            }
            if let Some(r) = m.max_ratio_to_floor {
                let limit = (r * floor as f64).ceil();
                out.push(Verdict {
                    name: format!("misses (<= {r} x the floor's {floor} wake-ups beyond the deadline)"),
                    value: misses as f64,
                    limit,
                    ok: misses as f64 <= limit,
                });
            }
        }
        for (name, limit) in self.latency_limits() {
            let Some(l) = limit else { continue };
            let Some(o) = run.latency(name) else {
                out.push(Verdict {
                    name: format!("{name} (not measured)"),
                    value: f64::NAN,
                    limit: f64::NAN,
                    ok: false,
                });
                continue;
            };
            if let Some(max) = l.max_us {
                out.push(Verdict {
                    name: format!("{name} (absolute, us, worst round)"),
                    value: o.worst_us,
                    limit: max,
                    ok: o.worst_us <= max,
                });
            }
            if let Some(r) = l.max_ratio_to_floor {
                out.push(Verdict {
                    name: format!("{name} (ratio to floor, median of rounds)"),
                    value: o.median_ratio,
                    limit: r,
                    ok: o.median_ratio <= r,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Run;
    impl Measured for Run {
        fn misses(&self) -> (u64, u64) {
            (3, 2)
        }
        fn latency(&self, name: &str) -> Option<Observed> {
            (name != "wakeup_max").then_some(Observed {
                worst_us: 120.0,
                median_ratio: 1.4,
            })
        }
    }

    fn parse(text: &str) -> Result<Check, String> {
        let c: Check = config_file::parse_toml(text, "check.toml").map_err(|e| e.to_string())?;
        c.validate().map_err(|e| e.in_file("check.toml").to_string())?;
        Ok(c)
    }

    #[test]
    fn absolute_and_ratio_limits_are_each_judged() {
        let c = parse(
            "[misses]\nmax_ratio_to_floor = 1.0\n[wakeup_p999]\nmax_ratio_to_floor = 1.5\nmax_us = 100.0\n\
             [round_trip_p99]\nmax_ratio_to_floor = 1.3\n",
        )
        .expect("parsed");
        let v = c.judge(&Run);
        let verdict = |prefix: &str| v.iter().find(|v| v.name.starts_with(prefix)).map(|v| v.ok);
        assert_eq!(verdict("misses"), Some(false), "3 misses > 1.0 x 2: {v:?}");
        assert_eq!(verdict("wakeup_p999 (absolute"), Some(false), "120 us > 100 us");
        assert_eq!(verdict("wakeup_p999 (ratio"), Some(true), "1.4 <= 1.5");
        assert_eq!(verdict("round_trip_p99 (ratio"), Some(false), "1.4 > 1.3");
        assert_eq!(v.len(), 4);
    }

    #[test]
    fn a_quantity_the_run_lacks_fails_and_bad_files_are_refused_naming_the_field() {
        let c = parse("[wakeup_max]\nmax_us = 1000.0\n").expect("parsed");
        assert!(!c.judge(&Run)[0].ok);
        let e = parse("[wakeup_p999]\nmax_ratio = 1.5\n").expect_err("unknown key");
        assert!(e.contains("check.toml") && e.contains("max_ratio"), "{e}");
        let e = parse("[jitter]\nmax_us = 1.0\n").expect_err("unknown quantity");
        assert!(e.contains("jitter"), "{e}");
        let e = parse("[round_trip_p99]\n").expect_err("empty section");
        assert!(e.contains("round_trip_p99") && e.contains("max_us"), "{e}");
        let e = parse("[wakeup_p99]\nmax_us = -1.0\n").expect_err("negative");
        assert!(e.contains("wakeup_p99.max_us"), "{e}");
    }
}
