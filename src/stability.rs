//! Closed-loop eigenvalues of the sampled linear loop and stable parameter ranges.
//!
//! The loop analysed is the one simulated: the plant (with its actuator lag, without
//! saturation) discretized exactly at the controller period, in feedback with the
//! discrete controller. It is stable iff the spectral radius of the closed-loop matrix is
//! below one. Poles are also reported as continuous-equivalent `s = ln(z) / T`.

use controller_rt::{Controller, LinearModel, Measurement};
use hil_runtime::run_config::RunConfig;
use nalgebra::{Complex, DMatrix};
use plant_rt::{Plant, PlantConfig, TwoMassSpring};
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

/// Spectral radius of the closed loop of `config`'s controller with the benchmark plant
/// `plant` (its parameters and actuator).
pub fn spectral_radius(config: &RunConfig, model: &LinearModel, plant: &PlantConfig) -> Option<f64> {
    let plant = Plant::new(plant.parameters(), plant.actuator, config.run.controller_period_s).ok()?;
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

/// The verdict of one probe of a range search: whether the value passes, and whether its
/// metric is close to the threshold (so that a hole or an island could hide between it and
/// its grid neighbours).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Probe {
    /// The value passes (stable, or settles in time).
    pub pass: bool,
    /// Its metric is within the search's margin of the threshold.
    pub near: bool,
}

/// How finely a range search looks: a log grid of `points` over the scan, refined to a log
/// spacing of `fine_step` (relative) inside every grid cell whose two ends differ or either
/// of whose ends is [`Probe::near`] its threshold; edges are then bisected between every two
/// neighbours of the refined grid that differ. An interval (or a hole) narrower than
/// `fine_step`, or one inside a cell whose ends agree and are both far from the threshold,
/// is not seen: that is the stated resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SearchResolution {
    /// Points of the coarse log grid.
    pub points: usize,
    /// Relative spacing of the refined grid, e.g. 0.02.
    pub fine_step: f64,
}

/// The refined points inside the coarse grid's cells `(i, i + 1)` whose ends differ or
/// either of whose ends is near its threshold.
fn refined_points(grid: &[f64], probes: &[Probe], fine_step: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if !(fine_step.is_finite() && fine_step > 0.0) {
        return out;
    }
    for i in 0..grid.len().saturating_sub(1) {
        let (a, b) = (probes[i], probes[i + 1]);
        if a.pass == b.pass && !a.near && !b.near {
            continue;
        }
        let ratio = grid[i + 1] / grid[i];
        let n = (ratio.ln() / fine_step.ln_1p()).ceil().max(1.0) as usize;
        out.extend((1..n).map(|j| grid[i] * ratio.powf(j as f64 / n as f64)));
    }
    out
}

/// The runs of passing values of a sorted `(value, pass)` list, as `(start, end)` indices.
fn runs(flags: &[(f64, bool)]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        if !flags[i].1 {
            i += 1;
            continue;
        }
        let start = i;
        while i + 1 < flags.len() && flags[i + 1].1 {
            i += 1;
        }
        out.push((start, i));
        i += 1;
    }
    out
}

/// The inner edges of the runs, in order, as the values `(inside, outside)` on both sides of
/// each.
fn edge_requests(flags: &[(f64, bool)], runs: &[(usize, usize)]) -> Vec<(f64, f64)> {
    let mut requests = Vec::new();
    for &(start, end) in runs {
        if start > 0 {
            requests.push((flags[start].0, flags[start - 1].0));
        }
        if end < flags.len() - 1 {
            requests.push((flags[end].0, flags[end + 1].0));
        }
    }
    requests
}

/// The intervals of the runs, with the bisected inner edges in the order of
/// [`edge_requests`].
fn assemble(flags: &[(f64, bool)], runs: &[(usize, usize)], edges: Vec<f64>) -> Vec<StableInterval> {
    let last = flags.len() - 1;
    let mut edges = edges.into_iter();
    let mut next = || edges.next().unwrap_or(f64::NAN);
    runs.iter()
        .map(|&(start, end)| StableInterval {
            low: if start == 0 { flags[0].0 } else { next() },
            high: if end == last { flags[end].0 } else { next() },
            low_is_scan_bound: start == 0,
            high_is_scan_bound: end == last,
        })
        .collect()
}

