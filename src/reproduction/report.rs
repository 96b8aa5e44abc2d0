//! report.md of a reproduction: every measured number beside the published one, with its
//! verdict, the claims, the figures and how everything was measured.

use super::compare::{intervals_text, published_settling};
use super::reproduce::{ControllerSpec, RangeResult, Reproduction, TableRow};
use plant_rt::metrics::Metrics;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// `to` relative to the folder `from` (both made absolute first), with `/` separators.
pub fn relative_link(from: &Path, to: &Path) -> String {
    let abs = |p: &Path| -> PathBuf {
        let p = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().unwrap_or_default().join(p)
        };
        let mut out = PathBuf::new();
        for c in p.components() {
            match c {
                Component::ParentDir => {
                    out.pop();
                }
                Component::CurDir => {}
                other => out.push(other),
            }
        }
        out
    };
    let (from, to) = (abs(from), abs(to));
    let f: Vec<_> = from.components().collect();
    let t: Vec<_> = to.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), f.len() - common).collect();
    parts.extend(t[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

fn range_cell(r: &RangeResult) -> String {
    intervals_text(&r.measured)
}

fn published_cell(r: &RangeResult) -> String {
    r.published.map_or("-".into(), |[a, b]| format!("[{a}, {b}]"))
}

fn verdict_cell(r: &RangeResult) -> String {
    match &r.comparison {
        None => String::new(),
        Some(c) => match c.measured {
            None => "**differs** (none measured)".into(),
            Some(_) if c.verdict() == "agrees" => "agrees".into(),
            Some(_) => format!("**differs** (edges x{:.2} / x{:.2})", c.low_ratio, c.high_ratio),
        },
    }
}

fn metric_cells(m: &Metrics) -> [String; 4] {
    let stable = !matches!(m.t_y, plant_rt::metrics::Settling::Unstable);
    let num = |v: f64| if stable { format!("{v:.2}") } else { "-".into() };
    [
        m.t_y.to_string(),
        m.t_l.to_string(),
        num(m.y_max_m),
        num(m.effort_abs_n_s),
    ]
}

fn table_verdict(row: &TableRow) -> String {
    if row.published.is_none() {
        return String::new();
    }
    let shown: Vec<&String> = row.verdicts.iter().filter(|v| !v.is_empty()).collect();
    let differs = shown.iter().filter(|v| v.as_str() == "differs").count();
    if differs == 0 {
        "agrees".into()
    } else {
        format!("**differs** in {differs} of {}", shown.len())
    }
}

/// Counts of the published numbers compared: (agree, differ).
pub fn tally(r: &Reproduction) -> (usize, usize) {
    let mut agree = 0;
    let mut differ = 0;
    for row in &r.table {
        for v in &row.verdicts {
            match v.as_str() {
                "agrees" => agree += 1,
                "differs" => differ += 1,
                _ => {}
            }
        }
    }
    for cr in &r.ranges {
        for rr in [&cr.stable, &cr.l_settles] {
            if let Some(c) = &rr.comparison {
                for ok in [c.low_agrees, c.high_agrees] {
                    if ok {
                        agree += 1;
                    } else {
                        differ += 1;
                    }
                }
            }
        }
    }
    (agree, differ)
}

fn label<'a>(r: &'a Reproduction, key: &'a str) -> &'a str {
    r.controller(key).map_or(key, |c| c.label)
}

/// The metric horizon of a controller's Scenario 1 config, s, as loaded into `r.configs`.
fn metric_horizon_s(r: &Reproduction, key: &str) -> Option<f64> {
    let c = r.controller(key)?;
    r.configs.get(c.scenario1)?.pointer("/metrics/horizon_s")?.as_f64()
}

fn feedback(c: Option<&ControllerSpec>) -> &'static str {
    c.map_or("", |c| c.feedback.label())
}

/// What a disagreement is about.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Disagreement {
    /// The stable k-range.
    Stable,
    /// The `|L| < 0.05 after 15 s` k-range.
    LSettles,
    /// A Scenario 1 table row at this k.
    Table(f64),
}

