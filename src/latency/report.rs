//! What `testbench latency` prints and writes: a cyclictest-style table per round, the loop's
//! ratios to the floors (median over the rounds), the checks, latency.json and an SVG
//! latency histogram with log-scale counts.

use super::check::{Check, Measured, Observed, Verdict};
use super::{LoopSegment, Round, Setup};
use hil_runtime::stats::LatencySummary;
use plotters::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Reads one percentile of a summary, ns.
type Quantile = fn(&LatencySummary) -> u64;

/// The percentiles compared: name and accessor.
const QUANTILES: [(&str, Quantile); 4] = [
    ("p50", |s| s.p50_ns),
    ("p99", |s| s.p99_ns),
    ("p999", |s| s.p999_ns),
    ("max", |s| s.max_ns),
];

/// The loop's ratios to its floors at each quantile: per round, and their median.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ratios {
    /// `p50`, `p99`, `p999`, `max` -> the ratio in each round.
    pub per_round: BTreeMap<String, Vec<f64>>,
    /// `p50`, `p99`, `p999`, `max` -> the median over the rounds.
    pub median: BTreeMap<String, f64>,
}

/// One kind of loop segment (without or with the monitor), over every round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentReport {
    /// `loop` or `loop+monitor`.
    pub name: String,
    /// Misses over every round.
    pub misses: u64,
    /// Plant wake-up error / floor wake-up latency.
    pub wakeup_to_floor: Option<Ratios>,
    /// Loop round trip / bare ping-pong round trip.
    pub round_trip_to_ping_pong: Ratios,
}

/// latency.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// What was measured, how.
    pub setup: Setup,
    /// Every round, in order.
    pub rounds: Vec<Round>,
    /// The floor's wake-ups beyond the deadline, over every round.
    pub floor_beyond_deadline: u64,
    /// Per kind of loop segment.
    pub segments: Vec<SegmentReport>,
    /// The checks of `--check`, per segment kind (empty without `--check`).
    pub checks: Vec<Verdict>,
}

/// The median of the values that are not NaN (NaN if none).
pub fn median(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn ratios(pairs: &[(&LatencySummary, &LatencySummary)]) -> Ratios {
    let mut per_round = BTreeMap::new();
    let mut med = BTreeMap::new();
    for (name, q) in QUANTILES {
        let r: Vec<f64> = pairs
            .iter()
            .map(|(lp, floor)| q(lp) as f64 / q(floor).max(1) as f64)
            .collect();
        med.insert(name.to_string(), median(&r));
        per_round.insert(name.to_string(), r);
    }
    Ratios { per_round, median: med }
}

/// The loop segments of one kind, with their round's floor and ping-pong.
fn of_kind(rounds: &[Round], k: usize) -> Vec<(&Round, &LoopSegment)> {
    rounds.iter().filter_map(|r| r.loops.get(k).map(|l| (r, l))).collect()
}

fn segment_name(seg: &LoopSegment) -> &'static str {
    if seg.monitor { "loop+monitor" } else { "loop" }
}

/// The check's view of one kind of loop segment.
struct KindView<'a> {
    segs: Vec<(&'a Round, &'a LoopSegment)>,
    floor_beyond: u64,
    report: &'a SegmentReport,
}

impl Measured for KindView<'_> {
    fn misses(&self) -> (u64, u64) {
        (self.report.misses, self.floor_beyond)
    }
    fn latency(&self, name: &str) -> Option<Observed> {
        let (kind, q) = name.rsplit_once('_')?;
        let (_, pick) = QUANTILES.iter().find(|(n, _)| *n == q)?;
        let (values, ratios): (Vec<u64>, &Ratios) = match kind {
            "wakeup" => (
                self.segs
                    .iter()
                    .map(|(_, l)| l.timing.wakeup_error.as_ref().map(pick))
                    .collect::<Option<Vec<u64>>>()?,
                self.report.wakeup_to_floor.as_ref()?,
            ),
            "round_trip" => (
                self.segs.iter().map(|(_, l)| pick(&l.timing.round_trip)).collect(),
                &self.report.round_trip_to_ping_pong,
            ),
            _ => return None,
        };
        Some(Observed {
            worst_us: values.iter().copied().max().unwrap_or(0) as f64 / 1e3,
            median_ratio: *ratios.median.get(q)?,
        })
    }
}

