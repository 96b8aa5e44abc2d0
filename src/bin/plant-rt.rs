//! `plant-rt`: the plant side of the real-time loop as its own process.

mod rt_process;

use clap::Parser;
use hil_runtime::plant_loop::config::PlantProcessConfig;
use hil_runtime::plant_loop::{EndReason, PlantError, PlantOptions, PlantReport};
use rt_process::LoopArgs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The ACC benchmark plant as a real-time process: steps the plant every controller period
/// on absolute CLOCK_MONOTONIC deadlines, publishes sensor samples over iceoryx2 and applies
/// the controller's answers (docs/wire-contract.md).
///
/// It reads [run], [plant], [scenario], [noise], [metrics] and [realtime] of the config and
/// ignores the rest. It waits for a controller (any process publishing on
/// <instance>/actuator, e.g. controller-rt or a foreign one), runs the scenario, and exits.
///
/// Example, two terminals (or use `testbench run`, which does all of this):
///
///   plant-rt --instance demo --config configs/scenario1_comp1.toml --out runs/demo
///
///   controller-rt --instance demo --config configs/scenario1_comp1.toml
///
/// Exit status: 0 the scenario ended (or SIGINT/SIGTERM: 130), 1 error, 3 safe stop after
/// too many consecutive misses.
#[derive(Parser)]
#[command(name = "plant-rt", version, about, long_about, verbatim_doc_comment)]
struct Args {
    #[command(flatten)]
    common: LoopArgs,
    /// Write DIR/plant.json (report) and DIR/timeseries.csv (every step, as `testbench simulate`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Pin to this CPU (overrides [realtime].plant_cpu).
    #[arg(long)]
    cpu: Option<usize>,
    /// Wait at start until a recorder (a node named `monitor`, as the monitor's is) subscribes
    /// to <instance>/ground_truth; other subscribers (a bridge's) do not count.
    #[arg(long)]
    await_recorder: bool,
    /// With --out, write plant.json only: no timeseries.csv, and no memory kept per step
    /// (long and soak runs).
    #[arg(long)]
    no_timeseries: bool,
}

/// Largest time series plant-rt keeps in memory, bytes.
const MAX_TIMESERIES_BYTES: f64 = 4.0 * (1u64 << 30) as f64;

fn main() -> ExitCode {
    let args = Args::parse();
    rt_process::exit("plant-rt", run(&args))
}

fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let stop = args.common.start()?;
    let mut cfg = PlantProcessConfig::load(&args.common.config)?;
    args.common.override_realtime(&mut cfg.realtime);
    if let Some(c) = args.cpu {
        cfg.realtime.plant_cpu = Some(c);
    }
    rt_process::create_out_dir(args.out.as_deref())?;
    let opts = PlantOptions {
        instance: args.common.instance.clone(),
        rt: args.common.rt,
        await_recorder: args.await_recorder,
        record_steps: args.out.is_some() && !args.no_timeseries,
    };
    if opts.record_steps {
        // The time series is kept in memory (preallocated) until the end of the run.
        let steps = (cfg.run.duration_s / cfg.run.controller_period_s).round();
        let bytes = steps * std::mem::size_of::<plant_rt::rig::StepRecord>() as f64;
        anyhow::ensure!(
            bytes <= MAX_TIMESERIES_BYTES,
            "{}: run.duration_s: the time series of {steps:e} steps would hold {:.1} GiB in memory; expected at most {:.0} GiB (a shorter run, or --no-timeseries)",
            args.common.config.display(),
            bytes / (1u64 << 30) as f64,
            MAX_TIMESERIES_BYTES / (1u64 << 30) as f64
        );
    }
    // The rig is built before the loop starts any thread: an FMU is unpacked into the run
    // folder (a pythonfmu FMU also sets up its interpreter's environment here).
    let unpack_into = args
        .out
        .clone()
        .unwrap_or_else(hil_runtime::plant_model::default_unpack_folder);
    let rig = cfg
        .rig(&unpack_into)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.common.config.display()))?;
    let report = match hil_runtime::plant_loop::run_rig(rig, &cfg, &opts, &stop) {
        Ok(r) => r,
        Err(PlantError::Interrupted) => {
            // Nothing ran: no report, and the exit status of an interruption.
            eprintln!("plant-rt: {}", PlantError::Interrupted);
            return Ok(ExitCode::from(130));
        }
        Err(e) => return Err(e.into()),
    };
    print_report(&report);
    if let Some(dir) = &args.out {
        write_outputs(dir, &report)?;
    }
    Ok(match report.ended {
        EndReason::Completed | EndReason::Diverged => ExitCode::SUCCESS,
        EndReason::SafeStop | EndReason::PlantFailed => ExitCode::from(3),
        EndReason::Interrupted => ExitCode::from(130),
    })
}

fn print_report(r: &PlantReport) {
    let t = &r.timing;
    println!(
        "plant-rt {}: {:?} after {} of {} steps ({}, {}), {} misses, {} refused samples",
        r.instance, r.ended, r.steps, r.total_steps, r.mode, r.wait, r.misses.total, r.refused_samples
    );
    if let Some(w) = &t.wakeup_error {
        println!("  wake-up error  {}", w.line_us());
    }
    println!("  round trip     {}", t.round_trip.line_us());
    println!("  controller     {}", t.controller_execution.line_us());
}

fn write_outputs(dir: &Path, r: &PlantReport) -> anyhow::Result<()> {
    rt_process::write_json(dir, "plant.json", r)?;
    if r.recorded.is_empty() {
        return Ok(());
    }
    let f = std::fs::File::create(dir.join("timeseries.csv"))
        .map_err(|e| anyhow::anyhow!("creating timeseries.csv: {e}"))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{}", hil_runtime::timeseries::CSV_HEADER)?;
    for s in &r.recorded {
        hil_runtime::timeseries::write_row(&mut w, s)?;
    }
    w.flush()?;
    Ok(())
}
