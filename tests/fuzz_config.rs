//! Property tests of the config loaders (proptest): every config of `configs/`, mutated at
//! random (values of the wrong type or out of range, keys deleted, unknown keys, extra
//! `[[faults]]`, `[realtime]` and `[supervision]` entries, cut or garbled text), and the QRC
//! rule bases mutated the same way. Whatever comes in: no panic, and every refusal is one line
//! naming the file and the field, with a message.
//!
//! Case counts: `PROPTEST_CASES` overrides them (the default keeps the debug run short);
//! each test prints how many inputs it judged.

use hil_runtime::run_config::RunConfig;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use toml::Value;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Every run config of the repository, with its text.
fn configs() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for dir in ["configs", "configs/realtime"] {
        for e in std::fs::read_dir(repo(dir)).expect("configs dir").flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") {
                let text = std::fs::read_to_string(&p).expect("config text");
                out.push((p, text));
            }
        }
    }
    out.sort();
    assert!(out.len() >= 30, "the repository's configs");
    out
}

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A TOML value of any type, with the edge cases a user or a typo produces.
fn any_value() -> impl Strategy<Value = Value> {
    let float = prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1e-300),
        Just(1e300),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0005),
        Just(0.002),
        -1e3f64..1e3,
        any::<f64>(),
    ];
    let word = prop_oneof![
        Just("realtime".to_string()),
        Just("lockstep".to_string()),
        Just("zero".to_string()),
        Just("hold_last".to_string()),
        Just("drop".to_string()),
        Just("kill".to_string()),
        Just("controller".to_string()),
        Just("qrc".to_string()),
        Just("pid".to_string()),
        Just("qrc/behaviors_b.toml".to_string()),
        Just("does/not/exist.toml".to_string()),
        "[a-z_]{0,12}",
        any::<String>(),
    ];
    let leaf = prop_oneof![
        float.clone().prop_map(Value::Float),
        any::<i64>().prop_map(Value::Integer),
        (-5i64..100_000).prop_map(Value::Integer),
        any::<bool>().prop_map(Value::Boolean),
        word.prop_map(Value::String),
    ];
    prop_oneof![
        4 => leaf.clone(),
        1 => prop::collection::vec(leaf.clone(), 0..5).prop_map(Value::Array),
        1 => prop::collection::vec(float.prop_map(Value::Float), 0..5).prop_map(Value::Array),
        1 => prop::collection::btree_map("[a-z_]{1,8}", leaf, 0..3)
            .prop_map(|m| Value::Table(m.into_iter().collect())),
    ]
}

/// Key names: real ones of the config schema (so mutations reach deep validation), and junk.
fn any_key() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "kind",
            "step",
            "every",
            "count",
            "from",
            "to",
            "by_ms",
            "for_ms",
            "value",
            "target",
            "restart",
            "max_restarts",
            "mode",
            "deadline_s",
            "wait",
            "on_miss",
            "command_limit_n",
            "spin_margin_s",
            "rt_priority",
            "m1_kg",
            "m2_kg",
            "k_n_per_m",
            "duration_s",
            "controller_period_s",
            "plant_step_s",
            "seed",
            "gain",
            "std",
            "period_s",
            "impulse_n_s",
            "reference_m",
            "stop_after_consecutive_misses",
        ])
        .prop_map(str::to_string),
        "[a-z_]{1,10}",
    ]
}

