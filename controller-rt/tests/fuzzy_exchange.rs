//! `.fis` and `.fll` interchange (issue 18): export then import is the identity on generated
//! rule bases and on the QRC ones (bit-identical evaluation), the committed exports in
//! configs/qrc are what export writes today, bad files give one-line errors with the line,
//! and what the engine cannot compute is refused by name.
//!
//! The committed exports are compared, not rewritten; to regenerate them after changing a
//! rule base: `UPDATE_FUZZY_EXPORTS=1 cargo test -p controller-rt --test fuzzy_exchange`
//! (or `testbench fuzzy export`, see docs/fuzzy-engine.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use controller_rt::fuzzy::config::{BellConfig, GaussianConfig, InputConfig, OutputConfig};
use controller_rt::fuzzy::exchange::{self, Format, ImportOptions};
use controller_rt::fuzzy::{AndOperator, FuzzySystem, FuzzySystemConfig, InferenceKind, SugenoAggregation, TermConfig};
use proptest::prelude::*;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn qrc_rule_bases() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("configs/qrc"))
        .expect("configs/qrc")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    files
}

fn roundtrip(config: &FuzzySystemConfig, format: Format) -> FuzzySystemConfig {
    let text = exchange::export(config, format).unwrap_or_else(|e| panic!("export {format:?}: {e}"));
    exchange::import_str(&text, "generated", format, &ImportOptions::default())
        .unwrap_or_else(|e| panic!("import {format:?}: {e}\n{text}"))
        .config
}

fn import_error(text: &str, format: Format) -> String {
    match exchange::import_str(text, "bad", format, &ImportOptions::default()) {
        Ok(_) => panic!("expected an import error for\n{text}"),
        Err(e) => {
            let s = e.to_string();
            assert!(!s.contains('\n'), "one line: {s}");
            s
        }
    }
}

/// Evaluates both systems on a grid over every input's universe (and beyond) and requires
/// the same bits for the output and every firing strength.
fn assert_same_evaluation(a: &FuzzySystemConfig, b: &FuzzySystemConfig, what: &str) {
    let sa = FuzzySystem::from_config(a, "").expect("a compiles");
    let sb = FuzzySystem::from_config(b, "").expect("b compiles");
    assert_eq!(sa.rule_count(), sb.rule_count());
    let n = sa.input_count();
    let axes: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let (lo, hi) = sa.input_universe(i).unwrap_or((-2.0, 2.0));
            let pad = 0.1 * (hi - lo);
            let k = if n <= 2 { 41 } else { 7 };
            (0..k)
                .map(|j| lo - pad + (hi - lo + 2.0 * pad) * j as f64 / (k - 1) as f64)
                .collect()
        })
        .collect();
    let mut fa = vec![0.0; sa.rule_count()];
    let mut fb = vec![0.0; sb.rule_count()];
    let mut idx = vec![0usize; n];
    let mut x = vec![0.0; n];
    loop {
        for i in 0..n {
            x[i] = axes[i][idx[i]];
        }
        let ya = sa.evaluate(&x, &mut fa);
        let yb = sb.evaluate(&x, &mut fb);
        assert_eq!(ya.to_bits(), yb.to_bits(), "{what} at {x:?}: {ya} vs {yb}");
        for (r, (p, q)) in fa.iter().zip(&fb).enumerate() {
            assert_eq!(p.to_bits(), q.to_bits(), "{what} rule {r} at {x:?}");
        }
        let mut i = 0;
        while i < n {
            idx[i] += 1;
            if idx[i] < axes[i].len() {
                break;
            }
            idx[i] = 0;
            i += 1;
        }
        if i == n {
            break;
        }
    }
}

#[test]
fn every_qrc_rule_base_round_trips_through_fis_and_fll_bit_for_bit() {
    for path in qrc_rule_bases() {
        let config = FuzzySystemConfig::load(&path).expect("loads");
        let canonical = exchange::canonical(&config);
        for format in [Format::Fis, Format::Fll] {
            let back = roundtrip(&config, format);
            assert_eq!(back, canonical, "{} via {format:?}", path.display());
            assert_same_evaluation(&config, &back, &format!("{} via {format:?}", path.display()));
        }
    }
}

