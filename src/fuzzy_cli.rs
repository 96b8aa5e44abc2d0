//! `testbench fuzzy`: rule bases as MATLAB `.fis` and fuzzylite `.fll` files (export,
//! import) and their evaluation, for comparing with the tools fuzzy-control engineers use.
//! The engine side is `controller_rt::fuzzy::{exchange, fis, fll}`; docs/fuzzy-engine.md,
//! "Interchange", has the mapping table.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use controller_rt::fuzzy::exchange::{self, Format, ImportOptions};
use controller_rt::fuzzy::{EvaluationStatus, FuzzySystem, FuzzySystemConfig};

/// The largest number of points `eval --grid` evaluates.
const MAX_GRID_POINTS: usize = 20_000_000;

#[derive(clap::Subcommand)]
pub enum FuzzyCommand {
    /// Write a rule base as a MATLAB .fis or fuzzylite .fll file.
    ///
    /// Every element of the engine is written: Mamdani and Sugeno, triangle, trapezoid,
    /// shoulders (trapezoids with infinite feet), Gaussian, generalized bell (the paper's
    /// tinyBell is MATLAB's gbellmf and fuzzylite's Bell exactly), min/product AND, min
    /// implication, max aggregation, centroid, weighted average/sum, rule weights. What the
    /// format has no field for (the output when no rule fires in .fis, an exact centroid,
    /// units) goes into `testbench:` comment lines that other tools skip and `import` reads
    /// back, so that export then import gives the same rule base. What a format cannot hold
    /// is refused in one line naming the element.
    ///
    /// Examples:
    ///
    ///   testbench fuzzy export configs/qrc/spring_model.toml --format fis --out spring_model.fis
    ///
    ///   testbench fuzzy export configs/qrc/behaviors_b.toml --format fll     # to stdout
    ///
    ///   # regenerate the committed exports beside every QRC rule base
    ///   for f in configs/qrc/*.toml; do for x in fis fll; do
    ///     testbench fuzzy export "$f" --format $x --out "${f%.toml}.$x"; done; done
    #[command(verbatim_doc_comment)]
    Export {
        /// The rule base: the engine's TOML (or a .fis/.fll file, to convert between them).
        rulebase: PathBuf,
        /// fis (MATLAB Fuzzy Logic Toolbox, Octave, fuzzylite) or fll (fuzzylite, pyfuzzylite).
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Read a MATLAB .fis or fuzzylite .fll file into the engine's TOML rule base.
    ///
    /// The file must compile: a rule naming a missing term, an unknown membership function,
    /// a NaN in a range or a truncated file is a one-line error with the line number. What
    /// the engine cannot compute (OR rules, NOT and hedges, sigmoids and other MF types,
    /// bisector or mean-of-maximum defuzzification, product implication, several outputs) is
    /// refused by name, never changed. What the file leaves to the tool that reads it (the
    /// output when no rule fires, the centroid) is decided as documented and printed as a
    /// `note:` line on stderr.
    ///
    /// Examples:
    ///
    ///   testbench fuzzy import tipper.fis --out tipper.toml
    ///
    ///   testbench fuzzy import obstacle_avoidance.fll --default-output 0 --out obstacle.toml
    #[command(verbatim_doc_comment)]
    Import {
        /// A .fis or .fll file (a .toml is read and checked too).
        file: PathBuf,
        /// The TOML rule base to write (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The output when no rule fires, for files that give none or NaN (fuzzylite's
        /// `default: nan`); overrides the file's.
        #[arg(long, value_name = "VALUE")]
        default_output: Option<f64>,
    },
    /// Evaluate a rule base (.toml, .fis or .fll) at one point or on a grid.
    ///
    /// Prints the output and every rule's firing strength (AND of its antecedents times
    /// its weight), with --json as one JSON document, so that other tools' numbers can be
    /// compared with the engine's. Inputs with terms are clamped to their universe, as in
    /// the controller. Numbers are printed in Rust's shortest round-trip form.
    ///
    /// With --grid N every input not fixed by --input takes N evenly spaced values over its
    /// universe (or --range NAME=LO:HI; crisp inputs need one of the two), the first input
    /// varying slowest; the text form is CSV: the inputs, the output, then the firing
    /// strengths.
    ///
    /// Examples:
    ///
    ///   testbench fuzzy eval configs/qrc/spring_model.toml --input spring_length_estimate=0.1 \
    ///     --input delta_spring_length_estimate=-0.3
    ///
    ///   testbench fuzzy eval configs/qrc/spring_model.fll --grid 11 --json > grid.json
    ///
    ///   testbench fuzzy eval configs/qrc/behaviors_b.fis --grid 5 --input velocity=0 \
    ///     --range position_error=-1:1
    #[command(verbatim_doc_comment)]
    Eval {
        /// The rule base (.toml, .fis or .fll).
        rulebase: PathBuf,
        /// NAME=VALUE of an input (repeatable).
        #[arg(long = "input", value_name = "NAME=VALUE")]
        inputs: Vec<String>,
        /// Evaluate on a grid of N points per input that --input does not fix.
        #[arg(long, value_name = "N")]
        grid: Option<usize>,
        /// NAME=LO:HI, the grid range of an input (default: its universe; repeatable).
        #[arg(long = "range", value_name = "NAME=LO:HI")]
        ranges: Vec<String>,
        /// One JSON document instead of text.
        #[arg(long)]
        json: bool,
        /// For .fis/.fll files without a finite output for when no rule fires.
        #[arg(long, value_name = "VALUE")]
        default_output: Option<f64>,
    },
}

/// `--format`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ExportFormat {
    /// MATLAB Fuzzy Logic Toolbox .fis.
    Fis,
    /// FuzzyLite Language .fll.
    Fll,
}

