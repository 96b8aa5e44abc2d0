//! `controller-rt`: the controller side of the real-time loop as its own process.

use clap::{Parser, ValueEnum};
use controller_rt::process::config::ControllerProcessConfig;
use controller_rt::process::run::{ControllerOptions, ControllerReport};
use std::path::PathBuf;
use std::process::ExitCode;
use wire_contract::faults::FaultSpec;
use wire_contract::{LoopMode, WaitStrategy};

/// A controller of the testbench library as a real-time process: answers every sensor sample
/// of an instance with a command over iceoryx2 (docs/wire-contract.md).
///
/// It reads [run] (the controller period), [controller] and [realtime] of the config and
/// ignores the rest. It waits for sensor samples by busy-polling or on the iceoryx2 event
/// service ([realtime].wait), and ends when the plant sends its end-of-run sample.
///
/// Example (with plant-rt or a rig adapter on the same instance):
///
///   controller-rt --instance demo --config configs/scenario1_comp1.toml --out runs/demo
///
/// Faults for robustness tests (docs/faults.md), injected between the controller and the wire
/// and announced as FAULT_INJECTED events (`testbench run --fault` passes them on):
///
///   controller-rt --instance demo --config FILE --fault drop:step=500 \
///       --fault delay:from=1000,to=2000,by_ms=2 --fault corrupt:step=700,value=nan \
///       --fault freeze:step=3000,for_ms=200
///
/// Exit status: 0 end of run (or stopped by SIGINT/SIGTERM), 1 error, 3 the plant died or
/// vanished, 4 no plant appeared within twice [realtime].startup_timeout_s.
#[derive(Parser)]
#[command(name = "controller-rt", version, about, long_about, verbatim_doc_comment)]
struct Args {
    /// Instance name ([A-Za-z0-9_-], up to 64): selects the iceoryx2 services and shared memory.
    #[arg(long)]
    instance: String,
    /// Run config (TOML).
    #[arg(long)]
    config: PathBuf,
    /// Override [realtime].mode.
    #[arg(long, value_enum)]
    mode: Option<Mode>,
    /// Override [realtime].wait (how the controller waits for sensor samples).
    #[arg(long, value_enum)]
    wait: Option<Wait>,
    /// Write DIR/controller.json (report).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Ask for SCHED_FIFO ([realtime].rt_priority) and mlockall; falls back with a warning.
    #[arg(long)]
    rt: bool,
    /// Pin to this CPU (overrides [realtime].controller_cpu).
    #[arg(long)]
    cpu: Option<usize>,
    /// Inject a fault, repeatable: KIND:key=value,... (drop, delay, corrupt, freeze; kill is
    /// the launcher's and is ignored here). Numbered #0, #1, ... in the order given.
    #[arg(long = "fault", value_name = "SPEC", value_parser = parse_fault)]
    faults: Vec<FaultSpec>,
}

fn parse_fault(text: &str) -> Result<FaultSpec, String> {
    FaultSpec::parse(text).map_err(|e| e.message)
}

/// Loop mode.
#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    /// Wall-clock ticks with deadlines.
    Realtime,
    /// Wait for each answer (deterministic).
    Lockstep,
}

/// Wait strategy.
#[derive(Clone, Copy, ValueEnum)]
enum Wait {
    /// Spin on the subscriber.
    BusyPoll,
    /// Block on the iceoryx2 event service.
    Event,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("controller-rt: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let stop = plant_rt::process::os::stop_flag()?;
    wire_contract::validate_instance(&args.instance)?;
    let mut cfg = ControllerProcessConfig::load(&args.config)?;
    if let Some(m) = args.mode {
        cfg.realtime.mode = match m {
            Mode::Realtime => LoopMode::Realtime,
            Mode::Lockstep => LoopMode::Lockstep,
        };
    }
    if let Some(w) = args.wait {
        cfg.realtime.wait = match w {
            Wait::BusyPoll => WaitStrategy::BusyPoll,
            Wait::Event => WaitStrategy::Event,
        };
    }
    if let Some(c) = args.cpu {
        cfg.realtime.controller_cpu = Some(c);
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    }
    let opts = ControllerOptions {
        instance: args.instance.clone(),
        rt: args.rt,
        faults: args.faults.iter().cloned().enumerate().collect(),
    };
    let report = controller_rt::process::run::run(&cfg, &opts, &stop)?;
    print_report(&report);
    match report.ended {
        controller_rt::process::run::ControllerEnd::PlantDead => eprintln!(
            "controller-rt: the plant of instance {} died (its node is dead) after {} answers: ending (exit status 3)",
            report.instance, report.answered
        ),
        controller_rt::process::run::ControllerEnd::PlantGone => eprintln!(
            "controller-rt: the plant of instance {} vanished without ending the run after {} answers: ending (exit status 3)",
            report.instance, report.answered
        ),
        controller_rt::process::run::ControllerEnd::NoPlant => eprintln!(
            "controller-rt: no plant appeared on instance {}: ending (exit status 4)",
            report.instance
        ),
        _ => {}
    }
    if let Some(dir) = &args.out {
        let json = serde_json::to_string_pretty(&report)? + "\n";
        std::fs::write(dir.join("controller.json"), json)
            .map_err(|e| anyhow::anyhow!("writing controller.json: {e}"))?;
    }
    Ok(ExitCode::from(report.ended.exit_status()))
}

fn print_report(r: &ControllerReport) {
    let why = match r.ended {
        controller_rt::process::run::ControllerEnd::EndOfRun => "end of run",
        controller_rt::process::run::ControllerEnd::PlantDead => "the plant process died",
        controller_rt::process::run::ControllerEnd::PlantGone => "the plant vanished without ending the run",
        controller_rt::process::run::ControllerEnd::NoPlant => "no plant appeared",
        controller_rt::process::run::ControllerEnd::Interrupted => "stopped by signal",
    };
    println!(
        "controller-rt {}: {why}; answered {} samples ({}, {}), {} skipped, {} refused",
        r.instance, r.answered, r.mode, r.wait, r.skipped_samples, r.refused_samples
    );
    println!("  step time      {}", r.execution.line_us());
}
