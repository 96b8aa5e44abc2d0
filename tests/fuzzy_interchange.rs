//! `testbench fuzzy` against tools this project did not write (issue 18, item 4), and QRC
//! runs on .fis/.fll rule bases (item 5).
//!
//! - pyfuzzylite 8.0.6 (venv target/pyenv-fuzzy) imports every committed `configs/qrc/*.fll`
//!   and evaluates it on a grid; it must agree with `testbench fuzzy eval`: Sugeno outputs and
//!   every rule's firing strength to 1e-12 (the same arithmetic in another order), Mamdani
//!   outputs to the centroid's resolution: pyfuzzylite integrates the centroid with the
//!   midpoint rule on the file's 1000 cells, this engine exactly, so they may differ by the
//!   midpoint rule's guaranteed error bound (`FuzzySystem::grid_centroid_error_bound`, per
//!   point, docs/fuzzy-engine.md); against this engine's own 1000-cell midpoint centroid
//!   they must agree to 1e-9. Files pyfuzzylite writes import back to the same evaluations.
//! - Debian's `fuzzylite` 6.0 command line imports every committed `.fis` (and `.fll`) and
//!   writes its evaluations of the grid as `.fld`: the same tolerances, with its resolution
//!   (100 cells when it reads a `.fis`, which has no resolution field). `.fis` files it writes
//!   import back to the same evaluations. Skipped with a message when `fuzzylite` is not
//!   installed (CI installs it: .ci/run).
//! - A run of every QRC experiment with its rule bases named as `.fis` or `.fll` equals the
//!   run with the TOML originals bit for bit (the in-process closed loop and `testbench
//!   simulate`'s time series).

#[path = "support/python.rs"]
mod python;

use std::path::{Path, PathBuf};
use std::process::Command;

use controller_rt::fuzzy::exchange::{self, ImportOptions};
use controller_rt::fuzzy::{FuzzySystem, FuzzySystemConfig, InferenceKind};
use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn testbench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn exports(ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("configs/qrc"))
        .expect("configs/qrc")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    assert_eq!(files.len(), 5, "{files:?}");
    files
}

