//! `monitor`: records every stream of a testbench instance into a Rerun `.rrd` file.

use clap::Parser;
use monitor::listener::{self, EndReason, MonitorOptions};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Records every stream of a testbench instance (sensor, actuator, ground truth, controller
/// telemetry, timing, events) into a Rerun .rrd file, as a pure listener: it never publishes
/// and never blocks the loop. Open the file with the viewer of the PyPI package
/// rerun-sdk==0.36.3 (docs/monitor.md).
///
/// `testbench run` starts it for you. Alone, start it before the plant:
///
///   monitor --instance demo --config configs/scenario1_comp1.toml --out runs/demo/recording.rrd
///
/// It ends when the run ends, when the plant's node disappears, or on SIGINT/SIGTERM, and
/// closes the file. Killed with SIGKILL it leaves a readable file missing at most the last
/// 0.8 s.
///
/// Exit status: 0 the run ended (or SIGINT/SIGTERM), 1 error, 3 the plant disappeared before
/// the end of the run, 4 no plant within --startup-timeout-s.
#[derive(Parser)]
#[command(name = "monitor", version, about, long_about, verbatim_doc_comment)]
struct Args {
    /// Instance name ([A-Za-z0-9_-], up to 64): selects the iceoryx2 services and shared memory.
    #[arg(long)]
    instance: String,
    /// The .rrd file to write (its folder must exist).
    #[arg(long)]
    out: PathBuf,
    /// Run config (TOML): rule names, seed and controller period; its text is recorded.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Git revision to record (default: asked from git).
    #[arg(long)]
    git_revision: Option<String>,
    /// End if no plant appeared within this many seconds (default: wait until stopped).
    #[arg(long)]
    startup_timeout_s: Option<f64>,
    /// Write a JSON report (counts, drops, CPU time, file size) to this file at the end.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Chunks after which the file's footer (its chunk manifest, about 1 KiB of memory per
    /// chunk until the end) is given up to bound memory; the file then closes without one
    /// (`rerun rrd optimize` adds it). Default 20000 (about 6 min of a 1 kHz QRC run), or the
    /// environment variable MONITOR_FOOTER_MAX_CHUNKS.
    #[arg(long)]
    footer_max_chunks: Option<u64>,
}

/// Environment fallback of `--footer-max-chunks` (for monitors started by `testbench run`).
const FOOTER_ENV: &str = "MONITOR_FOOTER_MAX_CHUNKS";

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("monitor: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<ExitCode> {
    // Before any iceoryx2 node exists: our own SIGINT/SIGTERM handling.
    let stop = hil_runtime::os::stop_flag()?;
    wire_contract::validate_instance(&args.instance)?;
    let mut opts = MonitorOptions::new(&args.instance, &args.out);
    opts.config = args.config.clone();
    opts.git_revision = args.git_revision.clone();
    if let Some(s) = args.startup_timeout_s {
        anyhow::ensure!(
            s.is_finite() && s > 0.0,
            "--startup-timeout-s: expected a number of seconds > 0, got {s}"
        );
        opts.startup_timeout = Some(Duration::from_secs_f64(s));
    }
    let footer_max = match (args.footer_max_chunks, std::env::var(FOOTER_ENV)) {
        (Some(n), _) => Some(n),
        (None, Ok(v)) => Some(
            v.trim()
                .parse::<u64>()
                .map_err(|_| anyhow::anyhow!("{FOOTER_ENV}: expected a number of chunks, got {v:?}"))?,
        ),
        (None, Err(_)) => None,
    };
    if let Some(n) = footer_max {
        opts.recorder.footer.max_chunks = n;
    }
    let r = listener::run(&opts, &stop)?;
    let cpu = listener::process_cpu_time();
    let s = &r.stats;
    println!(
        "monitor: {}; recorded {} sensor, {} ground truth, {} actuator, {} telemetry, {} timing samples, {} events \
         ({} deadline misses); dropped {}, refused {}; largest backlog {}; cpu {:.3} s in {:.1} s; {} bytes in {}{}",
        r.ended.describe(),
        s.sensor,
        s.ground_truth,
        s.actuator,
        s.telemetry,
        s.timing,
        s.events,
        s.deadline_misses,
        r.drops.total(),
        r.refused,
        r.max_backlog,
        cpu.as_secs_f64(),
        r.elapsed.as_secs_f64(),
        r.file_bytes,
        args.out.display(),
        if s.footer_dropped {
            " (no footer: given up to bound memory, `rerun rrd optimize` adds one)"
        } else {
            ""
        }
    );
    if let Some(path) = &args.report {
        let report = serde_json::json!({
            "ended": format!("{:?}", r.ended),
            "recorded": {
                "sensor": s.sensor,
                "ground_truth": s.ground_truth,
                "actuator": s.actuator,
                "telemetry": s.telemetry,
                "timing": s.timing,
                "events": s.events,
                "deadline_misses": s.deadline_misses,
                "chunks": s.chunks,
            },
            "footer": !s.footer_dropped,
            "dropped": {
                "sensor": r.drops.sensor,
                "ground_truth": r.drops.ground_truth,
                "timing": r.drops.timing,
                "total": r.drops.total(),
            },
            "refused": r.refused,
            "receive_errors": r.receive_errors,
            "max_backlog": r.max_backlog,
            "behind_polls": r.behind_polls,
            "cpu_s": cpu.as_secs_f64(),
            "elapsed_s": r.elapsed.as_secs_f64(),
            "file_bytes": r.file_bytes,
            "file": args.out.display().to_string(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    }
    if r.ended == EndReason::PlantGone {
        eprintln!(
            "monitor: the plant disappeared before the end of the run (after {} sensor samples, no end-of-run \
             sample or event): the recording ends there; exit status 3",
            s.sensor
        );
    }
    Ok(match r.ended {
        EndReason::RunEnded | EndReason::Stopped => ExitCode::SUCCESS,
        EndReason::PlantGone => ExitCode::from(3),
        EndReason::StartupTimeout => ExitCode::from(4),
    })
}