impl Report {
    /// The report of a run; with `check`, its verdicts on every kind of loop segment.
    pub fn new(setup: Setup, rounds: Vec<Round>, check: Option<&Check>) -> Self {
        let floor_beyond_deadline = rounds.iter().map(|r| r.floor.beyond_deadline_on_every_cpu()).sum();
        let kinds = rounds.iter().map(|r| r.loops.len()).max().unwrap_or(0);
        let mut segments = Vec::new();
        for k in 0..kinds {
            let segs = of_kind(&rounds, k);
            let Some((_, first)) = segs.first() else { continue };
            let wake: Option<Vec<(&LatencySummary, &LatencySummary)>> = segs
                .iter()
                .map(|(r, l)| l.timing.wakeup_error.as_ref().map(|w| (w, &r.floor.latency)))
                .collect();
            let rtt: Vec<(&LatencySummary, &LatencySummary)> = segs
                .iter()
                .map(|(r, l)| (&l.timing.round_trip, &r.ping_pong.round_trip))
                .collect();
            segments.push(SegmentReport {
                name: segment_name(first).to_string(),
                misses: segs.iter().map(|(_, l)| l.misses.total).sum(),
                wakeup_to_floor: wake.map(|w| ratios(&w)),
                round_trip_to_ping_pong: ratios(&rtt),
            });
        }
        let mut checks = Vec::new();
        if let Some(c) = check {
            for (k, seg) in segments.iter().enumerate() {
                let view = KindView {
                    segs: of_kind(&rounds, k),
                    floor_beyond: floor_beyond_deadline,
                    report: seg,
                };
                for mut v in c.judge(&view) {
                    v.name = format!("{}: {}", seg.name, v.name);
                    checks.push(v);
                }
            }
        }
        Report {
            setup,
            rounds,
            floor_beyond_deadline,
            segments,
            checks,
        }
    }

    /// The tables and verdicts, on stdout.
    pub fn print(&self) {
        let s = &self.setup;
        let prio = s.fifo_priority.map_or("SCHED_OTHER".to_string(), |p| format!("P:{p}"));
        let interval = (s.period_s * 1e6).round();
        println!();
        println!(
            "{:<30} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}   (us; {prio} I:{interval})",
            "", "C", "Min", "Avg", "P50", "P99", "P99.9", "Max"
        );
        for (i, r) in self.rounds.iter().enumerate() {
            let floor_name = match &r.floor.method {
                super::floor::FloorMethod::Cyclictest { .. } => "floor (cyclictest)",
                super::floor::FloorMethod::OwnThread { .. } => "floor (own sleeping thread)",
            };
            row(&format!("{} {floor_name}", i + 1), &r.floor.latency);
            if let Some(c) = &r.floor.controller_cpu {
                row(&format!("{} floor, controller's CPU {}", i + 1, c.cpu), &c.latency);
            }
            for l in &r.loops {
                if let Some(w) = &l.timing.wakeup_error {
                    row(&format!("{} {} plant wake-up", i + 1, segment_name(l)), w);
                }
            }
            row(&format!("{} bare ping-pong round trip", i + 1), &r.ping_pong.round_trip);
            for l in &r.loops {
                row(
                    &format!("{} {} round trip", i + 1, segment_name(l)),
                    &l.timing.round_trip,
                );
            }
        }
        println!();
        println!(
            "{:<44} {:>7} {:>7} {:>7} {:>7}   (median of {} round(s))",
            "ratio",
            "p50",
            "p99",
            "p99.9",
            "max",
            self.rounds.len()
        );
        for seg in &self.segments {
            if let Some(w) = &seg.wakeup_to_floor {
                ratio_row(&format!("{} plant wake-up / floor", seg.name), w);
            }
            ratio_row(
                &format!("{} round trip / bare ping-pong", seg.name),
                &seg.round_trip_to_ping_pong,
            );
        }
        println!();
        let on_controller_cpu: u64 = self
            .rounds
            .iter()
            .filter_map(|r| r.floor.controller_cpu.as_ref())
            .map(|c| c.beyond_deadline)
            .sum();
        let on_plant_cpu: u64 = self.rounds.iter().map(|r| r.floor.beyond_deadline).sum();
        let measured_both = self.rounds.iter().all(|r| r.floor.controller_cpu.is_some());
        let split = match s.cpus {
            (Some(plant), Some(controller)) if measured_both => format!(
                " ({on_plant_cpu} on the plant's CPU {plant}, {on_controller_cpu} on the controller's CPU {controller})"
            ),
            _ => String::new(),
        };
        for seg in &self.segments {
            println!(
                "{}: {} misses in {} round(s); the floor's wake-ups beyond the {:.0} us deadline: {}{split}",
                seg.name,
                seg.misses,
                self.rounds.len(),
                s.deadline_s * 1e6,
                self.floor_beyond_deadline
            );
        }
        let catch_up: u64 = self
            .rounds
            .iter()
            .map(|r| r.floor.catch_up_samples_on_every_cpu())
            .sum();
        if catch_up > 0 {
            println!(
                "the floor counts every period, as the loop does: {catch_up} of its samples are the periods cyclictest skipped after a late wake-up (docs/latency.md)"
            );
        }
        for r in &self.rounds {
            for l in &r.loops {
                for (who, sch) in [
                    ("plant-rt", &l.timing.plant_scheduling),
                    ("controller-rt", &l.timing.controller_scheduling),
                ] {
                    if let Some(sch) = sch {
                        for w in &sch.warnings {
                            println!("warning: {who}: {w}");
                        }
                    }
                }
                if !l.ok || l.ended != "completed" {
                    println!("warning: the loop in {} ended {} (ok: {})", l.dir, l.ended, l.ok);
                }
            }
        }
        if !self.checks.is_empty() {
            println!();
            for c in &self.checks {
                println!(
                    "{} {}: {} (limit {})",
                    if c.ok { "PASS" } else { "FAIL" },
                    c.name,
                    fmt_value(c.value),
                    fmt_value(c.limit)
                );
            }
        }
    }
}