fn scratch(name: &str) -> PathBuf {
    let dir = python::target_dir()
        .join("tmp")
        .join(format!("fuzzy_interchange_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The points `testbench fuzzy eval --grid` evaluates: 11 per input with a universe (101 for
/// one or two inputs), crisp inputs over [-2, 2]. Returns the JSON document.
fn eval_grid(path: &Path, extra: &[&str]) -> Value {
    let config = exchange::load(
        path,
        &ImportOptions {
            default_output: Some(0.0),
        },
    )
    .expect("loads")
    .config;
    let n = if config.inputs.len() <= 2 { "101" } else { "9" };
    let mut cmd = testbench();
    cmd.args(["fuzzy", "eval"])
        .arg(path)
        .args(["--grid", n, "--json"])
        .args(extra);
    for input in config.inputs.iter().filter(|x| x.universe.is_none()) {
        cmd.arg("--range").arg(format!("{}=-2:2", input.name));
    }
    serde_json::from_str(&run(&mut cmd)).expect("eval --json")
}

fn points(doc: &Value) -> Vec<(Vec<f64>, f64, Vec<f64>)> {
    let f = |v: &Value| v.as_f64().expect("a number");
    doc["points"]
        .as_array()
        .expect("points")
        .iter()
        .map(|p| {
            (
                p["inputs"].as_array().expect("inputs").iter().map(f).collect(),
                f(&p["output"]),
                p["firing"].as_array().expect("firing").iter().map(f).collect(),
            )
        })
        .collect()
}

/// The same rule base with a midpoint-grid centroid of `cells` cells (the tools' rule).
fn gridded(config: &FuzzySystemConfig, cells: usize) -> FuzzySystem {
    let mut c = config.clone();
    if c.kind == InferenceKind::Mamdani {
        c.centroid_grid_intervals = Some(cells);
    }
    FuzzySystem::from_config(&c, "").expect("compiles")
}

/// Compares another tool's outputs (and firing strengths, if it gives them) with this
/// engine's evaluation of `config` at `doc`'s points; `cells` is the tool's centroid
/// resolution. Returns the largest difference to the exact output.
fn compare(
    what: &str,
    config: &FuzzySystemConfig,
    doc: &Value,
    outputs: &[f64],
    firing: Option<&[Vec<f64>]>,
    cells: usize,
) -> f64 {
    let pts = points(doc);
    assert_eq!(outputs.len(), pts.len(), "{what}: one output per point");
    let grid = gridded(config, cells);
    let mut scratch = vec![0.0; grid.rule_count()];
    let mut worst: f64 = 0.0;
    for (k, (x, ours, our_firing)) in pts.iter().enumerate() {
        let theirs = outputs[k];
        if theirs.is_nan() {
            // the tool's `default: nan` where no rule fires (the import was given a default)
            assert!(
                our_firing.iter().all(|w| *w == 0.0),
                "{what} at {x:?}: NaN from the tool, but rules fired here"
            );
            continue;
        }
        let d = (theirs - ours).abs();
        worst = worst.max(d);
        if config.kind == InferenceKind::Sugeno {
            assert!(
                d <= 1e-12 * (1.0 + ours.abs()),
                "{what} at {x:?}: tool {theirs}, testbench {ours}"
            );
        } else {
            let ours_grid = grid.evaluate(x, &mut scratch);
            assert!(
                (theirs - ours_grid).abs() <= 1e-9,
                "{what} at {x:?}: tool {theirs}, testbench with the same {cells}-cell grid {ours_grid}"
            );
            let bound = grid.grid_centroid_error_bound(x).expect("a grid bound");
            assert!(
                d <= bound + 1e-9,
                "{what} at {x:?}: tool {theirs}, testbench exact {ours}: {d} > bound {bound}"
            );
        }
        if let Some(f) = firing {
            for (r, w) in our_firing.iter().enumerate() {
                assert!(
                    (f[r][k] - w).abs() <= 1e-12,
                    "{what} rule {} at {x:?}: {} vs {w}",
                    r + 1,
                    f[r][k]
                );
            }
        }
    }
    worst
}

fn pyfuzzylite(args: &[&std::ffi::OsStr]) {
    let py = python::python_with("pyenv-fuzzy", python::FUZZY_REQUIREMENTS);
    let script = repo().join("tests/support/pyfuzzylite_check.py");
    run(Command::new(py).arg(script).args(args));
}

fn pyfuzzylite_eval(fll: &Path, grid_json: &Path, out: &Path) -> (Vec<f64>, Vec<Vec<f64>>) {
    pyfuzzylite(&["eval".as_ref(), fll.as_os_str(), grid_json.as_os_str(), out.as_os_str()]);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(out).expect("pyfuzzylite output")).expect("json");
    let nums = |a: &Value| {
        a.as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().unwrap_or(f64::NAN))
            .collect()
    };
    let firing = v["firing"].as_array().expect("firing").iter().map(nums).collect();
    (nums(&v["outputs"]), firing)
}

#[test]
fn pyfuzzylite_imports_every_exported_fll_and_agrees_with_eval_on_a_grid() {
    let dir = scratch("pyfuzzylite");
    for fll in exports("fll") {
        let stem = fll.file_stem().expect("stem").to_string_lossy().to_string();
        let config = exchange::load(&fll, &ImportOptions::default()).expect("imports").config;
        let doc = eval_grid(&fll, &[]);
        let grid_json = dir.join(format!("{stem}.grid.json"));
        std::fs::write(&grid_json, doc.to_string()).expect("grid");
        let (outputs, firing) = pyfuzzylite_eval(&fll, &grid_json, &dir.join(format!("{stem}.py.json")));
        let worst = compare(
            &format!("pyfuzzylite {stem}.fll"),
            &config,
            &doc,
            &outputs,
            Some(&firing),
            1000,
        );
        println!(
            "pyfuzzylite {stem}.fll: {} points, max |pyfuzzylite - testbench| = {worst:.3e}",
            outputs.len()
        );

        // pyfuzzylite's own .fll of it imports back to the same evaluations as pyfuzzylite's
        let written = dir.join(format!("{stem}.pyfuzzylite.fll"));
        pyfuzzylite(&["write".as_ref(), fll.as_os_str(), written.as_os_str()]);
        let back = exchange::load(&written, &ImportOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
            .config;
        let doc_back = eval_grid(&written, &[]);
        let back_outputs: Vec<f64> = points(&doc_back).iter().map(|p| p.1).collect();
        for (k, (a, b)) in back_outputs.iter().zip(&outputs).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "{stem}: pyfuzzylite-written file at point {k}: testbench {a}, pyfuzzylite {b}"
            );
        }
        assert_eq!(back.rules, config.rules, "{stem}: the same rules");
    }
}

