//! report.md of a reproduction: every measured number beside the published one, with its
//! verdict, the claims, the figures and how everything was measured.

use super::compare::{intervals_text, published_settling};
use super::reproduce::{ControllerSpec, RangeResult, Reproduction};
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

/// One line of the fidelity table: a published number (or range), the project's value(s),
/// the verdict and, beside a disagreement, its cause.
struct FidelityRow {
    what: String,
    published: String,
    project: String,
    noiseless: String,
    verdict: String,
    cause: Option<String>,
}

fn spread_cell(sp: &super::compare::Spread, digits: usize) -> String {
    sp.text(digits)
}

fn settling_text(st: &plant_rt::metrics::Settling) -> String {
    st.to_string()
}

/// The rows of the fidelity table: every published table cell, then every published range.
fn fidelity_rows(r: &Reproduction, link: &dyn Fn(&str) -> String) -> Vec<FidelityRow> {
    let mut rows = Vec::new();
    let cause = |key: &str, what: Disagreement| -> String {
        match why(key, what) {
            Some((sentence, file, section)) => format!("{} ([{file}]({}), {section})", quote(r, sentence), link(file)),
            None => "no measured cause written up yet".into(),
        }
    };
    for row in &r.table {
        let Some(p) = &row.published else { continue };
        let names = ["t_y", "t_L", "y_max", "Σ\\|u\\|15"];
        let published = [
            published_settling(p.t_y, &p.t_y_censored, p.unstable),
            published_settling(p.t_l, &p.t_l_censored, p.unstable),
            p.y_max.map_or("-".into(), |v| v.to_string()),
            p.u_sum.map_or("-".into(), |v| v.to_string()),
        ];
        let project: [String; 4] = match &row.seeds {
            Some(sp) => [
                spread_cell(&sp.t_y, 1),
                spread_cell(&sp.t_l, 1),
                spread_cell(&sp.y_max, 2),
                spread_cell(&sp.effort, 2),
            ],
            None => metric_cells(&row.metrics),
        };
        let noiseless: [String; 4] = row.noiseless.as_ref().map_or(Default::default(), |m| {
            let stable = !matches!(m.t_y, plant_rt::metrics::Settling::Unstable);
            let num = |v: f64| if stable { format!("{v:.2}") } else { "-".into() };
            [
                settling_text(&m.t_y),
                settling_text(&m.t_l),
                num(m.y_max_m),
                num(m.effort_abs_n_s),
            ]
        });
        for i in 0..4 {
            let verdict = &row.verdicts[i];
            if verdict.is_empty() && !(i == 0 && p.unstable) {
                continue;
            }
            let differs = verdict == "differs";
            rows.push(FidelityRow {
                what: format!("{}, k = {}: {}", label(r, &row.controller), row.k, names[i]),
                published: published[i].clone(),
                project: project[i].clone(),
                noiseless: noiseless[i].clone(),
                verdict: if differs { "**differs**".into() } else { verdict.clone() },
                cause: differs.then(|| cause(&row.controller, Disagreement::Table(row.k))),
            });
        }
    }
    for cr in &r.ranges {
        for (rr, kind, what, noiseless) in [
            (
                &cr.stable,
                "stable k",
                Disagreement::Stable,
                cr.stable_noiseless.as_ref(),
            ),
            (
                &cr.l_settles,
                "|L| < 0.05 after 15 s",
                Disagreement::LSettles,
                cr.l_settles_noiseless.as_ref(),
            ),
        ] {
            let Some(c) = &rr.comparison else { continue };
            let differs = c.verdict() != "agrees";
            let others = rr.measured.len().saturating_sub(1);
            let project = match c.measured {
                Some(m) if others > 0 => format!(
                    "{m} ({}; {} other interval{} below)",
                    rr.judged_by,
                    others,
                    if others == 1 { "" } else { "s" }
                ),
                Some(m) => format!("{m} ({})", rr.judged_by),
                None => format!("none ({})", rr.judged_by),
            };
            rows.push(FidelityRow {
                what: format!("Fig. 10, {}: {}", label(r, &cr.controller), kind.replace('|', "\\|")),
                published: published_cell(rr),
                project,
                noiseless: noiseless
                    .map(|n| super::compare::headline_interval(n, 1.0).map_or("none".into(), |i| i.to_string()))
                    .unwrap_or_else(|| {
                        if rr.judged_by == "eigenvalues" {
                            "(noise-free)".into()
                        } else {
                            "-".into()
                        }
                    }),
                verdict: verdict_cell(rr),
                cause: differs.then(|| cause(&cr.controller, what)),
            });
        }
    }
    rows
}