/// One change of a config.
#[derive(Debug, Clone)]
enum Op {
    /// Replace the n-th leaf (in a depth-first walk) with a value.
    Set(usize, Value),
    /// Delete the n-th leaf.
    Delete(usize),
    /// Add a key to the n-th table.
    Add(usize, String, Value),
    /// Append a `[[faults]]` table with these keys.
    Fault(Vec<(String, Value)>),
    /// Set a key of a section (`realtime`, `supervision`, `run`, `plant`).
    Section(&'static str, String, Value),
}

fn any_op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (any::<usize>(), any_value()).prop_map(|(i, v)| Op::Set(i, v)),
        2 => any::<usize>().prop_map(Op::Delete),
        1 => (any::<usize>(), any_key(), any_value()).prop_map(|(i, k, v)| Op::Add(i, k, v)),
        2 => prop::collection::vec((any_key(), any_value()), 0..5).prop_map(Op::Fault),
        2 => (
            prop::sample::select(vec!["realtime", "supervision", "run", "plant"]),
            any_key(),
            any_value()
        )
            .prop_map(|(s, k, v)| Op::Section(s, k, v)),
    ]
}

/// Paths of every leaf and every table, depth first.
fn walk(v: &Value, path: &mut Vec<PathPart>, leaves: &mut Vec<Vec<PathPart>>, tables: &mut Vec<Vec<PathPart>>) {
    match v {
        Value::Table(t) => {
            tables.push(path.clone());
            for (k, x) in t {
                path.push(PathPart::Key(k.clone()));
                walk(x, path, leaves, tables);
                path.pop();
            }
        }
        Value::Array(a) => {
            leaves.push(path.clone());
            for (i, x) in a.iter().enumerate() {
                path.push(PathPart::Index(i));
                walk(x, path, leaves, tables);
                path.pop();
            }
        }
        _ => leaves.push(path.clone()),
    }
}