/// Runs one `testbench fuzzy` command.
pub fn run(command: FuzzyCommand) -> anyhow::Result<()> {
    match command {
        FuzzyCommand::Export { rulebase, format, out } => {
            let config = load(&rulebase, &ImportOptions::default())?;
            let format = match format {
                ExportFormat::Fis => Format::Fis,
                ExportFormat::Fll => Format::Fll,
            };
            let text = exchange::export(&config, format)
                .map_err(|e| anyhow::anyhow!("{}: {}: {}", rulebase.display(), e.field, e.message))?;
            write_out(out.as_deref(), &text)
        }
        FuzzyCommand::Import {
            file,
            out,
            default_output,
        } => {
            let config = load(&file, &ImportOptions { default_output })?;
            let text = to_toml(&config, &file)?;
            write_out(out.as_deref(), &text)
        }
        FuzzyCommand::Eval {
            rulebase,
            inputs,
            grid,
            ranges,
            json,
            default_output,
        } => {
            let config = load(&rulebase, &ImportOptions { default_output })?;
            let system = FuzzySystem::from_config(&config, "")
                .map_err(|e| anyhow::anyhow!("{}: {}: {}", rulebase.display(), e.field, e.message))?;
            match eval(&system, &rulebase, &inputs, grid, &ranges, json) {
                // `testbench fuzzy eval ... | head`: the reader stopped, not an error
                Err(e)
                    if e.downcast_ref::<std::io::Error>()
                        .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) =>
                {
                    Ok(())
                }
                other => other,
            }
        }
    }
}

/// Loads a rule base of any format, printing the importer's notes.
fn load(path: &Path, options: &ImportOptions) -> anyhow::Result<FuzzySystemConfig> {
    let imported = exchange::load(path, options)?;
    for note in &imported.notes {
        eprintln!("note: {}: {note}", path.display());
    }
    Ok(imported.config)
}

fn write_out(out: Option<&Path>, text: &str) -> anyhow::Result<()> {
    match out {
        Some(path) => std::fs::write(path, text).with_context(|| format!("writing {}", path.display())),
        None => {
            std::io::stdout().write_all(text.as_bytes())?;
            Ok(())
        }
    }
}

/// The engine's TOML for an imported rule base, headed by where it came from.
pub fn to_toml(config: &FuzzySystemConfig, source: &Path) -> anyhow::Result<String> {
    let body = toml::to_string_pretty(config).context("writing TOML")?;
    let name = source
        .file_name()
        .map_or_else(|| source.display().to_string(), |n| n.to_string_lossy().into_owned());
    Ok(format!(
        "# Imported by `testbench fuzzy import` from {name}; schema: docs/fuzzy-engine.md.\n{body}"
    ))
}

fn parse_pair<'a>(text: &'a str, what: &str) -> anyhow::Result<(&'a str, &'a str)> {
    text.split_once('=')
        .map(|(n, v)| (n.trim(), v.trim()))
        .with_context(|| format!("expected {what}, found `{text}`"))
}

fn number(text: &str, what: &str) -> anyhow::Result<f64> {
    match text.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => bail!("{what}: expected a finite number, found `{text}`"),
    }
}

/// One evaluation as printed.
#[derive(serde::Serialize)]
struct Point {
    inputs: Vec<f64>,
    output: f64,
    status: &'static str,
    firing: Vec<f64>,
}

fn status_name(s: EvaluationStatus) -> &'static str {
    match s {
        EvaluationStatus::Fired => "fired",
        EvaluationStatus::NoRuleFired => "no_rule_fired",
        EvaluationStatus::NonFiniteInput => "non_finite_input",
        EvaluationStatus::LengthMismatch => "length_mismatch",
    }
}

#[derive(serde::Serialize)]
struct RuleInfo<'a> {
    name: &'a str,
    text: &'a str,
    weight: f64,
}