#[test]
fn committed_exports_match_what_export_writes() {
    let update = std::env::var_os("UPDATE_FUZZY_EXPORTS").is_some();
    let mut stale = Vec::new();
    for path in qrc_rule_bases() {
        let config = FuzzySystemConfig::load(&path).expect("loads");
        for format in [Format::Fis, Format::Fll] {
            let text = exchange::export(&config, format).expect("exports");
            let target = path.with_extension(format.extension());
            if update {
                std::fs::write(&target, &text).expect("writing the export");
            } else if std::fs::read_to_string(&target).ok().as_deref() != Some(text.as_str()) {
                stale.push(target.display().to_string());
            }
        }
    }
    assert!(
        stale.is_empty(),
        "these exports differ from what `testbench fuzzy export` writes today: {stale:?}; regenerate with \
         UPDATE_FUZZY_EXPORTS=1 cargo test -p controller-rt --test fuzzy_exchange"
    );
}

#[test]
fn a_qrc_config_naming_a_fis_or_fll_rule_base_loads_the_same_rule_bases() {
    use controller_rt::config::ControllerConfig;
    let dir = repo().join("configs");
    let text = config_file::resolved_text(&dir.join("controllers/qrc_b_pfi.toml")).expect("qrc_b_pfi");
    for ext in ["fis", "fll"] {
        let mut doc: toml::Table = toml::from_str(&text).expect("toml");
        let controller = doc
            .get_mut("controller")
            .and_then(|c| c.as_table_mut())
            .expect("[controller]");
        for key in ["spring_model_file", "behaviors_file"] {
            let file = controller[key]
                .as_str()
                .expect("a path")
                .replace(".toml", &format!(".{ext}"));
            controller.insert(key.into(), toml::Value::String(file));
        }
        let section = toml::Value::Table(controller.clone());
        let mut by_ext: ControllerConfig = section.try_into().expect("controller config");
        let mut original: ControllerConfig = toml::Value::Table(
            toml::from_str::<toml::Table>(&text).expect("toml")["controller"]
                .as_table()
                .expect("table")
                .clone(),
        )
        .try_into()
        .expect("controller config");
        let (ControllerConfig::Qrc(a), ControllerConfig::Qrc(b)) = (&mut by_ext, &mut original) else {
            panic!("a qrc controller");
        };
        a.load_rule_bases(&dir.join("controllers")).expect("loads the exports");
        b.load_rule_bases(&dir.join("controllers")).expect("loads the TOML");
        let (sa, sb) = (
            a.spring_model.as_ref().expect("loaded"),
            b.spring_model.as_ref().expect("loaded"),
        );
        assert_eq!(sa, &exchange::canonical(sb), "{ext} spring model");
        let (ba, bb) = (
            a.behaviors.as_ref().expect("loaded"),
            b.behaviors.as_ref().expect("loaded"),
        );
        assert_eq!(ba, &exchange::canonical(bb), "{ext} behaviors");
    }
}

// ---------------------------------------------------------------- generated rule bases

const FIS_NAMES: [&str; 4] = ["in0", "in1", "in2", "in3"];

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-10.0f64..10.0, (-40i32..40).prop_map(|k| k as f64 * 0.25)]
}

