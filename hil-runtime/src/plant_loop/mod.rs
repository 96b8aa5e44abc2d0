//! The plant loop: the [`SimulatedRig`] step protocol over the wire contract.
//!
//! At tick n the plant settles the answer to sensor sample n-1 (on time, or a miss handled
//! by the policy), advances the rig one controller period with the resulting command,
//! publishes sensor sample n and the ground truth, and waits for the answer to n until the
//! deadline (real-time mode) or until it arrives (lockstep mode). Nothing in the per-step
//! path allocates, locks or formats: event texts are static, records go to preallocated
//! vectors, histograms do not grow.
//!
//! - [`config`]: the config sections the plant side reads.

pub mod config;

use crate::clock::{CLOCK_SOURCE, monotonic_ns, s_to_ns, wait_until_ns};
use crate::liveness::PeerWatch;
use crate::os::{self, SchedulingReport};
use crate::stats::{LatencyRecorder, LatencySummary};
use crate::{LoopMode, MissPolicy, WaitStrategy};
use config::PlantProcessConfig;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::{Notifier, NotifierNotifyError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use plant_rt::SensorReading;
use plant_rt::metrics::Metrics;
use plant_rt::rig::{SimulatedRig, TrueState};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use wire_contract::ports::{self, Ipc, NODE_CONTROLLER, NODE_PLANT, PeerStatus, PortError};
use wire_contract::validate::{ActuatorVerdict, check_actuator};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, Event, GroundTruth, SENSOR_FLAG_END_OF_RUN, SensorSample, StepTiming, Stream,
    answer, event_kind,
};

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

/// One settled step, as the in-process loop records it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordedStep {
    /// Step n.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Reference, m.
    pub reference_m: f64,
    /// Measured y of sensor sample n, m.
    pub y_measured_m: f64,
    /// True state at t_n.
    pub state: [f64; 4],
    /// True spring length at t_n, m.
    pub spring_length_m: f64,
    /// Command held over [t_n, t_{n+1}) (the answer, or the miss policy's), N.
    pub u_command_n: f64,
    /// Force on m1 at t_n, N.
    pub u_applied_n: f64,
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Every step of the scenario ran.
    Completed,
    /// Stopped safely after too many consecutive misses.
    SafeStop,
    /// Stopped by SIGINT or SIGTERM.
    Interrupted,
    /// The state diverged (the metrics say when).
    Diverged,
}

/// Miss counts by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct MissCounts {
    /// Every miss.
    pub total: u64,
    /// Answer arrived after the deadline.
    pub late: u64,
    /// No answer.
    pub missing: u64,
    /// Only answers to other steps.
    pub wrong_sequence: u64,
    /// Command not finite.
    pub not_finite: u64,
    /// Command outside the plausibility range.
    pub out_of_range: u64,
    /// Only answers of another contract version.
    pub bad_version: u64,
    /// Longest run of consecutive misses.
    pub max_consecutive: u64,
}

impl MissCounts {
    /// Counts one miss of answer code `code` (an [`answer`] code other than `ON_TIME`);
    /// `max_consecutive` is the caller's.
    pub fn add(&mut self, code: u32) {
        self.total += 1;
        match code {
            answer::LATE => self.late += 1,
            answer::MISSING => self.missing += 1,
            answer::WRONG_SEQUENCE => self.wrong_sequence += 1,
            answer::NOT_FINITE => self.not_finite += 1,
            answer::OUT_OF_RANGE => self.out_of_range += 1,
            answer::BAD_VERSION => self.bad_version += 1,
            _ => {}
        }
    }
}

/// An event the plant published, kept for the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EventRecord {
    /// [`event_kind`] code.
    pub kind: u32,
    /// Step.
    pub step: u64,
    /// CLOCK_MONOTONIC, ns.
    pub monotonic_ns: u64,
    /// Kind-dependent value.
    pub value: f64,
    /// Static text.
    pub text: &'static str,
}

