//! The qualitative claims of the paper's sections IV.B and V, each decided from the
//! reproduction's own measurements.
//!
//! Conventions: a range's *width* is `k_max - k_min` of its interval containing the nominal
//! k = 1 (the paper's "stability radius" reading: Comp1's [0.5, 5.5] counts as more robust
//! than QRC A's [0.1, 3.0]); a settling time that is `>40` or `unstable` counts as infinite;
//! "at every k" means at every value of the paper's family.

use super::compare::headline_interval;
use super::reproduce::{Claim, RangeResult, Reproduction};
use plant_rt::metrics::{Metrics, Settling};

fn settle(s: &Settling) -> f64 {
    s.time_s().unwrap_or(f64::INFINITY)
}

fn width(r: &RangeResult) -> Option<f64> {
    headline_interval(&r.measured, 1.0).map(|i| i.high - i.low)
}

fn fmt_width(w: Option<f64>) -> String {
    w.map_or("none".into(), |w| format!("{w:.3}"))
}

fn fmt_time(t: f64) -> String {
    if t.is_finite() { format!("{t:.1}") } else { "inf".into() }
}

struct Ctx<'a> {
    r: &'a Reproduction,
}

impl<'a> Ctx<'a> {
    fn stable_width(&self, key: &str) -> Option<Option<f64>> {
        self.r.ranges_of(key).map(|r| width(&r.stable))
    }

    fn l_width(&self, key: &str) -> Option<Option<f64>> {
        self.r.ranges_of(key).map(|r| width(&r.l_settles))
    }

    fn table(&self, key: &str, k: f64) -> Option<&'a Metrics> {
        self.r.table_row(key, k).map(|t| &t.metrics)
    }

    /// Pairs of (value, metrics of a, metrics of b) over a family.
    fn family(&self, id: &str, a: &str, b: &str) -> Option<Vec<(f64, &'a Metrics, &'a Metrics)>> {
        let fa = self.r.family_points(id, a);
        let fb = self.r.family_points(id, b);
        if fa.is_empty() || fa.len() != fb.len() {
            return None;
        }
        let family = self.r.families.iter().find(|f| f.id == id)?;
        let value = |p: &super::reproduce::PointRecord| match family.varied {
            super::reproduce::Varied::K => p.point.k_n_per_m,
            super::reproduce::Varied::M1 => p.point.m1_kg,
            super::reproduce::Varied::M2 => p.point.m2_kg,
        };
        Some(
            fa.iter()
                .zip(&fb)
                .map(|(x, y)| (value(x), &x.metrics, &y.metrics))
                .collect(),
        )
    }
}

fn verdict(holds: bool) -> &'static str {
    if holds { "holds" } else { "does not hold" }
}

fn claim(section: &'static str, statement: &'static str, decided: Option<(String, bool)>) -> Claim {
    match decided {
        Some((measured, holds)) => Claim {
            section,
            statement,
            measured,
            verdict: verdict(holds),
        },
        None => Claim {
            section,
            statement,
            measured: "-".into(),
            verdict: "not evaluated",
        },
    }
}

fn wider(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => a > b,
        (Some(_), None) => true,
        _ => false,
    }
}