/// The `fuzzylite` binary on PATH; `None` (the test then skips, saying so) unless
/// `FUZZYLITE_REQUIRED` is set, as in CI, where a missing binary fails the test.
fn fuzzylite_cli() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|path| {
        std::env::split_paths(&path)
            .map(|d| d.join("fuzzylite"))
            .find(|p| p.is_file())
    });
    assert!(
        found.is_some() || std::env::var_os("FUZZYLITE_REQUIRED").is_none(),
        "FUZZYLITE_REQUIRED is set but no `fuzzylite` is on PATH (apt-get install fuzzylite)"
    );
    found
}

/// `fuzzylite -i FILE -of fld -d grid.fld`: its outputs at `doc`'s points.
fn fuzzylite_eval(cli: &Path, file: &Path, doc: &Value, dir: &Path) -> Vec<f64> {
    let names: Vec<&str> = doc["inputs"]
        .as_array()
        .expect("inputs")
        .iter()
        .map(|v| v.as_str().expect("name"))
        .collect();
    let mut fld = names.join(" ");
    fld.push('\n');
    for (x, _, _) in points(doc) {
        let row: Vec<String> = x.iter().map(|v| format!("{v:.17e}")).collect();
        fld.push_str(&row.join(" "));
        fld.push('\n');
    }
    let input = dir.join("grid.fld");
    let output = dir.join("out.fld");
    std::fs::write(&input, fld).expect("fld");
    let format = file.extension().expect("extension").to_string_lossy().to_string();
    run(Command::new(cli)
        .arg("-i")
        .arg(file)
        .args(["-if", &format, "-of", "fld", "-d"])
        .arg(&input)
        .arg("-o")
        .arg(&output)
        .args(["-dheader", "false", "-dinputs", "false", "-decimals", "15"]));
    std::fs::read_to_string(&output)
        .expect("fld output")
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .last()
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        })
        .collect()
}

#[test]
fn the_fuzzylite_cli_imports_every_exported_fis_and_agrees_with_eval_on_a_grid() {
    let Some(cli) = fuzzylite_cli() else {
        println!(
            "SKIPPED: the `fuzzylite` command line (Debian package fuzzylite 6.0) is not installed; \
             `apt-get install fuzzylite` to run this cross-check (CI does: .ci/run)"
        );
        return;
    };
    let dir = scratch("fuzzylite");
    for file in exports("fis").into_iter().chain(exports("fll")) {
        let name = file.file_name().expect("name").to_string_lossy().to_string();
        let config = exchange::load(&file, &ImportOptions::default())
            .expect("imports")
            .config;
        let doc = eval_grid(&file, &[]);
        let outputs = fuzzylite_eval(&cli, &file, &doc, &dir);
        // fuzzylite reads a .fis centroid at its default 100 cells, an .fll one at the file's 1000
        let cells = if name.ends_with(".fis") { 100 } else { 1000 };
        let worst = compare(&format!("fuzzylite {name}"), &config, &doc, &outputs, None, cells);
        println!(
            "fuzzylite {name}: {} points, max |fuzzylite - testbench| = {worst:.3e}",
            outputs.len()
        );
        if name.ends_with(".fll") {
            continue;
        }
        // the .fis fuzzylite writes imports back to the same evaluations
        let written = dir.join(format!("fuzzylite_{name}"));
        run(Command::new(&cli)
            .arg("-i")
            .arg(&file)
            .args(["-if", "fis", "-of", "fis", "-decimals", "12", "-o"])
            .arg(&written));
        let doc_back = eval_grid(&written, &["--default-output", "0"]);
        for ((x, a, fa), (_, b, fb)) in points(&doc_back).iter().zip(points(&doc)) {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "{name} written by fuzzylite at {x:?}: {a} vs {b}"
            );
            assert_eq!(fa.len(), fb.len());
        }
    }
}

