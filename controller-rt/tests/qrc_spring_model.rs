//! The numbers of the committed spring process model (`configs/qrc/spring_model.toml`, five
//! evenly spaced terms per input over L in [-1, 1] m and L_dot in [-1.5, 1.5] m/s): the
//! output surface has the qualitative shape section IV-A describes (Figure 4), and the
//! claims docs/qrc-spring-model.md makes about it hold. (Table 1 itself, the partition of
//! unity and the antisymmetry are checked in fuzzy_spring_model.rs.)

use std::path::Path;

use controller_rt::fuzzy::{EvaluationStatus, FuzzySystem};

fn model() -> FuzzySystem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/qrc/spring_model.toml");
    FuzzySystem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Q_L at (L, L_dot).
fn q(model: &FuzzySystem, l_m: f64, l_dot_m_s: f64) -> f64 {
    let mut firing = [0.0; 17];
    let e = model.evaluate_with_status(&[l_m, l_dot_m_s], &mut firing);
    assert_eq!(e.status, EvaluationStatus::Fired, "L {l_m} L_dot {l_dot_m_s}");
    e.output
}

/// A single fast state firing alone defuzzifies to the centroid of its trapezoid.
const FAST: f64 = 0.805_555_555_555_555_5;

#[test]
fn q_l_is_neutral_when_the_spring_is_far_from_neutral() {
    // |L| >= 1 m: only rules 1 and 17 (L negative / positive -> neutral) fire
    let m = model();
    for l in [1.0, 1.2, 3.0] {
        for l_dot in [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0] {
            for sign in [-1.0, 1.0] {
                let v = q(&m, sign * l, l_dot);
                assert!(v.abs() < 1e-12, "L {} L_dot {l_dot}: Q_L {v}", sign * l);
            }
        }
    }
}

#[test]
fn at_neutral_q_l_has_the_sign_of_the_rate_and_grows_with_it() {
    // along L = 0 (rules 7-11): sign(Q_L) = sign(L_dot), |Q_L| rising with |L_dot| up to the
    // `sm` peak (0.75 m/s) where a fast state fires alone, and staying fast beyond
    let m = model();
    assert_eq!(q(&m, 0.0, 0.0), 0.0);
    let mut previous = 0.0;
    for j in 1..=150 {
        let l_dot = 1.5 * j as f64 / 150.0;
        let up = q(&m, 0.0, l_dot);
        let down = q(&m, 0.0, -l_dot);
        assert!((up + down).abs() < 1e-12 && up > 0.0, "L_dot {l_dot}: {up} {down}");
        if l_dot <= 0.75 + 1e-12 {
            assert!(up > previous, "L_dot {l_dot}: {up} <= {previous}");
        } else {
            assert!(up > 0.75, "L_dot {l_dot}: {up}");
        }
        previous = up;
    }
    assert!((q(&m, 0.0, 0.75) - FAST).abs() < 1e-12);
    assert!((q(&m, 0.0, -0.75) + FAST).abs() < 1e-12);
}

#[test]
fn a_small_spring_length_needs_a_large_rate_to_count_as_vibration() {
    // noise immunity (section IV-A): with L small (|L| >= 0.5 m, not zero) an |L_dot| up to
    // the sm peak (0.75 m/s) is neutral; only the large terms (beyond 0.75 m/s) mark it
    let m = model();
    for l in [0.5, 0.6, 0.8] {
        for l_dot in [-0.75, -0.5, -0.2, 0.0, 0.2, 0.5, 0.75] {
            for sign in [-1.0, 1.0] {
                let v = q(&m, sign * l, l_dot);
                assert!(v.abs() < 1e-12, "L {} L_dot {l_dot}: Q_L {v}", sign * l);
            }
        }
        assert!(q(&m, l, -1.2) < -0.3, "L {l}: a fast compression is a vibration");
        assert!(q(&m, -l, 1.2) > 0.3, "L {}: a fast stretch is a vibration", -l);
    }
    // while at L zero the same moderate rate is a full vibration
    assert!(q(&m, 0.0, 0.75) > 0.75);
}

#[test]
fn a_fast_spring_counts_as_vibration_on_both_sides_of_neutral() {
    // the pulse window: at the 1 m/s of the first crossing after the unit impulse Q_L is
    // -0.79 at neutral, at most -0.5 for |L| <= 0.15 m and still at most -0.3 at 0.35 m,
    // symmetric about neutral and fading with |L|
    let m = model();
    assert!(q(&m, 0.0, -1.0) < -0.78);
    let mut previous = q(&m, 0.0, -1.0);
    for i in 1..=35 {
        let l = 0.01 * i as f64;
        let (after, before) = (q(&m, -l, -1.0), q(&m, l, -1.0));
        assert!((after - before).abs() < 1e-12, "L +-{l}");
        assert!(after >= previous - 1e-12, "L {l}: {after} < {previous}");
        assert!(after < if l <= 0.15 + 1e-12 { -0.5 } else { -0.3 }, "L {l}: {after}");
        previous = after;
    }
}

#[test]
fn measurement_noise_at_rest_moves_q_l_only_a_little() {
    // a spring at rest seen through 0.028 std on L and L_dot (full-state feedback): within
    // +-1.5 std on both inputs |Q_L| <= 0.08, far from the fast states (about 0.8)
    let m = model();
    let mut largest: f64 = 0.0;
    for i in -10..=10 {
        for j in -10..=10 {
            let l = 0.042 * i as f64 / 10.0;
            let l_dot = 0.042 * j as f64 / 10.0;
            largest = largest.max(q(&m, l, l_dot).abs());
        }
    }
    assert!(largest <= 0.08, "{largest}");
    assert!(largest > 0.05, "the model does react to the rate, {largest}");
}