/// The measured cause or the correction behind a disagreement, as one sentence and the doc
/// (file, section) that writes it up. Written from those docs: it must be updated with them.
fn why(key: &str, what: Disagreement) -> Option<(&'static str, &'static str, &'static str)> {
    use Disagreement::*;
    const CORR: &str = "paper-corrections.md";
    const QRC: &str = "qrc.md";
    const LIN: &str = "linear-references.md";
    Some(match (key, what) {
        ("comp1", Stable) => (
            "Comp1 is the corrected compensator (zero at s + 0.57; as printed, s + 5.7, it is stable for no k), whose \
             eigenvalue edges are 0.44 and 5.75 (5.76 on the finer grid of linear-references.md); the paper's [0.5, 5.5] lies within 12 % of them, inside, as if \
             rounded inward (the correction: paper-corrections.md, 2).",
            LIN,
            "Stable ranges",
        ),
        ("lqr", Stable) => (
            "The printed K_LQR destabilizes the nominal plant (stable only for k <= 0.0512) and none of its \
             reorderings or single sign flips reproduces the published range, so the LQR here is computed from \
             Q = C'C, R = 1 and is stable over the whole scan; the paper's two LQR ranges also contradict each \
             other at k = 0.5.",
            CORR,
            "5. The printed LQR gain",
        ),
        ("lqr", LSettles) => (
            "The computed LQR (R = 1) is weakly damped at the spring mode (poles -0.156 ± 1.457j) and settles L \
             within 15 s only from k = 16.6; the family J = ∫ y² + R u² measured in qrc.md M3b gives 0.42 - 1.35 \
             at R = 0.3, near the paper's 0.5 - 1.6, so the paper's (unprinted) weights were likely different.",
            QRC,
            "M3b. LQR family",
        ),
        ("lqg_pfi", Stable) => (
            "The LQG uses the computed LQR (the printed K_LQR is unusable); with the plain Kalman filter its range \
             [0.810, 1.39] matches the paper's [0.8, 1.4], while the PFI filter, whose fading gain K_F the paper \
             does not give and this project chose, narrows it.",
            CORR,
            "6. LQG",
        ),
        ("stability_fsfb", LSettles) => (
            "At soft springs the first pulse (t = 0) stops the spring about 0.26 m from neutral (k = 0.15), where \
             the spring force (0.04 N) is too weak to bring it back against the small braking pulses within 15 s \
             (L settles in 18 s).",
            QRC,
            "What still differs",
        ),
        ("stability_pfi", LSettles) => (
            "The edges are within 15 % of the paper's; the spring-model membership functions and the PFI fading \
             gain, which set them, are this project's choices because the paper shows the functions only as a \
             figure and does not give K_F.",
            QRC,
            "5. The fading gain K_F and 7. Spring model membership functions",
        ),
        ("qrc_a_fsfb", Stable) => (
            "Stable here means bounded states (limit cycles and slow decays count), a weaker test than settling: \
             qrc.md M1, demanding settling into the bands over the last 50 s of 200 s, measures 0.35 - >=1000 \
             against the paper's 0.2 - 1000; the paper does not state its criterion.",
            QRC,
            "M1. k-ranges",
        ),
        ("qrc_a_pfi", Stable) => (
            "Bounded states reach up to 23.5 (limit cycles count), settling reaches 0.49 - 3.11 (qrc.md M1); \
             below about 0.4 the nominal-model filter sees too little of the slow spring (gain L_hat / L 0.52 at \
             k = 0.5, qrc.md E1), and the paper's own A range (0.1 - 3.0) is wider than its L range, which \
             suggests a weaker criterion.",
            QRC,
            "What still differs (lower edge of QRC A) and E1",
        ),
        ("qrc_a_pfi", LSettles) => (
            "The lower edge is set by the PFI filter's view of soft springs (it underestimates L: gain 0.52 at \
             k = 0.5, qrc.md E1) and the upper by the chosen membership functions and fading gain, which the \
             paper does not give.",
            QRC,
            "E1. Estimator",
        ),
        ("qrc_b_pfi", Stable) => (
            "The upper edge is 36 % above the paper's also with a settling criterion (2.83 in qrc.md M1), so it \
             comes from B's membership functions and large-error terms, which are this project's choices (the \
             paper shows them only as a figure).",
            QRC,
            "9. Position-error terms and M1",
        ),
        ("comp3", Table(k)) if (k - 1.0).abs() < 1e-9 => (
            "Not explained: Comp3 at k = 1 has a lightly damped pole pair at -0.043 ± 1.052j, so its y settling \
             is sensitive, but the 25 % lower first peak published is reached before noise matters; t_L, the \
             effort and all of k = 2 agree.",
            CORR,
            "8. Published figures that the corrected controllers do not reproduce",
        ),
        ("qrc_a_pfi", Table(k)) if (k - 1.0).abs() < 1e-9 => (
            "Traced: the PFI filter's transient spoils the first two spring crossings (a false stretching crossing \
             at 0.7 - 1.1 s pushes m1 forward, the real compression crossing at 1.90 s is seen 0.17 s late), so \
             the brake stops the spring past neutral with both masses moving; with full-state feedback the peak \
             is 1.80 m.",
            QRC,
            "What still differs (QRC A's peak)",
        ),
        ("qrc_a_pfi", Table(_)) => (
            "Not traced at this k; at k = 1 the peak and t_L are set by the PFI filter's transient at the first \
             spring crossings, and at k = 0.5 the filter underestimates the soft spring (gain 0.52, qrc.md E1).",
            QRC,
            "What still differs (QRC A's peak) and E1",
        ),
        ("qrc_b_pfi", Table(k)) if (k - 0.5).abs() < 1e-9 => (
            "k = 0.5 lies just below B's stable range with the PFI filter (lower edge 0.523 here, 0.55 in \
             qrc.md M1), so the loop diverges where the paper's stays bounded.",
            QRC,
            "What still differs (QRC B at k = 0.5)",
        ),
        ("qrc_b_pfi", Table(_)) => (
            "The last 0.1 - 0.2 m of error is handled by B's small-error PD (slow pole about 0.1 1/s, halved by \
             rule 3), so whether y dips under its band early is sensitive: t_y ranges over 7.7 - 19.7 s across \
             B's variants (qrc.md T2).",
            QRC,
            "What still differs (QRC B's settling time) and T2",
        ),
        _ => return None,
    })
}

