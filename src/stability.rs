//! Closed-loop eigenvalues of the sampled linear loop and stable parameter ranges.
//!
//! The loop analysed is the one simulated: the plant (with its actuator lag, without
//! saturation) discretized exactly at the controller period, in feedback with the
//! discrete controller. It is stable iff the spectral radius of the closed-loop matrix is
//! below one. Poles are also reported as continuous-equivalent `s = ln(z) / T`.

use controller_rt::{Controller, LinearModel, Measurement};
use hil_runtime::run_config::RunConfig;
use nalgebra::{Complex, DMatrix};
use plant_rt::{Plant, TwoMassSpring};
use serde::Serialize;

/// A plant parameter that a range is computed over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Spring constant, N/m.
    K,
    /// Mass m1, kg.
    M1,
    /// Mass m2, kg.
    M2,
}

impl Parameter {
    /// Every parameter.
    pub const ALL: [Parameter; 3] = [Parameter::K, Parameter::M1, Parameter::M2];

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::K => "k",
            Parameter::M1 => "m1",
            Parameter::M2 => "m2",
        }
    }

    /// The plant with this parameter set to `value`.
    pub fn apply(self, base: TwoMassSpring, value: f64) -> TwoMassSpring {
        let mut p = base;
        match self {
            Parameter::K => p.k_n_per_m = value,
            Parameter::M1 => p.m1_kg = value,
            Parameter::M2 => p.m2_kg = value,
        }
        p
    }

    /// The value of this parameter in a plant.
    pub fn get(self, p: &TwoMassSpring) -> f64 {
        match self {
            Parameter::K => p.k_n_per_m,
            Parameter::M1 => p.m1_kg,
            Parameter::M2 => p.m2_kg,
        }
    }
}

/// Closed-loop matrix of the sampled plant with a linear controller model.
pub fn closed_loop_matrix(plant: &Plant, model: &LinearModel, period_s: f64) -> DMatrix<f64> {
    let (a, b) = plant.continuous();
    let (ad, bd) = lti::state_space::zoh_matrices(&a, &b, period_s);
    let n = ad.nrows();
    let cm = match model.measurement {
        Measurement::Output => {
            let mut c = DMatrix::zeros(1, n);
            c[(0, 1)] = 1.0;
            c
        }
        Measurement::FullState => {
            let mut c = DMatrix::zeros(4, n);
            for i in 0..4 {
                c[(i, i)] = 1.0;
            }
            c
        }
    };
    let s = &model.system;
    let nc = s.a.nrows();
    let mut acl = DMatrix::zeros(n + nc, n + nc);
    acl.view_mut((0, 0), (n, n)).copy_from(&(&ad + &bd * &s.d * &cm));
    if nc > 0 {
        acl.view_mut((0, n), (n, nc)).copy_from(&(&bd * &s.c));
        acl.view_mut((n, 0), (nc, n)).copy_from(&(&s.b * &cm));
        acl.view_mut((n, n), (nc, nc)).copy_from(&s.a);
    }
    acl
}

/// Spectral radius of the closed loop with plant parameters `params`.
pub fn spectral_radius(config: &RunConfig, model: &LinearModel, params: TwoMassSpring) -> Option<f64> {
    let plant = Plant::new(params, config.plant.actuator, config.run.controller_period_s).ok()?;
    lti::spectrum::spectral_radius(&closed_loop_matrix(&plant, model, config.run.controller_period_s)).ok()
}

/// A closed interval of parameter values for which the loop is stable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StableInterval {
    /// Lower edge (bisected), or the scan bound.
    pub low: f64,
    /// Upper edge (bisected), or the scan bound.
    pub high: f64,
    /// The interval reaches the lower scan bound (it may extend further).
    pub low_is_scan_bound: bool,
    /// The interval reaches the upper scan bound.
    pub high_is_scan_bound: bool,
}

