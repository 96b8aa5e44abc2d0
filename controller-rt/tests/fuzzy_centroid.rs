//! Centroid defuzzification: the exact piecewise-linear centroid against fine grids on random
//! rule outcomes, and the grid centroid (smooth sets) against its stated error bound.

use controller_rt::fuzzy::MembershipFunction;
use controller_rt::fuzzy::centroid::{exact_centroid, grid_centroid, grid_error_bound};

/// A small deterministic generator (the tests must not depend on a seed file).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn knots(mf: &MembershipFunction) -> [f64; 4] {
    match *mf {
        MembershipFunction::Trapezoid { a, b, c, d } => [a, b, c, d],
        _ => panic!("not piecewise linear"),
    }
}

fn random_linear_term(rng: &mut Lcg) -> MembershipFunction {
    let mut p = [0.0; 4];
    for v in &mut p {
        *v = -1.5 + 3.0 * rng.next();
    }
    p.sort_by(f64::total_cmp);
    match (rng.next() * 6.0) as usize {
        0 => MembershipFunction::triangle(p[0], p[1], p[3]),
        1 => MembershipFunction::left_shoulder(p[1], p[2]),
        2 => MembershipFunction::right_shoulder(p[1], p[2]),
        3 => MembershipFunction::triangle(p[0], p[0], p[2]), // vertical left edge
        4 => MembershipFunction::trapezoid(p[0], p[1], p[2], p[2]), // vertical right edge
        _ => MembershipFunction::trapezoid(p[0], p[1], p[2], p[3]),
    }
    .expect("sorted points")
}

#[test]
fn exact_centroid_matches_fine_grid_within_the_bound() {
    let mut rng = Lcg(7);
    let (lo, hi) = (-1.0, 1.0);
    let n = 50_000;
    let mut checked = 0;
    for case in 0..250 {
        let count = 1 + case % 5;
        let terms: Vec<MembershipFunction> = (0..count).map(|_| random_linear_term(&mut rng)).collect();
        let heights: Vec<f64> = (0..count)
            .map(|_| if rng.next() < 0.2 { 0.0 } else { rng.next().max(0.01) })
            .collect();
        let k: Vec<[f64; 4]> = terms.iter().map(knots).collect();
        let exact = exact_centroid(&k, &heights, lo, hi);
        let grid = grid_centroid(&terms, &heights, lo, hi, n);
        match (exact, grid) {
            (Some(c), Some((g, area_h))) => {
                let slope = terms.iter().map(MembershipFunction::max_slope).fold(0.0, f64::max);
                let jumps = 2 * count; // at most two vertical edges per term
                let bound = grid_error_bound(lo, hi, n, slope, jumps, area_h);
                assert!(
                    (c - g).abs() <= bound,
                    "case {case}: exact {c} grid {g} bound {bound} {terms:?} {heights:?}"
                );
                assert!((lo..=hi).contains(&c));
                checked += 1;
            }
            (None, None) => {}
            (None, Some((g, area_h))) => {
                // a sliver the exact method found empty cannot have area on the grid either
                panic!("case {case}: exact found no area, grid {g} area {area_h}")
            }
            (Some(c), None) => {
                // an aggregate thinner than one fine-grid cell: the exact one still sees it
                assert!((lo..=hi).contains(&c), "case {case}");
            }
        }
    }
    assert!(checked > 180, "{checked}");
}

#[test]
fn exact_centroid_of_overlapping_sets_at_a_crossing() {
    // tri[0,1,2] and tri[1,2,3] both at full height on [0, 3]: symmetric about 1.5, crossing
    // at 1.5 (height 0.5): area = 2 - 0.25, centroid 1.5
    let k = [[0.0, 1.0, 1.0, 2.0], [1.0, 2.0, 2.0, 3.0]];
    let c = exact_centroid(&k, &[1.0, 1.0], 0.0, 3.0).expect("area");
    assert!((c - 1.5).abs() < 1e-14, "{c}");
    // three sets whose envelope switches twice inside one elementary interval:
    // lines crossing inside [0, 1]: compare with a very fine grid
    let terms = [
        MembershipFunction::left_shoulder(0.0, 1.0).expect("ok"),
        MembershipFunction::triangle(-1.0, 0.5, 2.0).expect("ok"),
        MembershipFunction::right_shoulder(0.0, 1.0).expect("ok"),
    ];
    let k: Vec<[f64; 4]> = terms.iter().map(knots).collect();
    let h = [0.9, 0.8, 0.7];
    let c = exact_centroid(&k, &h, -1.0, 2.0).expect("area");
    let (g, area_h) = grid_centroid(&terms, &h, -1.0, 2.0, 1_000_000).expect("area");
    let bound = grid_error_bound(-1.0, 2.0, 1_000_000, 1.0, 0, area_h);
    assert!((c - g).abs() < bound.min(1e-9), "{c} vs {g} (bound {bound})");
}