/// A shape whose core is inside `[lo, hi]`, so that it is positive there and has area.
fn shape(lo: f64, hi: f64, smooth: bool) -> impl Strategy<Value = TermConfig> {
    let w = hi - lo;
    let core = lo + 0.1 * w..hi - 0.1 * w;
    let half = 0.01 * w..0.6 * w;
    let linear = prop_oneof![
        (core.clone(), half.clone(), half.clone()).prop_map(|(b, l, r)| TermConfig {
            triangle: Some([b - l, b, b + r]),
            ..TermConfig::default()
        }),
        (core.clone(), half.clone(), half.clone(), half.clone()).prop_map(|(b, l, p, r)| TermConfig {
            trapezoid: Some([b - l, b, b + p, b + p + r]),
            ..TermConfig::default()
        }),
        (core.clone(), half.clone()).prop_map(|(c, d)| TermConfig {
            left_shoulder: Some([c, c + d]),
            ..TermConfig::default()
        }),
        (core.clone(), half.clone()).prop_map(|(b, d)| TermConfig {
            right_shoulder: Some([b - d, b]),
            ..TermConfig::default()
        }),
        // a vertical edge
        (core.clone(), half.clone()).prop_map(|(b, r)| TermConfig {
            triangle: Some([b, b, b + r]),
            ..TermConfig::default()
        }),
    ];
    let curved = prop_oneof![
        (core.clone(), half.clone()).prop_map(|(mean, sigma)| TermConfig {
            gaussian: Some(GaussianConfig { mean, sigma }),
            ..TermConfig::default()
        }),
        (core, half, 0.5f64..4.0).prop_map(|(center, half_width, slope)| TermConfig {
            bell: Some(BellConfig {
                center,
                half_width,
                slope,
            }),
            ..TermConfig::default()
        }),
    ];
    if smooth {
        curved.boxed()
    } else {
        prop_oneof![3 => linear, 1 => curved].boxed()
    }
}

fn named(mut terms: Vec<TermConfig>, prefix: &str) -> Vec<TermConfig> {
    for (k, t) in terms.iter_mut().enumerate() {
        t.name = format!("{prefix}{k}");
    }
    terms
}

fn universe() -> impl Strategy<Value = [f64; 2]> {
    (finite(), 0.5f64..20.0).prop_map(|(lo, w)| [lo, lo + w])
}

fn text() -> impl Strategy<Value = Option<String>> {
    proptest::option::of("[A-Za-z][A-Za-z0-9 .,:()=/_-]{0,30}[A-Za-z0-9)]")
}

fn input(crisp_allowed: bool) -> impl Strategy<Value = InputConfig> {
    let with_terms = (universe(), text(), 1usize..5).prop_flat_map(|(u, unit, n)| {
        proptest::collection::vec(shape(u[0], u[1], false), n).prop_map(move |terms| InputConfig {
            name: String::new(),
            unit: unit.clone(),
            universe: Some(u),
            terms: named(terms, "t"),
        })
    });
    if crisp_allowed {
        prop_oneof![
            3 => with_terms,
            1 => text().prop_map(|unit| InputConfig { name: String::new(), unit, universe: None, terms: Vec::new() }),
        ]
        .boxed()
    } else {
        with_terms.boxed()
    }
}

/// A Sugeno output function in the form import gives back: coefficients nonzero, a zero
/// constant omitted when there are coefficients.
fn function(inputs: usize) -> impl Strategy<Value = TermConfig> {
    let nonzero = || finite().prop_filter("nonzero", |c| *c != 0.0);
    prop_oneof![
        finite().prop_map(|c| TermConfig {
            constant: Some(c),
            ..TermConfig::default()
        }),
        (
            proptest::collection::btree_map(0..inputs, nonzero(), 1..=inputs),
            proptest::option::of(nonzero())
        )
            .prop_map(|(coefficients, constant)| TermConfig {
                coefficients: Some(
                    coefficients
                        .into_iter()
                        .map(|(i, c)| (FIS_NAMES[i].to_string(), c))
                        .collect::<BTreeMap<_, _>>()
                ),
                constant,
                ..TermConfig::default()
            }),
    ]
}