fn why_line(r: &Reproduction, key: &str, what: Disagreement, subject: &str, link: &dyn Fn(&str) -> String) -> String {
    match why(key, what) {
        Some((sentence, file, section)) => format!(
            "- **{}, {subject}**: {sentence} ([{file}]({}), {section})\n",
            label(r, key),
            link(file)
        ),
        None => format!(
            "- **{}, {subject}**: no measured cause written up yet (see the section at the end).\n",
            label(r, key)
        ),
    }
}

fn differs(rr: &RangeResult) -> bool {
    rr.comparison.as_ref().is_some_and(|c| c.verdict() != "agrees")
}

/// Renders report.md; `out` is the folder it is written to (for relative links).
pub fn render(r: &Reproduction, out: &Path) -> String {
    let docs = Path::new(&r.published).parent().unwrap_or(Path::new(".")).to_path_buf();
    let link = |file: &str| relative_link(out, &docs.join(file));
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's section V, reproduced\n");
    let _ = writeln!(
        s,
        "Generated by `{}`; do not edit by hand. Every number is measured by this project from the configs in \
         `{}/` (results.json holds them all, with every config as loaded); the published figures come from \
         `docs/paper-results.toml`. Why a config differs from what the paper prints: \
         [paper-corrections.md]({}) (linear references, Kalman noise), [qrc.md]({}) (the QRC membership \
         functions, pulse signs, PFI fading gain and other choices the paper leaves open), and the linear \
         references checked coefficient by coefficient: [linear-references.md]({}).\n",
        r.command,
        r.configs_dir,
        link("paper-corrections.md"),
        link("qrc.md"),
        link("linear-references.md")
    );
    let (agree, differ) = tally(r);
    let holds = r.claims.iter().filter(|c| c.verdict == "holds").count();
    let fails = r.claims.iter().filter(|c| c.verdict == "does not hold").count();
    let _ = writeln!(
        s,
        "**Summary.** Of the published numbers compared (table cells and range edges), {agree} agree and \
         {differ} differ. Of the paper's {} qualitative claims checked, {holds} hold and {fails} do not \
         ({} not evaluated).\n",
        r.claims.len(),
        r.claims.len() - holds - fails
    );

    let c = &r.criterion;
    let _ = writeln!(s, "## How it was measured\n");
    let _ = writeln!(
        s,
        "- Every run: the config as it is (1 ms plant step and controller period, exact plant discretization, the \
         config's actuator, measurement noise std 0.02 held for 0.01 s, the config's seed), with only k, m1, m2 \
         (and, for Figure 8d, the scenario config) changed. Metrics over the config's duration; settling is the \
         last entry into the band, `>40` when not settled within the 40 s horizon.\n\
         - **Stable** (linear loops): spectral radius of the sampled closed loop < 1 (saturation left out). \
         **Stable** (QRC): bounded states over {} s: no state beyond the divergence limit, and the envelope \
         `a(t) = sqrt((x_c - r)^2 + v_c^2 + L^2 + (L_dot/w_s)^2)` either ends below {} m or grows by at most x{} \
         between the first and the last of {} windows of {} s at the end of the run (resolves growth rates above \
         {:.4} 1/s; `src/reproduction/criterion.rs`). Linear loops are judged by this criterion too, as a check \
         of it (column \"simulated\"); where it finds a stable interval the eigenvalues do not (at large k), \
         the loop grows more slowly than the criterion resolves.\n\
         - **|L| < 0.05 after 15 s**: `t_L <= 15 s` in the run with noise (the paper's vibration criterion).\n\
         - Ranges: k scanned over [{}, {}] on {} log-spaced points, each edge bisected \
         (`stability::stable_intervals`) to a relative width of 1e-4 for eigenvalue verdicts and 1e-3 for \
         simulated ones (a simulated k is snapped to a log grid of that spacing); `<=`/`>=` marks an edge at \
         the scan bound. The interval \
         compared with the paper is the one containing k = 1 (else the widest).\n\
         - **Agrees**: a settling time within 10 % (or the same `>40` / `inf`), a value within 10 %, a range \
         edge within 10 % (or both at the top of the scan).\n",
        c.horizon_s,
        c.floor,
        c.growth_limit,
        c.windows,
        c.window_s,
        c.resolved_growth_rate_per_s(),
        r.scan.k_low,
        r.scan.k_high,
        r.scan.points,
    );

    if !r.ranges.is_empty() {
        let _ = writeln!(s, "## Figure 10: stable and vibration-suppressing k-ranges\n");
        let _ = writeln!(s, "![Figure 10 analogue](fig10.svg)\n");
        let _ = writeln!(
            s,
            "| controller | feedback | actuator | stable k | judged by | published | verdict | simulated (check) | \
             \\|L\\| < 0.05 after 15 s | published | verdict |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
        for cr in &r.ranges {
            let spec = r.controller(&cr.controller);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                label(r, &cr.controller),
                feedback(spec),
                cr.actuator,
                range_cell(&cr.stable),
                cr.stable.judged_by,
                published_cell(&cr.stable),
                verdict_cell(&cr.stable),
                cr.stable_simulated
                    .as_ref()
                    .map(range_cell)
                    .unwrap_or_else(|| "-".into()),
                range_cell(&cr.l_settles),
                published_cell(&cr.l_settles),
                verdict_cell(&cr.l_settles),
            );
        }
        let _ = writeln!(s);
        let mut reasons = String::new();
        for cr in &r.ranges {
            if differs(&cr.stable) {
                reasons += &why_line(r, &cr.controller, Disagreement::Stable, "stable k", &link);
            }
            if differs(&cr.l_settles) {
                reasons += &why_line(
                    r,
                    &cr.controller,
                    Disagreement::LSettles,
                    "|L| < 0.05 after 15 s",
                    &link,
                );
            }
        }
        if !reasons.is_empty() {
            let _ = writeln!(s, "Why each range differs:\n\n{reasons}");
        }
    }

    let _ = writeln!(s, "## Scenario 1 at k = 0.5, 1, 2 (the paper's table)\n");
    let _ = writeln!(
        s,
        "`t_y`, `t_L` in s, `y_max` in m, `Σ|u|15` = integral of |u| over the first 15 s in N s, `∫u 15` the \
         integral of u; published values in parentheses.\n"
    );
    let _ = writeln!(
        s,
        "| controller | feedback | k | t_y | t_L | y_max | Σ\\|u\\|15 | ∫u 15 | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for row in &r.table {
        let [ty, tl, ym, u] = metric_cells(&row.metrics);
        let (pty, ptl, pym, pu) = match &row.published {
            None => Default::default(),
            Some(p) => (
                format!(" ({})", published_settling(p.t_y, &p.t_y_censored, p.unstable)),
                format!(" ({})", published_settling(p.t_l, &p.t_l_censored, p.unstable)),
                format!(" ({})", p.y_max.map_or("-".into(), |v| v.to_string())),
                format!(" ({})", p.u_sum.map_or("-".into(), |v| v.to_string())),
            ),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {ty}{pty} | {tl}{ptl} | {ym}{pym} | {u}{pu} | {:.2} | {} |",
            label(r, &row.controller),
            feedback(r.controller(&row.controller)),
            row.k,
            row.metrics.effort_signed_n_s,
            table_verdict(row)
        );
    }
    let mut reasons = String::new();
    for row in &r.table {
        if row.verdicts.iter().any(|v| v == "differs") {
            reasons += &why_line(
                r,
                &row.controller,
                Disagreement::Table(row.k),
                &format!("k = {}", row.k),
                &link,
            );
        }
    }
    if !reasons.is_empty() {
        let _ = writeln!(s, "\nWhy each row differs:\n\n{}", reasons.trim_end());
    }
    for row in &r.table {
        if let Some(note) = row.published.as_ref().and_then(|p| p.note.as_ref()) {
            let _ = writeln!(
                s,
                "\nPaper's footnote ({}, k = {}): {note}.",
                label(r, &row.controller),
                row.k
            );
        }
    }
    let _ = writeln!(s);

    let _ = writeln!(s, "## The paper's claims\n");
    let _ = writeln!(
        s,
        "Widths are `k_max - k_min` of the interval containing k = 1; `>40` and `unstable` count as infinite \
         settling times (`src/reproduction/claims.rs`).\n"
    );
    let _ = writeln!(s, "| section | claim | measured | verdict |");
    let _ = writeln!(s, "|---|---|---|---|");
    for c in &r.claims {
        let v = if c.verdict == "does not hold" {
            "**does not hold**"
        } else {
            c.verdict
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {v} |",
            c.section,
            c.statement,
            c.measured.replace('|', "\\|")
        );
    }
    let _ = writeln!(s);

    if let Some(mc) = &r.montecarlo {
        let spec = &mc.spec;
        // The metric run of each sample: the spec's duration, else each config's metric horizon.
        let mut run_lengths_s: Vec<f64> = match spec.duration_s {
            Some(d) => vec![d],
            None => mc
                .controllers
                .iter()
                .filter_map(|row| metric_horizon_s(r, &row.controller))
                .collect(),
        };
        run_lengths_s.sort_by(f64::total_cmp);
        run_lengths_s.dedup();
        let run_length = if run_lengths_s.is_empty() {
            "metric-horizon".to_string()
        } else {
            run_lengths_s
                .iter()
                .map(|d| format!("{d} s"))
                .collect::<Vec<_>>()
                .join(" or ")
        };
        let _ = writeln!(s, "## Stochastic robustness (Monte Carlo)\n");
        let _ = writeln!(
            s,
            "In the sense of Marrison and Stengel: {} plants drawn once (seed {}; k {}, m1 {}, m2 {}, each with its \
             own noise seed) and every controller run on the same plants (common random numbers), Scenario 1 with \
             the config's noise. Per plant: **unstable** by the eigenvalues of the sampled loop (linear) or the \
             bounded-states criterion above (fuzzy); **t_y > {} s** when y is not inside its band from {} s to the \
             end of a {} run; **|u| > {} N** when the largest force on m1 over that run exceeds it. An unstable \
             plant counts as missing both specifications. Probabilities in percent with {} % Wilson score intervals \
             (`src/reproduction/montecarlo.rs`); {} samples per controller keep the whole command within its time \
             budget, so the intervals are wide: rerun with `--mc-samples` for narrower ones, or use \
             `testbench montecarlo`.\n",
            spec.samples,
            spec.seed,
            spec.k.describe(),
            spec.m1.describe(),
            spec.m2.describe(),
            spec.t_y_limit_s,
            spec.t_y_limit_s,
            run_length,
            spec.u_limit_n,
            if (spec.z - 1.96).abs() < 1e-9 {
                "95".to_string()
            } else {
                format!("z = {}", spec.z)
            },
            spec.samples
        );
        let _ = writeln!(
            s,
            "| controller | feedback | unstable by | P(unstable) | P(t_y > {} s) | P(\\|u\\| > {} N) |",
            spec.t_y_limit_s, spec.u_limit_n
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        let pct = |e: &super::montecarlo::Estimate| {
            format!("{:.0} [{:.0}, {:.0}]", 100.0 * e.p, 100.0 * e.low, 100.0 * e.high)
        };
        for row in &mc.controllers {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                label(r, &row.controller),
                feedback(r.controller(&row.controller)),
                row.stability_by,
                pct(&row.p_unstable),
                pct(&row.p_t_y_exceeds),
                pct(&row.p_u_exceeds)
            );
        }
        let _ = writeln!(s);
    }

    let _ = writeln!(s, "## Figures 5 to 9\n");
    let mut drawn = std::collections::BTreeSet::new();
    for f in &r.families {
        let file = format!("fig{}", f.figure);
        if drawn.insert(file.clone()) {
            let _ = writeln!(s, "### Figure {}\n", f.figure);
            let _ = writeln!(s, "![Figure {} analogue]({file}.svg)\n", f.figure);
        }
        let _ = writeln!(s, "{}.\n", f.caption);
        let keys: Vec<&str> = f
            .controllers
            .iter()
            .copied()
            .filter(|k| r.controller(k).is_some())
            .collect();
        let mut header = format!("| {} |", f.varied.label());
        let mut rule = "|---|".to_string();
        for k in &keys {
            let _ = write!(
                header,
                " {}: t_y / t_L / y_max / Σ\\|u\\|15{} |",
                label(r, k),
                if f.step { " / overshoot %" } else { "" }
            );
            rule.push_str("---|");
        }
        let _ = writeln!(s, "{header}\n{rule}");
        let columns: Vec<Vec<&super::reproduce::PointRecord>> = keys.iter().map(|k| r.family_points(f.id, k)).collect();
        for (i, v) in f.values.iter().enumerate() {
            let mut line = format!("| {v} |");
            for col in &columns {
                match col.get(i) {
                    Some(p) => {
                        let [ty, tl, ym, u] = metric_cells(&p.metrics);
                        let over = if f.step {
                            format!(" / {:.0}", p.metrics.overshoot_percent.unwrap_or(f64::NAN))
                        } else {
                            String::new()
                        };
                        let _ = write!(line, " {ty} / {tl} / {ym} / {u}{over} |");
                    }
                    None => line.push_str(" - |"),
                }
            }
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(s);
    }

    let _ = writeln!(s, "## Where measured and published numbers differ, in general\n");
    let _ = writeln!(
        s,
        "- **QRC (A, B, stability behavior alone).** The paper gives the membership functions only as a figure \
         (Figure 3), not the fading gain K_F of the PFI filter, and prints two Q_L states with the same name and \
         both small pulses of eq. (11) with the same sign. Every number this project had to choose is in \
         `configs/qrc/*.toml` with its reason in [qrc.md]({}); differences from the published QRC figures are \
         to be read against those choices, not as a fault of the simulation. Rerun this command after changing a \
         rule base to see its effect.\n\
         - **Linear references.** Comp1's printed zero (s + 5.7) is corrected to (s + 0.57), the LQR and Kalman \
         gains are computed from the weights and noise that reproduce the printed ones, and the feedback sign of \
         each compensator is made explicit: see [paper-corrections.md]({}) and [linear-references.md]({}).\n\
         - **Actuator.** The paper models the actuator 40/(s+40) only for the fuzzy configurations; the \
         configs of the linear references follow it (column \"actuator\" of the range table), which changes \
         their stable ranges, the LQR's most of all.\n\
         - **The paper against itself.** Some published numbers contradict each other (e.g. the LQR is published \
         stable for 1 <= k <= 4 but settling L for 0.5 <= k <= 1.6, which includes unstable k); such cells cannot \
         all agree with any simulation.\n\
         - **Noise.** Every run has the paper's measurement noise with one seed; a settling time near a band edge \
         can move by more than 10 % with another seed (try `testbench sweep --seeds 1,2,3`).\n",
        link("qrc.md"),
        link("paper-corrections.md"),
        link("linear-references.md")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_are_relative_to_the_report() {
        assert_eq!(
            relative_link(Path::new("/w/docs/reproduction"), Path::new("/w/docs/qrc.md")),
            "../qrc.md"
        );
        assert_eq!(
            relative_link(Path::new("/w/target/x"), Path::new("/w/docs/qrc.md")),
            "../../docs/qrc.md"
        );
    }
}
