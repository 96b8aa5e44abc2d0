//! Evaluates a fuzzy-system config on input rows read from stdin; used by
//! `scripts/bench-fuzzy.sh` to compare the engine with pyfuzzylite.
//!
//! ```sh
//! printf '0.0,0.5\n0.1,-0.2\n' | cargo run -p controller-rt --example fuzzy_eval -- configs/qrc/spring_model.toml
//! ```
//!
//! Each input line holds the inputs in config order, separated by commas or spaces (lines
//! starting with `#` are skipped). Each output line is `output,status,firing_1,...,firing_n`
//! with the output printed to 17 significant digits.

use std::io::{BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

use controller_rt::fuzzy::FuzzySystem;

fn main() -> ExitCode {
    let Some(config) = std::env::args().nth(1) else {
        eprintln!("usage: fuzzy_eval CONFIG.toml < inputs.csv > outputs.csv");
        return ExitCode::from(2);
    };
    let system = match FuzzySystem::load(Path::new(&config)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let mut firing = vec![0.0; system.rule_count()];
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("stdin line {}: {e}", n + 1);
                return ExitCode::from(2);
            }
        };
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let values: Result<Vec<f64>, _> = line
            .split([',', ' ', '\t'])
            .filter(|s| !s.is_empty())
            .map(str::parse::<f64>)
            .collect();
        let values = match values {
            Ok(v) if v.len() == system.input_count() => v,
            Ok(v) => {
                eprintln!(
                    "stdin line {}: expected {} inputs, got {}",
                    n + 1,
                    system.input_count(),
                    v.len()
                );
                return ExitCode::from(2);
            }
            Err(e) => {
                eprintln!("stdin line {}: expected numbers: {e}", n + 1);
                return ExitCode::from(2);
            }
        };
        let e = system.evaluate_with_status(&values, &mut firing);
        let mut row = format!("{:.17e},{:?}", e.output, e.status);
        for f in &firing {
            row.push_str(&format!(",{f}"));
        }
        if writeln!(out, "{row}").is_err() {
            return ExitCode::from(1);
        }
    }
    if out.flush().is_err() {
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