/// Timing of the run.
#[derive(Debug, Clone, Serialize)]
pub struct PlantTiming {
    /// `CLOCK_MONOTONIC`.
    pub clock_source: &'static str,
    /// Scheduling actually in force.
    pub scheduling: SchedulingReport,
    /// Controller period, s.
    pub period_s: f64,
    /// Answer deadline after each tick, s.
    pub deadline_s: f64,
    /// Sleep-to-this-before-the-tick margin, s.
    pub spin_margin_s: f64,
    /// Wake-up minus tick (real-time mode only).
    pub wakeup_error: Option<LatencySummary>,
    /// Sensor publish to the plant's receipt of the answer (on-time and late answers; a late
    /// answer's receipt is seen at the next tick, an upper bound).
    pub round_trip: LatencySummary,
    /// The answers' `published - received` (controller execution).
    pub controller_execution: LatencySummary,
    /// Duration of the node-liveness checks made at misses.
    pub liveness_check: LatencySummary,
    /// Notifications on `sensor_ready` that iceoryx2 reported past the event service's
    /// deadline (the plant itself overran), the first one after creation not counted.
    pub event_deadline_overruns: u64,
    /// Wall time from the first tick to the end, s.
    pub wall_time_s: f64,
}

/// What a plant run produced.
#[derive(Debug, Clone, Serialize)]
pub struct PlantReport {
    /// Instance name.
    pub instance: String,
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// `busy_poll` or `event`.
    pub wait: &'static str,
    /// `hold_last` or `zero`.
    pub on_miss: &'static str,
    /// Why the run ended.
    pub ended: EndReason,
    /// Steps settled (answered or missed).
    pub steps: u64,
    /// Steps of the scenario.
    pub total_steps: u64,
    /// The paper's metrics of the simulated run.
    pub metrics: Metrics,
    /// Misses by kind.
    pub misses: MissCounts,
    /// Samples refused (bad version, impossible sequence).
    pub refused_samples: u64,
    /// Answers to earlier steps that arrived after their step was settled (discarded).
    pub stale_answers: u64,
    /// Failed `receive` calls.
    pub receive_errors: u64,
    /// Failed iceoryx2 node listings (liveness checks).
    pub liveness_errors: u64,
    /// Failed loans or sends.
    pub publish_errors: u64,
    /// Events published (the first 4096).
    pub events: Vec<EventRecord>,
    /// Timing.
    pub timing: PlantTiming,
    /// Every settled step (empty unless requested).
    #[serde(skip)]
    pub recorded: Vec<RecordedStep>,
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

/// How the answer to the step being waited on came out.
#[derive(Debug, Clone, Copy)]
struct StepAnswer {
    code: u32,
    u_n: f64,
    round_trip_ns: u64,
    execution_ns: u64,
}

impl StepAnswer {
    const NONE: StepAnswer = StepAnswer {
        code: answer::MISSING,
        u_n: 0.0,
        round_trip_ns: 0,
        execution_ns: 0,
    };
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Peer {
    /// Not yet answered validly.
    Unknown,
    /// Answering.
    Connected,
    /// Alive but silent (reported).
    Silent,
    /// Dead or gone (reported).
    Dead,
}

const MAX_EVENT_RECORDS: usize = 4096;
/// Time between the peers' arrival and tick 0, ns.
const STARTUP_SETTLE_NS: u64 = 50_000_000;

fn event_text(kind: u32, value: u32) -> &'static str {
    match (kind, value) {
        (event_kind::DEADLINE_MISS, answer::LATE) => "answer arrived after the deadline",
        (event_kind::DEADLINE_MISS, answer::MISSING) => "no answer by the deadline",
        (event_kind::DEADLINE_MISS, answer::WRONG_SEQUENCE) => "only answers to other steps",
        (event_kind::DEADLINE_MISS, answer::NOT_FINITE) => "command not finite",
        (event_kind::DEADLINE_MISS, answer::OUT_OF_RANGE) => "command outside the plausibility range",
        (event_kind::DEADLINE_MISS, answer::BAD_VERSION) => "only answers of another contract version",
        (event_kind::SAMPLE_REFUSED, answer::BAD_VERSION) => "actuator sample of another contract version refused",
        (event_kind::SAMPLE_REFUSED, _) => "actuator sample for a step not yet published refused",
        _ => "",
    }
}

/// A loaned, not yet written sensor sample.
type SensorSlot = iceoryx2::sample_mut_uninit::SampleMutUninit<Ipc, std::mem::MaybeUninit<SensorSample>, ()>;

struct Ports {
    sensor: Publisher<Ipc, SensorSample, ()>,
    /// The next sensor sample, loaned after the previous step's answer: off the tick's path.
    next_sensor: Option<SensorSlot>,
    truth: Publisher<Ipc, GroundTruth, ()>,
    timing: Publisher<Ipc, StepTiming, ()>,
    events: Publisher<Ipc, Event, ()>,
    actuator: Subscriber<Ipc, ActuatorSample, ()>,
    sensor_ready: Notifier<Ipc>,
    actuator_ready: Option<Listener<Ipc>>,
}

struct Loop<'a> {
    watch: PeerWatch,
    ports: Ports,
    stop: &'a AtomicBool,
    mode: LoopMode,
    wait: WaitStrategy,
    limit_n: f64,
    deadline_ns: u64,
    lockstep_timeout_ns: u64,
    liveness_interval_ns: u64,
    // state
    misses: MissCounts,
    consecutive: u64,
    refused: u64,
    stale: u64,
    receive_errors: u64,
    liveness_errors: u64,
    events: Vec<EventRecord>,
    peer: Peer,
    last_valid_ns: u64,
    next_liveness_ns: u64,
    consecutive_unanswered: u64,
    liveness_cost: LatencyRecorder,
    wakeup: LatencyRecorder,
    round_trip: LatencyRecorder,
    execution: LatencyRecorder,
    notify_calls: u64,
    overruns: u64,
    publish_errors: u64,
}