fn fmt_value(v: f64) -> String {
    if v.is_nan() {
        "not measured".into()
    } else if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

fn row(name: &str, l: &LatencySummary) {
    println!(
        "{name:<30} {:>8} {:>9} {:>9.1} {:>9} {:>9} {:>9} {:>9}",
        l.count,
        us(l.min_ns),
        l.mean_ns / 1e3,
        us(l.p50_ns),
        us(l.p99_ns),
        us(l.p999_ns),
        us(l.max_ns)
    );
}

fn ratio_row(name: &str, r: &Ratios) {
    let g = |q: &str| r.median.get(q).copied().unwrap_or(f64::NAN);
    println!(
        "{name:<44} {:>7.2} {:>7.2} {:>7.2} {:>7.2}",
        g("p50"),
        g("p99"),
        g("p999"),
        g("max")
    );
}

/// The setup, before the first round.
pub fn print_setup(s: &Setup) {
    println!(
        "latency of {} at {} Hz (period {} us, deadline {} us, spin margin {} us, wait {}), {}, {} round(s) of {} s: floor, bare ping-pong, loop{}",
        s.config_file,
        s.rate_hz,
        s.period_s * 1e6,
        s.deadline_s * 1e6,
        s.spin_margin_s * 1e6,
        s.wait.name(),
        match (s.fifo_priority, s.cpus) {
            (Some(p), (Some(a), Some(b))) =>
                format!("SCHED_FIFO {p}, plant side on CPU {a}, controller side on CPU {b}"),
            (Some(p), _) => format!("SCHED_FIFO {p}, unpinned"),
            (None, _) => "SCHED_OTHER (no --rt)".to_string(),
        },
        s.rounds,
        s.segment_s,
        match s.monitor {
            super::MonitorChoice::Off => "",
            super::MonitorChoice::On => " with the monitor",
            super::MonitorChoice::Both => ", loop with the monitor",
        }
    );
    for n in &s.notes {
        println!("  {n}");
    }
    if let (Some(_), Some((runtime, period))) = (s.fifo_priority, s.rt_throttling_us) {
        if runtime >= 0 {
            println!(
                "  kernel real-time throttling: SCHED_FIFO tasks may run {runtime} us of every {period} us (a task spinning longer is stopped until the period ends)"
            );
        } else {
            println!("  kernel real-time throttling: off (sched_rt_runtime_us = -1)");
        }
    }
}

/// One line per finished segment.
pub fn print_progress(round: u32, s: &Setup, what: &str, l: &LatencySummary) {
    println!(
        "  round {round}/{}: {what}: p50 {} p99.9 {} max {} us (n = {})",
        s.rounds,
        us(l.p50_ns),
        us(l.p999_ns),
        us(l.max_ns),
        l.count
    );
}

/// Bucket counts summed over the rounds (the buckets of every summary share their bounds).
fn pooled<'a>(summaries: impl Iterator<Item = &'a LatencySummary>) -> Vec<(f64, f64)> {
    let mut sum: BTreeMap<u64, u64> = BTreeMap::new();
    for s in summaries {
        for b in &s.histogram {
            *sum.entry(b.le_ns).or_default() += b.count;
        }
    }
    sum.into_iter()
        .filter(|&(_, c)| c > 0)
        .map(|(le, c)| (le as f64 / 1e3, c as f64))
        .collect()
}

