//! The QRC spring process model `configs/qrc/spring_model.toml` (paper Table 1, Figure 4):
//! its rule base is Table 1 and its output surface has the qualitative shape the paper claims.

use std::path::Path;

use controller_rt::fuzzy::{EvaluationStatus, FuzzySystem, InferenceKind};

fn model() -> FuzzySystem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/qrc/spring_model.toml");
    FuzzySystem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

const FAST_COMPRESSING: &str = "compressing_fast_with_neutral_spring";
const NEUTRAL: &str = "not_stretching_or_compressing_with_neutral_spring";
const FAST_STRETCHING: &str = "stretching_fast_with_neutral_spring";

/// Table 1 restated as (L term, L_dot term or "" for a one-antecedent rule, state).
const TABLE_1: [(&str, &str, &str); 17] = [
    ("negative", "", NEUTRAL),
    ("small_negative", "negative", FAST_COMPRESSING),
    ("small_negative", "sm_neg", NEUTRAL),
    ("small_negative", "zero", NEUTRAL),
    ("small_negative", "sm_pos", NEUTRAL),
    ("small_negative", "positive", FAST_STRETCHING),
    ("zero", "negative", FAST_COMPRESSING),
    ("zero", "sm_neg", FAST_COMPRESSING),
    ("zero", "zero", NEUTRAL),
    ("zero", "sm_pos", FAST_STRETCHING),
    ("zero", "positive", FAST_STRETCHING),
    ("small_positive", "negative", FAST_COMPRESSING),
    ("small_positive", "sm_neg", NEUTRAL),
    ("small_positive", "zero", NEUTRAL),
    ("small_positive", "sm_pos", NEUTRAL),
    ("small_positive", "positive", FAST_STRETCHING),
    ("positive", "", NEUTRAL),
];

/// Q_L at (L, L_dot).
fn q(model: &FuzzySystem, l_m: f64, l_dot_m_s: f64) -> f64 {
    let mut firing = [0.0; 17];
    let e = model.evaluate_with_status(&[l_m, l_dot_m_s], &mut firing);
    assert_eq!(e.status, EvaluationStatus::Fired, "L {l_m} L_dot {l_dot_m_s}");
    e.output
}

#[test]
fn the_rule_base_is_table_1() {
    let m = model();
    assert_eq!(m.kind(), InferenceKind::Mamdani);
    assert_eq!(m.input_index("spring_length_estimate"), Some(0));
    assert_eq!(m.input_index("delta_spring_length_estimate"), Some(1));
    assert_eq!(m.output_name(), "spring_state");
    assert_eq!(m.output_universe(), Some((-1.0, 1.0)));
    assert!(m.centroid_is_exact());
    assert_eq!(
        m.input_term_names(0),
        ["negative", "small_negative", "zero", "small_positive", "positive"]
    );
    assert_eq!(
        m.input_term_names(1),
        ["negative", "sm_neg", "zero", "sm_pos", "positive"]
    );
    assert_eq!(
        m.output_term_names(),
        [
            FAST_COMPRESSING,
            "compressing_slowly_with_neutral_spring",
            NEUTRAL,
            "stretching_slowly_at_zero_accel",
            FAST_STRETCHING
        ]
    );
    assert_eq!(m.rule_count(), 17);
    for (i, (l, l_dot, state)) in TABLE_1.iter().enumerate() {
        let expected = if l_dot.is_empty() {
            format!("If (spring_length_estimate is {l}) then (spring_state is {state})")
        } else {
            format!(
                "If (spring_length_estimate is {l}) and (delta_spring_length_estimate is {l_dot}) then (spring_state is \
                 {state})"
            )
        };
        assert_eq!(m.rule_text(i), expected, "rule {}", i + 1);
        let consequent = &m.output_term_names()[m.rule_consequent(i)];
        assert_eq!(consequent, state);
        let name = if l_dot.is_empty() {
            format!("r{:02}_{l}", i + 1)
        } else {
            format!("r{:02}_{l}_and_{l_dot}", i + 1)
        };
        assert_eq!(m.rule_name(i), name);
    }
}

#[test]
fn each_input_is_a_partition_of_unity() {
    // so that no (L, L_dot) leaves every rule silent, and the fallback is for NaN only
    let m = model();
    let mut firing = [0.0; 17];
    for i in 0..=400 {
        for j in 0..=400 {
            let l = -1.2 + 2.4 * i as f64 / 400.0;
            let l_dot = -1.8 + 3.6 * j as f64 / 400.0;
            let e = m.evaluate_with_status(&[l, l_dot], &mut firing);
            assert_eq!(e.status, EvaluationStatus::Fired);
            assert!((-1.0..=1.0).contains(&e.output), "{l} {l_dot}: {}", e.output);
        }
    }
    // the fallback: a NaN input gives default_output = 0 ("neutral, do nothing")
    let e = m.evaluate_with_status(&[f64::NAN, 0.0], &mut firing);
    assert_eq!((e.output, e.status), (0.0, EvaluationStatus::NonFiniteInput));
}