fn rule_base() -> impl Strategy<Value = FuzzySystemConfig> {
    let kind = prop_oneof![Just(InferenceKind::Mamdani), Just(InferenceKind::Sugeno)];
    (kind, 1usize..=4).prop_flat_map(|(kind, n)| {
        let sugeno = kind == InferenceKind::Sugeno;
        let inputs = proptest::collection::vec(input(sugeno), n)
            .prop_filter("an input with terms", |v| v.iter().any(|x| !x.terms.is_empty()));
        let out_universe = universe();
        let smooth_out = any::<bool>();
        (
            inputs,
            out_universe,
            smooth_out,
            text(),
            text(),
            text(),
            any::<bool>(),
            any::<bool>(),
            finite(),
            1usize..2000,
        )
            .prop_flat_map(
                move |(mut inputs, u, smooth, name, description, unit, product, wsum, default, grid)| {
                    for (i, x) in inputs.iter_mut().enumerate() {
                        x.name = FIS_NAMES[i].to_string();
                    }
                    let out_terms = if sugeno {
                        proptest::collection::vec(function(inputs.len()), 1..5).boxed()
                    } else {
                        proptest::collection::vec(shape(u[0], u[1], smooth), 1..5).boxed()
                    };
                    let term_counts: Vec<usize> = inputs.iter().map(|x| x.terms.len()).collect();
                    (
                        Just(inputs),
                        out_terms,
                        proptest::collection::vec(rule(term_counts), 1..8),
                    )
                        .prop_map(move |(inputs, out_terms, rules)| {
                            let out_terms = named(out_terms, "o");
                            let rules = rules
                                .into_iter()
                                .map(|(clauses, o, w)| {
                                    let ante: Vec<String> = clauses
                                        .iter()
                                        .map(|(i, t)| format!("{} is t{t}", FIS_NAMES[*i]))
                                        .collect();
                                    let o = o % out_terms.len();
                                    let mut text = format!("if {} then out is o{o}", ante.join(" and "));
                                    if let Some(w) = w {
                                        text.push_str(&format!(" with {w}"));
                                    }
                                    text
                                })
                                .collect();
                            let smooth_out = out_terms.iter().any(|t| t.gaussian.is_some() || t.bell.is_some());
                            FuzzySystemConfig {
                                name: name
                                    .as_ref()
                                    .map(|n| n.replace([' ', '\'', ':', '.', ',', '(', ')', '=', '/', '-'], "_")),
                                description: description.clone(),
                                kind,
                                and: if product {
                                    AndOperator::Product
                                } else {
                                    AndOperator::Min
                                },
                                default_output: default,
                                centroid_grid_intervals: (!sugeno && (smooth_out || wsum)).then_some(grid),
                                sugeno_aggregation: if sugeno && wsum {
                                    SugenoAggregation::WeightedSum
                                } else {
                                    SugenoAggregation::WeightedAverage
                                },
                                rules,
                                inputs,
                                output: OutputConfig {
                                    name: "out".into(),
                                    unit: unit.clone(),
                                    universe: (!sugeno).then_some(u),
                                    terms: out_terms,
                                },
                            }
                        })
                },
            )
    })
}

type GeneratedRule = (Vec<(usize, usize)>, usize, Option<f64>);

