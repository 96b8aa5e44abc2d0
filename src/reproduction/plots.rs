//! The figures of a reproduction, drawn with plotters as SVG and PNG: analogues of the
//! paper's Figures 5 to 9 (response families) and Figure 10 (stable and L-settling k-ranges
//! per controller on a log axis of k, the published ranges outlined beside them).
//!
//! Text is set in DejaVu Sans, embedded in the binary (the `dejavu` crate), so the PNGs look
//! the same on a machine without system fonts.

use super::reproduce::{FamilySpec, PointRecord, Reproduction};
use crate::stability::{StableInterval, sig3};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Plotted time window of the responses, s.
pub const WINDOW_S: f64 = 30.0;

const PALETTE: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 120, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
];

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing: {e}")
}

pub(crate) fn register_font() -> anyhow::Result<()> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow::anyhow!("drawing: the embedded DejaVu Sans font did not load"))
    }
}

/// A figure that can be drawn on any backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

fn save(figure: &impl Figure, out: &Path, stem: &str) -> anyhow::Result<Vec<PathBuf>> {
    let svg = out.join(format!("{stem}.svg"));
    let png = out.join(format!("{stem}.png"));
    {
        let root = SVGBackend::new(&svg, figure.size()).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(err)?;
    }
    {
        let root = BitMapBackend::new(&png, figure.size()).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(err)?;
    }
    Ok(vec![svg, png])
}

/// Which signal of a trace a panel shows.
#[derive(Debug, Clone, Copy)]
enum Signal {
    Y,
    L,
    U,
    CumulativeU,
}

impl Signal {
    fn label(self) -> &'static str {
        match self {
            Signal::Y => "y = x2 (m)",
            Signal::L => "L = x2 - x1 (m)",
            Signal::U => "u (N)",
            Signal::CumulativeU => "cumulative |u| (N s)",
        }
    }

    fn values(self, t: &super::runner::Trace) -> &[f64] {
        match self {
            Signal::Y => &t.y_m,
            Signal::L => &t.spring_length_m,
            Signal::U => &t.u_n,
            Signal::CumulativeU => &t.cumulative_abs_u_n_s,
        }
    }
}

/// One panel: several controllers' families of one signal.
struct Panel<'a> {
    title: String,
    signal: Signal,
    /// (controller label, colour, its runs)
    groups: Vec<(String, RGBColor, Vec<&'a PointRecord>)>,
}

/// A y range that shows every bounded response and does not let one diverging run flatten
/// the others: the largest |value| over the window, capped at 4 times the median of the
/// per-run peaks.
fn y_range(panel: &Panel) -> (f64, f64) {
    let mut peaks = Vec::new();
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (_, _, runs) in &panel.groups {
        for r in runs {
            let Some(t) = &r.trace else { continue };
            let v = panel.signal.values(t);
            let mut peak = 0.0f64;
            for (i, &x) in v.iter().enumerate() {
                if t.time_s[i] > WINDOW_S || !x.is_finite() {
                    continue;
                }
                peak = peak.max(x.abs());
                lo = lo.min(x);
                hi = hi.max(x);
            }
            peaks.push(peak);
        }
    }
    peaks.sort_by(f64::total_cmp);
    let cap = peaks.get(peaks.len() / 2).copied().unwrap_or(1.0).max(1e-6) * 4.0;
    let (lo, hi) = (lo.max(-cap), hi.min(cap));
    let pad = 0.05 * (hi - lo).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = y_range(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..WINDOW_S, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(panel.signal.label())
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (label, color, runs) in &panel.groups {
        let mut first = true;
        for r in runs {
            let Some(t) = &r.trace else { continue };
            let v = panel.signal.values(t);
            let points: Vec<(f64, f64)> = t
                .time_s
                .iter()
                .zip(v)
                .filter(|(t, x)| **t <= WINDOW_S && x.is_finite())
                .map(|(t, x)| (*t, x.clamp(lo, hi)))
                .collect();
            let series = chart
                .draw_series(LineSeries::new(points, color.stroke_width(1)))
                .map_err(err)?;
            if first {
                let c = *color;
                series
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
                first = false;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

struct PanelFigure<'a> {
    title: String,
    panels: Vec<Panel<'a>>,
    columns: usize,
}

impl Figure for PanelFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.columns);
        (620 * self.columns as u32, 40 + 380 * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 18)).map_err(err)?;
        let rows = self.panels.len().div_ceil(self.columns);
        let areas = root.split_evenly((rows, self.columns));
        for (panel, area) in self.panels.iter().zip(&areas) {
            draw_panel(area, panel)?;
        }
        Ok(())
    }
}

