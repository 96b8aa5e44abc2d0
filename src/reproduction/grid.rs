//! Parameter grids (for sweeps) and distributions (for Monte Carlo), as given on the CLI.
//!
//! Grid axes: `lin:A:B:N` (N values evenly spaced from A to B), `log:A:B:N` (evenly spaced
//! in log, A and B > 0), `list:V1,V2,...` or just `V1,V2,...` (explicit values), or one
//! number. Distributions: `fixed:V`, `uniform:A:B`, `loguniform:A:B` (A, B > 0),
//! `normal:MEAN:STD` (truncated to values > 0 by redrawing, since every parameter here is a
//! mass or a stiffness).

use rand_distr::{Distribution as _, Normal, Uniform};
use serde::Serialize;

/// One axis of a sweep grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "spacing", rename_all = "snake_case")]
pub enum Axis {
    /// Evenly spaced.
    Linear {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values.
        count: usize,
    },
    /// Evenly spaced in log.
    Log {
        /// First value (> 0).
        from: f64,
        /// Last value (> 0).
        to: f64,
        /// Number of values.
        count: usize,
    },
    /// Explicit values.
    List {
        /// The values.
        values: Vec<f64>,
    },
}

fn number(option: &str, s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{option}: expected a number, got {s:?}"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{option}: expected a finite number, got {s:?}"))
    }
}

fn count(option: &str, s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("{option}: expected a count >= 1, got {s:?}")),
    }
}

impl Axis {
    /// Parses `lin:A:B:N`, `log:A:B:N`, `list:V,...`, `V,...` or `V`; errors name `option`.
    pub fn parse(option: &str, text: &str) -> Result<Self, String> {
        let parts: Vec<&str> = text.split(':').collect();
        let axis = match parts.as_slice() {
            ["lin", a, b, n] => Axis::Linear {
                from: number(option, a)?,
                to: number(option, b)?,
                count: count(option, n)?,
            },
            ["log", a, b, n] => {
                let (from, to) = (number(option, a)?, number(option, b)?);
                if from <= 0.0 || to <= 0.0 {
                    return Err(format!("{option}: log spacing needs values > 0, got {text:?}"));
                }
                Axis::Log {
                    from,
                    to,
                    count: count(option, n)?,
                }
            }
            ["list", values] | [values] => Axis::List {
                values: values.split(',').map(|v| number(option, v)).collect::<Result<_, _>>()?,
            },
            _ => {
                return Err(format!(
                    "{option}: expected lin:A:B:N, log:A:B:N, list:V1,V2,... or V1,V2,..., got {text:?}"
                ));
            }
        };
        let values = axis.values();
        if values.iter().any(|&v| v <= 0.0) {
            return Err(format!(
                "{option}: every value must be > 0 (a mass or a stiffness), got {text:?}"
            ));
        }
        Ok(axis)
    }

    /// The axis' values, in order.
    pub fn values(&self) -> Vec<f64> {
        match self {
            Axis::Linear { from, to, count } => {
                if *count == 1 {
                    return vec![*from];
                }
                (0..*count)
                    .map(|i| from + (to - from) * i as f64 / (*count - 1) as f64)
                    .collect()
            }
            Axis::Log { from, to, count } => {
                if *count == 1 {
                    return vec![*from];
                }
                (0..*count)
                    .map(|i| from * (to / from).powf(i as f64 / (*count - 1) as f64))
                    .collect()
            }
            Axis::List { values } => values.clone(),
        }
    }
}

/// A distribution of one plant parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ParameterDistribution {
    /// Always the same value.
    Fixed {
        /// The value.
        value: f64,
    },
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// `exp(U[ln low, ln high))`.
    LogUniform {
        /// Lower bound (> 0).
        low: f64,
        /// Upper bound (> 0).
        high: f64,
    },
    /// Normal, truncated to values > 0 by redrawing.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
}

