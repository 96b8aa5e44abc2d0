//! `extends`: merge rules, `*_file` paths, cycles, missing and invalid bases, and which file
//! an error names.

use config_file::{ConfigFileError, load_toml, parse_toml, resolve, resolve_str, resolved_text, standalone_text};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A fresh folder of the temp dir for one test.
fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("config-file-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Writes `text` to `dir/rel` (folders made) and returns the path.
fn put(dir: &Path, rel: &str, text: &str) -> PathBuf {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().expect("a folder")).expect("folder");
    std::fs::write(&p, text).expect("write");
    p
}

fn table(text: &str) -> toml::Table {
    toml::from_str(text).expect("test TOML")
}

fn err(r: Result<config_file::Resolved, ConfigFileError>) -> String {
    let e = r.expect_err("refused").to_string();
    assert!(!e.contains('\n'), "more than one line: {e}");
    e
}

#[test]
fn tables_merge_later_files_win_arrays_replace_and_extends_is_gone() {
    let d = scratch("merge");
    put(
        &d,
        "base/a.toml",
        "[run]\nduration_s = 60.0\nseed = 1\n[plant]\nm1_kg = 1.0\n[plant.actuator]\nlag = 40.0\n[list]\nv = [1, 2, 3]\n",
    );
    put(
        &d,
        "base/b.toml",
        "[run]\nseed = 2\n[plant.actuator]\nsaturation_n = 1.0\n[list]\nv = [9]\n",
    );
    let top = put(
        &d,
        "top.toml",
        "extends = [\"base/a.toml\", \"base/b.toml\"]\n[run]\nduration_s = 20.0\n[[faults]]\nkind = \"drop\"\n",
    );
    let got = resolve(&top).expect("resolves").table();
    let want = table(
        "[run]\nduration_s = 20.0\nseed = 2\n[plant]\nm1_kg = 1.0\n[plant.actuator]\nlag = 40.0\nsaturation_n = 1.0\n\
         [list]\nv = [9]\n[[faults]]\nkind = \"drop\"\n",
    );
    assert_eq!(got, want);
    // the order of `extends` is the order of merging
    let top = put(&d, "swapped.toml", "extends = [\"base/b.toml\", \"base/a.toml\"]\n");
    let got = resolve(&top).expect("resolves").table();
    assert_eq!(got["run"]["seed"].as_integer(), Some(1));
    assert_eq!(got["list"]["v"].as_array().map(Vec::len), Some(3));
    // a file's own bases come before the file, recursively; the same base twice (a diamond)
    // is no cycle
    put(&d, "mid.toml", "extends = [\"base/a.toml\"]\n[run]\nseed = 5\n");
    let top = put(
        &d,
        "diamond.toml",
        "extends = [\"mid.toml\", \"base/a.toml\"]\n[plant]\nm1_kg = 2.0\n",
    );
    let got = resolve(&top).expect("resolves");
    assert_eq!(
        got.table()["run"]["seed"].as_integer(),
        Some(1),
        "a.toml again, after mid.toml"
    );
    assert_eq!(got.table()["plant"]["m1_kg"].as_float(), Some(2.0));
    let files: Vec<&str> = got.files().collect();
    assert_eq!(files.len(), 4, "{files:?}");
    // a value over a table and a table over a value replace
    put(&d, "v.toml", "x = 1\n[y]\nz = 1\n");
    let top = put(&d, "over.toml", "extends = [\"v.toml\"]\ny = 2\n[x]\nw = 3\n");
    assert_eq!(resolve(&top).expect("resolves").table(), table("y = 2\n[x]\nw = 3\n"));
}

#[test]
fn a_table_of_another_kind_replaces_one_of_the_same_kind_merges() {
    let d = scratch("kind");
    put(
        &d,
        "qrc.toml",
        "[controller]\nkind = \"qrc\"\nbehaviors_file = \"b.toml\"\n[controller.estimator]\nkind = \"pfi_kalman\"\nintegral_gain_k_i = 20.0\n",
    );
    let top = put(
        &d,
        "kalman.toml",
        "extends = [\"qrc.toml\"]\n[controller.estimator]\nkind = \"kalman\"\ndiscretization = \"zoh\"\n",
    );
    let got = resolve(&top).expect("resolves").table();
    assert_eq!(
        got["controller"],
        toml::Value::Table(table(
            "kind = \"qrc\"\nbehaviors_file = \"b.toml\"\n[estimator]\nkind = \"kalman\"\ndiscretization = \"zoh\"\n"
        ))
    );
    let top = put(
        &d,
        "pid.toml",
        "extends = [\"qrc.toml\"]\n[controller]\nkind = \"pid\"\nkp = 1.0\n",
    );
    assert_eq!(
        resolve(&top).expect("resolves").table()["controller"],
        toml::Value::Table(table("kind = \"pid\"\nkp = 1.0\n"))
    );
    // same kind, or no kind on one side: merged
    let top = put(
        &d,
        "same.toml",
        "extends = [\"qrc.toml\"]\n[controller]\nkind = \"qrc\"\nname = \"x\"\n",
    );
    let got = resolve(&top).expect("resolves").table();
    assert_eq!(got["controller"]["behaviors_file"].as_str(), Some("b.toml"));
    assert_eq!(
        got["controller"]["estimator"]["integral_gain_k_i"].as_float(),
        Some(20.0)
    );
    // the top level of a file is never replaced
    put(&d, "rules.toml", "kind = \"mamdani\"\n[a]\nb = 1\n");
    let top = put(&d, "sugeno.toml", "extends = [\"rules.toml\"]\nkind = \"sugeno\"\n");
    assert_eq!(
        resolve(&top).expect("resolves").table(),
        table("kind = \"sugeno\"\n[a]\nb = 1\n")
    );
}