/// The first half of a search: the coarse grid judged by `probe` (with its margin) and the
/// refined points its verdicts call for, which [`Refinement::intervals`] judges. Split from
/// [`find_intervals`] so that a caller running two searches over the same values can judge
/// the refined points both need once, before either finishes.
#[derive(Debug, Clone)]
pub struct Refinement {
    /// The grid values with their verdicts, in order.
    grid: Vec<(f64, bool)>,
    /// The refined points, in order.
    fine: Vec<f64>,
}

impl Refinement {
    /// Judges the log grid of `resolution.points` over `[lo, hi]` by `probe`, on every core.
    pub fn new(probe: impl Fn(f64) -> Probe + Sync, lo: f64, hi: f64, resolution: SearchResolution) -> Self {
        use rayon::prelude::*;
        let grid = scan_grid(lo, hi, resolution.points.max(2));
        let probes: Vec<Probe> = grid.par_iter().map(|&v| probe(v)).collect();
        let fine = refined_points(&grid, &probes, resolution.fine_step);
        Self {
            grid: grid.into_iter().zip(probes).map(|(v, p)| (v, p.pass)).collect(),
            fine,
        }
    }

    /// The refined points `pass` will be asked for, in order.
    pub fn fine(&self) -> &[f64] {
        &self.fine
    }

    /// The second half: the refined points judged by `pass`, then every edge between two
    /// differing neighbours bisected by `pass`. Refined points and edges each run on every
    /// core; each edge's bisection is sequential, so the intervals are those of a sequential
    /// search.
    pub fn intervals(self, pass: impl Fn(f64) -> bool + Sync) -> Vec<StableInterval> {
        use rayon::prelude::*;
        let fine_flags: Vec<bool> = self.fine.par_iter().map(|&v| pass(v)).collect();
        let mut flags: Vec<(f64, bool)> = self
            .grid
            .into_iter()
            .chain(self.fine.into_iter().zip(fine_flags))
            .collect();
        flags.sort_by(|a, b| a.0.total_cmp(&b.0));
        let runs = runs(&flags);
        let edges = edge_requests(&flags, &runs)
            .par_iter()
            .map(|&(i, o)| bisect_edge(&pass, i, o))
            .collect();
        assemble(&flags, &runs, edges)
    }
}

/// Every interval of `[lo, hi]` where the value passes, at the stated resolution
/// ([`SearchResolution`]): `probe` judges the coarse grid (with its margin), `pass` the
/// refined points and the bisection steps (it may be a cheaper test of the same verdict).
/// [`Refinement::new`] then [`Refinement::intervals`].
pub fn find_intervals(
    probe: impl Fn(f64) -> Probe + Sync,
    pass: impl Fn(f64) -> bool + Sync,
    lo: f64,
    hi: f64,
    resolution: SearchResolution,
) -> Vec<StableInterval> {
    Refinement::new(probe, lo, hi, resolution).intervals(pass)
}

/// Stable intervals of `stable(value)` over `[lo, hi]`: a log grid of `points`, refined to a
/// relative spacing of 2 % in every cell whose ends differ, edges bisected in log space to a
/// relative width of 1e-4 (at least 3 significant digits). Without a margin, a hole between
/// two passing grid points is not looked for: give one with [`find_intervals`].
pub fn stable_intervals(stable: impl Fn(f64) -> bool + Sync, lo: f64, hi: f64, points: usize) -> Vec<StableInterval> {
    find_intervals(
        |v| Probe {
            pass: stable(v),
            near: false,
        },
        &stable,
        lo,
        hi,
        SearchResolution {
            points,
            fine_step: 0.02,
        },
    )
}