impl std::fmt::Display for StableInterval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let lo = if self.low_is_scan_bound {
            format!("<={}", sig3(self.low))
        } else {
            sig3(self.low)
        };
        let hi = if self.high_is_scan_bound {
            format!(">={}", sig3(self.high))
        } else {
            sig3(self.high)
        };
        write!(f, "[{lo}, {hi}]")
    }
}

/// Three significant digits.
pub fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = 2 - v.abs().log10().floor() as i32;
    if digits > 0 {
        format!("{:.*}", digits as usize, v)
    } else {
        let scale = 10f64.powi(-digits);
        format!("{}", (v / scale).round() * scale)
    }
}

/// The log-spaced scan grid of [`stable_intervals`].
pub fn scan_grid(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    (0..points)
        .map(|i| lo * (hi / lo).powf(i as f64 / (points - 1) as f64))
        .collect()
}

/// Bisects one edge in log space from a stable `inside` and an unstable `outside` value to
/// a relative width of 1e-4; returns the last stable value.
pub fn bisect_edge(stable: impl Fn(f64) -> bool, mut inside: f64, mut outside: f64) -> f64 {
    while (inside / outside - 1.0).abs() > 1e-4 {
        let mid = (inside * outside).sqrt();
        if stable(mid) {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    inside
}

/// The runs of stable flags on the grid, as `(start, end)` index pairs.
fn runs(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        if !flags[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i + 1 < flags.len() && flags[i + 1] {
            i += 1;
        }
        out.push((start, i));
        i += 1;
    }
    out
}

/// The inner edges of the stable runs of `flags` on `grid`, in order, as the grid values
/// `(inside, outside)` on both sides of each.
fn edge_requests(grid: &[f64], runs: &[(usize, usize)]) -> Vec<(f64, f64)> {
    let mut requests = Vec::new();
    for &(start, end) in runs {
        if start > 0 {
            requests.push((grid[start], grid[start - 1]));
        }
        if end < grid.len() - 1 {
            requests.push((grid[end], grid[end + 1]));
        }
    }
    requests
}

/// The intervals of the stable runs, with the bisected inner edges in the order of
/// [`edge_requests`].
fn assemble(grid: &[f64], runs: &[(usize, usize)], edges: Vec<f64>) -> Vec<StableInterval> {
    let points = grid.len();
    let mut edges = edges.into_iter();
    let mut next = || edges.next().unwrap_or(f64::NAN);
    runs.iter()
        .map(|&(start, end)| StableInterval {
            low: if start == 0 { grid[0] } else { next() },
            high: if end == points - 1 { grid[end] } else { next() },
            low_is_scan_bound: start == 0,
            high_is_scan_bound: end == points - 1,
        })
        .collect()
}

/// Stable intervals of `stable(value)` over `[lo, hi]` (log grid of `points`, edges bisected
/// in log space to a relative width of 1e-4, i.e. at least 3 significant digits).
pub fn stable_intervals(stable: impl Fn(f64) -> bool, lo: f64, hi: f64, points: usize) -> Vec<StableInterval> {
    let grid = scan_grid(lo, hi, points);
    let flags: Vec<bool> = grid.iter().map(|&v| stable(v)).collect();
    let runs = runs(&flags);
    let edges = edge_requests(&grid, &runs)
        .into_iter()
        .map(|(i, o)| bisect_edge(&stable, i, o))
        .collect();
    assemble(&grid, &runs, edges)
}

/// [`stable_intervals`] with the grid evaluated and the edges bisected on every core (each
/// edge's bisection stays sequential): the same intervals, for a `stable` that is a pure
/// function of its argument.
pub fn stable_intervals_parallel(
    stable: impl Fn(f64) -> bool + Sync,
    lo: f64,
    hi: f64,
    points: usize,
) -> Vec<StableInterval> {
    use rayon::prelude::*;
    let grid = scan_grid(lo, hi, points);
    let flags: Vec<bool> = grid.par_iter().map(|&v| stable(v)).collect();
    let runs = runs(&flags);
    let edges = edge_requests(&grid, &runs)
        .par_iter()
        .map(|&(i, o)| bisect_edge(&stable, i, o))
        .collect();
    assemble(&grid, &runs, edges)
}

/// The stability of one config's linear loop.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityReport {
    /// Spectral radius at the configured plant.
    pub spectral_radius: f64,
    /// Whether the configured plant's loop is stable.
    pub stable: bool,
    /// Closed-loop poles as continuous equivalents `ln(z)/T`, `[re, im]`, 1/s.
    pub poles: Vec<[f64; 2]>,
    /// Stable intervals of each parameter, the others at their configured values.
    pub ranges: Vec<ParameterRanges>,
}

/// Stable intervals of one parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRanges {
    /// Which parameter.
    pub parameter: Parameter,
    /// Scan bounds.
    pub scan: [f64; 2],
    /// Stable intervals found.
    pub intervals: Vec<StableInterval>,
}

