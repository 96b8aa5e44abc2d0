//! The plant loop: any [`Rig`] behind the step protocol over the wire contract.
//!
//! At tick n the plant settles the answer to sensor sample n-1 (on time, or a miss handled
//! by the policy), advances the rig one controller period with the resulting command,
//! publishes sensor sample n and the ground truth, and waits for the answer to n until the
//! deadline (real-time mode) or until it arrives (lockstep mode). The [`Clock`] decides when
//! ticks happen and when a wait gives up, so one loop serves both modes. Nothing in the
//! per-step path allocates, locks or formats: event texts are static, records go to
//! preallocated vectors, histograms do not grow.
//!
//! - [`config`]: the config sections the plant side reads;
//! - [`report`]: what a run reports (`plant.json`);
//! - `settle`: the miss policy; `peer`: the controller's liveness; `ports`: the wire.

pub mod config;
mod peer;
mod ports;
pub mod report;
mod settle;

pub use report::{EndReason, EventRecord, MissCounts, PlantReport, PlantTiming};
pub use settle::{Settled, Settler, StepAnswer};

use crate::clock::{CLOCK_SOURCE, Clock, LockstepClock, MonotonicClock, Tick, s_to_ns};
use crate::liveness::PeerWatch;
use crate::os;
use crate::stats::LatencyRecorder;
use crate::{LoopMode, WaitStrategy};
use config::PlantProcessConfig;
use iceoryx2::prelude::PortFactory;
use peer::{PeerNews, PeerTracker};
use plant_rt::SensorReading;
use plant_rt::rig::{Rig, StepRecord, TrueState};
use ports::Ports;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use wire_contract::ports::{NODE_CONTROLLER, NODE_MONITOR, NODE_PLANT, PeerStatus, PortError};
use wire_contract::validate::{ActuatorVerdict, check_actuator};
use wire_contract::{Answer, CONTRACT_VERSION, Event, EventKind, PlantInfo, SENSOR_FLAG_END_OF_RUN, StepTiming};

/// Options of one plant run that do not come from the config file.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Instance name.
    pub instance: String,
    /// Ask for SCHED_FIFO and mlockall.
    pub rt: bool,
    /// Wait at start until a recorder subscribes to `ground_truth`.
    pub await_recorder: bool,
    /// Keep every step for the time series (preallocated for the whole run).
    pub record_steps: bool,
}

/// A plant run that could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// A service or port could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The rig could not be built.
    #[error("{0}")]
    Rig(String),
    /// No peer joined in time.
    #[error("{0}")]
    Startup(String),
    /// SIGINT or SIGTERM came before the run started.
    #[error("stopped (SIGINT/SIGTERM) while waiting for peers")]
    Interrupted,
    /// Publishing failed.
    #[error("publishing on {service}: {detail}")]
    Publish {
        /// Service.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
}

const MAX_EVENT_RECORDS: usize = 4096;
/// Time between the peers' arrival and tick 0, ns.
const STARTUP_SETTLE_NS: u64 = 50_000_000;
/// A controller node alive this long without an actuator publisher was refused (or is
/// stuck): said once, while the plant goes on waiting.
const REFUSED_PEER_AFTER_NS: u64 = 1_000_000_000;

/// The text of a miss event.
fn miss_text(code: Answer) -> &'static str {
    match code {
        Answer::OnTime => "",
        Answer::Late => "answer arrived after the deadline",
        Answer::Missing => "no answer by the deadline",
        Answer::WrongSequence => "only answers to other steps",
        Answer::NotFinite => "command not finite",
        Answer::OutOfRange => "command outside the plausibility range",
        Answer::BadVersion => "only answers of another contract version",
    }
}

/// The text of a refused actuator sample: another contract version, or an answer to a step
/// not yet published (the only two refusals, [`ActuatorVerdict::BadVersion`] and `Future`).
fn refusal_text(code: Answer) -> &'static str {
    if code == Answer::BadVersion {
        "actuator sample of another contract version refused"
    } else {
        "actuator sample for a step not yet published refused"
    }
}