#[test]
fn a_fuzzylite_written_fis_is_a_foreign_file_that_imports_with_notes() {
    let Some(cli) = fuzzylite_cli() else {
        println!("SKIPPED: the `fuzzylite` command line is not installed (apt-get install fuzzylite)");
        return;
    };
    let dir = scratch("foreign");
    // fuzzylite's built-in Mamdani example, written as .fis by fuzzylite itself
    let fis = dir.join("fuzzylite_example.fis");
    run(Command::new(&cli).args(["-example", "m", "-of", "fis", "-o"]).arg(&fis));
    let out = testbench()
        .args(["fuzzy", "import"])
        .arg(&fis)
        .output()
        .expect("import");
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("import of fuzzylite's example:\n{stderr}");
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("note:"), "the decisions are told: {stderr}");
}

// ---------------------------------------------------------------- QRC runs on .fis / .fll

fn qrc_experiments() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("configs"))
        .expect("configs")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "toml")
                && p.file_name().is_some_and(|n| n.to_string_lossy().contains("qrc"))
        })
        .collect();
    files.sort();
    assert!(files.len() >= 17, "{files:?}");
    files
}

/// `experiment` with its two rule bases named as `.ext` files (absolute paths), written into
/// `dir`.
fn with_rule_bases(experiment: &Path, ext: &str, dir: &Path) -> PathBuf {
    let resolved = config_file::resolved_text(experiment).expect("resolves");
    let doc: toml::Table = toml::from_str(&resolved).expect("toml");
    let controller = doc["controller"].as_table().expect("[controller]");
    let qrc = repo().join("configs/qrc");
    let mut text = format!("extends = [{:?}]\n\n[controller]\n", experiment.display().to_string());
    for key in ["spring_model_file", "behaviors_file"] {
        let file = Path::new(controller[key].as_str().expect("a path"));
        let stem = file.file_stem().expect("stem").to_string_lossy().to_string();
        text.push_str(&format!(
            "{key} = {:?}\n",
            qrc.join(format!("{stem}.{ext}")).display().to_string()
        ));
    }
    let name = experiment.file_stem().expect("stem").to_string_lossy().to_string();
    let path = dir.join(format!("{name}_{ext}.toml"));
    std::fs::write(&path, text).expect("config");
    path
}

fn samples(path: &Path) -> (String, String) {
    let config = hil_runtime::run_config::RunConfig::load(path).unwrap_or_else(|e| panic!("{e}"));
    let mut out = String::new();
    let outcome = hil_runtime::closed_loop::ClosedLoop::new(&config)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .run(|s| out.push_str(&format!("{s:?}\n")));
    (out, format!("{outcome:?}"))
}

#[test]
fn qrc_runs_on_fis_and_fll_rule_bases_equal_the_toml_runs_bit_for_bit() {
    let dir = scratch("qrc");
    for experiment in qrc_experiments() {
        let (original, original_outcome) = samples(&experiment);
        for ext in ["fis", "fll"] {
            let config = with_rule_bases(&experiment, ext, &dir);
            let (run, outcome) = samples(&config);
            assert!(
                run == original,
                "{} with .{ext} rule bases: the samples differ",
                experiment.display()
            );
            assert_eq!(outcome, original_outcome, "{} with .{ext}", experiment.display());
        }
    }
    // and through `testbench simulate --out`: the same timeseries.csv, byte for byte
    let experiment = repo().join("configs/scenario1_qrc_b_pfi.toml");
    let simulate = |config: &Path, out: &Path| {
        run(testbench().arg("simulate").arg(config).arg("--out").arg(out));
        std::fs::read(out.join("timeseries.csv")).expect("timeseries.csv")
    };
    let original = simulate(&experiment, &dir.join("sim_toml"));
    for ext in ["fis", "fll"] {
        let config = with_rule_bases(&experiment, ext, &dir);
        assert!(
            simulate(&config, &dir.join(format!("sim_{ext}"))) == original,
            "simulate with .{ext} rule bases"
        );
    }
}

// ---------------------------------------------------------------- the CLI