impl Loop<'_> {
    fn event(&mut self, kind: u32, step: u64, at_ns: u64, value: f64, text: &'static str) {
        if let Ok(s) = self.ports.events.loan_uninit() {
            let e = Event::new(kind, step, at_ns, value, text);
            if s.write_payload(e).send().is_err() {
                self.publish_errors += 1;
            }
        } else {
            self.publish_errors += 1;
        }
        if self.events.len() < MAX_EVENT_RECORDS {
            self.events.push(EventRecord {
                kind,
                step,
                monotonic_ns: at_ns,
                value,
                text,
            });
        }
    }

    /// Loans the next sensor sample ahead of its tick (a failed loan is retried at the tick).
    fn loan_next_sensor(&mut self) {
        if self.ports.next_sensor.is_none() {
            self.ports.next_sensor = self.ports.sensor.loan_uninit().ok();
        }
    }

    fn publish_sensor(&mut self, r: &SensorReading, flags: u32) -> u64 {
        let slot = match self.ports.next_sensor.take() {
            Some(s) => Ok(s),
            None => self.ports.sensor.loan_uninit(),
        };
        let published = monotonic_ns();
        let sample = SensorSample {
            contract_version: CONTRACT_VERSION,
            flags,
            sequence: r.step,
            sim_time_s: r.time_s,
            published_monotonic_ns: published,
            y_measured_m: r.y_m,
            state_measured: r.state_measured,
            reference_m: r.reference_m,
        };
        match slot {
            Ok(s) => {
                if s.write_payload(sample).send().is_err() {
                    self.publish_errors += 1;
                }
            }
            Err(_) => self.publish_errors += 1,
        }
        self.notify_calls += 1;
        if let Err(NotifierNotifyError::MissedDeadline) = self.ports.sensor_ready.notify() {
            // iceoryx2 measures the deadline from the service's creation: the first
            // notification of a run may report a miss that is none. In lockstep mode the
            // pace is the answers', and a silence longer than the deadline is none either.
            if self.notify_calls > 1 && self.mode == LoopMode::Realtime {
                self.overruns += 1;
            }
        }
        published
    }

    /// Publishes the ground truth of a step: for recorders, off the sensor-to-actuator path
    /// (after the answer is in, or its deadline passed).
    fn publish_truth(&mut self, t: &TrueState) {
        let truth = GroundTruth {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            sequence: t.step,
            sim_time_s: t.time_s,
            state: t.state,
            spring_length_m: t.spring_length_m,
            u_held_n: t.u_held_n,
            u_applied_n: t.u_applied_n,
        };
        match self.ports.truth.loan_uninit() {
            Ok(s) => {
                if s.write_payload(truth).send().is_err() {
                    self.publish_errors += 1;
                }
            }
            Err(_) => self.publish_errors += 1,
        }
    }

    /// Waits for the answer to step `n` until `until_ns`.
    fn await_answer(&mut self, n: u64, published_ns: u64, until_ns: u64) -> StepAnswer {
        let mut last_bad = answer::MISSING;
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
                let now = monotonic_ns();
                let verdict = check_actuator(&s, n, self.limit_n);
                match verdict {
                    ActuatorVerdict::Answer(u) => {
                        return StepAnswer {
                            code: answer::ON_TIME,
                            u_n: u,
                            round_trip_ns: now.saturating_sub(published_ns),
                            execution_ns: s.published_monotonic_ns.saturating_sub(s.received_monotonic_ns),
                        };
                    }
                    ActuatorVerdict::NotFinite | ActuatorVerdict::OutOfRange => {
                        return StepAnswer {
                            code: verdict.code(),
                            u_n: 0.0,
                            round_trip_ns: now.saturating_sub(published_ns),
                            execution_ns: s.published_monotonic_ns.saturating_sub(s.received_monotonic_ns),
                        };
                    }
                    ActuatorVerdict::Stale => self.stale += 1,
                    ActuatorVerdict::Future | ActuatorVerdict::BadVersion => {
                        self.refused += 1;
                        last_bad = verdict.code();
                        self.event(
                            event_kind::SAMPLE_REFUSED,
                            n,
                            now,
                            f64::from(verdict.code()),
                            event_text(event_kind::SAMPLE_REFUSED, verdict.code()),
                        );
                    }
                }
            }
            let now = monotonic_ns();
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
                    if l.timed_wait(|_| {}, Duration::from_nanos(left)).is_err() {
                        self.receive_errors += 1;
                    }
                }
                _ => std::hint::spin_loop(),
            }
        }
    }

    /// At every miss: liveness of the controller. While a live controller process is known,
    /// only the kernel is asked whether it still runs (cheap, no allocation, at every miss of
    /// a streak however long); a process that exited or began to exit is reported dead at
    /// once, before any node listing. The iceoryx2 node check (which lists nodes and
    /// allocates) runs when no process is known, and for the silence report, at most every
    /// liveness interval.
    fn check_peer(&mut self, n: u64) {
        let now = monotonic_ns();
        let silent_ns = if self.last_valid_ns == 0 {
            0
        } else {
            now.saturating_sub(self.last_valid_ns)
        };
        let since_s = silent_ns as f64 * 1e-9;
        let running = self.watch.process_running();
        if running == Some(false) {
            self.watch.mark_dead();
            if self.peer != Peer::Dead {
                self.peer = Peer::Dead;
                self.event(
                    event_kind::PEER_DEAD,
                    n,
                    monotonic_ns(),
                    since_s,
                    "controller process died (exiting or exited)",
                );
            }
            return;
        }
        let due = now >= self.next_liveness_ns;
        let full = match running {
            Some(_) => due && self.peer == Peer::Connected && silent_ns >= self.liveness_interval_ns,
            None => due,
        };
        if !full {
            return;
        }
        self.next_liveness_ns = now + self.liveness_interval_ns;
        let status = self.watch.refresh();
        let done = monotonic_ns();
        self.liveness_cost.record(done - now);
        match status {
            Ok(PeerStatus::Dead) if self.peer != Peer::Dead => {
                self.peer = Peer::Dead;
                self.event(
                    event_kind::PEER_DEAD,
                    n,
                    done,
                    since_s,
                    "controller process died (node dead)",
                );
            }
            Ok(PeerStatus::Absent) if self.peer != Peer::Dead && self.peer != Peer::Unknown => {
                self.peer = Peer::Dead;
                self.event(
                    event_kind::PEER_DEAD,
                    n,
                    done,
                    since_s,
                    "controller gone (no controller node)",
                );
            }
            Ok(PeerStatus::Alive) if self.peer == Peer::Connected && silent_ns >= self.liveness_interval_ns => {
                self.peer = Peer::Silent;
                self.event(
                    event_kind::PEER_SILENT,
                    n,
                    done,
                    since_s,
                    "controller alive but not answering",
                );
            }
            Err(_) => self.liveness_errors += 1,
            _ => {}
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
            let now = monotonic_ns();
            match check_actuator(&s, n, self.limit_n) {
                v @ (ActuatorVerdict::Answer(_) | ActuatorVerdict::NotFinite | ActuatorVerdict::OutOfRange)
                    if a.code == answer::MISSING
                        || a.code == answer::WRONG_SEQUENCE
                        || a.code == answer::BAD_VERSION =>
                {
                    // A late command that is not finite or out of range is told as such.
                    a.code = match v {
                        ActuatorVerdict::Answer(_) => answer::LATE,
                        other => other.code(),
                    };
                    a.round_trip_ns = now.saturating_sub(published_ns);
                    a.execution_ns = s.published_monotonic_ns.saturating_sub(s.received_monotonic_ns);
                }
                ActuatorVerdict::BadVersion | ActuatorVerdict::Future => {
                    self.refused += 1;
                    let code = check_actuator(&s, n, self.limit_n).code();
                    if a.code == answer::MISSING {
                        a.code = code;
                    }
                    self.event(
                        event_kind::SAMPLE_REFUSED,
                        n,
                        now,
                        f64::from(code),
                        event_text(event_kind::SAMPLE_REFUSED, code),
                    );
                }
                _ => self.stale += 1,
            }
        }
    }

    fn publish_timing(&mut self, t: &StepTiming) {
        match self.ports.timing.loan_uninit() {
            Ok(s) => {
                if s.write_payload(*t).send().is_err() {
                    self.publish_errors += 1;
                }
            }
            Err(_) => self.publish_errors += 1,
        }
    }
}