/// The loop's state between ticks: ports, counters, histograms and the peer's state.
struct Loop<'a, C> {
    clock: C,
    ports: Ports,
    stop: &'a AtomicBool,
    mode: LoopMode,
    wait: WaitStrategy,
    limit_n: f64,
    settler: Settler,
    peer: PeerTracker<PeerWatch>,
    refused: u64,
    stale: u64,
    receive_errors: u64,
    publish_errors: u64,
    notify_calls: u64,
    overruns: u64,
    events: Vec<EventRecord>,
    recorded: Option<Vec<StepRecord>>,
    wakeup: LatencyRecorder,
    round_trip: LatencyRecorder,
    execution: LatencyRecorder,
}

/// How the steps ended: why, the next step index, and the steps settled.
struct StepsEnd {
    ended: EndReason,
    next: u64,
    settled: u64,
}

impl<C: Clock> Loop<'_, C> {
    fn event(&mut self, kind: EventKind, step: u64, at_ns: u64, value: f64, text: &'static str) {
        if self.ports.publish_event(Event::new(kind, step, at_ns, value, text)) {
            self.publish_errors += 1;
        }
        if self.events.len() < MAX_EVENT_RECORDS {
            self.events.push(EventRecord {
                kind: kind.code(),
                step,
                monotonic_ns: at_ns,
                value,
                text,
            });
        }
    }

    fn news(&mut self, n: u64, news: Option<PeerNews>) {
        if let Some(p) = news {
            self.event(p.kind, n, p.at_ns, p.since_s, p.text);
        }
    }

    fn publish_sensor(&mut self, r: &SensorReading, flags: u32) -> u64 {
        let published = self.clock.now_ns();
        let (failed, overrun) = self.ports.publish_sensor(r, flags, published);
        self.publish_errors += u64::from(failed);
        self.notify_calls += 1;
        // iceoryx2 measures the deadline from the service's creation: the first notification
        // of a run may report a miss that is none. In lockstep mode the pace is the answers',
        // and a silence longer than the deadline is none either.
        if overrun && self.notify_calls > 1 && self.mode == LoopMode::Realtime {
            self.overruns += 1;
        }
        published
    }

    /// Publishes the ground truth of a step, and the plant's named outputs beside it: for
    /// recorders, off the sensor-to-actuator path (after the answer is in, or its deadline
    /// passed).
    fn publish_truth(&mut self, t: &TrueState, outputs: &[f64]) {
        if self.ports.publish_truth(t) {
            self.publish_errors += 1;
        }
        if self.ports.publish_outputs(t.step, t.time_s, outputs) {
            self.publish_errors += 1;
        }
        if t.step % crate::INFO_CONNECT_EVERY == 1 && self.ports.connect_plant_info() {
            self.publish_errors += 1;
        }
    }

    fn refuse(&mut self, n: u64, at_ns: u64, code: Answer) {
        self.refused += 1;
        self.event(
            EventKind::SampleRefused,
            n,
            at_ns,
            f64::from(code.code()),
            refusal_text(code),
        );
    }

    /// Waits for the answer to step `n` until `until_ns`.
    fn await_answer(&mut self, n: u64, published_ns: u64, until_ns: u64) -> StepAnswer {
        let mut last_bad = Answer::Missing;
        loop {
            loop {
                let s = match self.ports.actuator.receive() {
                    Ok(Some(sample)) => *sample.payload(),
                    Ok(None) => break,
                    Err(_) => {
                        self.receive_errors += 1;
                        break;
                    }
                };
                let now = self.clock.now_ns();
                let verdict = check_actuator(&s, n, self.limit_n);
                let answered = |code, u_n| StepAnswer {
                    code,
                    u_n,
                    round_trip_ns: now.saturating_sub(published_ns),
                    execution_ns: s.published_monotonic_ns.saturating_sub(s.received_monotonic_ns),
                };
                match verdict {
                    ActuatorVerdict::Answer(u) => return answered(Answer::OnTime, u),
                    ActuatorVerdict::NotFinite | ActuatorVerdict::OutOfRange => return answered(verdict.code(), 0.0),
                    ActuatorVerdict::Stale => self.stale += 1,
                    ActuatorVerdict::Future | ActuatorVerdict::BadVersion => {
                        last_bad = verdict.code();
                        self.refuse(n, now, verdict.code());
                    }
                }
            }
            let now = self.clock.now_ns();
            if now >= until_ns || self.stop.load(Ordering::Relaxed) {
                return StepAnswer {
                    code: last_bad,
                    ..StepAnswer::NONE
                };
            }
            match (&self.ports.actuator_ready, self.wait) {
                (Some(l), WaitStrategy::Event) => {
                    // Cap the block so that lockstep waits still see the stop flag.
                    let left = (until_ns - now).min(50_000_000);
                    if wire_contract::ports::wait_notified(l, Duration::from_nanos(left)).is_err() {
                        self.receive_errors += 1;
                    }
                }
                _ => std::hint::spin_loop(),
            }
        }
    }

    /// Takes answers that arrived after the wait for step `n` ended: a late answer to `n`
    /// turns a miss into `LATE`; anything older is stale.
    fn drain_late(&mut self, n: u64, a: &mut StepAnswer, published_ns: u64) {
        loop {
            let s = match self.ports.actuator.receive() {
                Ok(Some(sample)) => *sample.payload(),
                Ok(None) => return,
                Err(_) => {
                    self.receive_errors += 1;
                    return;
                }
            };
            let now = self.clock.now_ns();
            let verdict = check_actuator(&s, n, self.limit_n);
            match verdict {
                ActuatorVerdict::Answer(_) | ActuatorVerdict::NotFinite | ActuatorVerdict::OutOfRange
                    if matches!(a.code, Answer::Missing | Answer::WrongSequence | Answer::BadVersion) =>
                {
                    // A late command that is not finite or out of range is told as such.
                    a.code = match verdict {
                        ActuatorVerdict::Answer(_) => Answer::Late,
                        other => other.code(),
                    };
                    a.round_trip_ns = now.saturating_sub(published_ns);
                    a.execution_ns = s.published_monotonic_ns.saturating_sub(s.received_monotonic_ns);
                }
                ActuatorVerdict::BadVersion | ActuatorVerdict::Future => {
                    if a.code == Answer::Missing {
                        a.code = verdict.code();
                    }
                    self.refuse(n, now, verdict.code());
                }
                _ => self.stale += 1,
            }
        }
    }

    /// Settles step `step` (sampled at `reading`/`truth`, ticked at `step_tick`, published at
    /// `published_ns`) at tick `now_tick`: the answer, the miss policy, the record and the
    /// timing sample. Returns the settlement.
    fn settle(&mut self, step: u64, pending: StepAnswer, at: &Sampled, now_tick: Tick) -> Settled {
        let mut a = pending;
        if self.clock.takes_late_answers() {
            self.drain_late(step, &mut a, at.published_ns);
        }
        if a.round_trip_ns > 0 {
            self.round_trip.record(a.round_trip_ns);
            self.execution.record(a.execution_ns);
        }
        let settled = self.settler.settle(&a);
        if settled.missed {
            let at_ns = self.clock.missed_at_ns(at.tick, now_tick);
            self.event(
                EventKind::DeadlineMiss,
                step,
                at_ns,
                f64::from(a.code.code()),
                miss_text(a.code),
            );
        }
        if let Some(r) = self.recorded.as_mut() {
            r.push(StepRecord::new(&at.reading, &at.truth, settled.applied_n));
        }
        let timing = StepTiming {
            contract_version: CONTRACT_VERSION,
            answer: a.code.code(),
            sequence: step,
            tick_monotonic_ns: at.tick.at_ns,
            wakeup_error_ns: at.tick.wakeup_error_ns.unwrap_or(0) as i64,
            round_trip_ns: a.round_trip_ns,
            controller_execution_ns: a.execution_ns,
            misses_total: self.settler.misses.total,
        };
        if self.ports.publish_timing(&timing) {
            self.publish_errors += 1;
        }
        settled
    }

    /// Publishes sensor sample `n` of `rig` at `tick` and waits for its answer.
    fn sample_and_wait(&mut self, n: u64, rig: &impl Rig, tick: Tick) -> (Sampled, StepAnswer) {
        let reading = rig.reading();
        let truth = rig.true_state();
        let published_ns = self.publish_sensor(&reading, 0);
        let until = self.clock.answer_deadline_ns(tick, published_ns);
        let answer = self.await_answer(n, published_ns, until);
        self.publish_truth(&truth, rig.outputs());
        self.ports.loan_next_sensor();
        if !answer.code.is_miss() {
            let news = self.peer.answered(published_ns + answer.round_trip_ns, &self.clock);
            self.news(n, news);
        } else {
            let news = self.peer.missed(&self.clock);
            self.news(n, news);
        }
        let sampled = Sampled {
            reading,
            truth,
            tick,
            published_ns,
        };
        (sampled, answer)
    }

    /// Every step of the run: tick, settle the previous step, advance the rig, sample.
    fn steps(&mut self, rig: &mut impl Rig) -> StepsEnd {
        let mut n: u64 = 0;
        let mut settled: u64 = 0;
        let mut pending = StepAnswer::NONE;
        let mut prev: Option<Sampled> = None;
        self.ports.loan_next_sensor();
        let ended = loop {
            let tick = self.clock.tick(n);
            if let Some(w) = tick.wakeup_error_ns {
                self.wakeup.record(w);
            }
            if let Some(at) = prev.take() {
                let step = n - 1;
                settled += 1;
                let s = self.settle(step, pending, &at, tick);
                if s.safe_stop {
                    let consecutive = self.settler.consecutive() as f64;
                    let now = self.clock.now_ns();
                    self.event(
                        EventKind::SafeStop,
                        step,
                        now,
                        consecutive,
                        "safe stop: too many consecutive misses, zero force",
                    );
                    break EndReason::SafeStop;
                }
                rig.advance(s.applied_n);
                if rig.finished() {
                    break if let Some(fault) = rig.fault() {
                        eprintln!("plant-rt: the plant failed at step {step}: {fault}");
                        EndReason::PlantFailed
                    } else if rig.diverged() {
                        EndReason::Diverged
                    } else {
                        EndReason::Completed
                    };
                }
            }
            if self.stop.load(Ordering::Relaxed) {
                break EndReason::Interrupted;
            }
            let (sampled, answer) = self.sample_and_wait(n, rig, tick);
            prev = Some(sampled);
            pending = answer;
            n += 1;
        };
        StepsEnd {
            ended,
            next: n,
            settled,
        }
    }
}