fn draw_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing the latency histogram: {e}")
}

/// latency.svg: two panels (wake-up: floor and plant; round trip: bare ping-pong and loop),
/// latency on a log axis, counts on a log axis, pooled over the rounds.
pub fn histogram_svg(rep: &Report, path: &Path) -> anyhow::Result<()> {
    crate::reproduction::plots::register_font()?;
    let colors = [
        RGBColor(0, 0, 0),
        RGBColor(230, 120, 0),
        RGBColor(0, 114, 178),
        RGBColor(0, 158, 115),
    ];
    let mut wake: Vec<(String, Vec<(f64, f64)>)> =
        vec![("floor".into(), pooled(rep.rounds.iter().map(|r| &r.floor.latency)))];
    let mut rtt: Vec<(String, Vec<(f64, f64)>)> = vec![(
        "bare ping-pong".into(),
        pooled(rep.rounds.iter().map(|r| &r.ping_pong.round_trip)),
    )];
    for (k, seg) in rep.segments.iter().enumerate() {
        let segs = of_kind(&rep.rounds, k);
        wake.push((
            format!("{} plant wake-up", seg.name),
            pooled(segs.iter().filter_map(|(_, l)| l.timing.wakeup_error.as_ref())),
        ));
        rtt.push((
            format!("{} round trip", seg.name),
            pooled(segs.iter().map(|(_, l)| &l.timing.round_trip)),
        ));
    }
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let title = format!(
        "{} at {} Hz, {} round(s) of {} s",
        rep.setup.config_file,
        rep.setup.rate_hz,
        rep.setup.segment_s,
        rep.rounds.len()
    );
    let root = root.titled(&title, ("sans-serif", 16)).map_err(draw_err)?;
    let panels = root.split_evenly((1, 2));
    for (area, (name, series)) in panels.iter().zip([("wake-up latency", &wake), ("round trip", &rtt)]) {
        let max_x = series
            .iter()
            .flat_map(|(_, v)| v.iter().map(|p| p.0))
            .fold(10.0f64, f64::max)
            * 1.5;
        let max_y = series
            .iter()
            .flat_map(|(_, v)| v.iter().map(|p| p.1))
            .fold(10.0f64, f64::max)
            * 2.0;
        let mut chart = ChartBuilder::on(area)
            .caption(name, ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d((0.5f64..max_x).log_scale(), (0.8f64..max_y).log_scale())
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("latency, us (bucket upper bound)")
            .y_desc("count")
            .draw()
            .map_err(draw_err)?;
        for (i, (label, points)) in series.iter().enumerate() {
            let color = colors[i % colors.len()];
            chart
                .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))
                .map_err(draw_err)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_runtime::stats::LatencyRecorder;

    fn summary(values_us: &[u64]) -> LatencySummary {
        let mut r = LatencyRecorder::new();
        for v in values_us {
            r.record(v * 1000);
        }
        r.summary()
    }

    #[test]
    fn ratios_are_per_round_and_their_median_is_reported() {
        let floor = [summary(&[10, 10, 20]), summary(&[10, 10, 40]), summary(&[10, 10, 10])];
        let lp = [summary(&[20, 20, 20]), summary(&[10, 10, 20]), summary(&[30, 30, 30])];
        let pairs: Vec<_> = lp.iter().zip(floor.iter()).collect();
        let r = ratios(&pairs);
        let p50 = &r.per_round["p50"];
        assert_eq!(p50.len(), 3);
        assert!((p50[0] - 2.0).abs() < 0.01 && (p50[1] - 1.0).abs() < 0.01 && (p50[2] - 3.0).abs() < 0.01);
        assert!((r.median["p50"] - 2.0).abs() < 0.01);
        assert!(
            (r.median["max"] - 1.0).abs() < 0.01,
            "max ratios 1.0, 0.5, 3.0: {:?}",
            r.per_round["max"]
        );
    }

    #[test]
    fn pooled_histograms_sum_the_rounds_buckets() {
        let a = summary(&[5, 5, 100]);
        let b = summary(&[5, 7000]);
        let p = pooled([&a, &b].into_iter());
        assert_eq!(p.iter().map(|x| x.1).sum::<f64>(), 5.0);
        assert!(p.windows(2).all(|w| w[1].0 > w[0].0));
    }
}
