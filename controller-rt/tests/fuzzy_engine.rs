//! Fuzzy engine: hand-computed Mamdani and Sugeno cases, boundary behaviour, load errors.

use controller_rt::fuzzy::{EvaluationStatus, FuzzySystem, FuzzySystemConfig, MembershipFunction};

fn system(text: &str) -> FuzzySystem {
    FuzzySystem::from_toml_str(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn load_error(text: &str) -> String {
    match FuzzySystem::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("expected a load error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Two rules on one input `x` whose degrees at x = 0.5 are 1 (`p`) and 0.25 (`q`).
const TWO_CLIPS: &str = r#"
kind = "mamdani"
default_output = -7.0
rules = ["if x is p then y is a", "if x is q then y is b"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{ name = "p", left_shoulder = [0.5, 1.0] }, { name = "q", right_shoulder = [0.0, 2.0] }]
[output]
name = "y"
universe = [0.0, 4.0]
terms = [{ name = "a", triangle = [0.0, 1.0, 2.0] }, { name = "b", triangle = [1.0, 2.0, 3.0] }]
"#;

#[test]
fn mamdani_overlapping_clipped_sets_hand_computed() {
    // a = tri[0,1,2] clipped at 1, b = tri[1,2,3] clipped at 0.25 = trapezoid [1, 1.25, 2.75, 3]
    // of height 0.25. Envelope: a on [0, 1.75] (a meets the clip level 0.25 of b at 1.75),
    // 0.25 on [1.75, 2.75], b's falling edge on [2.75, 3].
    // area = 0.5 + 0.46875 + 0.25 + 0.03125 = 1.25
    // moment = 1/3 + 0.609375 + 0.5625 + 0.0885416.. = 1.59375; centroid = 1.275
    let s = system(TWO_CLIPS);
    let mut firing = [0.0; 2];
    let y = s.evaluate(&[0.5], &mut firing);
    assert_eq!(firing, [1.0, 0.25]);
    assert!(close(y, 1.275, 1e-12), "{y}");
}

#[test]
fn mamdani_disjoint_sets_hand_computed() {
    // low = trapezoid [0,0,1,2] at full height: area 1.5, moment 7/6;
    // high = tri[2,3,4] clipped at 0.5: trapezoid [2, 2.5, 3.5, 4], area 0.75, moment 2.25.
    // centroid = (7/6 + 9/4) / 2.25 = 41/27
    let text = r#"
kind = "mamdani"
default_output = 0.0
rules = ["if x is p then y is low", "if x is q then y is high"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{ name = "p", left_shoulder = [0.5, 1.0] }, { name = "q", triangle = [0.0, 1.0, 1.0] }]
[output]
name = "y"
universe = [0.0, 4.0]
terms = [{ name = "low", trapezoid = [0.0, 0.0, 1.0, 2.0] }, { name = "high", triangle = [2.0, 3.0, 4.0] }]
"#;
    let s = system(text);
    let mut firing = [0.0; 2];
    let y = s.evaluate(&[0.5], &mut firing);
    assert_eq!(firing, [1.0, 0.5]);
    assert!(close(y, 41.0 / 27.0, 1e-12), "{y}");
}

#[test]
fn mamdani_vertical_edge_and_single_set() {
    // right-angle triangle [0, 0, 1] (vertical edge at 0): centroid 1/3; clipped at 0.5 it is
    // 0.5 on [0, 0.5] and 1 - y on [0.5, 1]: area 0.375, moment 0.0625 + 0.0833.. = 7/48,
    // centroid 7/18.
    let text = r#"
kind = "mamdani"
default_output = 0.0
rules = ["if x is p then y is edge"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{ name = "p", triangle = [0.0, 1.0, 1.0] }]
[output]
name = "y"
universe = [-1.0, 1.0]
terms = [{ name = "edge", triangle = [0.0, 0.0, 1.0] }]
"#;
    let s = system(text);
    let mut firing = [0.0; 1];
    assert!(close(s.evaluate(&[1.0], &mut firing), 1.0 / 3.0, 1e-12));
    assert!(close(s.evaluate(&[0.5], &mut firing), 7.0 / 18.0, 1e-12));
    assert!(s.centroid_is_exact());
}

#[test]
fn and_operators_and_rule_weights() {
    let text = |and: &str| {
        format!(
            r#"
kind = "mamdani"
and = "{and}"
default_output = 0.0
rules = ["if x is p and v is q then y is a", "if x is p then y is a with 0.5"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{{ name = "p", triangle = [0.0, 1.0, 2.0] }}]
[[inputs]]
name = "v"
universe = [0.0, 1.0]
terms = [{{ name = "q", triangle = [0.0, 1.0, 2.0] }}]
[output]
name = "y"
universe = [0.0, 1.0]
terms = [{{ name = "a", triangle = [0.0, 0.5, 1.0] }}]
"#
        )
    };
    let mut firing = [0.0; 2];
    let min = system(&text("min"));
    assert!(close(min.evaluate(&[0.5, 0.6], &mut firing), 0.5, 1e-15));
    assert_eq!(firing, [0.5, 0.25]);
    let product = system(&text("product"));
    product.evaluate(&[0.5, 0.6], &mut firing);
    assert!(close(firing[0], 0.3, 1e-15) && firing[1] == 0.25, "{firing:?}");
    assert_eq!(product.rule_weight(1), 0.5);
}

const SUGENO: &str = r#"
kind = "sugeno"
default_output = 0.0
rules = ["if e is neg then u is f1", "if e is pos then u is f2"]
[[inputs]]
name = "e"
universe = [-1.0, 1.0]
terms = [{ name = "neg", left_shoulder = [-1.0, 1.0] }, { name = "pos", right_shoulder = [-1.0, 1.0] }]
[[inputs]]
name = "x"
unit = "m"
[[inputs]]
name = "v"
unit = "m/s"
[output]
name = "u"
terms = [
  { name = "f1", constant = 1.0, coefficients = { x = 2.0, v = -1.0 } },
  { name = "f2", constant = -0.5 },
]
"#;

#[test]
fn sugeno_linear_outputs_hand_computed() {
    let s = system(SUGENO);
    assert_eq!(s.input_index("x"), Some(1));
    assert_eq!(s.input_universe(1), None);
    let mut firing = [0.0; 2];
    // neg(0.5) = 0.25, pos(0.5) = 0.75; f1 = 1 + 2*0.3 - 2 = -0.4, f2 = -0.5
    let y = s.evaluate(&[0.5, 0.3, 2.0], &mut firing);
    assert_eq!(firing, [0.25, 0.75]);
    assert!(close(y, 0.25 * -0.4 + 0.75 * -0.5, 1e-15), "{y}");
    // crisp inputs are not clamped: f1 = 1 + 200 - 2 = 199
    let y = s.evaluate(&[0.5, 100.0, 2.0], &mut firing);
    assert!(close(y, 0.25 * 199.0 - 0.375, 1e-12), "{y}");
    // fuzzy inputs are clamped: e = 5 counts as e = 1 (pos = 1)
    assert_eq!(s.evaluate(&[5.0, 0.3, 2.0], &mut firing), -0.5);
    assert_eq!(firing, [0.0, 1.0]);
}

#[test]
fn inputs_beyond_the_universe_are_clamped() {
    let s = system(TWO_CLIPS);
    let mut a = [0.0; 2];
    let mut b = [0.0; 2];
    assert_eq!(s.evaluate(&[-3.0], &mut a), s.evaluate(&[0.0], &mut b));
    assert_eq!(a, b);
    assert_eq!(s.evaluate(&[1e300], &mut a), s.evaluate(&[1.0], &mut b));
    assert_eq!(a, b);
}

#[test]
fn no_rule_firing_gives_default_output() {
    let text = r#"
kind = "mamdani"
default_output = 0.123
rules = ["if x is p then y is a"]
[[inputs]]
name = "x"
universe = [0.0, 1.0]
terms = [{ name = "p", triangle = [0.0, 0.2, 0.4] }]
[output]
name = "y"
universe = [0.0, 1.0]
terms = [{ name = "a", triangle = [0.0, 0.5, 1.0] }]
"#;
    let s = system(text);
    let mut firing = [9.0];
    let e = s.evaluate_with_status(&[0.8], &mut firing);
    assert_eq!(e.output, 0.123);
    assert_eq!(e.status, EvaluationStatus::NoRuleFired);
    assert_eq!(firing, [0.0]);
    let e = s.evaluate_with_status(&[0.2], &mut firing);
    assert_eq!((e.output, e.status), (0.5, EvaluationStatus::Fired));

    let sugeno = system(
        &SUGENO
            .replace("right_shoulder = [-1.0, 1.0]", "triangle = [0.5, 0.75, 1.0]")
            .replace("left_shoulder = [-1.0, 1.0]", "triangle = [-1.0, -0.75, -0.5]"),
    );
    let mut firing = [0.0; 2];
    let e = sugeno.evaluate_with_status(&[0.0, 1.0, 1.0], &mut firing);
    assert_eq!((e.output, e.status), (0.0, EvaluationStatus::NoRuleFired));
}

#[test]
fn non_finite_inputs_and_wrong_lengths_give_default_output() {
    let s = system(TWO_CLIPS);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut firing = [5.0, 5.0];
        let e = s.evaluate_with_status(&[bad], &mut firing);
        assert_eq!((e.output, e.status), (-7.0, EvaluationStatus::NonFiniteInput));
        assert_eq!(firing, [0.0, 0.0]);
    }
    let sugeno = system(SUGENO);
    let mut firing = [5.0, 5.0];
    let e = sugeno.evaluate_with_status(&[0.0, f64::NAN, 0.0], &mut firing);
    assert_eq!((e.output, e.status), (0.0, EvaluationStatus::NonFiniteInput));
    let mut short = [5.0];
    let e = s.evaluate_with_status(&[0.5], &mut short);
    assert_eq!((e.output, e.status), (-7.0, EvaluationStatus::LengthMismatch));
    assert_eq!(short, [0.0]);
    let mut firing = [0.0; 2];
    let e = s.evaluate_with_status(&[0.5, 0.5], &mut firing);
    assert_eq!(e.status, EvaluationStatus::LengthMismatch);
}

#[test]
fn introspection_names_and_texts() {
    let s = system(TWO_CLIPS);
    assert_eq!(s.rule_count(), 2);
    assert_eq!(s.rule_text(1), "if x is q then y is b");
    assert_eq!(s.rule_name(0), "r01_p");
    assert_eq!(s.input_term_names(0), ["p", "q"]);
    assert_eq!(s.output_term_names(), ["a", "b"]);
    assert_eq!(s.rule_consequent(1), 1);
    assert_eq!(s.output_universe(), Some((0.0, 4.0)));
    let two = system(&TWO_CLIPS.replace(
        r#"rules = ["if x is p then y is a", "if x is q then y is b"]"#,
        r#"rules = ["If (x is p) and (z is n) then (y is a)", "if x is q then y is b"]"#,
    )
    .replace(
        "[output]",
        "[[inputs]]\nname = \"z\"\nuniverse = [0.0, 1.0]\nterms = [{ name = \"n\", triangle = [0.0, 0.0, 1.0] }]\n[output]",
    ));
    assert_eq!(two.rule_name(0), "r01_p_and_n");
}

#[test]
fn membership_shapes() {
    let tri = MembershipFunction::triangle(0.0, 1.0, 3.0).expect("valid");
    assert_eq!(tri.degree(-1.0), 0.0);
    assert_eq!(tri.degree(0.5), 0.5);
    assert_eq!(tri.degree(1.0), 1.0);
    assert_eq!(tri.degree(2.5), 0.25);
    assert_eq!(tri.degree(3.0), 0.0);
    assert_eq!(tri.degree(f64::NAN), 0.0);
    let trap = MembershipFunction::trapezoid(0.0, 1.0, 2.0, 4.0).expect("valid");
    assert_eq!(
        [trap.degree(0.5), trap.degree(1.5), trap.degree(3.0), trap.degree(5.0)],
        [0.5, 1.0, 0.5, 0.0]
    );
    let left = MembershipFunction::left_shoulder(-1.0, 1.0).expect("valid");
    assert_eq!(
        [
            left.degree(-1e300),
            left.degree(-1.0),
            left.degree(0.0),
            left.degree(2.0)
        ],
        [1.0, 1.0, 0.5, 0.0]
    );
    let right = MembershipFunction::right_shoulder(-1.0, 1.0).expect("valid");
    assert_eq!(
        [
            right.degree(-2.0),
            right.degree(0.0),
            right.degree(1.0),
            right.degree(1e300)
        ],
        [0.0, 0.5, 1.0, 1.0]
    );
    let vertical = MembershipFunction::triangle(0.0, 0.0, 1.0).expect("valid");
    assert_eq!(
        [vertical.degree(-0.1), vertical.degree(0.0), vertical.degree(0.5)],
        [0.0, 1.0, 0.5]
    );
    let g = MembershipFunction::gaussian(1.0, 0.5).expect("valid");
    assert_eq!(g.degree(1.0), 1.0);
    assert!(close(g.degree(1.5), (-0.5f64).exp(), 1e-15));
    let b = MembershipFunction::bell(0.0, 0.02, 2.0).expect("valid");
    assert_eq!(b.degree(0.0), 1.0);
    assert!(close(b.degree(0.02), 0.5, 1e-15));
    assert!(close(b.degree(-0.04), 1.0 / (1.0 + 2f64.powi(4)), 1e-15));
    assert_eq!(b.degree(f64::NAN), 0.0);
    // max slope of the bell, checked against a finite difference
    let numeric = (0..20_000)
        .map(|i| {
            let x = i as f64 * 1e-5;
            ((b.degree(x + 1e-8) - b.degree(x)) / 1e-8).abs()
        })
        .fold(0.0, f64::max);
    assert!(
        close(b.max_slope(), numeric, 1e-3 * numeric),
        "{} vs {numeric}",
        b.max_slope()
    );

    for bad in [
        MembershipFunction::triangle(1.0, 0.0, 2.0),
        MembershipFunction::triangle(1.0, 1.0, 1.0),
        MembershipFunction::trapezoid(0.0, 2.0, 1.0, 3.0),
        MembershipFunction::left_shoulder(1.0, 0.0),
        MembershipFunction::right_shoulder(1.0, 0.0),
        MembershipFunction::gaussian(0.0, 0.0),
        MembershipFunction::bell(0.0, -1.0, 2.0),
        MembershipFunction::bell(0.0, 1.0, 0.0),
        MembershipFunction::triangle(f64::NAN, 0.0, 1.0),
        MembershipFunction::gaussian(f64::INFINITY, 1.0),
    ] {
        assert!(bad.is_err(), "{bad:?}");
    }
}

/// Replaces `from` (which must occur) in `TWO_CLIPS`.
fn broken(from: &str, to: &str) -> String {
    assert!(TWO_CLIPS.contains(from), "{from}");
    TWO_CLIPS.replace(from, to)
}

#[test]
fn load_errors_name_the_field_and_the_expectation() {
    for (text, expected) in [
        (
            broken("if x is q then y is b", "if w is q then y is b"),
            "test.toml: rules[1]: unknown input `w` (inputs: x)",
        ),
        (
            broken("if x is q then y is b", "if x is r then y is b"),
            "test.toml: rules[1]: unknown term `r` of input `x` (terms: p, q)",
        ),
        (
            broken("if x is q then y is b", "if x is q then y is c"),
            "test.toml: rules[1]: unknown term `c` of output `y` (terms: a, b)",
        ),
        (
            broken("if x is q then y is b", "if x is q then x is b"),
            "test.toml: rules[1]: expected the output `y` after `then`, found `x`",
        ),
        (
            broken("if x is q then y is b", "if x is q and x is p then y is b"),
            "test.toml: rules[1]: input `x` appears twice in one rule",
        ),
        (
            broken("if x is q then y is b", "when x is q then y is b"),
            "test.toml: rules[1]: expected the rule to start with `if`",
        ),
        (
            broken("if x is q then y is b", "if x q then y is b"),
            "test.toml: rules[1]: expected `is` after `x`",
        ),
        (
            broken("universe = [0.0, 1.0]", "universe = [1.0, 1.0]"),
            "test.toml: inputs[0].universe: expected a non-empty universe [lo, hi] with lo < hi for input `x`, got [1, 1]",
        ),
        (
            broken("universe = [0.0, 1.0]", "universe = [1.0, 0.0]"),
            "test.toml: inputs[0].universe: expected a non-empty",
        ),
        (
            broken("universe = [0.0, 4.0]", "universe = [0.0, nan]"),
            "test.toml: output.universe: expected finite",
        ),
        (
            broken("left_shoulder = [0.5, 1.0]", "triangle = [2.0, 3.0, 4.0]"),
            "test.toml: inputs[0].terms[0]: term `p` is 0 everywhere on the universe [0, 1] of `x`, so a rule using it \
             could never fire",
        ),
        (
            broken("left_shoulder = [0.5, 1.0]", "triangle = [0.5, 0.2, 1.0]"),
            "test.toml: inputs[0].terms[0].triangle: expected [a, b, c] with a <= b <= c and a < c, got [0.5, 0.2, 1]",
        ),
        (
            broken("left_shoulder = [0.5, 1.0]", "triangle = [0.0, inf, 1.0]"),
            "test.toml: inputs[0].terms[0].triangle: expected finite numbers",
        ),
        (
            broken("left_shoulder = [0.5, 1.0]", "gaussian = { mean = 0.0, sigma = -1.0 }"),
            "test.toml: inputs[0].terms[0].gaussian: expected sigma > 0, got -1",
        ),
        (
            broken(
                "left_shoulder = [0.5, 1.0]",
                "bell = { center = 0.0, half_width = 0.0, slope = 2.0 }",
            ),
            "test.toml: inputs[0].terms[0].bell: expected half_width > 0, got 0",
        ),
        (
            broken(
                "left_shoulder = [0.5, 1.0]",
                "left_shoulder = [0.5, 1.0], triangle = [0.0, 0.5, 1.0]",
            ),
            "test.toml: inputs[0].terms[0]: term `p` gives both `triangle` and `left_shoulder`",
        ),
        (
            broken(r#"{ name = "p", left_shoulder = [0.5, 1.0] }"#, r#"{ name = "p" }"#),
            "test.toml: inputs[0].terms[0]: term `p` has no shape",
        ),
        (
            broken(r#"name = "q", right_shoulder"#, r#"name = "p", right_shoulder"#),
            "test.toml: inputs[0].terms[1].name: duplicate term name `p`",
        ),
        (
            broken("name = \"x\"", "name = \"y\""),
            "test.toml: inputs[0].name: duplicate variable name `y`",
        ),
        (
            broken("name = \"x\"", "name = \"x y\""),
            "test.toml: inputs[0].name: expected an input name to be an identifier",
        ),
        (
            broken("triangle = [1.0, 2.0, 3.0]", "triangle = [4.0, 5.0, 6.0]"),
            "test.toml: output.terms[1]: term `b` has no area inside the output universe [0, 4]",
        ),
        (
            broken("triangle = [1.0, 2.0, 3.0]", "gaussian = { mean = 2.0, sigma = 0.5 }"),
            "test.toml: centroid_grid_intervals: expected a number of grid intervals",
        ),
        (
            broken("triangle = [1.0, 2.0, 3.0]", "constant = 1.0"),
            "test.toml: output.terms[1]: term `b`: `constant` and `coefficients` belong to sugeno output terms only",
        ),
        (
            broken("default_output = -7.0", "default_output = nan"),
            "test.toml: default_output: expected a finite number",
        ),
        (
            broken(
                "default_output = -7.0",
                "default_output = -7.0\ncentroid_grid_intervals = 0",
            ),
            "test.toml: centroid_grid_intervals: expected 1 to 1000000, got 0",
        ),
        (
            broken("kind = \"mamdani\"", "kind = \"mamdani\"\nor = \"max\""),
            "test.toml: or (line 3): unknown field `or`",
        ),
        (
            broken("universe = [0.0, 1.0]", "universe = [0.0, 1.0]\nunits = \"m\""),
            "test.toml: inputs[0].units",
        ),
        (
            broken("kind = \"mamdani\"", "kind = \"tsukamoto\""),
            "test.toml: kind (line 2): unknown variant `tsukamoto`",
        ),
        (broken("rules = [", "rules = [[\"x\"], "), "test.toml: rules[0]"),
        (broken("[output]", "[output"), "test.toml: line "),
        (
            broken(
                "rules = [\"if x is p then y is a\", \"if x is q then y is b\"]",
                "rules = []",
            ),
            "test.toml: rules: expected at least one rule",
        ),
    ] {
        let err = load_error(&text);
        assert!(err.starts_with(expected), "expected `{expected}`, got `{err}`");
        assert!(!err.contains('\n'), "one line: {err}");
    }
}

#[test]
fn sugeno_specific_load_errors() {
    for (text, expected) in [
        (
            SUGENO.replace("x = 2.0", "w = 2.0"),
            "test.toml: output.terms[0].coefficients.w: unknown input `w`",
        ),
        (
            SUGENO.replace(
                "{ name = \"f2\", constant = -0.5 }",
                "{ name = \"f2\", triangle = [0.0, 1.0, 2.0] }",
            ),
            "test.toml: output.terms[1].triangle: term `f2`: a sugeno output term is an output function",
        ),
        (
            SUGENO.replace("{ name = \"f2\", constant = -0.5 }", "{ name = \"f2\" }"),
            "test.toml: output.terms[1]: term `f2`: expected `constant`",
        ),
        (
            SUGENO.replace("if e is pos then u is f2", "if x is pos then u is f2"),
            "test.toml: rules[1]: input `x` has no terms",
        ),
        (
            SUGENO.replace("name = \"x\"\nunit = \"m\"", "name = \"x\"\nuniverse = [0.0, 1.0]"),
            "test.toml: inputs[1].universe: input `x` has no terms",
        ),
        (
            SUGENO.replace(
                "[output]\nname = \"u\"",
                "[output]\nname = \"u\"\nuniverse = [0.0, 1.0]",
            ),
            "test.toml: output.universe: a sugeno output has no universe",
        ),
        (
            SUGENO.replace("kind = \"sugeno\"", "kind = \"mamdani\""),
            "test.toml: inputs[1].terms: input `x` has no terms",
        ),
    ] {
        let err = load_error(&text);
        assert!(err.starts_with(expected), "expected `{expected}`, got `{err}`");
    }
}

#[test]
fn field_prefix_starts_every_semantic_error() {
    let mut config = FuzzySystemConfig::from_toml_str(TWO_CLIPS, "test.toml").expect("parses");
    config.rules[0] = "if x is nothing then y is a".into();
    let err = FuzzySystem::from_config(&config, "controller.spring_model").expect_err("unknown term");
    assert_eq!(err.field, "controller.spring_model.rules[0]");
    assert!(
        err.to_string()
            .starts_with("controller.spring_model.rules[0]: unknown term `nothing`"),
        "{err}"
    );
    // One field error type for the fuzzy engine and the controllers: no conversion between them.
    let controller_error: controller_rt::ControllerError = err;
    assert_eq!(controller_error.field, "controller.spring_model.rules[0]");
}

#[test]
fn file_loader_names_the_file() {
    let err = FuzzySystem::load(std::path::Path::new("/nonexistent/spring.toml")).expect_err("missing");
    assert!(
        err.to_string()
            .starts_with("/nonexistent/spring.toml: (file): cannot read"),
        "{err}"
    );
}