fn groups<'a>(
    r: &'a Reproduction,
    family: &FamilySpec,
    keep: impl Fn(&PointRecord) -> bool + Copy,
) -> Vec<(String, RGBColor, Vec<&'a PointRecord>)> {
    family
        .controllers
        .iter()
        .enumerate()
        .filter_map(|(i, key)| {
            let spec = r.controller(key)?;
            let runs: Vec<&PointRecord> = r
                .family_points(family.id, key)
                .into_iter()
                .filter(|p| keep(p))
                .collect();
            (!runs.is_empty()).then(|| (spec.label.to_string(), PALETTE[i % PALETTE.len()], runs))
        })
        .collect()
}

fn values_text(values: &[f64]) -> String {
    let v: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
    v.join(", ")
}

fn panel<'a>(title: String, signal: Signal, groups: Vec<(String, RGBColor, Vec<&'a PointRecord>)>) -> Panel<'a> {
    Panel { title, signal, groups }
}

/// Draws every figure into `out`; returns the files written.
pub fn draw_all(r: &Reproduction, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    register_font()?;
    let mut written = Vec::new();
    let family = |id: &str| r.families.iter().find(|f| f.id == id);
    let all = |_: &PointRecord| true;
    if let Some(f) = family("fig5") {
        let fig = PanelFigure {
            title: format!(
                "Figure 5 analogue: stability behavior alone, k = {}",
                values_text(&f.values)
            ),
            panels: vec![
                panel("(a) spring length".into(), Signal::L, groups(r, f, all)),
                panel("(b) actuator output".into(), Signal::U, groups(r, f, all)),
            ],
            columns: 2,
        };
        written.extend(save(&fig, out, "fig5")?);
    }
    if let Some(f) = family("fig6") {
        let fig = PanelFigure {
            title: format!(
                "Figure 6 analogue: QRC A and B, PFI Kalman, k = {}",
                values_text(&f.values)
            ),
            panels: vec![
                panel("(a) plant output".into(), Signal::Y, groups(r, f, all)),
                panel("(b) spring length".into(), Signal::L, groups(r, f, all)),
            ],
            columns: 2,
        };
        written.extend(save(&fig, out, "fig6")?);
    }
    if let Some(f) = family("fig7") {
        let paper_k = |p: &PointRecord| {
            [1.0, 2.0, 3.0, 4.0]
                .iter()
                .any(|k| (p.point.k_n_per_m - k).abs() < 1e-9)
        };
        let fig = PanelFigure {
            title: "Figure 7 analogue: QRC B and LQR, full-state feedback".into(),
            panels: vec![
                panel(
                    "(a) plant output, k = 1, 2, 3, 4".into(),
                    Signal::Y,
                    groups(r, f, paper_k),
                ),
                panel(
                    "(b) spring length, k = 1, 2, 3, 4".into(),
                    Signal::L,
                    groups(r, f, paper_k),
                ),
                panel(
                    "(c) compensator output, k = 1, 2, 3, 4".into(),
                    Signal::U,
                    groups(r, f, paper_k),
                ),
                panel(
                    format!("(d) cumulative |u|, k = {}", values_text(&f.values)),
                    Signal::CumulativeU,
                    groups(r, f, all),
                ),
            ],
            columns: 2,
        };
        written.extend(save(&fig, out, "fig7")?);
    }
    let ids = ["fig8a", "fig8b", "fig8c", "fig8d"];
    let titles = [
        "(a) impulse on m2, k varied",
        "(b) impulse on m2, m1 varied",
        "(c) impulse on m2, m2 varied",
        "(d) unit step, k varied",
    ];
    let mut panels = Vec::new();
    for (id, title) in ids.iter().zip(titles) {
        if let Some(f) = family(id) {
            panels.push(panel(
                format!("{title}: {}", values_text(&f.values)),
                Signal::Y,
                groups(r, f, all),
            ));
        }
    }
    if !panels.is_empty() {
        let fig = PanelFigure {
            title: "Figure 8 analogue: QRC B (PFI Kalman) and Comp1".into(),
            panels,
            columns: 2,
        };
        written.extend(save(&fig, out, "fig8")?);
    }
    if let Some(f) = family("fig9") {
        let fig = PanelFigure {
            title: "Figure 9 analogue: nominal plant, m1 = m2 = k = 1".into(),
            panels: vec![
                panel("(a) plant output".into(), Signal::Y, groups(r, f, all)),
                panel("(b) spring length".into(), Signal::L, groups(r, f, all)),
            ],
            columns: 2,
        };
        written.extend(save(&fig, out, "fig9")?);
    }
    if !r.ranges.is_empty() {
        written.extend(save(&RangeChart { r }, out, "fig10")?);
    }
    Ok(written)
}

