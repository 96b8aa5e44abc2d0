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

// The tests of the partition's numbers (where the surface is neutral, fast, noise-immune)
// are in qrc_spring_model.rs, next to the partition chosen in docs/qrc.md.