#[derive(Debug, Clone)]
enum PathPart {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut Value, path: &[PathPart]) -> Option<&'a mut Value> {
    let mut cur = v;
    for p in path {
        cur = match (p, cur) {
            (PathPart::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (PathPart::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn apply(doc: &mut Value, op: &Op) {
    let (mut leaves, mut tables) = (Vec::new(), Vec::new());
    walk(doc, &mut Vec::new(), &mut leaves, &mut tables);
    match op {
        Op::Set(i, v) if !leaves.is_empty() => {
            if let Some(x) = at(doc, &leaves[i % leaves.len()]) {
                *x = v.clone();
            }
        }
        Op::Delete(i) if !leaves.is_empty() => {
            let path = &leaves[i % leaves.len()];
            if let Some((last, parent)) = path.split_last() {
                match (last, at(doc, parent)) {
                    (PathPart::Key(k), Some(Value::Table(t))) => {
                        t.remove(k);
                    }
                    (PathPart::Index(j), Some(Value::Array(a))) if *j < a.len() => {
                        a.remove(*j);
                    }
                    _ => {}
                }
            }
        }
        Op::Add(i, k, v) if !tables.is_empty() => {
            if let Some(Value::Table(t)) = at(doc, &tables[i % tables.len()]) {
                t.insert(k.clone(), v.clone());
            }
        }
        Op::Fault(keys) => {
            if let Value::Table(root) = doc {
                let list = root.entry("faults").or_insert_with(|| Value::Array(Vec::new()));
                if let Value::Array(a) = list {
                    a.push(Value::Table(keys.iter().cloned().collect()));
                }
            }
        }
        Op::Section(section, k, v) => {
            if let Value::Table(root) = doc {
                let s = root
                    .entry(section.to_string())
                    .or_insert_with(|| Value::Table(Default::default()));
                if let Value::Table(t) = s {
                    t.insert(k.clone(), v.clone());
                }
            }
        }
        _ => {}
    }
}

/// Text-level damage: cut at a byte, or insert a character.
fn damage(text: &str, cut: Option<usize>, insert: Option<(usize, char)>) -> String {
    let mut t = text.to_string();
    if let Some(c) = cut {
        let mut c = c % (t.len() + 1);
        while !t.is_char_boundary(c) {
            c -= 1;
        }
        t.truncate(c);
    }
    if let Some((p, ch)) = insert {
        let mut p = p % (t.len() + 1);
        while !t.is_char_boundary(p) {
            p -= 1;
        }
        t.insert(p, ch);
    }
    t
}

/// A refusal must be one line, `<file>: <field>: <message>`, with a field and a message.
fn clear(err: &str, file: &str) -> Result<(), TestCaseError> {
    prop_assert!(!err.contains('\n'), "more than one line: {err}");
    let rest = err.strip_prefix(&format!("{file}: "));
    prop_assert!(rest.is_some(), "does not start with the file: {err}");
    let rest = rest.unwrap_or_default();
    let (field, message) = rest.split_once(": ").unwrap_or(("", ""));
    prop_assert!(
        !field.trim().is_empty() && !message.trim().is_empty(),
        "no field or no message: {err}"
    );
    Ok(())
}

#[derive(Default)]
struct Tally {
    inputs: AtomicU64,
    refused: AtomicU64,
}

impl Tally {
    fn report(&self, what: &str) {
        eprintln!(
            "{what}: {} inputs, {} refused with a one-line error, no panic",
            self.inputs.load(Ordering::Relaxed),
            self.refused.load(Ordering::Relaxed)
        );
    }
}

fn judge(file: &str, text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    tally.inputs.fetch_add(1, Ordering::Relaxed);
    let started = std::time::Instant::now();
    let r = judge_all(file, text, tally);
    let took = started.elapsed();
    // A loader that takes long on some input is a bug too (a hang on a bad config).
    prop_assert!(took < std::time::Duration::from_secs(20), "took {took:?} on:\n{text}");
    r
}

fn judge_all(file: &str, text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    // The launcher's loader (whole file, rule bases relative to it) ...
    if let Err(e) = RunConfig::parse(text, file) {
        tally.refused.fetch_add(1, Ordering::Relaxed);
        clear(&e.to_string(), file)?;
    }
    // ... and each process's own.
    match hil_runtime::plant_loop::config::parse_sections::<hil_runtime::plant_loop::config::PlantProcessConfig>(
        text, file,
    ) {
        Err(e) => clear(&e.to_string(), file)?,
        Ok(c) => {
            if let Err(e) = c.validate() {
                prop_assert!(!e.field.is_empty() && !e.message.is_empty() && !e.message.contains('\n'));
            }
        }
    }
    match hil_runtime::plant_loop::config::parse_sections::<hil_runtime::controller_loop::config::ControllerProcessConfig>(
        text, file,
    ) {
        Err(e) => clear(&e.to_string(), file)?,
        Ok(c) => {
            if let Err(e) = c.validate() {
                prop_assert!(!e.field.is_empty() && !e.message.is_empty() && !e.message.contains('\n'));
            }
        }
    }
    Ok(())
}

#[test]
fn mutated_configs_never_panic_and_every_refusal_is_one_clear_line() {
    let configs = configs();
    let tally = Tally::default();
    let mut runner = TestRunner::new(Config {
        cases: cases(12_000),
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        0..configs.len(),
        prop::collection::vec(any_op(), 1..4),
        prop::option::weighted(0.1, any::<usize>()),
        prop::option::weighted(0.1, (any::<usize>(), any::<char>())),
    );
    let result = runner.run(&strategy, |(i, ops, cut, insert)| {
        let (path, text) = &configs[i];
        let file = path.display().to_string();
        let mut doc: Value = toml::from_str(text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for op in &ops {
            apply(&mut doc, op);
        }
        let mutated = toml::to_string(&doc).map_err(|e| TestCaseError::fail(e.to_string()))?;
        judge(&file, &damage(&mutated, cut, insert), &tally)
    });
    tally.report("configs");
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(tally.refused.load(Ordering::Relaxed) > 0);
}

#[test]
fn the_repository_configs_load_and_each_named_bad_value_is_refused_by_its_field() {
    // The list, one by one, on a real config.
    let base = repo("configs/realtime/scenario1_comp1_10s.toml");
    let text = config_file::standalone_text(&base).expect("config");
    let file = base.display().to_string();
    RunConfig::parse(&text, &file).expect("the repository config loads");
    for (from, to, field) in [
        ("m1_kg = 1.0", "m1_kg = \"heavy\"", "plant.m1_kg"),
        ("m1_kg = 1.0", "m1_kg = 1.0\nm3_kg = 1.0", "plant.m3_kg"),
        ("m1_kg = 1.0", "m1_kg = -1.0", "plant.m1_kg"),
        (
            "controller_period_s = 0.001",
            "controller_period_s = 0.0",
            "run.controller_period_s",
        ),
        (
            "on_miss = \"hold_last\"",
            "on_miss = \"hold_last\"\ndeadline_s = 0.002",
            "realtime.deadline_s",
        ),
        ("on_miss = \"hold_last\"", "on_miss = \"hold\"", "realtime.on_miss"),
        (
            "seed = 1",
            "seed = 1\n[[faults]]\nkind = \"delay\"\nstep = 5",
            "faults[0].by_ms",
        ),
        (
            "seed = 1",
            "seed = 1\n[[faults]]\nkind = \"drop\"\nstep = 99999",
            "faults[0].step",
        ),
        (
            "seed = 1",
            "seed = 1\n[[faults]]\nkind = \"explode\"\nstep = 5",
            "faults[0].kind",
        ),
        (
            "seed = 1",
            "seed = 1\n[supervision]\nrestart = [\"plant\"]",
            "supervision.restart",
        ),
        ("duration_s = 10.0", "duration_s = 1e300", "run.duration_s"),
    ] {
        assert!(text.contains(from), "{from}");
        // [[faults]] and [supervision] go after every other section.
        let bad = if to.contains("[[faults]]") || to.contains("[supervision]") {
            format!("{text}\n{}", to.trim_start_matches("seed = 1\n"))
        } else {
            text.replacen(from, to, 1)
        };
        let e = RunConfig::parse(&bad, &file).expect_err(field).to_string();
        assert!(e.starts_with(&format!("{file}: {field}")), "{field}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    // Rule bases with an unknown term or unordered membership points name the rule base's
    // file and field.
    let dir = std::env::temp_dir().join(format!("fuzz-config-rules-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let qrc = config_file::standalone_text(&repo("configs/scenario1_qrc_a_kalman.toml")).expect("qrc config");
    let behaviors = std::fs::read_to_string(repo("configs/qrc/behaviors_a.toml")).expect("rules");
    for (from, to, needle) in [
        (
            "then (control_output is zero)\"",
            "then (control_output is nothing)\"",
            "unknown term `nothing`",
        ),
        (
            "triangle = [-0.75, -0.4, 0.0]",
            "triangle = [0.0, -0.4, -0.75]",
            "triangle",
        ),
    ] {
        assert!(behaviors.contains(from), "{from}");
        let rules = dir.join("behaviors.toml");
        std::fs::write(&rules, behaviors.replacen(from, to, 1)).expect("write");
        let behaviors_a = format!("{:?}", repo("configs/qrc/behaviors_a.toml"));
        assert!(qrc.contains(&behaviors_a), "{qrc}");
        let cfg = qrc.replace(&behaviors_a, &format!("{rules:?}"));
        let cfg_file = dir.join("config.toml").display().to_string();
        let e = RunConfig::parse(&cfg, &cfg_file).expect_err(needle).to_string();
        // Named by the config file and its field that names the rule base, then by the rule
        // base's file and the field inside it.
        assert!(
            e.starts_with(&format!("{cfg_file}: controller.behaviors_file: {}: ", rules.display())),
            "{e}"
        );
        assert!(e.contains(needle) && e.lines().count() == 1, "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_rule_bases_never_panic_and_are_refused_in_one_line() {
    let dir = std::env::temp_dir().join(format!("fuzz-rules-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let bases: Vec<String> = [
        "behaviors_a.toml",
        "behaviors_b.toml",
        "spring_model.toml",
        "behaviors_stability.toml",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(repo(&format!("configs/qrc/{f}"))).expect("rule base"))
    .collect();
    let tally = Tally::default();
    let mut runner = TestRunner::new(Config {
        cases: cases(3_000),
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (0..bases.len(), prop::collection::vec(any_op(), 1..4));
    let result = runner.run(&strategy, |(i, ops)| {
        tally.inputs.fetch_add(1, Ordering::Relaxed);
        let mut doc: Value = toml::from_str(&bases[i]).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for op in ops
            .iter()
            .filter(|o| matches!(o, Op::Set(..) | Op::Delete(_) | Op::Add(..)))
        {
            apply(&mut doc, op);
        }
        let text = toml::to_string(&doc).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let file = dir.join("rules.toml").display().to_string();
        // parsed and compiled, as the run config's loader does
        if let Err(e) = controller_rt::fuzzy::FuzzySystem::from_toml_str(&text, &file) {
            tally.refused.fetch_add(1, Ordering::Relaxed);
            let e = e.to_string();
            prop_assert!(!e.contains('\n') && e.starts_with(&file), "{e}");
        }
        Ok(())
    });
    tally.report("rule bases");
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn fault_specs_from_the_command_line_never_panic() {
    let tally = Tally::default();
    let mut runner = TestRunner::new(Config {
        cases: cases(30_000),
        failure_persistence: None,
        ..Config::default()
    });
    let token = prop_oneof![
        Just("step=".to_string()),
        Just("every=".to_string()),
        Just("count=".to_string()),
        Just("from=".to_string()),
        Just("to=".to_string()),
        Just("by_ms=".to_string()),
        Just("for_ms=".to_string()),
        Just("value=".to_string()),
        Just("target=".to_string()),
        Just(",".to_string()),
        Just(":".to_string()),
        Just("=".to_string()),
        Just("nan".to_string()),
        Just("huge".to_string()),
        Just("-1".to_string()),
        Just("18446744073709551616".to_string()),
        "[0-9]{1,6}",
        "[a-z]{1,6}",
        any::<String>(),
    ];
    let garbled = (
        prop::sample::select(vec!["drop", "delay", "corrupt", "freeze", "kill", "", "dro"]),
        prop::collection::vec(token, 0..12),
    )
        .prop_map(|(k, t)| format!("{k}:{}", t.concat()));
    // Well-formed key=value lists with keys and values that may not fit the kind.
    let pair = (
        prop::sample::select(vec![
            "step", "every", "count", "from", "to", "by_ms", "for_ms", "value", "target",
        ]),
        prop_oneof![
            (0u64..20_000).prop_map(|v| v.to_string()),
            prop::sample::select(vec![
                "0",
                "-3",
                "1.5",
                "nan",
                "inf",
                "-inf",
                "huge",
                "controller",
                "plant",
                "monitor",
                "x"
            ])
            .prop_map(str::to_string),
        ],
    )
        .prop_map(|(k, v)| format!("{k}={v}"));
    let structured = (
        prop::sample::select(vec!["drop", "delay", "corrupt", "freeze", "kill"]),
        prop::collection::vec(pair, 0..5),
    )
        .prop_map(|(k, p)| format!("{k}:{}", p.join(",")));
    let spec = prop_oneof![garbled, structured];
    let result = runner.run(&spec, |text| {
        tally.inputs.fetch_add(1, Ordering::Relaxed);
        match hil_runtime::faults::FaultSpec::parse(&text) {
            Ok(f) => {
                // What parses prints back to the same spec, and validates against a run.
                let again = hil_runtime::faults::FaultSpec::parse(&f.to_arg());
                prop_assert!(again.is_ok(), "{text} -> {} does not parse", f.to_arg());
                let _ = f.validate(0, 10_000);
            }
            Err(e) => {
                tally.refused.fetch_add(1, Ordering::Relaxed);
                let e = e.to_string();
                prop_assert!(!e.contains('\n') && e.starts_with("--fault "), "{e}");
            }
        }
        Ok(())
    });
    tally.report("fault specs");
    if let Err(e) = result {
        panic!("{e}");
    }
}