#[test]
fn q_l_is_neutral_when_the_spring_is_far_from_neutral() {
    let m = model();
    for l in [0.15, 0.2, 0.3, 0.5, 0.707, 1.0, 3.0] {
        for l_dot in [-2.0, -1.0, -0.5, -0.2, 0.0, 0.2, 0.5, 1.0, 2.0] {
            for sign in [-1.0, 1.0] {
                let v = q(&m, sign * l, l_dot);
                assert!(v.abs() < 1e-12, "L {} L_dot {l_dot}: Q_L {v}", sign * l);
            }
        }
    }
}

#[test]
fn q_l_is_strongly_negative_for_a_neutral_spring_compressing() {
    let m = model();
    for l_dot in [-1.5, -1.0, -0.7, -0.4, -0.2, -0.1] {
        let v = q(&m, 0.0, l_dot);
        assert!(v < -0.75, "L 0 L_dot {l_dot}: Q_L {v}");
    }
    // fast compression still counts a little before and after neutral
    assert!(q(&m, 0.05, -1.0) < -0.75);
    assert!(q(&m, -0.05, -1.0) < -0.75);
}

#[test]
fn q_l_is_strongly_positive_for_a_neutral_spring_stretching() {
    let m = model();
    for l_dot in [0.1, 0.2, 0.4, 0.7, 1.0, 1.5] {
        let v = q(&m, 0.0, l_dot);
        assert!(v > 0.75, "L 0 L_dot {l_dot}: Q_L {v}");
    }
    assert!(q(&m, 0.05, 1.0) > 0.75);
    assert!(q(&m, -0.05, 1.0) > 0.75);
}

#[test]
fn small_spring_length_with_small_rate_stays_neutral() {
    // noise immunity (section IV-A): for L small_positive / small_negative only a large |L_dot|
    // marks a vibration; a small one (sm_pos / sm_neg, up to the sm peak of 0.1 m/s) does not
    let m = model();
    for l in [0.05, 0.08, 0.1] {
        for l_dot in [-0.1, -0.05, 0.0, 0.05, 0.1] {
            for sign in [-1.0, 1.0] {
                let v = q(&m, sign * l, sign * l_dot);
                assert!(v.abs() < 1e-12, "L {} L_dot {}: Q_L {v}", sign * l, sign * l_dot);
            }
        }
    }
    // while at L zero the same small rate is a vibration
    assert!(q(&m, 0.0, 0.1) > 0.75);
    assert!(q(&m, 0.0, -0.1) < -0.75);
}

#[test]
fn the_surface_is_antisymmetric() {
    // Q_L(-L, -L_dot) = -Q_L(L, L_dot): the terms and Table 1 are mirror-symmetric
    let m = model();
    for i in 0..=60 {
        for j in 0..=60 {
            let l = -0.3 + 0.6 * i as f64 / 60.0;
            let l_dot = -1.2 + 2.4 * j as f64 / 60.0;
            let a = q(&m, l, l_dot);
            let b = q(&m, -l, -l_dot);
            assert!((a + b).abs() < 1e-12, "L {l} L_dot {l_dot}: {a} vs {b}");
        }
    }
}

#[test]
fn at_neutral_q_l_follows_the_sign_of_the_rate_outside_a_dead_band() {
    // along L = 0: Q_L = 0 inside the flat core of L_dot `zero` (|L_dot| <= 0.05 m/s, the
    // noise dead band), sign(Q_L) = sign(L_dot) beyond it, rising steadily to stretching fast
    // across the `zero` -> `sm_pos` edge (0.05 .. 0.1 m/s) and staying above 0.75 after.
    // (Beyond 0.1 m/s Q_L is not monotone: where `sm_pos` hands over to `positive` both clip
    // the same set at 0.5, and the centroid of a lower-clipped trapezoid lies nearer the centre.)
    let m = model();
    let mut previous = 0.0;
    for j in 0..=300 {
        let l_dot = 1.5 * j as f64 / 300.0;
        let up = q(&m, 0.0, l_dot);
        let down = q(&m, 0.0, -l_dot);
        if l_dot <= 0.05 {
            assert!(up.abs() < 1e-12 && down.abs() < 1e-12, "L_dot {l_dot}: {up} {down}");
        } else {
            assert!(up > 0.0 && down < 0.0, "L_dot {l_dot}");
        }
        if (0.05..=0.1).contains(&l_dot) && j > 0 {
            assert!(up > previous || l_dot == 0.05, "L_dot {l_dot}: {up} <= {previous}");
        } else if l_dot > 0.1 {
            assert!(up > 0.75, "L_dot {l_dot}: {up}");
        }
        previous = up;
    }
}

#[test]
fn measurement_noise_at_rest_reads_neutral() {
    // a spring at rest seen through noise of 0.028 std on L and L_dot (two 0.02-std readings
    // differenced): within +-1.5 std on both, Q_L is exactly neutral
    let m = model();
    for i in -10..=10 {
        for j in -10..=10 {
            let l = 0.042 * i as f64 / 10.0;
            let l_dot = 0.042 * j as f64 / 10.0;
            assert!(q(&m, l, l_dot).abs() < 1e-12, "L {l} L_dot {l_dot}");
        }
    }
}
