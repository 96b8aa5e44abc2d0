//! Draws the output surface of the QRC spring process model (the paper's Figure 4 analogue):
//! Q_L over (L, L_dot), as a 3D surface and as a map with the term breakpoints.
//!
//! ```sh
//! cargo run -p controller-rt --example spring_surface            # docs/img/spring_model_surface.svg
//! cargo run -p controller-rt --example spring_surface -- CONFIG OUT.svg
//! ```

use std::error::Error;
use std::path::{Path, PathBuf};

use controller_rt::fuzzy::{FuzzySystem, MembershipFunction};
use plotters::prelude::*;

/// The plotted window: the L and L_dot universes of configs/qrc/spring_model.toml (beyond
/// |L| = 1 m every rule but 1 and 17 is silent and Q_L = 0).
const L_RANGE_M: (f64, f64) = (-1.0, 1.0);
const L_DOT_RANGE_M_S: (f64, f64) = (-1.5, 1.5);

/// Blue (compressing, -1) .. white (neutral, 0) .. red (stretching, +1).
fn color(q: f64) -> RGBColor {
    let t = q.clamp(-1.0, 1.0);
    let mix = |a: u8, b: u8, s: f64| (f64::from(a) + (f64::from(b) - f64::from(a)) * s).round() as u8;
    if t < 0.0 {
        let s = -t;
        RGBColor(mix(255, 33, s), mix(255, 102, s), mix(255, 172, s))
    } else {
        RGBColor(mix(255, 178, t), mix(255, 24, t), mix(255, 43, t))
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let root_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut args = std::env::args().skip(1);
    let config = args
        .next()
        .map_or_else(|| root_dir.join("configs/qrc/spring_model.toml"), PathBuf::from);
    let out = args
        .next()
        .map_or_else(|| root_dir.join("docs/img/spring_model_surface.svg"), PathBuf::from);
    let model = FuzzySystem::load(&config)?;
    let mut firing = vec![0.0; model.rule_count()];
    let mut q = |l: f64, l_dot: f64| model.evaluate(&[l, l_dot], &mut firing);

    let root = SVGBackend::new(&out, (1200, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        "QRC spring process model: Q_L(L, L_dot) (17 Mamdani rules of Table 1, min/max/exact centroid)",
        ("sans-serif", 20),
    )?;
    let (left, right) = root.split_horizontally(620);

    // 3D surface: x = L, z = L_dot, y = Q_L
    let n = 41;
    let axis = |(lo, hi): (f64, f64)| (0..n).map(move |i| lo + (hi - lo) * i as f64 / (n - 1) as f64);
    let mut chart = ChartBuilder::on(&left).margin(10).build_cartesian_3d(
        L_RANGE_M.0..L_RANGE_M.1,
        -1.0..1.0,
        L_DOT_RANGE_M_S.0..L_DOT_RANGE_M_S.1,
    )?;
    chart.with_projection(|mut p| {
        p.pitch = 0.85;
        p.yaw = 0.75;
        p.scale = 0.78;
        p.into_matrix()
    });
    let fmt = |v: &f64| format!("{:.1}", if v.abs() < 1e-9 { 0.0 } else { *v });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.1))
        .max_light_lines(2)
        .x_labels(7)
        .z_labels(5)
        .y_labels(5)
        .x_formatter(&fmt)
        .z_formatter(&fmt)
        .y_formatter(&fmt)
        .draw()?;
    let mut surface = Vec::new();
    for l in axis(L_RANGE_M) {
        for l_dot in axis(L_DOT_RANGE_M_S) {
            surface.push(((l, l_dot), q(l, l_dot)));
        }
    }
    let lookup = |l: f64, l_dot: f64| {
        surface
            .iter()
            .find(|((a, b), _)| *a == l && *b == l_dot)
            .map_or(0.0, |(_, v)| *v)
    };
    let style = |v: &f64| color(*v).mix(0.95).filled();
    chart.draw_series(SurfaceSeries::xoz(axis(L_RANGE_M), axis(L_DOT_RANGE_M_S), lookup).style_func(&style))?;
    left.draw_text(
        "x: L (m)   z: L_dot (m/s)   height: Q_L",
        &("sans-serif", 15).into(),
        (330, 505),
    )?;

    // map: L across, L_dot up, with the breakpoints of the terms
    let mut map = ChartBuilder::on(&right)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(L_RANGE_M.0..L_RANGE_M.1, L_DOT_RANGE_M_S.0..L_DOT_RANGE_M_S.1)?;
    map.configure_mesh()
        .disable_mesh()
        .x_desc("spring_length_estimate L (m)")
        .y_desc("delta_spring_length_estimate L_dot (m/s)")
        .draw()?;
    let (nx, ny) = (60, 50);
    let dx = (L_RANGE_M.1 - L_RANGE_M.0) / nx as f64;
    let dy = (L_DOT_RANGE_M_S.1 - L_DOT_RANGE_M_S.0) / ny as f64;
    let mut cells = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            let x0 = L_RANGE_M.0 + i as f64 * dx;
            let y0 = L_DOT_RANGE_M_S.0 + j as f64 * dy;
            let v = q(x0 + 0.5 * dx, y0 + 0.5 * dy);
            cells.push(Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], color(v).filled()));
        }
    }
    map.draw_series(cells)?;
    // the breakpoints of both inputs' terms (from the config) as thin lines
    let grey = BLACK.mix(0.35);
    let breakpoints = |input: usize| {
        let mut v: Vec<f64> = model
            .input_terms(input)
            .iter()
            .flat_map(|mf| match *mf {
                MembershipFunction::Trapezoid { a, b, c, d } => vec![a, b, c, d],
                MembershipFunction::Gaussian { mean, .. } => vec![mean],
                MembershipFunction::Bell { center, .. } => vec![center],
            })
            .filter(|x| x.is_finite())
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    for x in breakpoints(0)
        .into_iter()
        .filter(|x| (L_RANGE_M.0..=L_RANGE_M.1).contains(x))
    {
        map.draw_series(LineSeries::new([(x, L_DOT_RANGE_M_S.0), (x, L_DOT_RANGE_M_S.1)], grey))?;
    }
    for y in breakpoints(1)
        .into_iter()
        .filter(|y| (L_DOT_RANGE_M_S.0..=L_DOT_RANGE_M_S.1).contains(y))
    {
        map.draw_series(LineSeries::new([(L_RANGE_M.0, y), (L_RANGE_M.1, y)], grey))?;
    }
    // colour key, in the flat (neutral) top-right corner of the map
    right.draw(&Rectangle::new([(398, 30), (575, 104)], WHITE.filled()))?;
    right.draw(&Rectangle::new([(398, 30), (575, 104)], BLACK.mix(0.5).stroke_width(1)))?;
    for (k, (v, label)) in [
        (-0.8, "Q_L -0.8 compressing fast"),
        (0.0, "Q_L 0 neutral"),
        (0.8, "Q_L +0.8 stretching fast"),
    ]
    .into_iter()
    .enumerate()
    {
        let y = 38 + 22 * k as i32;
        right.draw(&Rectangle::new([(406, y), (426, y + 14)], color(v).filled()))?;
        right.draw(&Rectangle::new([(406, y), (426, y + 14)], BLACK.stroke_width(1)))?;
        right.draw_text(label, &("sans-serif", 13).into(), (432, y + 1))?;
    }
    root.present()?;
    println!("wrote {}", out.display());
    Ok(())
}