fn open_ports(
    node: &iceoryx2::node::Node<Ipc>,
    instance: &str,
    cfg: &PlantProcessConfig,
) -> Result<(Ports, ports::PubSub<ActuatorSample>, ports::PubSub<GroundTruth>), PortError> {
    let period = cfg.run.controller_period_s;
    let ev_deadline = Some(cfg.realtime.event_service_deadline(period));
    let sensor = ports::open_stream::<SensorSample>(node, instance, Stream::Sensor)?;
    let actuator = ports::open_stream::<ActuatorSample>(node, instance, Stream::Actuator)?;
    let truth = ports::open_stream::<GroundTruth>(node, instance, Stream::GroundTruth)?;
    let timing = ports::open_stream::<StepTiming>(node, instance, Stream::Timing)?;
    let events = ports::open_stream::<Event>(node, instance, Stream::Events)?;
    let sensor_ready = ports::open_event(node, instance, Stream::SensorReady, ev_deadline)?;
    let actuator_ready = ports::open_event(node, instance, Stream::ActuatorReady, ev_deadline)?;
    let p = Ports {
        sensor: ports::publisher(&sensor, instance, Stream::Sensor)?,
        next_sensor: None,
        truth: ports::publisher(&truth, instance, Stream::GroundTruth)?,
        timing: ports::publisher(&timing, instance, Stream::Timing)?,
        events: ports::publisher(&events, instance, Stream::Events)?,
        actuator: ports::subscriber(&actuator, instance, Stream::Actuator, ports::LOOP_SUBSCRIBER_BUFFER)?,
        sensor_ready: ports::notifier(&sensor_ready, instance, Stream::SensorReady)?,
        actuator_ready: match cfg.realtime.wait {
            WaitStrategy::Event => Some(ports::listener(&actuator_ready, instance, Stream::ActuatorReady)?),
            WaitStrategy::BusyPoll => None,
        },
    };
    Ok((p, actuator, truth))
}