fn eval(
    system: &FuzzySystem,
    path: &Path,
    inputs: &[String],
    grid: Option<usize>,
    ranges: &[String],
    json: bool,
) -> anyhow::Result<()> {
    let n = system.input_count();
    let names: Vec<&str> = (0..n).map(|i| system.input_name(i)).collect();
    let index = |name: &str| {
        system
            .input_index(name)
            .with_context(|| format!("unknown input `{name}` (inputs: {})", names.join(", ")))
    };
    let mut fixed: Vec<Option<f64>> = vec![None; n];
    for text in inputs {
        let (name, value) = parse_pair(text, "--input NAME=VALUE")?;
        fixed[index(name)?] = Some(number(value, &format!("--input {name}"))?);
    }
    let mut range: Vec<Option<(f64, f64)>> = (0..n).map(|i| system.input_universe(i)).collect();
    for text in ranges {
        let (name, value) = parse_pair(text, "--range NAME=LO:HI")?;
        let (lo, hi) = value
            .split_once(':')
            .with_context(|| format!("--range {name}: expected LO:HI, found `{value}`"))?;
        let (lo, hi) = (number(lo, "--range LO")?, number(hi, "--range HI")?);
        if lo > hi {
            bail!("--range {name}: expected LO <= HI, found {lo}:{hi}");
        }
        range[index(name)?] = Some((lo, hi));
    }
    let axes: Vec<Vec<f64>> = match grid {
        None => {
            let missing: Vec<&str> = (0..n).filter(|&i| fixed[i].is_none()).map(|i| names[i]).collect();
            if !missing.is_empty() {
                bail!(
                    "give every input with --input NAME=VALUE (missing: {}), or use --grid N",
                    missing.join(", ")
                );
            }
            fixed.iter().map(|v| vec![v.unwrap_or_default()]).collect()
        }
        Some(points) => {
            if points == 0 {
                bail!("--grid: expected N >= 1");
            }
            let mut axes = Vec::with_capacity(n);
            for i in 0..n {
                axes.push(match (fixed[i], range[i]) {
                    (Some(v), _) => vec![v],
                    (None, Some((lo, hi))) => linspace(lo, hi, points),
                    (None, None) => bail!(
                        "input `{}` has no universe (a crisp input): fix it with --input {0}=VALUE or give --range {0}=LO:HI",
                        names[i]
                    ),
                });
            }
            let total = axes.iter().try_fold(1usize, |acc, a| acc.checked_mul(a.len()));
            match total {
                Some(t) if t <= MAX_GRID_POINTS => {}
                _ => bail!(
                    "--grid {points}: more than {MAX_GRID_POINTS} points; use a smaller N or fix inputs with --input"
                ),
            }
            axes
        }
    };

    let mut firing = vec![0.0; system.rule_count()];
    let mut x = vec![0.0; n];
    let mut counter = vec![0usize; n];
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let rules: Vec<RuleInfo> = (0..system.rule_count())
        .map(|r| RuleInfo {
            name: system.rule_name(r),
            text: system.rule_text(r),
            weight: system.rule_weight(r),
        })
        .collect();
    let mut points = Vec::new();
    let single = grid.is_none();
    if !json && !single {
        let mut header: Vec<&str> = names.clone();
        header.push(system.output_name());
        header.extend(rules.iter().map(|r| r.name));
        writeln!(out, "{}", header.join(","))?;
    }
    loop {
        for i in 0..n {
            x[i] = axes[i][counter[i]];
        }
        let e = system.evaluate_with_status(&x, &mut firing);
        if json {
            points.push(Point {
                inputs: x.clone(),
                output: e.output,
                status: status_name(e.status),
                firing: firing.clone(),
            });
        } else if single {
            writeln!(
                out,
                "{} = {} ({})",
                system.output_name(),
                e.output,
                status_name(e.status)
            )?;
            writeln!(out, "rule firing strengths:")?;
            let width = rules.iter().map(|r| r.name.len()).max().unwrap_or(0);
            for (r, w) in rules.iter().zip(&firing) {
                writeln!(out, "  {:width$}  {w}  {}", r.name, r.text)?;
            }
        } else {
            let mut row: Vec<String> = x.iter().map(|v| v.to_string()).collect();
            row.push(e.output.to_string());
            row.extend(firing.iter().map(|w| w.to_string()));
            writeln!(out, "{}", row.join(","))?;
        }
        // next grid point, the last input fastest
        let mut i = n;
        loop {
            if i == 0 {
                break;
            }
            i -= 1;
            counter[i] += 1;
            if counter[i] < axes[i].len() {
                break;
            }
            counter[i] = 0;
            if i == 0 {
                i = usize::MAX;
                break;
            }
        }
        if i == usize::MAX || n == 0 {
            break;
        }
    }
    if json {
        #[derive(serde::Serialize)]
        struct Doc<'a> {
            rule_base: String,
            inputs: Vec<&'a str>,
            output: &'a str,
            rules: Vec<RuleInfo<'a>>,
            points: Vec<Point>,
        }
        let doc = Doc {
            rule_base: path.display().to_string(),
            inputs: names,
            output: system.output_name(),
            rules,
            points,
        };
        serde_json::to_writer(&mut out, &doc)?;
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}

/// `n` evenly spaced values from `lo` to `hi` (both included; `lo` alone for n = 1).
fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![lo];
    }
    (0..n)
        .map(|k| {
            if k == n - 1 {
                hi
            } else {
                lo + (hi - lo) * (k as f64) / ((n - 1) as f64)
            }
        })
        .collect()
}