#[test]
fn file_paths_in_a_base_stay_relative_to_the_base() {
    let d = scratch("paths");
    put(
        &d,
        "configs/controllers/qrc.toml",
        "[controller]\nspring_model_file = \"../qrc/spring.toml\"\nbehaviors_file = \"/abs/b.toml\"\nname = \"../not/a/path\"\n\
         [[controller.list]]\nrule_file = \"r.toml\"\n",
    );
    put(
        &d,
        "configs/controllers/deep/more.toml",
        "extends = [\"../qrc.toml\"]\n[x]\ny_file = \"z.toml\"\n",
    );
    let top = put(
        &d,
        "configs/exp.toml",
        "extends = [\"controllers/deep/more.toml\"]\n[own]\nmine_file = \"../stays.toml\"\n",
    );
    let resolved = resolve(&top).expect("resolves");
    let mut refs = resolved.file_refs();
    refs.sort();
    assert_eq!(
        refs,
        [
            "../stays.toml",
            "/abs/b.toml",
            "controllers/deep/z.toml",
            "controllers/r.toml",
            "qrc/spring.toml"
        ],
        "every *_file value, rebased, and nothing else"
    );
    let got = resolved.table();
    assert_eq!(got["controller"]["spring_model_file"].as_str(), Some("qrc/spring.toml"));
    assert_eq!(
        got["controller"]["behaviors_file"].as_str(),
        Some("/abs/b.toml"),
        "absolute: as is"
    );
    assert_eq!(
        got["controller"]["name"].as_str(),
        Some("../not/a/path"),
        "not a *_file key"
    );
    assert_eq!(
        got["controller"]["list"][0]["rule_file"].as_str(),
        Some("controllers/r.toml")
    );
    assert_eq!(got["x"]["y_file"].as_str(), Some("controllers/deep/z.toml"));
    assert_eq!(
        got["own"]["mine_file"].as_str(),
        Some("../stays.toml"),
        "the loaded file's own: as is"
    );
    // the same base seen from a file in another folder
    let other = put(
        &d,
        "configs/realtime/exp.toml",
        "extends = [\"../controllers/qrc.toml\"]\n",
    );
    let got = resolve(&other).expect("resolves").table();
    assert_eq!(
        got["controller"]["spring_model_file"].as_str(),
        Some("../qrc/spring.toml")
    );
}

#[test]
fn cycles_are_refused_naming_the_file_and_the_entry() {
    let d = scratch("cycle");
    let a = put(&d, "a.toml", "x = 1\nextends = [\"sub/b.toml\"]\n");
    put(&d, "sub/b.toml", "extends = [\"../a.toml\"]\n");
    let e = err(resolve(&a));
    let a_s = a.display().to_string();
    let b_s = d.join("sub/b.toml").display().to_string();
    assert_eq!(
        e,
        format!("{a_s}: extends[0] (line 2): {b_s}: extends[0] (line 1): a cycle: {a_s} -> {b_s} -> {a_s}")
    );
    let own = put(&d, "self.toml", "extends = [\"./self.toml\"]\n");
    let e = err(resolve(&own));
    assert!(
        e.ends_with(
            "a cycle: {s} -> {s}"
                .replace("{s}", &own.display().to_string())
                .as_str()
        ),
        "{e}"
    );
    // text given with a file name resolves relative to that name
    let e = err(resolve_str("extends = [\"a.toml\"]\n", &a_s));
    assert!(e.starts_with(&format!("{a_s}: extends[0] (line 1): a cycle: ")), "{e}");
}