/// A published sensor sample, kept until its step is settled.
struct Sampled {
    reading: SensorReading,
    truth: TrueState,
    tick: Tick,
    published_ns: u64,
}

/// Waits until a controller publishes on `actuator` and, if asked, a recorder subscribes to
/// `ground_truth`. A controller node that stays alive without an actuator publisher was
/// refused by iceoryx2 (another contract version or payload layout): said at once on
/// stderr, and named in the error if nothing else came.
fn await_peers(
    watched: &ports::Watched,
    iox_config: &iceoryx2::config::Config,
    cfg: &PlantProcessConfig,
    opts: &PlantOptions,
    stop: &AtomicBool,
) -> Result<(), PlantError> {
    let instance = opts.instance.as_str();
    let timeout_s = cfg.realtime.startup_timeout_s;
    let started = wire_contract::clock::monotonic_ns();
    let deadline = started + s_to_ns(timeout_s);
    let mut node_without_publisher_since: Option<u64> = None;
    let mut refused_told = false;
    let mut next_node_check = started;
    loop {
        let controller = watched.actuator.dynamic_config().number_of_publishers() >= 1;
        // The monitor's subscriber, not just any: the plant's end of a bridge subscribes to
        // ground_truth too, and a plant that took it for the recorder started before the
        // monitor had its queues (a cross-host recording lacked its first steps).
        let recorder = !opts.await_recorder
            || (watched.truth.dynamic_config().number_of_subscribers() >= 1
                && wire_contract::ports::role_subscribes(iox_config, &watched.truth, NODE_MONITOR).unwrap_or(false));
        if controller && recorder {
            return Ok(());
        }
        if stop.load(Ordering::Relaxed) {
            return Err(PlantError::Interrupted);
        }
        let now = wire_contract::clock::monotonic_ns();
        if !controller && now >= next_node_check {
            next_node_check = now + 100_000_000;
            let alive = wire_contract::ports::peer_status(iox_config, NODE_CONTROLLER) == Ok(PeerStatus::Alive);
            node_without_publisher_since = alive.then(|| node_without_publisher_since.unwrap_or(now));
            if let Some(since) = node_without_publisher_since
                && now - since >= REFUSED_PEER_AFTER_NS
                && !refused_told
            {
                refused_told = true;
                eprintln!(
                    "plant-rt: a controller node is alive on instance {instance} but has no publisher on {instance}/actuator after 1 s: it was most likely refused (another contract version or payload layout than acc_hil_v{CONTRACT_VERSION}); still waiting"
                );
            }
        }
        if now > deadline {
            let what = if controller {
                format!("a recorder (a node `{NODE_MONITOR}`) subscribed to {instance}/ground_truth")
            } else {
                format!("a controller publishing on {instance}/actuator")
            };
            let hint = if refused_told {
                " (a controller node was alive but never published: refused for another contract version or layout?)"
            } else {
                ""
            };
            return Err(PlantError::Startup(format!(
                "waited realtime.startup_timeout_s = {timeout_s} s for {what}: none came{hint}"
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Runs the plant side of one instance with the config's benchmark rig until the scenario
/// ends, a safe stop, or `stop`.
pub fn run(cfg: &PlantProcessConfig, opts: &PlantOptions, stop: &AtomicBool) -> Result<PlantReport, PlantError> {
    let rig = cfg
        .rig(&crate::plant_model::default_unpack_folder())
        .map_err(|e| PlantError::Rig(e.to_string()))?;
    run_rig(rig, cfg, opts, stop)
}

/// Runs the plant side of one instance with any rig, on the clock of `[realtime].mode`.
pub fn run_rig<R: Rig>(
    rig: R,
    cfg: &PlantProcessConfig,
    opts: &PlantOptions,
    stop: &AtomicBool,
) -> Result<PlantReport, PlantError> {
    let rt = &cfg.realtime;
    let period_s = cfg.run.controller_period_s;
    let margin_ns = s_to_ns(rt.spin_margin_s(period_s));
    match rt.mode {
        LoopMode::Realtime => {
            let deadline_ns = s_to_ns(rt.deadline_s(period_s));
            let clock = MonotonicClock::new(s_to_ns(period_s), deadline_ns, margin_ns);
            run_on(rig, clock, cfg, opts, stop)
        }
        LoopMode::Lockstep => {
            let clock = LockstepClock::new(s_to_ns(rt.lockstep_timeout_s), margin_ns);
            run_on(rig, clock, cfg, opts, stop)
        }
    }
}

fn run_on<R: Rig, C: Clock>(
    mut rig: R,
    clock: C,
    cfg: &PlantProcessConfig,
    opts: &PlantOptions,
    stop: &AtomicBool,
) -> Result<PlantReport, PlantError> {
    let instance = opts.instance.as_str();
    let rt = &cfg.realtime;
    let period_s = cfg.run.controller_period_s;
    let total = rig.total_samples();
    let node = wire_contract::ports::create_node(instance, NODE_PLANT)?;
    let iox_config = node.config().clone();
    let named_outputs = !rig.output_names().is_empty();
    let (mut p, watched) = ports::open_ports(&node, instance, cfg, named_outputs)?;
    // Before any sample, kept for recorders that subscribe later (history 1).
    let info = PlantInfo::new(
        rig.plant_name(),
        rig.output_names(),
        wire_contract::clock::monotonic_ns(),
    );
    let info_failed = p.publish_plant_info(&info);
    await_peers(&watched, &iox_config, cfg, opts, stop)?;

    // Connect to the controller's publisher now (the first receive maps its data segment),
    // not at the first tick.
    while let Ok(Some(_)) = p.actuator.receive() {}
    let scheduling = os::prepare("plant-rt", opts.rt, rt.rt_priority, rt.plant_cpu);
    let mut lp = Loop {
        clock,
        ports: p,
        stop,
        mode: rt.mode,
        wait: rt.wait,
        limit_n: rt.command_limit_n,
        settler: Settler::new(rt.on_miss, rt.stop_after_consecutive_misses),
        peer: PeerTracker::new(
            PeerWatch::new(&iox_config, NODE_CONTROLLER),
            s_to_ns(rt.liveness_check_interval_s),
        ),
        refused: 0,
        stale: 0,
        receive_errors: 0,
        publish_errors: u64::from(info_failed),
        notify_calls: 0,
        overruns: 0,
        events: Vec::with_capacity(MAX_EVENT_RECORDS),
        recorded: opts.record_steps.then(|| Vec::with_capacity(total as usize)),
        wakeup: LatencyRecorder::new(),
        round_trip: LatencyRecorder::new(),
        execution: LatencyRecorder::new(),
    };
    // A settling time before tick 0, so that the controller's subscriber connects to the
    // sensor publisher (and maps its segment) before the first sample is due.
    lp.peer.learn_before_start();
    let period_ns = s_to_ns(period_s);
    let t0 = lp.clock.now_ns() + (2 * period_ns).max(STARTUP_SETTLE_NS);
    lp.event(EventKind::RunStarted, 0, t0, 0.0, "plant-rt started the run");
    lp.clock.start(t0);
    let end = lp.steps(&mut rig);
    let end_ns = lp.clock.now_ns();
    // The last sample: no answer expected.
    let mut last = rig.reading();
    last.step = end.next;
    let mut last_truth = rig.true_state();
    last_truth.step = end.next;
    lp.publish_truth(&last_truth, rig.outputs());
    lp.publish_sensor(&last, SENSOR_FLAG_END_OF_RUN);
    lp.event(EventKind::RunEnded, end.next, end_ns, 0.0, "plant-rt ended the run");
    let realtime = rt.mode == LoopMode::Realtime;
    Ok(PlantReport {
        instance: instance.to_string(),
        mode: rt.mode.name(),
        wait: rt.wait.name(),
        on_miss: rt.on_miss.name(),
        ended: end.ended,
        plant_fault: rig.fault().map(str::to_string),
        steps: end.settled,
        total_steps: total,
        metrics: rig.metrics(),
        misses: lp.settler.misses,
        refused_samples: lp.refused,
        stale_answers: lp.stale,
        receive_errors: lp.receive_errors,
        liveness_errors: lp.peer.liveness_errors,
        publish_errors: lp.publish_errors,
        timing: PlantTiming {
            clock_source: CLOCK_SOURCE,
            scheduling,
            period_s,
            deadline_s: rt.deadline_s(period_s),
            spin_margin_s: rt.spin_margin_s(period_s),
            wakeup_error: realtime.then(|| lp.wakeup.summary()),
            round_trip: lp.round_trip.summary(),
            controller_execution: lp.execution.summary(),
            liveness_check: lp.peer.cost.summary(),
            event_deadline_overruns: lp.overruns,
            wall_time_s: end_ns.saturating_sub(t0) as f64 * 1e-9,
        },
        events: lp.events,
        recorded: lp.recorded.unwrap_or_default(),
    })
}