/// The continuous-time loop of a transfer-function compensator (no sampling): the plant with
/// its actuator lag in feedback with `T(s)` as configured; `None` for other controllers.
pub fn continuous_closed_loop_matrix(config: &RunConfig, plant: &PlantConfig) -> Option<DMatrix<f64>> {
    let controller_rt::ControllerConfig::TransferFunction(tc) = &config.controller else {
        return None;
    };
    let tf = controller_rt::linear::transfer_function(&tc.transfer_function, "controller.transfer_function").ok()?;
    let mut k = tf.realize();
    let sign = tc.sign.factor();
    k.c *= sign;
    k.d *= sign;
    let plant = Plant::new(plant.parameters(), plant.actuator, config.run.controller_period_s).ok()?;
    let (a, b) = plant.continuous();
    let n = a.nrows();
    let mut c = DMatrix::zeros(1, n);
    c[(0, 1)] = 1.0;
    let nc = k.a.nrows();
    let mut acl = DMatrix::zeros(n + nc, n + nc);
    acl.view_mut((0, 0), (n, n)).copy_from(&(&a + &b * &k.d * &c));
    if nc > 0 {
        acl.view_mut((0, n), (n, nc)).copy_from(&(&b * &k.c));
        acl.view_mut((n, 0), (nc, n)).copy_from(&(&k.b * &c));
        acl.view_mut((n, n), (nc, nc)).copy_from(&k.a);
    }
    Some(acl)
}

/// The growth rate of the slowest mode, 1/s: the spectral abscissa of the continuous loop, or
/// `ln(radius) / T` of the loop sampled at `period_s` (the controller rediscretized at it).
pub fn slowest_mode_rate(config: &RunConfig, plant: &PlantConfig, period_s: Option<f64>) -> Option<f64> {
    match period_s {
        None => lti::spectrum::spectral_abscissa(&continuous_closed_loop_matrix(config, plant)?).ok(),
        Some(t) => {
            let mut c = config.clone();
            c.run.controller_period_s = t;
            c.run.plant_step_s = t;
            let model = Controller::from_config(&c.controller, t).ok()?.linear_model()?;
            spectral_radius(&c, &model, plant).map(|r| r.ln() / t)
        }
    }
}

/// How sensitive a marginal stability edge is to the sampling.
#[derive(Debug, Clone, Serialize)]
pub struct EdgeSensitivity {
    /// The parameter.
    pub parameter: Parameter,
    /// The edge of the continuous-time loop (bisected to 1e-6 relative).
    pub continuous: f64,
    /// `(period_s, edge)` of the loop sampled at each period.
    pub sampled: Vec<(f64, f64)>,
    /// `(value, slowest mode's rate in 1/s)` of the sampled loop (the config's period) over
    /// the band below the edge: how close to zero it stays.
    pub band: Vec<(f64, f64)>,
}

