//! `testbench run`: one real-time run as child processes.
//!
//! Validates the whole config, makes a fresh instance name, starts the monitor (when its
//! binary sits next to this one), controller-rt and plant-rt as children, prints one progress
//! line per second from the plant's `timing` stream, stops everything on Ctrl-C or when the
//! scenario ends, writes the run folder (config copy, summary.json, the children's reports
//! and logs, the recording) and removes the instance's shared-memory leftovers.
//!
//! It also injects the `kill` faults of the run (SIGKILL to a process once the plant reached
//! a step), restarts the roles of `[supervision]` / `--restart` when they die, collects every
//! event of the run from the `events` stream and writes, per injected fault, when it was
//! injected, detected and recovered from (docs/faults.md).
//!
//! By responsibility:
//! - [`options`]: the command line merged into the config, checked; instance and folder;
//! - [`shm`]: the instance's shared memory before and after the run;
//! - [`children`]: the child processes' command lines, spawning, signalling, stopping;
//! - [`progress`]: the launcher's ports and the progress line; [`tally`]: what it keeps of
//!   the `timing` and `events` streams;
//! - [`supervise`]: kills at their steps, restarts, the end of the run;
//! - [`teardown`]: the monitor's last file, the last events, the cleanup;
//! - [`fault_report`]: per fault, its injection, detection and recovery;
//! - [`summary`]: the children's reports read back and summary.json built
//!   ([`crate::run_summary`], docs/run-summary.md);
//! - [`console`]: the start line, the final report and the exit status.

mod children;
mod console;
mod fault_report;
mod options;
mod placement;
mod progress;
mod shm;
mod summary;
mod supervise;
mod tally;
mod teardown;

use crate::run_summary::{RunSummary, Supervision};
use anyhow::Context;
use children::{Children, Launch, Proc};
use fault_report::{FaultInputs, ProcEnds};
use options::Plan;
pub use options::RunOptions;
use progress::{Observed, Streams};
use summary::{ControllerFile, PlantFile, PlantSide, RunParts};
use supervise::Supervisor;

/// Runs one instance; returns the exit status for the CLI (0: every process ended well).
pub fn run(opts: &RunOptions) -> anyhow::Result<u8> {
    anyhow::ensure!(
        !(opts.no_plant && opts.no_controller),
        "--no-plant and --no-controller together leave nothing to run"
    );
    let stop = crate::os::stop_flag()?;
    let plan = Plan::resolve(opts)?;
    // A remote controller comes through the plant's end of the bridge: no local controller-rt.
    let remote = RunOptions {
        no_controller: true,
        ..opts.clone()
    };
    let opts = if plan.remote_controller() {
        anyhow::ensure!(
            !opts.no_plant,
            "{}: bridge.remote_controller: expected a plant on this host (not with --no-plant)",
            opts.config.display()
        );
        &remote
    } else {
        opts
    };
    shm::prepare(&plan.instance, opts)?;
    let launch = Launch::new(&plan, opts)?;
    let placement = placement::Placement::plan(opts.rt, launch.cpus, launch.loop_cpus);
    if !opts.quiet {
        console::print_start(&plan, opts);
        println!("  {}", placement.describe(launch.cpus));
    }
    if !opts.quiet
        && plan.realtime.mode == crate::LoopMode::Realtime
        && let Some(w) = crate::os::load_warning(opts.rt, launch.cpus)
    {
        eprintln!("{w}");
    }
    // Restored when the run is over (a caller such as `testbench latency` goes on).
    let _affinity = match placement.background_cpus.as_deref().map(placement::move_to) {
        Some(Err(w)) => {
            eprintln!("warning: {w}");
            None
        }
        other => other.and_then(Result::ok),
    };
    // Progress comes from the plant's timing stream: subscribe before the plant starts.
    let streams = Streams::open(&plan.instance, plan.remote_controller())?;
    let mut children = Children::start(&launch, &plan, opts)?;
    let mut sup = Supervisor::new(&plan, &launch, &children);
    let mut observed = Observed::new(plan.total_steps);
    let interrupted = supervise::supervise(&mut children, &streams, &mut observed, &mut sup, opts, &stop)?;
    let leftovers = teardown::finish(&mut children, streams, &mut observed, &plan.instance, opts)?;
    let summary = summarize(&plan, opts, &children, observed, sup, interrupted, leftovers.shm_files);
    let path = summary.write(&plan.dir).context("writing summary.json")?;
    if !opts.quiet {
        console::print_report(&summary, &children, &plan.dir, &path);
    }
    let ends: Vec<(bool, Option<i32>)> = children
        .all()
        .iter()
        .map(|p| (p.ok(), p.status.and_then(|s| s.code())))
        .collect();
    let plant_killed = children.plant.as_ref().is_some_and(|p| p.killed_by_fault);
    Ok(console::exit_status(interrupted, plant_killed, &ends))
}

/// The summary of the run: the children's reports, what the launcher saw, the fault report.
fn summarize(
    plan: &Plan,
    opts: &RunOptions,
    children: &Children,
    observed: Observed,
    sup: Supervisor<'_>,
    interrupted: bool,
    shm_leftovers_removed: usize,
) -> RunSummary {
    let dir = &plan.dir;
    let ends = ProcEnds {
        controller: children.controller.as_ref().map(Proc::describe),
        monitor: children.monitor.as_ref().map(Proc::describe),
    };
    let faults = (!plan.faults.is_empty()).then(|| {
        fault_report::fault_report(FaultInputs {
            faults: &plan.faults,
            kills: &sup.kills,
            kills_not_done: sup.kills_not_done.clone(),
            events: &observed.events.events,
            codes: &observed.tally.codes,
            restarts: &sup.restarts,
            ends: &ends,
        })
    });
    let plant = match summary::read_report::<PlantFile>(&dir.join("plant.json")) {
        Some(p) => PlantSide::from(p),
        None => {
            let period_s = plan.config.run.controller_period_s;
            observed.tally.plant_side(
                plan.realtime_mode(),
                period_s,
                plan.realtime.deadline_s(period_s),
                observed.events.run_ended(),
            )
        }
    };
    summary::build(RunParts {
        config_file: opts.config.display().to_string(),
        config: plan.config.clone(),
        instance: plan.instance.clone(),
        mode: plan.realtime.mode,
        wait: plan.realtime.wait,
        rt_requested: opts.rt,
        interrupted,
        processes: children.all().iter().map(|p| (p.name.to_string(), p.end())).collect(),
        plant,
        controller: summary::read_report::<ControllerFile>(&dir.join("controller.json")),
        bridge: plan.remote_controller().then(|| observed.bridge.summary()),
        events: observed.events.into_summary(),
        faults,
        supervision: Supervision {
            config: plan.supervision.clone(),
            restarts: sup.restarts,
            ended_before_restart: sup.ended_before,
        },
        recordings: sup.recordings.iter().map(|r| r.display().to_string()).collect(),
        shm_leftovers_removed,
    })
}