/// Counts of the published numbers and ranges compared (the rows of the fidelity table):
/// (agree, differ).
pub fn tally(r: &Reproduction) -> (usize, usize) {
    let rows = fidelity_rows(r, &|f: &str| f.to_string());
    let agree = rows.iter().filter(|f| f.verdict == "agrees").count();
    (agree, rows.len() - agree)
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

/// This run's interval that a cause quotes as `{<controller>.<stable|l_settles>.<i>}` (the
/// i-th measured interval) or `{....<i>.low}` / `{....<i>.high}` (one of its edges), each filled
/// in by [`quote`] so that the sentence cannot go stale when the reproduction changes.
fn quoted(r: &Reproduction, place: &str) -> Option<String> {
    let mut parts = place.split('.');
    let (key, range, i) = (parts.next()?, parts.next()?, parts.next()?.parse::<usize>().ok()?);
    let ranges = r.ranges_of(key)?;
    let iv = match range {
        "stable" => &ranges.stable,
        "l_settles" => &ranges.l_settles,
        _ => return None,
    }
    .measured
    .get(i)?;
    match parts.next() {
        None => Some(iv.to_string()),
        Some("low") => Some(crate::stability::sig3(iv.low)),
        Some("high") => Some(crate::stability::sig3(iv.high)),
        Some(_) => None,
    }
}

/// A cause with its `{...}` placeholders filled from this run ([`quoted`]); one this run
/// does not have (a partial `--only` run) is `?`.
fn quote(r: &Reproduction, sentence: &str) -> String {
    let mut out = String::with_capacity(sentence.len());
    let mut rest = sentence;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        out.push_str(&quoted(r, &rest[open + 1..open + close]).unwrap_or_else(|| "?".into()));
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    out
}

/// The measured cause or the correction behind a disagreement, as one sentence and the doc
/// (file, section) that writes it up. Written from those docs: it must be updated with them;
/// this run's own intervals are placeholders ([`quoted`]).
fn why(key: &str, what: Disagreement) -> Option<(&'static str, &'static str, &'static str)> {
    use Disagreement::*;
    const CORR: &str = "paper-corrections.md";
    const QRC: &str = "qrc.md";
    const LIN: &str = "linear-references.md";
    Some(match (key, what) {
        ("comp1", Stable) => (
            "Comp1 is the corrected compensator (zero at s + 0.57; as printed, s + 5.7, it is stable for no k), whose \
             eigenvalue edges are {comp1.stable.0.low} and {comp1.stable.0.high} (linear-references.md: \
             [0.439, 5.76]); the paper's [0.5, 5.5] lies within 12 % of them, inside, as if rounded inward (the \
             correction: paper-corrections.md, 2).",
            LIN,
            "Stable ranges",
        ),
        ("lqr", Stable) => (
            "The printed K_LQR is not a state-feedback gain (it is a Kalman gain, noise on m2, V = 0.02); the LQR \
             here is chosen by the paper's design rule (Q = C'C, R = 0.19: peak |u| 2.30 against QRC B's \
             2.27 - 2.28), and its eigenvalues are stable from the bottom of the scan to {lqr.stable.0.high}; the paper's own \
             L-settling range 0.5 - 1.6 contains k < 1, where its stable range [1, 4] says the LQR is unstable.",
            CORR,
            "5. The printed LQR gain",
        ),
        ("lqr", LSettles) => (
            "The paper prints no LQR weights (its printed gain is a Kalman gain); over the family \
             J = ∫ y² + R u² (Q = C'C) the lower edge stays at 0.41 - 0.43 for R = 0.3 to 0.03 while the upper \
             moves with R (qrc.md M3b), so no R of this family gives the published 0.5; the design-rule R = 0.19 \
             gives the published upper edge ({lqr.l_settles.0.high} against 1.6).",
            QRC,
            "M3b. LQR family",
        ),
        ("qrc_b_fsfb", Stable) => (
            "Not traced; not the criterion: the settling and the bounded criteria of qrc.md M1 put the edge at \
             0.46 too. B's large-error terms and membership functions, which set how B handles soft springs, are \
             this project's choices (qrc.md 9).",
            QRC,
            "M1. k-ranges and 9. Position-error terms",
        ),
        ("qrc_b_pfi", LSettles) => (
            "A hole: k = {qrc_b_pfi.l_settles.0.high} - {qrc_b_pfi.l_settles.1.low} fail (t_L 17.4 s at k = 0.8, \
             Figure 8a's table), so the hole-free interval around k = 1 starts at {qrc_b_pfi.l_settles.1.low} \
             (qrc.md M1, seed 1: 0.94 - 1.86); below the hole {qrc_b_pfi.l_settles.0} passes. \
             The soft-spring response that sets it comes from B's membership functions and the PFI fading gain, \
             both this project's choices (qrc.md 5, 9); not traced further.",
            QRC,
            "M1. k-ranges",
        ),
        ("lqg_pfi", Stable) | ("lqg_pfi_printed_filter", Stable) => (
            "The LQG is the design-rule LQR (R = 0.19) on a PFI filter whose fading gain K_F the paper does not \
             give: with the QRC's filter (K_I = +20, K_F = -1) its eigenvalue range is {lqg_pfi.stable.0}, with the \
             printed K_I = -20 and K_F = -0.1 {lqg_pfi_printed_filter.stable.0}.",
            CORR,
            "6. LQG and the one PFI filter",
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
            "qrc.md M1, demanding settling into the bands over the last 50 s of a 200 s run, measures 0.35 - \
             >=1000 against the paper's 0.2 - 1000; the paper does not state its stability criterion.",
            QRC,
            "M1. k-ranges",
        ),
        ("qrc_a_pfi", Stable) => (
            "Settling into the bands (qrc.md M1) reaches 0.49 - 3.11; below about 0.4 the nominal-model filter \
             sees too little of the slow spring (gain L_hat / L 0.52 at k = 0.5, qrc.md E1), and the paper's own \
             A range (0.1 - 3.0) is wider than its L range.",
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
             is 1.80 m, and no reading of rules 7 - 9 the text allows (AND, aggregation, tinyBell width and \
             slope) brings it below 2.16 m with PFI.",
            QRC,
            "What still differs (QRC A's peak) and Issue 14, item 6",
        ),
        ("qrc_a_pfi", Table(_)) => (
            "Not traced at this k; at k = 1 the peak and t_L are set by the PFI filter's transient at the first \
             spring crossings, and at k = 0.5 the filter underestimates the soft spring (gain 0.52, qrc.md E1).",
            QRC,
            "What still differs (QRC A's peak) and E1",
        ),
        ("qrc_b_pfi", Table(k)) if (k - 0.5).abs() < 1e-9 => (
            "k = 0.5 lies below B's converging range with the PFI filter ({qrc_b_pfi.stable.0} here, 0.55 - 2.83 by \
             the settling criterion of qrc.md M1): 15 of 20 seeds diverge or do not settle, where the paper's loop \
             stays bounded.",
            QRC,
            "What still differs (QRC B at k = 0.5)",
        ),
        ("qrc_b_pfi", Table(_)) => (
            "The last 0.1 - 0.2 m of error is handled by B's small-error PD (slow pole about 0.1 1/s, halved by \
             rule 3), so whether y dips under its band early is sensitive: t_y ranges over 7.7 - 19.7 s across \
             B's variants (qrc.md T2), and with tinyBell's slope 1 (the text fixes no slope) it is 12.4 s \
             [7.8, 15.9] over 20 seeds at k = 1.",
            QRC,
            "What still differs (QRC B's settling time), T2 and Issue 14, item 6",
        ),
        _ => return None,
    })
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
    let fidelity = fidelity_rows(r, &link);
    let agree = fidelity.iter().filter(|f| f.verdict == "agrees").count();
    let differ = fidelity.len() - agree;
    let holds = r.claims.iter().filter(|c| c.verdict == "holds").count();
    let fails = r.claims.iter().filter(|c| c.verdict == "does not hold").count();
    let _ = writeln!(
        s,
        "**Summary.** Of the {} published numbers and ranges compared (the paper's table and Figure 10), {agree} \
         agree and {differ} differ. Of the paper's {} qualitative claims checked, {holds} hold and {fails} do not \
         ({} not evaluated).\n",
        fidelity.len(),
        r.claims.len(),
        r.claims.len() - holds - fails
    );

    let c = &r.criterion;
    let _ = writeln!(s, "## How it was measured\n");
    let _ = writeln!(
        s,
        "- Every run: the config as it is (1 ms plant step and controller period, exact plant discretization, the \
         config's actuator, measurement noise std 0.02 held for 0.01 s), with only k, m1, m2, the noise seed or \
         the noise switch (and, for Figure 8d, the scenario config) changed. Metrics over the config's duration; \
         settling is the last entry into the band, `>40` when not settled within the 40 s horizon.\n\
         - **Seeds.** Every published table number is compared with the spread over {} noise seeds (seeds 1 to \
         {}; the config's seed is 1): `mean [min, max]` (the mean over the seeds that settled; `>40` where some \
         did not), with the noiseless run beside it. It **agrees** when the published value lies within \
         `[min - tol, max + tol]`, tol the single-run tolerance (10 % of the value, of `max(t, 1 s)` for a \
         settling time); a published `>40` agrees when some seed does not settle, `inf` when some seed is \
         unstable. The ranges are searched with the config's seed, and without noise beside them \
         (column \"noiseless\"); their spread over seeds is not measured.\n\
         - **Stable** (linear loops): spectral radius of the sampled closed loop < 1 (saturation left out), \
         named \"eigenvalues\". **Stable** (QRC), named \"converging\": {}, and no state beyond the divergence \
         limit; the envelope is `a(t) = sqrt((x_c - r)^2 + v_c^2 + L^2 + (L_dot/w_s)^2)` \
         (`src/reproduction/criterion.rs`). A limit cycle or an undamped oscillation is **not** stable by it; \
         the weaker \"bounded states\" verdict (envelope grows by at most x{}) is kept in results.json and named \
         as such wherever it is used. Linear loops are judged by the converging criterion too, as a check of it \
         (column \"simulated\" below); where it disagrees with the eigenvalues the loop's slowest mode grows or \
         decays more slowly than the criterion resolves ({:.4} 1/s growth, {:.4} 1/s decay).\n\
         - **|L| < 0.05 after 15 s**: `t_L <= 15 s` in the run with noise (the paper's vibration criterion).\n\
         - **Ranges.** k scanned over [{}, {}] on {} log-spaced points (x{:.2} apart), refined to a log spacing of \
         {} % in every cell whose two ends differ **or either of whose ends is near its threshold** (t_L within \
         {} s of 15 s; the envelope's last peak within x{} of the floor or, above the floor, its decay ratio within x{} of the \
         decay limit; for eigenvalues, the slowest mode within {} 1/s of zero), then every edge between two \
         differing neighbours bisected to 1e-4 (eigenvalues, refined to 0.5 %) or 1e-3 (simulated: a k is \
         snapped to a log grid of that spacing). So every interval and every hole wider than the refined spacing \
         is found where a metric comes near its threshold; a hole inside a cell whose ends pass with margin is \
         not looked for. `<=`/`>=` marks an edge at the scan bound. The interval compared with the paper is the \
         hole-free one containing k = 1 (else the widest); all others are listed in the range table.\n\
         - **Agrees** (single values: eigenvalue ranges): a range edge within 10 % (or both at the top of the \
         scan).\n",
        r.seeds,
        r.seeds,
        c.describe_converging(),
        c.growth_limit,
        c.resolved_growth_rate_per_s(),
        c.resolved_decay_rate_per_s(),
        r.scan.k_low,
        r.scan.k_high,
        r.scan.points,
        (r.scan.k_high / r.scan.k_low).powf(1.0 / (r.scan.points.max(2) - 1) as f64),
        100.0 * r.scan.fine_step,
        super::sweep::L_NEAR_S,
        super::criterion::NEAR_FACTOR,
        super::criterion::NEAR_FACTOR,
        crate::stability::EIGEN_NEAR_RATE_PER_S,
    );

    let _ = writeln!(s, "## Fidelity: every published number\n");
    let _ = writeln!(
        s,
        "Every number of the paper's Scenario 1 table and every range of its Figure 10, the project's value \
         (over {} seeds where noise moves it), the noiseless value, the verdict, and beside each disagreement its \
         measured cause with the doc that writes it up.\n",
        r.seeds
    );
    let _ = writeln!(
        s,
        "| published number | paper | project | noiseless | verdict | cause of the difference |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for f in &fidelity {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            f.what,
            f.published,
            f.project,
            f.noiseless,
            f.verdict,
            f.cause.as_deref().unwrap_or("")
        );
    }
    let _ = writeln!(s);

    if !r.ranges.is_empty() {
        let _ = writeln!(s, "## Figure 10: every interval found\n");
        let _ = writeln!(s, "![Figure 10 analogue](fig10.svg)\n");
        let _ = writeln!(
            s,
            "Every interval at the stated resolution, with the config's noise (the interval containing k = 1 is the \
             one the fidelity table compares).\n"
        );
        let _ = writeln!(
            s,
            "| controller | feedback | actuator | stable k | judged by | simulated (check) | \\|L\\| < 0.05 after 15 s |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for cr in &r.ranges {
            let spec = r.controller(&cr.controller);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                label(r, &cr.controller),
                feedback(spec),
                cr.actuator,
                range_cell(&cr.stable),
                cr.stable.judged_by,
                cr.stable_simulated
                    .as_ref()
                    .map(range_cell)
                    .unwrap_or_else(|| "-".into()),
                range_cell(&cr.l_settles),
            );
        }
        let _ = writeln!(s);
    }

    let _ = writeln!(s, "## Scenario 1 at k = 0.5, 1, 2 (the paper's table), config's seed\n");
    let _ = writeln!(
        s,
        "`t_y`, `t_L` in s, `y_max` in m, `Σ|u|15` = integral of |u| over the first 15 s in N s, `∫u 15` the \
         integral of u; one run with the config's seed (the seed spread of the published entries: fidelity \
         table).\n"
    );
    let _ = writeln!(
        s,
        "| controller | feedback | k | t_y | t_L | y_max | Σ\\|u\\|15 | ∫u 15 |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for row in &r.table {
        let [ty, tl, ym, u] = metric_cells(&row.metrics);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {ty} | {tl} | {ym} | {u} | {:.2} |",
            label(r, &row.controller),
            feedback(r.controller(&row.controller)),
            row.k,
            row.metrics.effort_signed_n_s,
        );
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
        "Widths are `k_max - k_min` of the interval containing k = 1; stable means eigenvalues for linear loops \
         and **converging** for QRC (as above); `>40` and `unstable` count as infinite settling times \
         (`src/reproduction/claims.rs`).\n"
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
             converging criterion above (fuzzy); **t_y > {} s** when y is not inside its band from {} s to the \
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
         - **Noise.** A settling time near a band edge moves by more than 10 % from seed to seed: the published \
         table numbers are therefore judged against the spread over seeds (fidelity table); the families of \
         Figures 5 to 9 and the ranges use the config's seed.\n",
        link("qrc.md"),
        link("paper-corrections.md"),
        link("linear-references.md")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduction::reproduce::{CONTROLLERS, ControllerRanges, RangeResult};
    use crate::stability::StableInterval;

    fn interval(low: f64, high: f64) -> StableInterval {
        StableInterval {
            low,
            high,
            low_is_scan_bound: false,
            high_is_scan_bound: false,
        }
    }

    fn range(measured: Vec<StableInterval>) -> RangeResult {
        RangeResult {
            measured,
            judged_by: "converging".into(),
            published: None,
            comparison: None,
        }
    }

    /// A reproduction of these controllers' ranges only, each with the same intervals.
    fn reproduction(keys: &[&str], stable: Vec<StableInterval>, l_settles: Vec<StableInterval>) -> Reproduction {
        Reproduction {
            command: String::new(),
            configs_dir: String::new(),
            published: String::new(),
            configs: Default::default(),
            controllers: Vec::new(),
            criterion: Default::default(),
            scan: crate::reproduction::sweep::EdgeScan::default(),
            seeds: 20,
            ranges: keys
                .iter()
                .map(|key| ControllerRanges {
                    controller: key.to_string(),
                    actuator: "ideal".into(),
                    stable: range(stable.clone()),
                    stable_simulated: None,
                    l_settles: range(l_settles.clone()),
                    stable_noiseless: None,
                    l_settles_noiseless: None,
                })
                .collect(),
            table: Vec::new(),
            families: Vec::new(),
            claims: Vec::new(),
            montecarlo: None,
            points: Vec::new(),
            wall_s: 0.0,
            timings: Vec::new(),
        }
    }

    #[test]
    fn a_cause_quotes_this_runs_intervals_and_a_question_mark_for_one_it_lacks() {
        let r = reproduction(
            &["qrc_b_pfi"],
            vec![interval(0.5384, 2.8461)],
            vec![interval(0.723, 0.754), interval(0.9348, 1.8705)],
        );
        assert_eq!(
            quote(
                &r,
                "{qrc_b_pfi.stable.0} here; a hole {qrc_b_pfi.l_settles.0.high} - {qrc_b_pfi.l_settles.1.low}, \
                 {comp1.stable.0}, {qrc_b_pfi.stable.3}, {qrc_b_pfi.stable.0.middle}."
            ),
            "[0.538, 2.85] here; a hole 0.754 - 0.935, ?, ?, ?."
        );
        assert_eq!(quote(&r, "no placeholder"), "no placeholder");
    }

    /// Every placeholder of every cause names a controller of the reproduction, a range and
    /// an interval: one that does not parse would print `?` in every run.
    #[test]
    fn every_placeholder_of_the_causes_is_well_formed() {
        let all = vec![interval(0.1, 0.2), interval(0.3, 0.4), interval(0.5, 0.6)];
        let keys: Vec<&str> = CONTROLLERS.iter().map(|c| c.key).collect();
        let r = reproduction(&keys, all.clone(), all);
        let mut checked = 0;
        for c in &CONTROLLERS {
            for what in [
                Disagreement::Stable,
                Disagreement::LSettles,
                Disagreement::Table(0.5),
                Disagreement::Table(1.0),
                Disagreement::Table(2.0),
            ] {
                let Some((sentence, _, _)) = why(c.key, what) else {
                    continue;
                };
                let filled = quote(&r, sentence);
                assert!(!filled.contains('?') && !filled.contains('{'), "{}: {filled}", c.key);
                checked += usize::from(sentence.contains('{'));
            }
        }
        assert_eq!(checked, 7, "the causes that quote this run");
    }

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