#[test]
fn a_missing_or_invalid_base_is_named_by_its_extends_entry() {
    let d = scratch("missing");
    put(&d, "ok.toml", "x = 1\n");
    let top = put(&d, "top.toml", "# bases\nextends = [\"ok.toml\",\n  \"nope/x.toml\"]\n");
    let e = err(resolve(&top));
    let want = format!(
        "{}: extends[1] (line 3): cannot read {}: ",
        top.display(),
        d.join("nope/x.toml").display()
    );
    assert!(e.starts_with(&want), "{e}");
    // in a base: the chain of entries down to it
    let mid = put(&d, "mid.toml", "extends = [\"ok.toml\", \"gone.toml\"]\n");
    let top = put(&d, "top2.toml", "extends = [\"mid.toml\"]\n");
    let e = err(resolve(&top));
    assert!(
        e.starts_with(&format!(
            "{}: extends[0] (line 1): {}: extends[1] (line 1): cannot read ",
            top.display(),
            mid.display()
        )),
        "{e}"
    );
    // not an array, not a string
    let top = put(&d, "t3.toml", "extends = \"ok.toml\"\n");
    assert_eq!(
        err(resolve(&top)),
        format!(
            "{}: extends (line 1): expected an array of file names, got a string",
            top.display()
        )
    );
    let top = put(&d, "t4.toml", "extends = [\"ok.toml\", 3]\n");
    assert_eq!(
        err(resolve(&top)),
        format!(
            "{}: extends[1] (line 1): expected a file name (a string), got a integer",
            top.display()
        )
    );
    // a base that is not TOML: its own file and line, through the entry
    let bad = put(&d, "bad.toml", "a = 1\nb = = 2\n");
    let top = put(&d, "t5.toml", "extends = [\"bad.toml\"]\n");
    let e = err(resolve(&top));
    assert!(
        e.starts_with(&format!(
            "{}: extends[0] (line 1): {}: line 2: ",
            top.display(),
            bad.display()
        )),
        "{e}"
    );
    // a folder
    let top = put(&d, "t6.toml", "extends = [\"\"]\n");
    assert!(err(resolve(&top)).contains("extends[0] (line 1): cannot read "));
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Doc {
    run: Run,
    plant: Plant,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Run {
    seed: u64,
    #[serde(default)]
    name: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Plant {
    m1_kg: f64,
    m2_kg: f64,
    #[serde(default)]
    k_n_per_m: Option<f64>,
}

#[test]
fn an_error_names_the_loaded_file_the_field_and_the_file_and_line_that_wrote_it() {
    let d = scratch("naming");
    let base = put(
        &d,
        "bases/base.toml",
        "# the rig\n[run]\nseed = 1\n\n[plant]\nm1_kg = \"heavy\"\nm2_kg = 1.0\n",
    );
    let top = put(&d, "exp.toml", "extends = [\"bases/base.toml\"]\n[run]\nname = \"x\"\n");
    let (t, b) = (top.display().to_string(), base.display().to_string());
    let e = load_toml::<Doc>(&top).expect_err("a string mass").to_string();
    assert!(
        e.starts_with(&format!("{t}: plant.m1_kg (in {b} line 6): invalid type")),
        "{e}"
    );
    // written by the loaded file: its own line
    let top = put(
        &d,
        "exp2.toml",
        "extends = [\"bases/base.toml\"]\n\n[plant]\nm1_kg = 1.0\nm2_kg = -1\n[run]\nseed = -3\n",
    );
    let e = load_toml::<Doc>(&top).expect_err("a negative seed").to_string();
    assert!(
        e.starts_with(&format!("{}: run.seed (line 7): invalid value", top.display())),
        "{e}"
    );
    // unknown keys: where they are written
    let top = put(
        &d,
        "exp3.toml",
        "extends = [\"bases/base.toml\"]\n[plant]\nm1_kg = 1.0\nm3_kg = 1.0\n",
    );
    let e = load_toml::<Doc>(&top).expect_err("unknown").to_string();
    assert!(
        e.starts_with(&format!(
            "{}: plant.m3_kg (line 4): unknown field `m3_kg`",
            top.display()
        )),
        "{e}"
    );
    // a missing field of a table several files write: all of them
    put(
        &d,
        "bases/partial.toml",
        "[run]\nseed = 1\n[plant]\nm1_kg = 1.0\nk_n_per_m = 1.0\n",
    );
    let top = put(
        &d,
        "exp4.toml",
        "extends = [\"bases/partial.toml\"]\n[plant]\nm1_kg = 2.0\n",
    );
    let e = load_toml::<Doc>(&top).expect_err("no m2").to_string();
    let p = d.join("bases/partial.toml").display().to_string();
    assert_eq!(
        e,
        format!(
            "{}: plant (in {} line 2, {p} line 3): missing field `m2_kg`",
            top.display(),
            top.display()
        )
    );
    let top = put(&d, "exp4b.toml", "extends = [\"bases/partial.toml\"]\n");
    let e = load_toml::<Doc>(&top).expect_err("no m2").to_string();
    assert_eq!(
        e,
        format!("{}: plant (in {p} line 3): missing field `m2_kg`", top.display())
    );
    // the whole document: no list of every file
    let top = put(
        &d,
        "exp4c.toml",
        "extends = [\"bases/partial.toml\"]\n[plant]\nm2_kg = 1.0\n",
    );
    put(&d, "bases/no_run.toml", "[plant]\nm1_kg = 1.0\nm2_kg = 1.0\n");
    let top2 = put(&d, "exp4d.toml", "extends = [\"bases/no_run.toml\"]\n");
    load_toml::<Doc>(&top).expect("complete");
    let e = load_toml::<Doc>(&top2).expect_err("no run").to_string();
    assert_eq!(e, format!("{}: (top level): missing field `run`", top2.display()));
    // errors found after loading (validation) are located the same way
    let r = resolve(&put(
        &d,
        "exp5.toml",
        "extends = [\"bases/partial.toml\"]\n[run]\nname = \"x\"\n",
    ))
    .expect("resolves");
    assert_eq!(
        r.error("plant.m1_kg", "expected > 0").to_string(),
        format!("{}: plant.m1_kg (in {p} line 4): expected > 0", r.file())
    );
    assert_eq!(
        r.error("run.name", "too long").to_string(),
        format!("{}: run.name: too long", r.file())
    );
    assert_eq!(
        r.error("run.x[3].y", "odd").to_string(),
        format!("{}: run.x[3].y (in {} line 2, {p} line 1): odd", r.file(), r.file())
    );
    // a file without `extends` reads as it always did
    let e = parse_toml::<Doc>("[run]\nseed = 1\n[plant]\nm1_kg = 1\n", "plain.toml")
        .expect_err("no m2")
        .to_string();
    assert_eq!(e, "plain.toml: plant (line 3): missing field `m2_kg`");
    let plain = resolve_str("[plant]\nm1_kg = -1.0\n", "plain.toml").expect("parses");
    assert_eq!(
        plain.error("plant.m1_kg", "expected > 0").to_string(),
        "plain.toml: plant.m1_kg: expected > 0"
    );
}

#[test]
fn the_resolved_text_is_the_merged_document_whatever_the_split() {
    let d = scratch("text");
    put(
        &d,
        "a.toml",
        "# comment\n[run]\nseed = 1\nstep_s = 0.001\n[plant]\nm1_kg = 1.0\n",
    );
    let split = put(
        &d,
        "split.toml",
        "extends = [\"a.toml\"]\n[plant]\nm2_kg = 0.1\nq = [[1.0, -0.0], [1e-300, 0.3]]\n",
    );
    let whole = put(
        &d,
        "whole.toml",
        "[plant]\nq = [[1.0, -0.0], [1e-300, 0.3]]\nm2_kg = 0.1\nm1_kg = 1.0\n[run]\nstep_s = 0.001\nseed = 1\n",
    );
    let text = resolved_text(&split).expect("resolves");
    assert_eq!(text, resolved_text(&whole).expect("resolves"));
    assert!(!text.contains("extends") && !text.contains('#'), "{text}");
    // it parses back to the same values, bit for bit
    let back = table(&text);
    assert_eq!(back, resolve(&split).expect("resolves").table());
    let q = back["plant"]["q"][0][1].as_float().expect("a float");
    assert_eq!(q.to_bits(), (-0.0f64).to_bits());
    assert_eq!(back["plant"]["q"][1][0].as_float(), Some(1e-300));
}

#[test]
fn a_standalone_text_loads_the_same_from_another_folder() {
    let d = scratch("standalone");
    put(&d, "configs/qrc/rules.toml", "x = 1\n");
    put(
        &d,
        "configs/controllers/qrc.toml",
        "[controller]\nrules_file = \"../qrc/rules.toml\"\nabs_file = \"/abs/b.toml\"\n",
    );
    let top = put(
        &d,
        "configs/exp.toml",
        "extends = [\"controllers/qrc.toml\"]\n[run]\nname = \"n\"\n",
    );
    let text = standalone_text(&top).expect("resolves");
    let elsewhere = put(&d, "elsewhere/deep/copy.toml", &text);
    let got = resolve(&elsewhere).expect("the copy resolves").table();
    let rules = Path::new(got["controller"]["rules_file"].as_str().expect("a path"));
    assert!(rules.is_absolute(), "{}", rules.display());
    assert_eq!(
        std::fs::read_to_string(rules).expect("the rule file is found"),
        "x = 1\n"
    );
    assert_eq!(got["controller"]["abs_file"].as_str(), Some("/abs/b.toml"));
    assert_eq!(got["run"]["name"].as_str(), Some("n"));
}
