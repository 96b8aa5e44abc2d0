//! Supervision while the run goes: the `kill` faults injected when the plant reaches their
//! step, the roles of `[supervision]` restarted when they die, and the end of the run (the
//! plant ended, or with an external plant, the controller).

use super::children::{Children, Launch, Proc, stop_all};
use super::fault_report::KillDone;
use super::options::{Plan, RunOptions};
use super::progress::{Observed, Streams};
use crate::faults::{FaultKind, FaultSpec, FaultTarget, SupervisionConfig};
use crate::run_summary::{EndedBeforeRestart, KillNotDone, Restart};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use wire_contract::clock::monotonic_ns;
use wire_contract::{Event, EventKind};

/// How long the controller gets to end on its own after the plant ended.
const PLANT_END_GRACE: Duration = Duration::from_secs(2);

/// A kill fault waiting for its step.
#[derive(Debug, Clone)]
struct KillPlan {
    fault: usize,
    spec: FaultSpec,
    /// Its next occurrence.
    next: u64,
}

impl KillPlan {
    /// The kill faults of a run, by their index.
    fn plans(faults: &[FaultSpec]) -> Vec<KillPlan> {
        faults
            .iter()
            .enumerate()
            .filter(|(_, f)| f.kind == FaultKind::Kill)
            .map(|(i, f)| KillPlan {
                fault: i,
                spec: f.clone(),
                next: 0,
            })
            .collect()
    }

    /// The step of the next occurrence, if it is due: the plant runs and is at or past it.
    fn due(&self, now_step: u64, plant_running: bool) -> Option<u64> {
        self.spec
            .step_of(self.next)
            .filter(|&step| now_step >= step && plant_running)
    }
}

/// What to do about a kill that is due.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum KillAction {
    /// The target runs: kill it.
    Kill,
    /// The target does not run now, but a restart will bring it back: wait for it.
    Wait,
    /// The target does not run and will not come back: give this occurrence up.
    Skip,
}

fn kill_action(target_running: bool, target_restarts: bool) -> KillAction {
    match (target_running, target_restarts) {
        (true, _) => KillAction::Kill,
        (false, true) => KillAction::Wait,
        (false, false) => KillAction::Skip,
    }
}

/// Whether a process that ended is restarted: it failed on its own while the plant runs, its
/// role is restarted and it has restarts left.
fn restart_due(
    failed: bool,
    stopped_by_us: bool,
    plant_running: bool,
    role_restarts: bool,
    restarts_so_far: u32,
    max_restarts: u32,
) -> bool {
    failed && plant_running && !stopped_by_us && role_restarts && restarts_so_far < max_restarts
}

/// Whether the run is over. With an external plant: when the controller the launcher started
/// ended. Otherwise when the plant ended (`plant_done_for`: how long ago) and the
/// controller too, or it had [`PLANT_END_GRACE`] to.
fn run_over(no_plant: bool, no_controller: bool, controller_ended: bool, plant_done_for: Option<Duration>) -> bool {
    if no_plant {
        return controller_ended && !no_controller;
    }
    plant_done_for.is_some_and(|d| controller_ended || d > PLANT_END_GRACE)
}

/// The kills and restarts of a run, as they happen.
pub(super) struct Supervisor<'a> {
    launch: &'a Launch,
    supervision: &'a SupervisionConfig,
    plans: Vec<KillPlan>,
    /// Kills done.
    pub kills: Vec<KillDone>,
    /// Kills given up.
    pub kills_not_done: Vec<KillNotDone>,
    /// Restarts done.
    pub restarts: Vec<Restart>,
    restart_count: [u32; 3],
    /// How each restarted process had ended.
    pub ended_before: Vec<EndedBeforeRestart>,
    /// Recordings the monitors write: the first, then a segment per restart.
    pub recordings: Vec<PathBuf>,
}

impl<'a> Supervisor<'a> {
    /// The supervisor of `plan`'s run, its children just started.
    pub fn new(plan: &'a Plan, launch: &'a Launch, children: &Children) -> Self {
        Supervisor {
            launch,
            supervision: &plan.supervision,
            plans: KillPlan::plans(&plan.faults),
            kills: Vec::new(),
            kills_not_done: Vec::new(),
            restarts: Vec::new(),
            restart_count: [0; 3],
            ended_before: Vec::new(),
            recordings: children
                .monitor
                .as_ref()
                .map(|_| launch.recording())
                .into_iter()
                .collect(),
        }
    }