/// Runs the plant side of one instance until the scenario ends, a safe stop, or `stop`.
pub fn run(cfg: &PlantProcessConfig, opts: &PlantOptions, stop: &AtomicBool) -> Result<PlantReport, PlantError> {
    let instance = opts.instance.as_str();
    let rt = &cfg.realtime;
    let period_s = cfg.run.controller_period_s;
    let period_ns = s_to_ns(period_s);
    let mut rig: SimulatedRig = cfg.rig().map_err(|e| PlantError::Rig(e.to_string()))?;
    let total = rig.total_samples();
    let node = ports::create_node(instance, NODE_PLANT)?;
    let iox_config = node.config().clone();
    let (p, actuator_service, truth_service) = open_ports(&node, instance, cfg)?;

    // Start: a controller (an actuator publisher) and, if asked, a recorder.
    let startup_deadline = monotonic_ns() + s_to_ns(rt.startup_timeout_s);
    loop {
        let controller = actuator_service.dynamic_config().number_of_publishers() >= 1;
        let recorder = !opts.await_recorder || truth_service.dynamic_config().number_of_subscribers() >= 1;
        if controller && recorder {
            break;
        }
        if stop.load(Ordering::Relaxed) {
            return Err(PlantError::Interrupted);
        }
        if monotonic_ns() > startup_deadline {
            let what = if controller {
                format!("a recorder subscribed to {instance}/ground_truth")
            } else {
                format!("a controller publishing on {instance}/actuator")
            };
            return Err(PlantError::Startup(format!(
                "waited realtime.startup_timeout_s = {} s for {what}: none came",
                rt.startup_timeout_s
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    }

    // Connect to the controller's publisher now (the first receive maps its data segment),
    // not at the first tick.
    while let Ok(Some(_)) = p.actuator.receive() {}
    let scheduling = os::prepare("plant-rt", opts.rt, rt.rt_priority, rt.plant_cpu);
    let mut recorded = Vec::with_capacity(if opts.record_steps { total as usize } else { 0 });
    let mut lp = Loop {
        watch: PeerWatch::new(&iox_config, NODE_CONTROLLER),
        ports: p,
        stop,
        mode: rt.mode,
        wait: rt.wait,
        limit_n: rt.command_limit_n,
        deadline_ns: s_to_ns(rt.deadline_s(period_s)),
        lockstep_timeout_ns: s_to_ns(rt.lockstep_timeout_s),
        liveness_interval_ns: s_to_ns(rt.liveness_check_interval_s),
        misses: MissCounts::default(),
        consecutive: 0,
        refused: 0,
        stale: 0,
        receive_errors: 0,
        liveness_errors: 0,
        events: Vec::with_capacity(MAX_EVENT_RECORDS),
        peer: Peer::Unknown,
        last_valid_ns: 0,
        next_liveness_ns: 0,
        consecutive_unanswered: 0,
        liveness_cost: LatencyRecorder::new(),
        wakeup: LatencyRecorder::new(),
        round_trip: LatencyRecorder::new(),
        execution: LatencyRecorder::new(),
        notify_calls: 0,
        overruns: 0,
        publish_errors: 0,
    };
    let margin_ns = s_to_ns(rt.spin_margin_s);
    let realtime = lp.mode == LoopMode::Realtime;
    // A settling time before tick 0, so that the controller's subscriber connects to the
    // sensor publisher (and maps its segment) before the first sample is due.
    let t0 = monotonic_ns() + (2 * period_ns).max(STARTUP_SETTLE_NS);
    lp.event(event_kind::RUN_STARTED, 0, t0, 0.0, "plant-rt started the run");
    if !realtime {
        // Lockstep has no ticks, but the same settling time before sample 0.
        wait_until_ns(t0, margin_ns);
    }

    let mut ended = EndReason::Completed;
    let mut last_cmd = 0.0;
    let mut n: u64 = 0;
    let mut settled: u64 = 0;
    let mut pending = StepAnswer::NONE;
    let mut prev_reading = rig.reading();
    let mut prev_truth = rig.true_state();
    let mut prev_tick = t0;
    let mut prev_wake_err: i64 = 0;
    let mut prev_published = t0;
    lp.loan_next_sensor();
    loop {
        // Tick n.
        let (tick, wake_err) = if realtime {
            let tick = t0 + n * period_ns;
            let woke = wait_until_ns(tick, margin_ns);
            let err = woke - tick;
            lp.wakeup.record(err);
            (tick, err as i64)
        } else {
            (monotonic_ns(), 0)
        };
        if n > 0 {
            // Settle step n-1.
            let step = n - 1;
            settled += 1;
            let mut a = pending;
            if realtime {
                lp.drain_late(step, &mut a, prev_published);
            }
            if a.round_trip_ns > 0 {
                lp.round_trip.record(a.round_trip_ns);
                lp.execution.record(a.execution_ns);
            }
            let applied = if a.code == answer::ON_TIME {
                lp.consecutive = 0;
                a.u_n
            } else {
                lp.misses.add(a.code);
                lp.consecutive += 1;
                lp.misses.max_consecutive = lp.misses.max_consecutive.max(lp.consecutive);
                let deadline_at = if realtime { prev_tick + lp.deadline_ns } else { tick };
                lp.event(
                    event_kind::DEADLINE_MISS,
                    step,
                    deadline_at,
                    f64::from(a.code),
                    event_text(event_kind::DEADLINE_MISS, a.code),
                );
                match rt.on_miss {
                    MissPolicy::HoldLast => last_cmd,
                    MissPolicy::Zero => 0.0,
                }
            };
            if opts.record_steps {
                recorded.push(RecordedStep {
                    step,
                    time_s: prev_reading.time_s,
                    reference_m: prev_reading.reference_m,
                    y_measured_m: prev_reading.y_m,
                    state: prev_truth.state,
                    spring_length_m: prev_truth.spring_length_m,
                    u_command_n: applied,
                    u_applied_n: prev_truth.u_applied_n,
                });
            }
            lp.publish_timing(&StepTiming {
                contract_version: CONTRACT_VERSION,
                answer: a.code,
                sequence: step,
                tick_monotonic_ns: prev_tick,
                wakeup_error_ns: prev_wake_err,
                round_trip_ns: a.round_trip_ns,
                controller_execution_ns: a.execution_ns,
                misses_total: lp.misses.total,
            });
            if let Some(k) = rt.stop_after_consecutive_misses
                && lp.consecutive >= k
            {
                ended = EndReason::SafeStop;
                lp.event(
                    event_kind::SAFE_STOP,
                    step,
                    monotonic_ns(),
                    lp.consecutive as f64,
                    "safe stop: too many consecutive misses, zero force",
                );
                break;
            }
            last_cmd = applied;
            rig.advance(applied);
            if rig.finished() {
                if rig.diverged() {
                    ended = EndReason::Diverged;
                }
                break;
            }
        }
        if lp.stop.load(Ordering::Relaxed) {
            ended = EndReason::Interrupted;
            break;
        }
        // Publish sensor sample n and wait for its answer.
        prev_reading = rig.reading();
        prev_truth = rig.true_state();
        let published = lp.publish_sensor(&prev_reading, 0);
        let until = if realtime {
            tick + lp.deadline_ns
        } else {
            published + lp.lockstep_timeout_ns
        };
        pending = lp.await_answer(n, published, until);
        lp.publish_truth(&prev_truth);
        lp.loan_next_sensor();
        if pending.code == answer::ON_TIME {
            lp.last_valid_ns = published + pending.round_trip_ns;
            lp.next_liveness_ns = 0;
            lp.consecutive_unanswered = 0;
            if lp.peer != Peer::Connected {
                let first = lp.peer == Peer::Unknown;
                lp.peer = Peer::Connected;
                // Learn the (new) controller's process now, once per join, so that its death
                // is seen by the cheap kernel check at the first miss after it.
                if lp.watch.process_running() != Some(true) {
                    let t0 = monotonic_ns();
                    if lp.watch.refresh().is_err() {
                        lp.liveness_errors += 1;
                    }
                    lp.liveness_cost.record(monotonic_ns() - t0);
                }
                lp.event(
                    event_kind::PEER_JOINED,
                    n,
                    lp.last_valid_ns,
                    0.0,
                    if first {
                        "controller answering"
                    } else {
                        "controller rejoined"
                    },
                );
            }
        } else {
            lp.consecutive_unanswered += 1;
            lp.check_peer(n);
        }
        prev_tick = tick;
        prev_wake_err = wake_err;
        prev_published = published;
        n += 1;
    }
    let end_ns = monotonic_ns();
    // The last sample: no answer expected.
    let mut last = rig.reading();
    last.step = n;
    let mut last_truth = rig.true_state();
    last_truth.step = n;
    lp.publish_truth(&last_truth);
    lp.publish_sensor(&last, SENSOR_FLAG_END_OF_RUN);
    lp.event(event_kind::RUN_ENDED, n, end_ns, 0.0, "plant-rt ended the run");

    Ok(PlantReport {
        instance: instance.to_string(),
        mode: rt.mode.name(),
        wait: rt.wait.name(),
        on_miss: rt.on_miss.name(),
        ended,
        steps: settled,
        total_steps: total,
        metrics: rig.metrics(),
        misses: lp.misses,
        refused_samples: lp.refused,
        stale_answers: lp.stale,
        receive_errors: lp.receive_errors,
        liveness_errors: lp.liveness_errors,
        publish_errors: lp.publish_errors,
        events: lp.events,
        timing: PlantTiming {
            clock_source: CLOCK_SOURCE,
            scheduling,
            period_s,
            deadline_s: rt.deadline_s(period_s),
            spin_margin_s: rt.spin_margin_s,
            wakeup_error: realtime.then(|| lp.wakeup.summary()),
            round_trip: lp.round_trip.summary(),
            controller_execution: lp.execution.summary(),
            liveness_check: lp.liveness_cost.summary(),
            event_deadline_overruns: lp.overruns,
            wall_time_s: end_ns.saturating_sub(t0) as f64 * 1e-9,
        },
        recorded,
    })
}