/// Every claim, in the paper's order.
pub fn evaluate(r: &Reproduction) -> Vec<Claim> {
    let c = Ctx { r };
    let mut out = Vec::new();

    out.push(claim(
        "IV.B",
        "The PFI Kalman filter, rather than the plain Kalman filter, doubles the stable range of the QRC controller.",
        (|| {
            let (ap, ak) = (c.stable_width("qrc_a_pfi")?, c.stable_width("qrc_a_kalman")?);
            let (bp, bk) = (c.stable_width("qrc_b_pfi")?, c.stable_width("qrc_b_kalman")?);
            let ratio = |p: Option<f64>, k: Option<f64>| match (p, k) {
                (Some(p), Some(k)) if k > 0.0 => p / k,
                (Some(_), None) => f64::INFINITY,
                _ => 0.0,
            };
            let (ra, rb) = (ratio(ap, ak), ratio(bp, bk));
            Some((
                format!(
                    "stable width (converging) PFI / Kalman: QRC A {} / {} = {ra:.2}, QRC B {} / {} = {rb:.2} (holds if both >= 1.8)",
                    fmt_width(ap),
                    fmt_width(ak),
                    fmt_width(bp),
                    fmt_width(bk)
                ),
                ra >= 1.8 && rb >= 1.8,
            ))
        })(),
    ));

    out.push(claim(
        "V.A",
        "With full-state feedback the stability behavior suppresses vibration faster, over a wider k-range and with less effort than with output feedback (Figure 5).",
        (|| {
            let fam = c.family("fig5", "stability_fsfb", "stability_pfi")?;
            let faster = fam.iter().filter(|(_, a, b)| settle(&a.t_l) < settle(&b.t_l)).count();
            let less = fam.iter().filter(|(_, a, b)| a.effort_abs_n_s < b.effort_abs_n_s).count();
            let (wf, wp) = (c.l_width("stability_fsfb")?, c.l_width("stability_pfi")?);
            let n = fam.len();
            Some((
                format!(
                    "t_L shorter with FSFB at {faster} of {n} k; Σ|u|15 smaller at {less} of {n}; L-settling width FSFB {} vs PFI {} (holds if a majority of k for both and wider)",
                    fmt_width(wf),
                    fmt_width(wp)
                ),
                2 * faster > n && 2 * less > n && wider(wf, wp),
            ))
        })(),
    ));

    out.push(claim(
        "V.A",
        "Even with output feedback (PFI) the stability behavior settles L over a wider k-range than an LQR with full-state feedback.",
        (|| {
            let (s, l) = (c.l_width("stability_pfi")?, c.l_width("lqr")?);
            Some((
                format!("L-settling width: stability behavior, PFI {} vs LQR {}", fmt_width(s), fmt_width(l)),
                wider(s, l),
            ))
        })(),
    ));

    out.push(claim(
        "V.B",
        "Tracking Behavior A is more robust than B: with output feedback it settles L over a wider k-range and has a larger stable range.",
        (|| {
            let (la, lb) = (c.l_width("qrc_a_pfi")?, c.l_width("qrc_b_pfi")?);
            let (sa, sb) = (c.stable_width("qrc_a_pfi")?, c.stable_width("qrc_b_pfi")?);
            Some((
                format!(
                    "L-settling width A {} vs B {}; stable width (converging) A {} vs B {}",
                    fmt_width(la),
                    fmt_width(lb),
                    fmt_width(sa),
                    fmt_width(sb)
                ),
                wider(la, lb) && wider(sa, sb),
            ))
        })(),
    ));

    out.push(claim(
        "V.C",
        "With full-state feedback QRC A and QRC B are stable over a far wider k-range than the LQR.",
        (|| {
            let (a, b, l) = (
                c.stable_width("qrc_a_fsfb")?,
                c.stable_width("qrc_b_fsfb")?,
                c.stable_width("lqr")?,
            );
            Some((
                format!(
                    "stable width (converging) QRC A {}, QRC B {} vs LQR (eigenvalues) {}",
                    fmt_width(a),
                    fmt_width(b),
                    fmt_width(l)
                ),
                wider(a, l) && wider(b, l),
            ))
        })(),
    ));

    out.push(claim(
        "V.C",
        "For 1 <= k <= 4 the LQR produces a larger peak compensator output than QRC B with full-state feedback (Figure 7c).",
        (|| {
            let fam = c.family("fig7", "qrc_b_fsfb", "lqr")?;
            let inside: Vec<_> = fam.iter().filter(|(k, _, _)| (1.0..=4.0).contains(k)).collect();
            if inside.is_empty() {
                return None;
            }
            let larger = inside.iter().filter(|(_, q, l)| l.u_abs_max_n > q.u_abs_max_n).count();
            let cells: Vec<String> = inside
                .iter()
                .map(|(k, q, l)| format!("k={k}: {:.2} vs {:.2}", l.u_abs_max_n, q.u_abs_max_n))
                .collect();
            Some((
                format!("peak |u| LQR vs QRC B: {}", cells.join(", ")),
                larger == inside.len(),
            ))
        })(),
    ));

    out.push(claim(
        "V.C",
        "QRC B with full-state feedback uses significantly less total effort than the LQR, except at k = 0.5 (Figure 7d).",
        (|| {
            let fam = c.family("fig7", "qrc_b_fsfb", "lqr")?;
            let rest: Vec<_> = fam.iter().filter(|(k, _, _)| (*k - 0.5).abs() > 1e-9).collect();
            if rest.is_empty() {
                return None;
            }
            let less = rest.iter().filter(|(_, q, l)| q.effort_abs_n_s < l.effort_abs_n_s).count();
            let cells: Vec<String> = fam
                .iter()
                .map(|(k, q, l)| format!("k={k}: {:.2} vs {:.2}", q.effort_abs_n_s, l.effort_abs_n_s))
                .collect();
            Some((
                format!(
                    "Σ|u|15 QRC B vs LQR: {}; smaller at {less} of {} k other than 0.5",
                    cells.join(", "),
                    rest.len()
                ),
                less == rest.len(),
            ))
        })(),
    ));

    out.push(claim(
        "V.D",
        "With output feedback QRC A and B are far more robust than the PFI-based LQG, but less robust than Comp1 and Comp3.",
        (|| {
            let (a, b) = (c.stable_width("qrc_a_pfi")?, c.stable_width("qrc_b_pfi")?);
            let (g, c1, c3) = (
                c.stable_width("lqg_pfi")?,
                c.stable_width("comp1")?,
                c.stable_width("comp3")?,
            );
            Some((
                format!(
                    "stable width (converging) QRC A {}, QRC B {}; (eigenvalues) LQG (PFI) {}, Comp1 {}, Comp3 {}",
                    fmt_width(a),
                    fmt_width(b),
                    fmt_width(g),
                    fmt_width(c1),
                    fmt_width(c3)
                ),
                wider(a, g) && wider(b, g) && wider(c1, a) && wider(c1, b) && wider(c3, a) && wider(c3, b),
            ))
        })(),
    ));

    for (id, what, statement) in [
        (
            "fig8a",
            "k",
            "QRC B (PFI) has a smaller peak output than Comp1 after an impulse on m2 over 0.6 <= k <= 2.0 (Figure 8a).",
        ),
        (
            "fig8b",
            "m1",
            "QRC B (PFI) has a smaller peak output than Comp1 when m1 is perturbed, 0.6 <= m1 <= 2.0 (Figure 8b).",
        ),
        (
            "fig8c",
            "m2",
            "QRC B (PFI) has a smaller peak output than Comp1 when m2 is perturbed, 0.8 <= m2 <= 2.0 (Figure 8c).",
        ),
    ] {
        out.push(claim(
            "V.D",
            statement,
            (|| {
                let fam = c.family(id, "qrc_b_pfi", "comp1")?;
                let smaller = fam.iter().filter(|(_, q, k)| q.y_max_m < k.y_max_m).count();
                Some((
                    format!("y_max smaller for QRC B at {smaller} of {} values of {what}", fam.len()),
                    smaller == fam.len(),
                ))
            })(),
        ));
    }

    out.push(claim(
        "V.D",
        "QRC B (PFI) tracks a unit step with a smaller overshoot than Comp1 (Figure 8d).",
        (|| {
            let fam = c.family("fig8d", "qrc_b_pfi", "comp1")?;
            let over = |m: &Metrics| m.overshoot_percent.unwrap_or(f64::NAN);
            let smaller = fam.iter().filter(|(_, q, k)| over(q) < over(k)).count();
            let cells: Vec<String> = fam
                .iter()
                .map(|(k, q, c)| format!("k={k}: {:.0} % vs {:.0} %", over(q), over(c)))
                .collect();
            Some((
                format!("overshoot QRC B vs Comp1: {}", cells.join(", ")),
                smaller == fam.len(),
            ))
        })(),
    ));

    out.push(claim(
        "V.D",
        "At k = 1, QRC B has the shortest settling time of y of Comp1, Comp3, QRC A and QRC B, but takes longer than QRC A to damp L.",
        (|| {
            let keys = ["comp1", "comp3", "qrc_a_pfi", "qrc_b_pfi"];
            let m: Vec<&Metrics> = keys.iter().map(|k| c.table(k, 1.0)).collect::<Option<_>>()?;
            let ty: Vec<f64> = m.iter().map(|m| settle(&m.t_y)).collect();
            let best = ty[3] < ty[0] && ty[3] < ty[1] && ty[3] < ty[2];
            let slower_l = settle(&m[3].t_l) > settle(&m[2].t_l);
            Some((
                format!(
                    "t_y: Comp1 {}, Comp3 {}, QRC A {}, QRC B {}; t_L QRC B {} vs QRC A {}",
                    fmt_time(ty[0]),
                    fmt_time(ty[1]),
                    fmt_time(ty[2]),
                    fmt_time(ty[3]),
                    fmt_time(settle(&m[3].t_l)),
                    fmt_time(settle(&m[2].t_l))
                ),
                best && slower_l,
            ))
        })(),
    ));

    out.push(claim(
        "V.D",
        "Comp3 has the smallest peak y at k = 1 of the four, but is not stable over the benchmark's 0.5 <= k <= 2.0.",
        (|| {
            let keys = ["comp1", "comp3", "qrc_a_pfi", "qrc_b_pfi"];
            let m: Vec<&Metrics> = keys.iter().map(|k| c.table(k, 1.0)).collect::<Option<_>>()?;
            let smallest = m.iter().all(|x| m[1].y_max_m <= x.y_max_m);
            let r = c.r.ranges_of("comp3")?;
            let covers = r.stable.measured.iter().any(|i| i.low <= 0.5 && i.high >= 2.0);
            Some((
                format!(
                    "y_max: Comp1 {:.2}, Comp3 {:.2}, QRC A {:.2}, QRC B {:.2}; Comp3 stable over [0.5, 2]: {covers}",
                    m[0].y_max_m, m[1].y_max_m, m[2].y_max_m, m[3].y_max_m
                ),
                smallest && !covers,
            ))
        })(),
    ));

    out.push(claim(
        "V.E",
        "The best stable ranges are those of the fuzzy controllers with full-state feedback, the worst that of the PFI-based LQG (Figure 10).",
        (|| {
            let keys = [
                "lqr",
                "lqg_pfi",
                "comp1",
                "comp3",
                "qrc_a_fsfb",
                "qrc_b_fsfb",
                "qrc_a_pfi",
                "qrc_b_pfi",
            ];
            let w: Vec<(&str, f64)> = keys
                .iter()
                .map(|k| c.stable_width(k).map(|w| (*k, w.unwrap_or(0.0))))
                .collect::<Option<_>>()?;
            let best = w.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
            let worst = w.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
            Some((
                format!(
                    "widest: {} ({:.3}), narrowest: {} ({:.3})",
                    best.0, best.1, worst.0, worst.1
                ),
                best.0.ends_with("_fsfb") && worst.0 == "lqg_pfi",
            ))
        })(),
    ));
    out
}