    /// Kills due: the plant is at or past the step and the target runs.
    fn inject_due_kills(&mut self, children: &mut Children, streams: &Streams, now_step: u64, plant_running: bool) {
        for plan in self.plans.iter_mut() {
            let Some(step) = plan.due(now_step, plant_running) else {
                continue;
            };
            let target = plan.spec.kill_target();
            let running = children.running(target);
            match kill_action(running, self.supervision.restarts(target)) {
                KillAction::Kill => {
                    if let Some(p) = children.slot(target).as_mut() {
                        self.kills.push(kill(p, plan, target, now_step, streams));
                        plan.next += 1;
                    }
                }
                KillAction::Wait => {}
                KillAction::Skip => {
                    self.kills_not_done.push(KillNotDone {
                        fault: plan.fault,
                        occurrence: plan.next,
                        step,
                        reason: format!("{} was not running", target.name()),
                    });
                    plan.next += 1;
                }
            }
        }
    }

    /// Notes when killed processes were reaped, and restarts the roles of `[supervision]`
    /// that died.
    fn reap_and_restart(
        &mut self,
        children: &mut Children,
        streams: &Streams,
        now_step: u64,
        plant_running: bool,
    ) -> anyhow::Result<()> {
        for role in [FaultTarget::Controller, FaultTarget::Monitor] {
            let slot = children.slot(role);
            let Some(p) = slot.as_mut() else { continue };
            if !p.poll() {
                continue;
            }
            if let Some(k) = self
                .kills
                .iter_mut()
                .rev()
                .find(|k| k.target == role && k.pid == p.child.id() && k.reaped_ns.is_none())
            {
                k.reaped_ns = p.ended_ns;
            }
            let idx = role as usize;
            if !restart_due(
                p.failed(),
                p.stopped_by_us,
                plant_running,
                self.supervision.restarts(role),
                self.restart_count[idx],
                self.supervision.max_restarts,
            ) {
                continue;
            }
            self.restart_count[idx] += 1;
            let n = self.restart_count[idx];
            self.ended_before.push(EndedBeforeRestart {
                process: p.name.to_string(),
                status: p.describe(),
                killed_by_fault: p.killed_by_fault,
            });
            let new = self.restart(role, n, now_step, streams)?;
            *slot = Some(new);
        }
        Ok(())
    }

    /// Starts the `n`th replacement of `role` and announces it.
    fn restart(&mut self, role: FaultTarget, n: u32, now_step: u64, streams: &Streams) -> anyhow::Result<Proc> {
        let (new, file) = match role {
            FaultTarget::Monitor => {
                let file = self.launch.recording_segment(n);
                (self.launch.spawn_monitor(&file)?, Some(file))
            }
            _ => (self.launch.spawn_controller()?, None),
        };
        let at_ns = monotonic_ns();
        let text = format!(
            "{} restarted by the launcher (restart {n}, pid {})",
            new.name,
            new.child.id()
        );
        let e = Event::new(EventKind::ProcessRestarted, now_step, at_ns, f64::from(n), &text);
        if !streams.publish(&e) {
            eprintln!("testbench: could not publish the PROCESS_RESTARTED event");
        }
        self.restarts.push(Restart {
            process: new.name.to_string(),
            restart: n,
            step: now_step,
            monotonic_ns: at_ns,
            pid: new.child.id(),
            recording: file.as_ref().map(|f| f.display().to_string()),
        });
        self.recordings.extend(file);
        Ok(new)
    }
}

/// SIGKILLs `p` for occurrence `plan.next` of its fault and announces it on `events`.
fn kill(p: &mut Proc, plan: &KillPlan, target: FaultTarget, now_step: u64, streams: &Streams) -> KillDone {
    let killed_ns = monotonic_ns();
    p.kill_by_fault();
    let desc = plan.spec.description();
    let e = crate::faults::fault_event(
        EventKind::FaultInjected,
        now_step,
        killed_ns,
        FaultKind::Kill,
        plan.fault,
        plan.next,
        &desc,
    );
    if !streams.publish(&e) {
        eprintln!(
            "testbench: could not publish the FAULT_INJECTED event of fault #{}",
            plan.fault
        );
    }
    KillDone {
        fault: plan.fault,
        occurrence: plan.next,
        target,
        step: now_step,
        killed_ns,
        pid: p.child.id(),
        reaped_ns: None,
    }
}

