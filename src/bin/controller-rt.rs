//! `controller-rt`: the controller side of the real-time loop as its own process.

mod rt_process;

use clap::Parser;
use hil_runtime::controller_loop::config::ControllerProcessConfig;
use hil_runtime::controller_loop::{ControllerOptions, ControllerReport};
use hil_runtime::faults::FaultSpec;
use rt_process::LoopArgs;
use std::path::PathBuf;
use std::process::ExitCode;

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
    #[command(flatten)]
    common: LoopArgs,
    /// Write DIR/controller.json (report).
    #[arg(long)]
    out: Option<PathBuf>,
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

fn main() -> ExitCode {
    let args = Args::parse();
    rt_process::exit("controller-rt", run(&args))
}

fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let stop = args.common.start()?;
    let mut cfg = ControllerProcessConfig::load(&args.common.config)?;
    args.common.override_realtime(&mut cfg.realtime);
    if let Some(c) = args.cpu {
        cfg.realtime.controller_cpu = Some(c);
    }
    rt_process::create_out_dir(args.out.as_deref())?;
    let opts = ControllerOptions {
        instance: args.common.instance.clone(),
        rt: args.common.rt,
        faults: args.faults.iter().cloned().enumerate().collect(),
    };
    let report = hil_runtime::controller_loop::run(&cfg, &opts, &stop)?;
    print_report(&report);
    match report.ended {
        hil_runtime::controller_loop::ControllerEnd::PlantDead => eprintln!(
            "controller-rt: the plant of instance {} died (its node is dead) after {} answers: ending (exit status 3)",
            report.instance, report.answered
        ),
        hil_runtime::controller_loop::ControllerEnd::PlantGone => eprintln!(
            "controller-rt: the plant of instance {} vanished without ending the run after {} answers: ending (exit status 3)",
            report.instance, report.answered
        ),
        hil_runtime::controller_loop::ControllerEnd::NoPlant => eprintln!(
            "controller-rt: no plant appeared on instance {}: ending (exit status 4)",
            report.instance
        ),
        _ => {}
    }
    if let Some(dir) = &args.out {
        rt_process::write_json(dir, "controller.json", &report)?;
    }
    Ok(ExitCode::from(report.ended.exit_status()))
}

fn print_report(r: &ControllerReport) {
    let why = match r.ended {
        hil_runtime::controller_loop::ControllerEnd::EndOfRun => "end of run",
        hil_runtime::controller_loop::ControllerEnd::PlantDead => "the plant process died",
        hil_runtime::controller_loop::ControllerEnd::PlantGone => "the plant vanished without ending the run",
        hil_runtime::controller_loop::ControllerEnd::NoPlant => "no plant appeared",
        hil_runtime::controller_loop::ControllerEnd::Interrupted => "stopped by signal",
    };
    println!(
        "controller-rt {}: {why}; answered {} samples ({}, {}), {} skipped, {} refused",
        r.instance, r.answered, r.mode, r.wait, r.skipped_samples, r.refused_samples
    );
    println!("  step time      {}", r.execution.line_us());
}