#[test]
fn the_cli_exports_imports_and_evaluates_and_refuses_in_one_line() {
    let dir = scratch("cli");
    // export then import through the CLI gives the canonical config back
    let spring = repo().join("configs/qrc/spring_model.toml");
    let fis = dir.join("spring.fis");
    run(testbench()
        .args(["fuzzy", "export"])
        .arg(&spring)
        .args(["--format", "fis", "--out"])
        .arg(&fis));
    let toml_back = dir.join("spring.toml");
    run(testbench()
        .args(["fuzzy", "import"])
        .arg(&fis)
        .arg("--out")
        .arg(&toml_back));
    let original = FuzzySystemConfig::load(&spring).expect("loads");
    let back = FuzzySystemConfig::load(&toml_back).expect("the imported TOML loads");
    assert_eq!(back, exchange::canonical(&original));

    // one point, with every rule's firing strength
    let doc: Value = serde_json::from_str(&run(testbench().args(["fuzzy", "eval"]).arg(&fis).args([
        "--input",
        "spring_length_estimate=0.1",
        "--input",
        "delta_spring_length_estimate=-0.3",
        "--json",
    ])))
    .expect("json");
    let point = &doc["points"][0];
    let system = FuzzySystem::from_config(&original, "").expect("compiles");
    let mut firing = vec![0.0; system.rule_count()];
    let y = system.evaluate(&[0.1, -0.3], &mut firing);
    assert_eq!(point["output"].as_f64(), Some(y));
    assert_eq!(point["status"], "fired");
    assert_eq!(point["firing"].as_array().expect("firing").len(), 17);
    assert_eq!(doc["rules"][7]["name"], "r08_zero_and_sm_neg");

    // errors: one line, non-zero exit
    for (args, expected) in [
        (
            vec!["fuzzy", "import", "tests/fixtures/fuzzy/tipper.fis"],
            "line 38: rule 1: connection 2 (OR) is not supported",
        ),
        (
            vec![
                "fuzzy",
                "eval",
                "configs/qrc/spring_model.fis",
                "--input",
                "spring_length_estimate=0.1",
            ],
            "missing: delta_spring_length_estimate",
        ),
        (
            vec!["fuzzy", "eval", "configs/qrc/behaviors_stability.fll", "--grid", "3"],
            "input `position_error` has no universe",
        ),
        (
            vec![
                "fuzzy",
                "eval",
                "configs/qrc/spring_model.fll",
                "--input",
                "nope=1",
                "--grid",
                "2",
            ],
            "unknown input `nope`",
        ),
    ] {
        let out = testbench().current_dir(repo()).args(&args).output().expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: one line: {stderr}");
    }
    // the long help teaches with examples
    let help = run(testbench().args(["fuzzy", "eval", "--help"]));
    assert!(
        help.contains("Examples:") && help.contains("--grid 11 --json"),
        "{help}"
    );
}

#[test]
fn pyfuzzylite_examples_the_engine_can_compute_import_and_evaluate_like_pyfuzzylite() {
    // foreign .fll files: the examples shipped with pyfuzzylite 8.0.6 (many from MATLAB's and
    // Octave's toolboxes); those with elements the engine lacks are refused by name
    let py = python::python_with("pyenv-fuzzy", python::FUZZY_REQUIREMENTS);
    let dir = run(Command::new(py).args([
        "-c",
        "import fuzzylite, os; print(os.path.join(os.path.dirname(fuzzylite.__file__), 'examples'))",
    ]));
    let mut files = Vec::new();
    let mut stack = vec![PathBuf::from(dir.trim())];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("examples").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "fll") {
                files.push(p);
            }
        }
    }
    files.sort();
    let scratch = scratch("examples");
    let options = ImportOptions {
        default_output: Some(0.0),
    };
    let (mut imported, mut refused) = (0, 0);
    for file in &files {
        let name = file.file_name().expect("name").to_string_lossy().to_string();
        let config = match exchange::load(file, &options) {
            Ok(i) => i.config,
            Err(e) => {
                let e = e.to_string();
                assert!(!e.contains('\n') && e.contains(": line "), "{e}");
                refused += 1;
                continue;
            }
        };
        if config.inputs.len() > 4 {
            continue;
        }
        imported += 1;
        let doc = eval_grid(file, &["--default-output", "0"]);
        let grid_json = scratch.join(format!("{name}.grid.json"));
        std::fs::write(&grid_json, doc.to_string()).expect("grid");
        let (outputs, firing) = pyfuzzylite_eval(file, &grid_json, &scratch.join(format!("{name}.py.json")));
        let cells = config.centroid_grid_intervals.unwrap_or(1000);
        let worst = compare(
            &format!("pyfuzzylite example {name}"),
            &config,
            &doc,
            &outputs,
            Some(&firing),
            cells,
        );
        println!(
            "{name}: {} points, max |pyfuzzylite - testbench| = {worst:.3e}",
            outputs.len()
        );
    }
    println!("{imported} pyfuzzylite examples imported and agree, {refused} refused by name");
    assert!(imported >= 15, "{imported} imported");
}