#[test]
fn exact_centroid_with_nothing_fired_is_none() {
    let k = [[0.0, 1.0, 1.0, 2.0]];
    assert_eq!(exact_centroid(&k, &[0.0], 0.0, 2.0), None);
    // a set entirely outside the universe has no area there
    assert_eq!(exact_centroid(&k, &[1.0], 5.0, 6.0), None);
}

#[test]
fn grid_centroid_of_smooth_sets_is_within_the_bound() {
    let (lo, hi) = (-1.0, 1.0);
    let cases: [(Vec<MembershipFunction>, Vec<f64>); 4] = [
        (vec![MembershipFunction::gaussian(0.3, 0.2).expect("ok")], vec![1.0]),
        (
            vec![
                MembershipFunction::gaussian(-0.6, 0.15).expect("ok"),
                MembershipFunction::gaussian(0.4, 0.3).expect("ok"),
            ],
            vec![0.8, 0.35],
        ),
        (
            vec![
                MembershipFunction::bell(0.9, 0.05, 2.0).expect("ok"),
                MembershipFunction::triangle(-1.0, -0.5, 0.0).expect("ok"),
            ],
            vec![0.6, 0.3],
        ),
        (vec![MembershipFunction::bell(-0.2, 0.3, 0.75).expect("ok")], vec![0.5]),
    ];
    for (terms, heights) in cases {
        let slope = terms.iter().map(MembershipFunction::max_slope).fold(0.0, f64::max);
        // reference: a grid so fine that its own bound is negligible
        let n_ref = 1_000_000;
        let (reference, area_ref) = grid_centroid(&terms, &heights, lo, hi, n_ref).expect("area");
        let ref_bound = grid_error_bound(lo, hi, n_ref, slope, 0, area_ref);
        assert!(ref_bound < 1e-3, "{ref_bound}");
        for n in [50, 200, 1000] {
            let (c, area_h) = grid_centroid(&terms, &heights, lo, hi, n).expect("area");
            let bound = grid_error_bound(lo, hi, n, slope, 0, area_h);
            let error = (c - reference).abs();
            assert!(
                error <= bound + ref_bound,
                "n {n}: error {error} bound {bound} {terms:?}"
            );
            if n == 1000 {
                // the O(h) bound is conservative: the observed error is far smaller
                assert!(error < 1e-4, "n {n}: error {error} (bound {bound})");
            }
        }
    }
}

#[test]
fn unclipped_symmetric_gaussian_centroid_is_its_mean() {
    let g = [MembershipFunction::gaussian(0.0, 0.1).expect("ok")];
    let (c, _) = grid_centroid(&g, &[1.0], -1.0, 1.0, 1001).expect("area");
    assert!(c.abs() < 1e-15, "{c}");
}

#[test]
fn grid_system_reports_its_bound() {
    let text = r#"
kind = "mamdani"
default_output = 0.0
centroid_grid_intervals = 400
rules = ["if x is p then y is a", "if x is q then y is b"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{ name = "p", left_shoulder = [0.0, 1.0] }, { name = "q", right_shoulder = [0.0, 1.0] }]
[output]
name = "y"
universe = [-1.0, 1.0]
terms = [{ name = "a", gaussian = { mean = -0.5, sigma = 0.2 } }, { name = "b", bell = { center = 0.5, half_width = 0.2, slope = 2.0 } }]
"#;
    let coarse = controller_rt::fuzzy::FuzzySystem::from_toml_str(text, "t.toml").expect("valid");
    let fine = controller_rt::fuzzy::FuzzySystem::from_toml_str(
        &text.replace("centroid_grid_intervals = 400", "centroid_grid_intervals = 1000000"),
        "t.toml",
    )
    .expect("valid");
    assert!(!coarse.centroid_is_exact());
    let mut firing = [0.0; 2];
    for x in [0.0, 0.2, 0.5, 0.9] {
        let y = coarse.evaluate(&[x], &mut firing);
        let reference = fine.evaluate(&[x], &mut firing);
        let bound = coarse.grid_centroid_error_bound(&[x]).expect("grid");
        let ref_bound = fine.grid_centroid_error_bound(&[x]).expect("grid");
        assert!(
            (y - reference).abs() <= bound + ref_bound,
            "x {x}: {y} vs {reference}, bound {bound}"
        );
    }
}