/// Scan bounds of each parameter: k over [0.01, 1000] as the issue asks, masses over
/// [0.01, 100].
pub fn scan_bounds(p: Parameter) -> [f64; 2] {
    match p {
        Parameter::K => [0.01, 1000.0],
        _ => [0.01, 100.0],
    }
}

/// Analyses a config's linear loop.
pub fn analyse(config: &RunConfig) -> Result<StabilityReport, String> {
    let controller =
        Controller::from_config(&config.controller, config.run.controller_period_s).map_err(|e| e.to_string())?;
    let model = controller
        .linear_model()
        .ok_or("not a linear controller: its stability is judged from simulation (testbench sweep)")?;
    let base = config.plant.parameters();
    let plant = Plant::new(base, config.plant.actuator, config.run.controller_period_s).map_err(|e| e.to_string())?;
    let acl = closed_loop_matrix(&plant, &model, config.run.controller_period_s);
    let eig = lti::spectrum::eigenvalues(&acl).map_err(|e| e.to_string())?;
    let t = config.run.controller_period_s;
    let mut poles: Vec<[f64; 2]> = eig
        .iter()
        .map(|z| {
            let s: Complex<f64> = z.ln() / t;
            [s.re, s.im]
        })
        .collect();
    poles.sort_by(|a, b| b[0].total_cmp(&a[0]).then(a[1].total_cmp(&b[1])));
    let radius = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let ranges = Parameter::ALL
        .iter()
        .map(|&p| {
            let scan = scan_bounds(p);
            let intervals = stable_intervals(
                |v| spectral_radius(config, &model, p.apply(base, v)).is_some_and(|r| r < 1.0),
                scan[0],
                scan[1],
                241,
            );
            ParameterRanges {
                parameter: p,
                scan,
                intervals,
            }
        })
        .collect();
    Ok(StabilityReport {
        spectral_radius: radius,
        stable: radius < 1.0,
        poles,
        ranges,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_edges_are_bisected() {
        let iv = stable_intervals(|v| (0.5..=4.0).contains(&v), 0.01, 1000.0, 101);
        assert_eq!(iv.len(), 1);
        assert!((iv[0].low / 0.5 - 1.0).abs() < 2e-4);
        assert!((iv[0].high / 4.0 - 1.0).abs() < 2e-4);
        let iv = stable_intervals(|v| v > 3.0, 0.01, 1000.0, 101);
        assert!(iv[0].high_is_scan_bound && !iv[0].low_is_scan_bound);
    }

    #[test]
    fn the_parallel_search_finds_the_same_intervals() {
        let f =
            |v: f64| (0.013..=0.02).contains(&v) || (0.5..=4.0).contains(&v) || (7.0..=9.5).contains(&v) || v > 300.0;
        for points in [2, 7, 41, 101] {
            let serial = stable_intervals(f, 0.01, 1000.0, points);
            assert_eq!(serial, stable_intervals_parallel(f, 0.01, 1000.0, points), "{points}");
        }
        assert!(stable_intervals(f, 0.01, 1000.0, 101).len() >= 4);
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(0.41234), "0.412");
        assert_eq!(sig3(5.5), "5.50");
        assert_eq!(sig3(1234.0), "1230");
    }
}