/// Antecedents `(input, term)` in input order over the inputs with terms, a consequent index
/// (reduced modulo the output terms) and an optional weight.
fn rule(term_counts: Vec<usize>) -> impl Strategy<Value = GeneratedRule> {
    let choices: Vec<BoxedStrategy<Option<(usize, usize)>>> = term_counts
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            if k == 0 {
                Just(None).boxed()
            } else {
                proptest::option::of((Just(i), 0..k)).boxed()
            }
        })
        .collect();
    let first = term_counts.iter().position(|&k| k > 0).unwrap_or(0);
    let k_first = term_counts[first].max(1);
    (choices, 0..k_first, 0usize..8, proptest::option::of(0.01f64..=1.0)).prop_map(move |(picks, t0, o, w)| {
        let mut clauses: Vec<(usize, usize)> = picks.into_iter().flatten().collect();
        if clauses.is_empty() {
            clauses.push((first, t0));
        }
        (clauses, o, w.filter(|w| *w != 1.0))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn export_then_import_is_the_identity(config in rule_base()) {
        prop_assume!(FuzzySystem::from_config(&config, "").is_ok());
        for format in [Format::Fis, Format::Fll] {
            let back = roundtrip(&config, format);
            prop_assert_eq!(&back, &config, "{:?}", format);
        }
    }
}

#[test]
fn generated_rule_bases_mostly_compile() {
    // the identity property above skips rule bases the engine refuses (e.g. a Mamdani term
    // with no area): make sure that is the exception
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = rule_base();
    let mut ok = 0;
    for _ in 0..300 {
        let config = strategy.new_tree(&mut runner).expect("tree").current();
        ok += usize::from(FuzzySystem::from_config(&config, "").is_ok());
    }
    assert!(ok >= 240, "only {ok} of 300 generated rule bases compile");
}

// ---------------------------------------------------------------- bad input

const FIS: &str = "[System]
Name='t'
Type='mamdani'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='e'
Range=[-1 1]
NumMFs=2
MF1='neg':'trapmf',[-inf -inf -0.5 0.5]
MF2='pos':'trimf',[-0.5 1 1]

[Output1]
Name='u'
Range=[0 1]
NumMFs=2
MF1='lo':'trimf',[0 0 0.5]
MF2='hi':'trimf',[0.5 1 1]

[Rules]
1, 1 (1) : 1
2, 2 (0.5) : 1
";

const FLL: &str = "Engine: t
InputVariable: e
  enabled: true
  range: -1 1
  lock-range: true
  term: neg Trapezoid -inf -inf -0.5 0.5
  term: pos Triangle -0.5 1 1
OutputVariable: u
  enabled: true
  range: 0 1
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 100
  default: 0
  lock-previous: false
  term: lo Triangle 0 0 0.5
  term: hi Triangle 0.5 1 1
RuleBlock: rules
  enabled: true
  conjunction: Minimum
  disjunction: none
  implication: Minimum
  activation: General
  rule: if e is neg then u is lo
  rule: if e is pos then u is hi with 0.5
";

#[test]
fn the_bad_input_fixtures_are_good_before_they_are_broken() {
    let fis = exchange::import_str(FIS, "ok.fis", Format::Fis, &ImportOptions::default()).expect("fis");
    let fll = exchange::import_str(FLL, "ok.fll", Format::Fll, &ImportOptions::default()).expect("fll");
    assert_eq!(fis.config.rules, fll.config.rules);
    // a foreign .fis gives no default output and no centroid: both are decided and told
    assert_eq!(fis.config.default_output, 0.5, "MATLAB's mid-range");
    assert_eq!(fis.notes.len(), 2, "{:?}", fis.notes);
    assert_eq!(fll.config.centroid_grid_intervals, Some(100));
}

fn replace(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn truncated_files_are_one_line_errors_at_the_end() {
    // cut inside the rules: NumRules says 2
    let cut = &FIS[..FIS.rfind("2, 2").expect("rule 2")];
    let e = import_error(cut, Format::Fis);
    assert!(
        e.starts_with("bad: line 29: NumRules=2 but the file has 1 rule lines"),
        "{e}"
    );
    assert!(e.contains("truncated"), "{e}");
    // cut after the inputs
    let cut = &FIS[..FIS.find("[Output1]").expect("output")];
    let e = import_error(cut, Format::Fis);
    assert!(e.contains("line 20") && e.contains("no [Output1] section"), "{e}");
    // an MF list cut short
    let cut = &FIS[..FIS.find("MF2='pos'").expect("mf2")];
    let e = import_error(cut, Format::Fis);
    assert!(
        e.contains("line 18") && e.contains("NumMFs=2 but the section has 1 MF lines"),
        "{e}"
    );
    // a term line cut mid-way
    let e = import_error(&replace(FIS, "[-0.5 1 1]", "[-0.5 1"), Format::Fis);
    assert!(
        e.starts_with("bad: line 19: MF2 of input `e`: expected the parameters in [ ]"),
        "{e}"
    );

    let cut = &FLL[..FLL.find("RuleBlock").expect("rule block")];
    let e = import_error(cut, Format::Fll);
    assert!(
        e.starts_with("bad: line 17: no RuleBlock (the file ends here: truncated?)"),
        "{e}"
    );
    let cut = &FLL[..FLL.find("OutputVariable").expect("output")];
    let e = import_error(cut, Format::Fll);
    assert!(e.contains("no OutputVariable"), "{e}");
    let e = import_error(
        &replace(FLL, "term: hi Triangle 0.5 1 1", "term: hi Triangle 0.5"),
        Format::Fll,
    );
    assert!(
        e.starts_with("bad: line 17: term `hi` of output `u`: Triangle takes 3 parameters, found 1"),
        "{e}"
    );
}

#[test]
fn unknown_membership_function_types_are_refused_by_name_and_line() {
    let e = import_error(&replace(FIS, "'trimf',[-0.5 1 1]", "'sigmf',[10 0]"), Format::Fis);
    assert!(
        e.starts_with("bad: line 19: MF `pos` of input `e`: membership function type 'sigmf' is not supported"),
        "{e}"
    );
    let e = import_error(&replace(FLL, "pos Triangle -0.5 1 1", "pos Sigmoid 0 10"), Format::Fll);
    assert!(
        e.starts_with("bad: line 7: term `pos` of input `e`: term type `Sigmoid` is not supported"),
        "{e}"
    );
}

#[test]
fn a_rule_naming_a_missing_term_is_an_error_at_its_line() {
    let e = import_error(&replace(FIS, "2, 2 (0.5) : 1", "3, 2 (0.5) : 1"), Format::Fis);
    assert_eq!(e, "bad: line 30: rule 2 names MF 3 of input `e`, which has 2 MFs");
    let e = import_error(&replace(FIS, "2, 2 (0.5) : 1", "2, 5 (0.5) : 1"), Format::Fis);
    assert_eq!(e, "bad: line 30: rule 2 names MF 5 of output `u`, which has 2 MFs");
    let e = import_error(&replace(FLL, "if e is pos then", "if e is zero then"), Format::Fll);
    assert!(
        e.starts_with("bad: line 25: rules[1]: unknown term `zero` of input `e` (terms: neg, pos)"),
        "{e}"
    );
}

#[test]
fn ranges_with_nan_are_refused_at_their_line() {
    let e = import_error(&replace(FIS, "Range=[-1 1]", "Range=[NaN 1]"), Format::Fis);
    assert!(
        e.starts_with("bad: line 16: Range of input `e`: `NaN` is not a number"),
        "{e}"
    );
    let e = import_error(&replace(FLL, "range: 0 1", "range: 0 nan"), Format::Fll);
    assert!(
        e.starts_with("bad: line 10: range of `u`: `nan` is not a number"),
        "{e}"
    );
    // and an empty or reversed range is the engine's check, at the same line
    let e = import_error(&replace(FIS, "Range=[-1 1]", "Range=[1 -1]"), Format::Fis);
    assert!(
        e.starts_with("bad: line 16: inputs[0].universe: expected a non-empty universe"),
        "{e}"
    );
}

#[test]
fn what_the_engine_cannot_compute_is_refused_in_one_line_naming_it() {
    for (from, to, expected) in [
        (
            "2, 2 (0.5) : 1",
            "-2, 2 (0.5) : 1",
            "line 30: rule 2: the index of input `e` is -2: NOT",
        ),
        (
            "2, 2 (0.5) : 1",
            "2.2, 2 (0.5) : 1",
            "hedges (fractional indices) are not supported",
        ),
        ("ImpMethod='min'", "ImpMethod='prod'", "line 10: ImpMethod 'prod'"),
        ("AggMethod='max'", "AggMethod='sum'", "line 11: AggMethod 'sum'"),
        (
            "DefuzzMethod='centroid'",
            "DefuzzMethod='bisector'",
            "line 12: DefuzzMethod 'bisector'",
        ),
        (
            "AndMethod='min'",
            "AndMethod='bounded_difference'",
            "line 8: AndMethod 'bounded_difference'",
        ),
        (
            "NumOutputs=1",
            "NumOutputs=2",
            "line 6: NumOutputs=2: this engine has exactly one output",
        ),
        ("Type='mamdani'", "Type='tsukamoto'", "line 3: Type 'tsukamoto'"),
        (
            "2, 2 (0.5) : 1",
            "2, 2 (0) : 1",
            "line 30: rule 2: expected a weight in (0, 1]",
        ),
    ] {
        let e = import_error(&replace(FIS, from, to), Format::Fis);
        assert!(e.contains(expected), "{to}: {e}");
    }
    for (from, to, expected) in [
        (
            "if e is pos then",
            "if e is very pos then",
            "line 25: rule 2: hedge `very` is not supported",
        ),
        ("if e is pos then", "if e is not pos then", "hedge `not`"),
        (
            "implication: Minimum",
            "implication: AlgebraicProduct",
            "line 22: implication: AlgebraicProduct",
        ),
        (
            "aggregation: Maximum",
            "aggregation: AlgebraicSum",
            "line 12: aggregation: AlgebraicSum",
        ),
        (
            "defuzzifier: Centroid 100",
            "defuzzifier: Bisector 100",
            "line 13: defuzzifier: Bisector",
        ),
        (
            "activation: General",
            "activation: Highest 2",
            "line 23: activation: Highest 2",
        ),
        (
            "default: 0",
            "default: nan",
            "line 14: default: nan: this engine needs a finite output",
        ),
        (
            "lock-previous: false",
            "lock-previous: true",
            "line 15: lock-previous: true",
        ),
        (
            "then u is hi with 0.5",
            "then u is hi with 0.5\n  rule: if e is neg or e is pos then u is lo",
            "line 26: rule 3: `or` is not supported",
        ),
    ] {
        let e = import_error(&replace(FLL, from, to), Format::Fll);
        assert!(e.contains(expected), "{to}: {e}");
    }
    // a default the file does not give can be supplied
    let text = replace(FLL, "default: 0", "default: nan");
    let ok = exchange::import_str(
        &text,
        "x",
        Format::Fll,
        &ImportOptions {
            default_output: Some(0.25),
        },
    )
    .expect("with a default");
    assert_eq!(ok.config.default_output, 0.25);
    // an .fll description cannot hold `#`
    let mut config = exchange::import_str(FLL, "x", Format::Fll, &ImportOptions::default())
        .expect("ok")
        .config;
    config.description = Some("see #3".into());
    let e = exchange::export(&config, Format::Fll).expect_err("refused");
    assert_eq!(e.field, "description");
    assert!(
        exchange::export(&config, Format::Fis).is_ok(),
        "a .fis comment holds it"
    );
}

#[test]
fn a_hand_written_matlab_fis_imports() {
    // tests/fixtures/fuzzy/tipper_and.fis: written by hand from the MATLAB documentation's
    // tipper example (gaussmf service, trapmf food, trimf tip), with AND rules
    let path = repo().join("tests/fixtures/fuzzy/tipper_and.fis");
    let imported = exchange::load(&path, &ImportOptions::default()).expect("imports");
    let c = &imported.config;
    assert_eq!(c.inputs.len(), 2);
    assert_eq!(
        c.inputs[0].terms[0].gaussian,
        Some(GaussianConfig { mean: 0.0, sigma: 1.5 })
    );
    assert_eq!(c.inputs[1].terms[0].trapezoid, Some([0.0, 0.0, 1.0, 3.0]));
    assert_eq!(c.default_output, 15.0, "the middle of [0 30]");
    assert_eq!(c.rules[0], "if service is poor and food is rancid then tip is cheap");
    let system = FuzzySystem::from_config(c, "").expect("compiles");
    let mut firing = vec![0.0; system.rule_count()];
    // service 5 (good = 1) and food 5 (neither rancid nor delicious): only rule 2 fires,
    // the tip is the centroid of the average triangle, 15
    let tip = system.evaluate(&[5.0, 5.0], &mut firing);
    assert!((tip - 15.0).abs() < 1e-12, "{tip}");
    // MATLAB's original tipper uses OR rules, which this engine refuses by name
    let original = repo().join("tests/fixtures/fuzzy/tipper.fis");
    let e = exchange::load(&original, &ImportOptions::default())
        .expect_err("OR")
        .to_string();
    assert!(e.contains("line 38: rule 1: connection 2 (OR) is not supported"), "{e}");
}

#[test]
fn a_sugeno_fis_aggregating_by_max_imports_with_a_note() {
    // fuzzylite writes AggMethod='max' for sugeno systems; the engine's weighted average is
    // MATLAB's 'sum', and the import says so instead of changing anything silently
    let config = FuzzySystemConfig::load(&repo().join("configs/qrc/behaviors_b.toml")).expect("loads");
    let text = exchange::export(&config, Format::Fis).expect("exports");
    let text = replace(&text, "AggMethod='sum'", "AggMethod='max'");
    let imported = exchange::import_str(&text, "b.fis", Format::Fis, &ImportOptions::default()).expect("imports");
    assert_eq!(imported.config, exchange::canonical(&config));
    assert!(
        imported
            .notes
            .iter()
            .any(|n| n.contains("AggMethod 'max' of a sugeno system")),
        "{:?}",
        imported.notes
    );
}