/// Supervises the run until it is over or `stop` is raised (then stops every process);
/// returns whether it was interrupted.
pub(super) fn supervise(
    children: &mut Children,
    streams: &Streams,
    observed: &mut Observed,
    sup: &mut Supervisor<'_>,
    opts: &RunOptions,
    stop: &AtomicBool,
) -> anyhow::Result<bool> {
    let mut plant_done_at: Option<Instant> = None;
    loop {
        observed.drain(streams);
        if !opts.quiet {
            observed.progress.print_when_due();
        }
        if stop.load(Ordering::Relaxed) {
            println!("interrupted: stopping every process");
            stop_all(&mut children.all_mut(), libc::SIGINT, Duration::from_secs(3));
            return Ok(true);
        }
        let plant_running = children.running(FaultTarget::Plant);
        let now_step = observed.progress.now_step();
        sup.inject_due_kills(children, streams, now_step, plant_running);
        sup.reap_and_restart(children, streams, now_step, plant_running)?;
        if end_of_run(children, opts, &mut plant_done_at, now_step) {
            return Ok(false);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Says why the plant ended (once), and whether the run is over; when it is, stops what is
/// left of the controller. The scenario ended (or the plant failed): the controller got the
/// end-of-run sample, or sees the plant gone; it gets a moment, then it is stopped.
fn end_of_run(children: &mut Children, opts: &RunOptions, plant_done_at: &mut Option<Instant>, now_step: u64) -> bool {
    let plant_ended = children.ended(FaultTarget::Plant);
    let controller_ended = children.ended(FaultTarget::Controller);
    if let Some(p) = children.plant.as_mut()
        && p.poll()
        && plant_done_at.is_none()
    {
        if !p.ok() {
            println!("plant-rt failed ({}): stopping the others", p.describe());
        }
        if p.killed_by_fault {
            println!(
                "plant-rt killed by an injected fault at step {now_step}: controller-rt and the monitor end on their own (plant lost)"
            );
        }
    }
    let plant_done_for =
        (!opts.no_plant && plant_ended).then(|| plant_done_at.get_or_insert_with(Instant::now).elapsed());
    let over = run_over(opts.no_plant, opts.no_controller, controller_ended, plant_done_for);
    if over
        && !opts.no_plant
        && let Some(c) = children.controller.as_mut()
    {
        stop_all(&mut [c], libc::SIGTERM, PLANT_END_GRACE);
    }
    over
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> KillPlan {
        KillPlan::plans(&[FaultSpec::parse(text).expect("fault")]).remove(0)
    }

    #[test]
    fn only_kill_faults_are_planned_with_their_index() {
        let faults = [
            FaultSpec::parse("drop:step=3").expect("fault"),
            FaultSpec::parse("kill:step=9").expect("fault"),
        ];
        let plans = KillPlan::plans(&faults);
        assert_eq!(plans.len(), 1);
        assert_eq!((plans[0].fault, plans[0].next), (1, 0));
    }

    #[test]
    fn a_kill_is_due_once_the_plant_runs_at_or_past_its_step() {
        let mut p = plan("kill:step=100,every=50,count=2");
        assert_eq!(p.due(99, true), None);
        assert_eq!(p.due(100, true), Some(100));
        assert_eq!(p.due(180, true), Some(100), "late is still due");
        assert_eq!(p.due(100, false), None, "not while the plant is not running");
        p.next = 1;
        assert_eq!(p.due(149, true), None);
        assert_eq!(p.due(150, true), Some(150));
        p.next = 2;
        assert_eq!(p.due(10_000, true), None, "count reached");
    }

    #[test]
    fn a_target_that_is_down_is_waited_for_only_if_it_comes_back() {
        assert_eq!(kill_action(true, false), KillAction::Kill);
        assert_eq!(kill_action(true, true), KillAction::Kill);
        assert_eq!(kill_action(false, true), KillAction::Wait);
        assert_eq!(kill_action(false, false), KillAction::Skip);
    }

    #[test]
    fn only_a_failure_of_a_supervised_role_while_the_plant_runs_is_restarted_within_the_limit() {
        assert!(restart_due(true, false, true, true, 0, 100));
        assert!(!restart_due(false, false, true, true, 0, 100), "ended well");
        assert!(!restart_due(true, true, true, true, 0, 100), "stopped by us");
        assert!(!restart_due(true, false, false, true, 0, 100), "the plant ended");
        assert!(!restart_due(true, false, true, false, 0, 100), "not supervised");
        assert!(!restart_due(true, false, true, true, 100, 100), "limit reached");
    }

    #[test]
    fn the_run_ends_with_the_plant_and_the_controller_or_the_grace() {
        let ms = Duration::from_millis;
        assert!(!run_over(false, false, false, None), "the plant runs");
        assert!(
            !run_over(false, false, true, None),
            "the plant runs on without a controller"
        );
        assert!(run_over(false, false, true, Some(ms(0))));
        assert!(!run_over(false, false, false, Some(ms(1_000))));
        assert!(run_over(false, false, false, Some(ms(2_001))));
        // An external plant: the run ends with the controller the launcher started.
        assert!(run_over(true, false, true, None));
        assert!(!run_over(true, false, false, None));
        assert!(!run_over(true, true, true, None));
    }
}