impl ParameterDistribution {
    /// Parses `fixed:V`, `uniform:A:B`, `loguniform:A:B`, `normal:MEAN:STD` or a bare number
    /// (fixed); errors name `option`.
    pub fn parse(option: &str, text: &str) -> Result<Self, String> {
        let parts: Vec<&str> = text.split(':').collect();
        let d = match parts.as_slice() {
            ["fixed", v] | [v] => ParameterDistribution::Fixed {
                value: number(option, v)?,
            },
            ["uniform", a, b] => ParameterDistribution::Uniform {
                low: number(option, a)?,
                high: number(option, b)?,
            },
            ["loguniform", a, b] => ParameterDistribution::LogUniform {
                low: number(option, a)?,
                high: number(option, b)?,
            },
            ["normal", m, s] => ParameterDistribution::Normal {
                mean: number(option, m)?,
                std: number(option, s)?,
            },
            _ => {
                return Err(format!(
                    "{option}: expected fixed:V, uniform:A:B, loguniform:A:B or normal:MEAN:STD, got {text:?}"
                ));
            }
        };
        let ok = match d {
            ParameterDistribution::Fixed { value } => value > 0.0,
            ParameterDistribution::Uniform { low, high } => low > 0.0 && high > low,
            ParameterDistribution::LogUniform { low, high } => low > 0.0 && high > low,
            ParameterDistribution::Normal { mean, std } => mean > 0.0 && std >= 0.0,
        };
        if ok {
            Ok(d)
        } else {
            Err(format!(
                "{option}: expected values > 0 with low < high (normal: mean > 0, std >= 0), got {text:?}"
            ))
        }
    }

    /// One draw.
    pub fn sample(&self, rng: &mut impl rand::Rng) -> f64 {
        match *self {
            ParameterDistribution::Fixed { value } => value,
            ParameterDistribution::Uniform { low, high } => match Uniform::new(low, high) {
                Ok(u) => u.sample(rng),
                Err(_) => low,
            },
            ParameterDistribution::LogUniform { low, high } => match Uniform::new(low.ln(), high.ln()) {
                Ok(u) => u.sample(rng).exp(),
                Err(_) => low,
            },
            ParameterDistribution::Normal { mean, std } => {
                let Ok(n) = Normal::new(mean, std) else {
                    return mean;
                };
                // P(draw <= 0) <= 1/2 since mean > 0, so this ends quickly; the bound keeps a
                // pathological std from looping for long.
                for _ in 0..1000 {
                    let v = n.sample(rng);
                    if v > 0.0 {
                        return v;
                    }
                }
                mean
            }
        }
    }

    /// A one-line description.
    pub fn describe(&self) -> String {
        match self {
            ParameterDistribution::Fixed { value } => format!("fixed at {value}"),
            ParameterDistribution::Uniform { low, high } => format!("uniform on [{low}, {high})"),
            ParameterDistribution::LogUniform { low, high } => format!("log-uniform on [{low}, {high})"),
            ParameterDistribution::Normal { mean, std } => format!("normal({mean}, {std}^2), truncated to > 0"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn axes_parse_and_expand() {
        assert_eq!(
            Axis::parse("--k", "lin:1:2:3").expect("ok").values(),
            vec![1.0, 1.5, 2.0]
        );
        let log = Axis::parse("--k", "log:0.1:10:3").expect("ok").values();
        assert!((log[1] - 1.0).abs() < 1e-12 && (log[2] - 10.0).abs() < 1e-12);
        assert_eq!(Axis::parse("--k", "0.5,1,2").expect("ok").values(), vec![0.5, 1.0, 2.0]);
        assert_eq!(Axis::parse("--k", "list:3").expect("ok").values(), vec![3.0]);
        assert_eq!(Axis::parse("--k", "2").expect("ok").values(), vec![2.0]);
        for bad in ["log:0:1:3", "lin:1:2:0", "x:1", "1,a", "-1", "lin:1:2"] {
            let e = Axis::parse("--k", bad).expect_err(bad);
            assert!(e.starts_with("--k: "), "{e}");
        }
    }

    #[test]
    fn distributions_stay_in_their_support() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let d = ParameterDistribution::parse("--k", "loguniform:0.5:2").expect("ok");
        let draws: Vec<f64> = (0..10_000).map(|_| d.sample(&mut rng)).collect();
        assert!(draws.iter().all(|&v| (0.5..2.0).contains(&v)));
        // Log-uniform: the median is the geometric mean.
        let below = draws.iter().filter(|&&v| v < 1.0).count();
        assert!((4700..5300).contains(&below), "{below}");
        let n = ParameterDistribution::parse("--m1", "normal:1:0.8").expect("ok");
        assert!((0..10_000).all(|_| n.sample(&mut rng) > 0.0));
        assert_eq!(
            ParameterDistribution::parse("--m2", "1.5").expect("ok"),
            ParameterDistribution::Fixed { value: 1.5 }
        );
        for bad in ["uniform:2:1", "loguniform:0:1", "normal:-1:1", "gamma:1:2"] {
            assert!(ParameterDistribution::parse("--k", bad).is_err(), "{bad}");
        }
    }
}