/// The edge between a stable `inside` and an unstable `outside` value of `parameter` for the
/// continuous loop and for the loop sampled at each of `periods_s`, with the slowest mode's
/// rate over `band` (values of the parameter).
pub fn edge_sensitivity(
    config: &RunConfig,
    plant: &PlantConfig,
    parameter: Parameter,
    inside: f64,
    outside: f64,
    periods_s: &[f64],
    band: &[f64],
) -> Option<EdgeSensitivity> {
    let base = plant.parameters();
    let at = |v: f64| plant.with_parameters(parameter.apply(base, v));
    let edge = |period: Option<f64>| -> Option<f64> {
        let rate = |v: f64| slowest_mode_rate(config, &at(v), period);
        let (mut i, mut o) = (inside, outside);
        if !(rate(i)? < 0.0 && rate(o)? >= 0.0) {
            return None;
        }
        while (i / o - 1.0).abs() > 1e-6 {
            let m = (i * o).sqrt();
            if rate(m)? < 0.0 {
                i = m;
            } else {
                o = m;
            }
        }
        Some(i)
    };
    Some(EdgeSensitivity {
        parameter,
        continuous: edge(None)?,
        sampled: periods_s.iter().filter_map(|&t| Some((t, edge(Some(t))?))).collect(),
        band: band
            .iter()
            .filter_map(|&v| {
                Some((
                    v,
                    slowest_mode_rate(config, &at(v), Some(config.run.controller_period_s))?,
                ))
            })
            .collect(),
    })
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

/// Growth rate of the slowest mode below which (in magnitude) an eigenvalue verdict counts as
/// near its threshold, 1/s: a loop this close to marginal is refined around.
pub const EIGEN_NEAR_RATE_PER_S: f64 = 0.02;

/// The eigenvalue probe of a range search from a spectral radius at period `period_s`.
pub fn eigen_probe(radius: Option<f64>, period_s: f64) -> Probe {
    match radius {
        Some(r) => Probe {
            pass: r < 1.0,
            near: (r.ln() / period_s).abs() < EIGEN_NEAR_RATE_PER_S,
        },
        None => Probe::default(),
    }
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
    let bench = config
        .plant
        .require_benchmark("the eigenvalue analysis")
        .map_err(|e| e.to_string())?;
    let controller =
        Controller::from_config(&config.controller, config.run.controller_period_s).map_err(|e| e.to_string())?;
    let model = controller
        .linear_model()
        .ok_or("not a linear controller: its stability is judged from simulation (testbench sweep)")?;
    let base = bench.parameters();
    let plant = Plant::new(base, bench.actuator, config.run.controller_period_s).map_err(|e| e.to_string())?;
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
            let radius = |v: f64| spectral_radius(config, &model, &bench.with_parameters(p.apply(base, v)));
            let intervals = find_intervals(
                |v| eigen_probe(radius(v), t),
                |v| radius(v).is_some_and(|r| r < 1.0),
                scan[0],
                scan[1],
                SearchResolution {
                    points: 241,
                    fine_step: 0.005,
                },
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
    fn several_intervals_are_found() {
        let f =
            |v: f64| (0.013..=0.02).contains(&v) || (0.5..=4.0).contains(&v) || (7.0..=9.5).contains(&v) || v > 300.0;
        assert_eq!(stable_intervals(f, 0.01, 1000.0, 101).len(), 4);
    }

    /// A synthetic "t_L <= 15 s" range with a hole, like QRC B PFI's: it settles in time on
    /// [0.5, 4] except on (0.78, 0.9), where it settles in 18 s. On the 41-point grid (x1.33
    /// apart) the hole lies between the grid points 0.75 and 1.0, which both pass: a search
    /// that bisects only between differing grid points reports [0.5, 4]. With the metric's
    /// margin (settling within 5 s of the threshold counts as near) the cell is refined and
    /// the interval around k = 1 is [0.9, 4].
    #[test]
    fn a_range_with_a_hole_between_two_passing_grid_points_is_found() {
        let t_l = |k: f64| {
            if (0.78..0.9).contains(&k) {
                18.0
            } else if (0.5..=4.0).contains(&k) {
                13.0
            } else {
                f64::INFINITY
            }
        };
        let pass = |k: f64| t_l(k) <= 15.0;
        let grid = scan_grid(0.01, 1000.0, 41);
        assert!(grid.iter().any(|&g| (g - 0.75).abs() < 0.01) && grid.iter().any(|&g| (g - 1.0).abs() < 1e-9));
        // Without the margin: the hole is missed.
        let blind = stable_intervals(pass, 0.01, 1000.0, 41);
        assert_eq!(blind.len(), 1, "{blind:?}");
        // With it: two intervals, the one around k = 1 starting at 0.9.
        let found = find_intervals(
            |k| Probe {
                pass: pass(k),
                near: (t_l(k) - 15.0).abs() <= 5.0,
            },
            pass,
            0.01,
            1000.0,
            SearchResolution {
                points: 41,
                fine_step: 0.02,
            },
        );
        assert_eq!(found.len(), 2, "{found:?}");
        assert!((found[0].low / 0.5 - 1.0).abs() < 2e-4 && (found[0].high / 0.78 - 1.0).abs() < 2e-4);
        assert!((found[1].low / 0.9 - 1.0).abs() < 2e-4 && (found[1].high / 4.0 - 1.0).abs() < 2e-4);
        let around_one = crate::reproduction::compare::headline_interval(&found, 1.0).expect("one");
        assert!((around_one.low / 0.9 - 1.0).abs() < 2e-4);
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(0.41234), "0.412");
        assert_eq!(sig3(5.5), "5.50");
        assert_eq!(sig3(1234.0), "1230");
    }
}