/// The Figure 10 analogue.
struct RangeChart<'a> {
    r: &'a Reproduction,
}

const STABLE_COLOR: RGBColor = RGBColor(0, 114, 178);
const L_COLOR: RGBColor = RGBColor(230, 120, 0);

impl Figure for RangeChart<'_> {
    fn size(&self) -> (u32, u32) {
        (1240, 140 + 56 * self.r.ranges.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        let root = root
            .titled(
                "Figure 10 analogue: stable k-range (blue) and k-range with |L| < 0.05 after 15 s (orange); published outlined",
                ("sans-serif", 16),
            )
            .map_err(err)?;
        let (labels, plot) = root.split_horizontally(230);
        let n = self.r.ranges.len();
        let (k_lo, k_hi) = (self.r.scan.k_low, self.r.scan.k_high);
        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .x_label_area_size(36)
            .build_cartesian_2d((k_lo..k_hi).log_scale(), 0.0..n as f64)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .x_desc("k (N/m), log scale")
            .x_label_formatter(&|v| format!("{v}"))
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let bar = |iv: &StableInterval, y0: f64, y1: f64, color: RGBColor, filled: bool| {
            let style = if filled { color.filled() } else { color.stroke_width(2) };
            Rectangle::new([(iv.low, y0), (iv.high, y1)], style)
        };
        let label_font = ("sans-serif", 11).into_font();
        for (i, cr) in self.r.ranges.iter().enumerate() {
            let row = (n - 1 - i) as f64;
            let label = self
                .r
                .controller(&cr.controller)
                .map_or(cr.controller.as_str(), |c| c.label);
            let (_, py) = chart.backend_coord(&(k_lo, row + 0.5));
            let (_, ly) = labels.get_base_pixel();
            labels
                .draw(&Text::new(
                    label.to_string(),
                    (8, py - ly - 7),
                    ("sans-serif", 14).into_font(),
                ))
                .map_err(err)?;
            for (range, y0, y1, color) in [
                (&cr.stable, row + 0.52, row + 0.88, STABLE_COLOR),
                (&cr.l_settles, row + 0.12, row + 0.48, L_COLOR),
            ] {
                for iv in &range.measured {
                    chart
                        .draw_series(std::iter::once(bar(iv, y0, y1, color, true)))
                        .map_err(err)?;
                    let text = format!("{} to {}", sig3(iv.low), sig3(iv.high));
                    chart
                        .draw_series(std::iter::once(Text::new(
                            text,
                            (iv.low * 1.03, y1 - 0.04),
                            label_font.clone(),
                        )))
                        .map_err(err)?;
                }
                if let Some([lo, hi]) = range.published {
                    let iv = StableInterval {
                        low: lo,
                        high: hi.min(k_hi),
                        low_is_scan_bound: false,
                        high_is_scan_bound: false,
                    };
                    chart
                        .draw_series(std::iter::once(bar(&iv, y0 - 0.04, y1 + 0.04, BLACK, false)))
                        .map_err(err)?;
                }
            }
        }
        Ok(())
    }
}
