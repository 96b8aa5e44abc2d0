//! The controller loop: wait for the newest sensor sample, check it, step the controller,
//! publish the answer (then notify `actuator_ready`) and the telemetry. Nothing in the
//! per-step path allocates, locks or formats.
//!
//! In real-time mode with busy-polling the process spins the whole period (one core busy, the
//! lowest latency), except under SCHED_FIFO or when `realtime.controller_spin_margin_s` says
//! otherwise: then after each answer it sleeps until shortly before the next sample is due
//! (the answered sample's publish time plus one period, minus the margin) and spins only
//! then, so that a SCHED_FIFO controller stays clear of the kernel's real-time throttling.
//!
//! - [`config`]: the config sections the controller side reads;
//! - [`faults`]: drop, delay, corrupt and freeze injected between the controller and the wire;
//! - [`report`]: what a run reports (`controller.json`);
//! - [`pacing`]: the plant's liveness while waiting and the sleep between answers;
//! - [`sequence`]: skipped samples and new runs from the sequence numbers.

pub mod config;
pub mod faults;
pub mod pacing;
pub mod report;
pub mod sequence;

pub use report::{ControllerEnd, ControllerReport, InjectedCounts};

use crate::clock::{CLOCK_SOURCE, monotonic_ns, s_to_ns, sleep_until_ns};
use crate::faults::FaultSpec;
use crate::os;
use crate::stats::LatencyRecorder;
use crate::{LoopMode, WaitStrategy};
use config::ControllerProcessConfig;
use controller_rt::Controller;
use faults::{AnswerPlan, Injector};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::{Notifier, NotifierNotifyError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use pacing::{Idle, Pacing, PlantWatch};
use plant_rt::SensorReading;
use sequence::{SequenceTracker, SequenceVerdict};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use wire_contract::ports::{self, Ipc, NODE_CONTROLLER, NODE_PLANT, PortError};
use wire_contract::validate::{SensorRefusal, check_sensor};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, ControllerInfo, ControllerTelemetry, Event, EventKind, MAX_RULES,
    SENSOR_FLAG_END_OF_RUN, SensorSample, Stream,
};

/// A loaned, not yet written actuator sample.
type AnswerSlot = iceoryx2::sample_mut_uninit::SampleMutUninit<Ipc, std::mem::MaybeUninit<ActuatorSample>, ()>;

/// Options of one controller run that do not come from the config file.
#[derive(Debug, Clone)]
pub struct ControllerOptions {
    /// Instance name.
    pub instance: String,
    /// Ask for SCHED_FIFO and mlockall.
    pub rt: bool,
    /// The run's faults with their index in the run's list (kills are left to the launcher).
    pub faults: Vec<(usize, FaultSpec)>,
}

/// A controller run that could not start.
#[derive(Debug, thiserror::Error)]
pub enum ControllerRunError {
    /// A service or port could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The controller could not be built.
    #[error("{0}")]
    Controller(String),
}

/// The telemetry of a controller's last step, as controller-rt publishes it (and `testbench
/// simulate --rrd` records it): the estimate and `Q_L` (NaN where the controller has none)
/// and the first [`MAX_RULES`] rule firing strengths; borrowed and copied, nothing allocated.
pub fn telemetry_of(controller: &Controller, sequence: u64, execution_ns: u64) -> ControllerTelemetry {
    let intro = controller.introspection();
    let rules = intro.rule_firing.len().min(MAX_RULES);
    let mut rule_firing = [0.0; MAX_RULES];
    rule_firing[..rules].copy_from_slice(&intro.rule_firing[..rules]);
    ControllerTelemetry {
        contract_version: CONTRACT_VERSION,
        rule_count: rules as u32,
        sequence,
        estimate: intro.estimate.unwrap_or([f64::NAN; 4]),
        q_l: intro.q_l.unwrap_or(f64::NAN),
        execution_ns,
        rule_firing,
    }
}

/// The controller's ports on the wire.
struct Ports {
    sensor: Subscriber<Ipc, SensorSample, ()>,
    sensor_ready: Option<Listener<Ipc>>,
    telemetry: Publisher<Ipc, ControllerTelemetry, ()>,
    events: Publisher<Ipc, Event, ()>,
    actuator_ready: Notifier<Ipc>,
    info: Publisher<Ipc, ControllerInfo, ()>,
    actuator: Publisher<Ipc, ActuatorSample, ()>,
    /// The next answer's sample, loaned while waiting (a failed loan is retried at the answer).
    next_answer: Option<AnswerSlot>,
}

impl Ports {
    /// Opens every port of the controller side. Order matters: the sensor subscriber (and
    /// listener) exist before the actuator publisher, whose appearance tells the plant that
    /// it may start; the controller info is published before that too.
    fn open(
        node: &iceoryx2::node::Node<Ipc>,
        instance: &str,
        cfg: &ControllerProcessConfig,
        info: &ControllerInfo,
    ) -> Result<(Self, bool), PortError> {
        let rt = &cfg.realtime;
        let ev_deadline = Some(rt.event_service_deadline(cfg.run.controller_period_s));
        let sensor_service = ports::open_stream::<SensorSample>(node, instance, Stream::Sensor)?;
        let sensor = ports::subscriber(&sensor_service, instance, Stream::Sensor, ports::NEWEST_SAMPLE_BUFFER)?;
        let sensor_ready_service = ports::open_event(node, instance, Stream::SensorReady, ev_deadline)?;
        let sensor_ready = match rt.wait {
            WaitStrategy::Event => Some(ports::listener(&sensor_ready_service, instance, Stream::SensorReady)?),
            WaitStrategy::BusyPoll => None,
        };
        let telemetry_service = ports::open_stream::<ControllerTelemetry>(node, instance, Stream::Telemetry)?;
        let events_service = ports::open_stream::<Event>(node, instance, Stream::Events)?;
        let actuator_ready_service = ports::open_event(node, instance, Stream::ActuatorReady, ev_deadline)?;
        // Who this controller is and what its rules are called, once, kept by the service for
        // recorders that join later (they receive it at the next update_connections).
        let info_service = ports::open_stream::<ControllerInfo>(node, instance, Stream::ControllerInfo)?;
        let info_pub = ports::publisher(&info_service, instance, Stream::ControllerInfo)?;
        let info_sent = match info_pub.loan_uninit() {
            Ok(s) => s.write_payload(*info).send().is_ok(),
            Err(_) => false,
        };
        let actuator_service = ports::open_stream::<ActuatorSample>(node, instance, Stream::Actuator)?;
        let actuator = ports::publisher(&actuator_service, instance, Stream::Actuator)?;
        let next_answer = actuator.loan_uninit().ok();
        let p = Self {
            sensor,
            sensor_ready,
            telemetry: ports::publisher(&telemetry_service, instance, Stream::Telemetry)?,
            events: ports::publisher(&events_service, instance, Stream::Events)?,
            actuator_ready: ports::notifier(&actuator_ready_service, instance, Stream::ActuatorReady)?,
            info: info_pub,
            actuator,
            next_answer,
        };
        Ok((p, info_sent))
    }
}

/// The loop's state between samples.
struct Loop<'a> {
    ports: Ports,
    controller: Controller,
    injector: Injector,
    stop: &'a AtomicBool,
    realtime: bool,
    iox_config: iceoryx2::config::Config,
    watch: PlantWatch,
    pacing: Pacing,
    sequence: SequenceTracker,
    execution: LatencyRecorder,
    sensor_latency: LatencyRecorder,
    receive_to_publish: LatencyRecorder,
    answered: u64,
    refused: u64,
    overruns: u64,
    notify_calls: u64,
    port_errors: u64,
}

impl Loop<'_> {
    /// Publishes an event; a failed loan or send is counted.
    fn publish_event(&mut self, e: &Event) {
        let sent = match self.ports.events.loan_uninit() {
            Ok(s) => s.write_payload(*e).send().is_ok(),
            Err(_) => false,
        };
        if !sent {
            self.port_errors += 1;
        }
    }

    /// Takes the queued sensor sample (the newest: a one-sample queue), if it is valid.
    fn take_sample(&mut self) -> Option<SensorSample> {
        let s = match self.ports.sensor.receive() {
            Ok(Some(s)) => *s.payload(),
            Ok(None) => return None,
            Err(_) => {
                self.port_errors += 1;
                return None;
            }
        };
        match check_sensor(&s) {
            Ok(()) => Some(s),
            Err(why) => {
                self.refused += 1;
                let text = match why {
                    SensorRefusal::BadVersion => "sensor sample of another contract version refused",
                    SensorRefusal::NotFinite => "sensor sample with a non-finite value refused",
                    SensorRefusal::Impossible => "sensor sample with an impossible value, time or flag refused",
                };
                let e = Event::new(
                    EventKind::SampleRefused,
                    s.sequence,
                    monotonic_ns(),
                    f64::from(why.code().code()),
                    text,
                );
                self.publish_event(&e);
                None
            }
        }
    }

    /// Waits for the newest valid sensor sample; `Err` ends the run (the plant is gone, or a
    /// stop).
    fn wait_sample(&mut self) -> Result<(SensorSample, u64), ControllerEnd> {
        loop {
            let sample = self.take_sample();
            let now = monotonic_ns();
            if let Some(s) = sample {
                return Ok((s, now));
            }
            if self.stop.load(Ordering::Relaxed) {
                return Err(ControllerEnd::Interrupted);
            }
            let config = &self.iox_config;
            if let Some(end) = self.watch.check(now, || ports::peer_status(config, NODE_PLANT)) {
                return Err(end);
            }
            match &self.ports.sensor_ready {
                Some(l) => {
                    if wire_contract::ports::wait_notified(l, Duration::from_nanos(self.watch_wait_ns())).is_err() {
                        self.port_errors += 1;
                    }
                }
                None => match self.pacing.idle(now) {
                    Idle::SleepUntil(t) => sleep_until_ns(t),
                    Idle::Spin => std::hint::spin_loop(),
                },
            }
        }
    }

    /// How long an event wait blocks before the loop looks at the stop flag and the plant.
    fn watch_wait_ns(&self) -> u64 {
        self.watch.silence_ns()
    }

    /// Holds still (no answer, no receive) for a freeze of `freeze_ns` from `received_ns`.
    fn freeze(&mut self, seq: u64, received_ns: u64, freeze_ns: u64) {
        let until = received_ns.saturating_add(freeze_ns);
        while monotonic_ns() < until && !self.stop.load(Ordering::Relaxed) {
            sleep_until_ns(until.min(monotonic_ns() + 10_000_000));
        }
        self.inject(|inj, publish| inj.thawed(seq, monotonic_ns(), &mut |e| publish(e)));
        self.watch.quiet_since(monotonic_ns());
        self.pacing.forget_due();
    }

    /// Runs `f` on the injector with a publisher of its events (a failed loan or send is
    /// counted).
    fn inject<T>(&mut self, f: impl FnOnce(&mut Injector, &mut dyn FnMut(&Event)) -> T) -> T {
        let events = &self.ports.events;
        let errors = &mut self.port_errors;
        let mut publish = |e: &Event| {
            let sent = match events.loan_uninit() {
                Ok(s) => s.write_payload(*e).send().is_ok(),
                Err(_) => false,
            };
            if !sent {
                *errors += 1;
            }
        };
        f(&mut self.injector, &mut publish)
    }

    /// Steps the controller on `sample` and answers (or not, as the faults say).
    fn answer(&mut self, sample: &SensorSample, received_ns: u64) {
        if self.sequence.see(sample.sequence) == SequenceVerdict::NewRun {
            // The plant started a new run: start the controller afresh.
            self.controller.reset();
        }
        let reading = SensorReading {
            step: sample.sequence,
            time_s: sample.sim_time_s,
            y_m: sample.y_measured_m,
            state_measured: sample.state_measured,
            reference_m: sample.reference_m,
        };
        let t_step = monotonic_ns();
        let mut u = self.controller.step(&reading);
        let t_done = monotonic_ns();
        let plan = if self.injector.is_empty() {
            AnswerPlan::NORMAL
        } else {
            self.inject(|inj, publish| inj.plan(sample.sequence, t_done, &mut |e| publish(e)))
        };
        if let Some(v) = plan.replace_n {
            u = v;
        }
        if plan.delay_ns > 0 {
            sleep_until_ns(monotonic_ns() + plan.delay_ns);
        }
        // The answer's sample was loaned after the previous answer, off this path.
        let slot = match self.ports.next_answer.take() {
            Some(s) => Ok(s),
            None => self.ports.actuator.loan_uninit(),
        };
        match slot {
            Ok(s) if plan.drop => self.ports.next_answer = Some(s),
            Ok(s) => {
                let published = monotonic_ns();
                let answer = ActuatorSample {
                    contract_version: CONTRACT_VERSION,
                    flags: 0,
                    answers_sequence: sample.sequence,
                    u_command_n: u,
                    sensor_published_monotonic_ns: sample.published_monotonic_ns,
                    received_monotonic_ns: received_ns,
                    published_monotonic_ns: published,
                };
                if s.write_payload(answer).send().is_err() {
                    self.port_errors += 1;
                }
                self.receive_to_publish.record(published - received_ns);
            }
            Err(_) => self.port_errors += 1,
        }
        self.notify_calls += 1;
        if let Err(NotifierNotifyError::MissedDeadline) = self.ports.actuator_ready.notify() {
            // The deadline clock starts at the service's creation: the first notification
            // may report a miss that is none; in lockstep mode none is one.
            if self.notify_calls > 1 && self.realtime {
                self.overruns += 1;
            }
        }
        self.execution.record(t_done - t_step);
        self.answered += 1;
        self.after_answer(sample, t_done - t_step);
    }

    /// Off the sensor-to-actuator path: telemetry, the next loan, the info for late
    /// recorders, and the sleep until the next sample is near.
    fn after_answer(&mut self, sample: &SensorSample, execution_ns: u64) {
        let sent = match self.ports.telemetry.loan_uninit() {
            Ok(s) => s
                .write_payload(telemetry_of(&self.controller, sample.sequence, execution_ns))
                .send()
                .is_ok(),
            Err(_) => false,
        };
        if !sent {
            self.port_errors += 1;
        }
        if self.ports.next_answer.is_none() {
            self.ports.next_answer = self.ports.actuator.loan_uninit().ok();
        }
        if self.answered % crate::INFO_CONNECT_EVERY == 1 && self.ports.info.update_connections().is_err() {
            // Hands the kept info sample to recorders that subscribed since.
            self.port_errors += 1;
        }
        if let Some(t) = self.pacing.after_answer(sample.published_monotonic_ns, monotonic_ns()) {
            sleep_until_ns(t);
        }
    }

    /// Every sample of the run, until its end.
    fn samples(&mut self) -> ControllerEnd {
        loop {
            let (sample, received_ns) = match self.wait_sample() {
                Ok(s) => s,
                Err(end) => return end,
            };
            self.watch.received(received_ns);
            self.sensor_latency
                .record(received_ns.saturating_sub(sample.published_monotonic_ns));
            if sample.flags & SENSOR_FLAG_END_OF_RUN != 0 {
                self.inject(|inj, publish| inj.finish(sample.sequence, received_ns, &mut |e| publish(e)));
                return ControllerEnd::EndOfRun;
            }
            let freeze = self.inject(|inj, publish| inj.freeze_at(&sample, received_ns, &mut |e| publish(e)));
            if let Some(freeze_ns) = freeze {
                // Alive and silent: no answer, no receive, until the freeze is over (or a stop).
                self.freeze(sample.sequence, received_ns, freeze_ns);
                continue;
            }
            self.answer(&sample, received_ns);
        }
    }
}

/// Runs the controller side of one instance until the plant's end-of-run sample, the loss
/// of the plant, or `stop`.
pub fn run(
    cfg: &ControllerProcessConfig,
    opts: &ControllerOptions,
    stop: &AtomicBool,
) -> Result<ControllerReport, ControllerRunError> {
    let instance = opts.instance.as_str();
    let rt = &cfg.realtime;
    let period_s = cfg.run.controller_period_s;
    let controller: Controller = cfg
        .controller()
        .map_err(|e| ControllerRunError::Controller(e.to_string()))?;
    let mut rule_names = controller.rule_names();
    rule_names.truncate(MAX_RULES);
    // Scheduling and locked memory before the ports: the actuator publisher tells the plant
    // that the controller is ready, and mlockall of a process that has mapped the contract's
    // segments takes tens of milliseconds (65 ms measured), long enough to miss the first
    // samples of a 10 kHz run; mapped after it, the segments are locked as they are opened.
    let scheduling = os::prepare("controller-rt", opts.rt, rt.rt_priority, rt.controller_cpu);
    let node = ports::create_node(instance, NODE_CONTROLLER)?;
    let iox_config = node.config().clone();
    let realtime = rt.mode == LoopMode::Realtime;
    let info = ControllerInfo::new(cfg.controller.kind(), &rule_names, monotonic_ns());
    let (ports, info_sent) = Ports::open(&node, instance, cfg, &info)?;
    // Silence longer than this makes the controller check the plant's liveness: the event
    // service's deadline in real-time mode, the liveness interval in lockstep.
    let silence_ns = if realtime {
        s_to_ns(period_s + rt.deadline_s(period_s))
    } else {
        s_to_ns(rt.liveness_check_interval_s)
    };
    // Busy-polling in real time: spin the whole period, or (SCHED_FIFO, or when configured)
    // sleep after each answer until this long before the next sample is due.
    let sleep_margin_ns = if realtime && rt.wait == WaitStrategy::BusyPoll {
        rt.controller_spin_margin_ns(period_s, scheduling.policy == "SCHED_FIFO")
    } else {
        None
    };
    let started = monotonic_ns();
    let mut lp = Loop {
        ports,
        controller,
        injector: Injector::new(&opts.faults),
        stop,
        realtime,
        iox_config,
        watch: PlantWatch::new(
            silence_ns,
            s_to_ns(rt.liveness_check_interval_s),
            started,
            started + 2 * s_to_ns(rt.startup_timeout_s),
        ),
        pacing: Pacing::new(sleep_margin_ns, s_to_ns(period_s), s_to_ns(rt.deadline_s(period_s))),
        sequence: SequenceTracker::default(),
        execution: LatencyRecorder::new(),
        sensor_latency: LatencyRecorder::new(),
        receive_to_publish: LatencyRecorder::new(),
        answered: 0,
        refused: 0,
        overruns: 0,
        notify_calls: 0,
        port_errors: u64::from(!info_sent),
    };
    let ended = lp.samples();
    let inj = &lp.injector;
    Ok(ControllerReport {
        instance: instance.to_string(),
        mode: rt.mode.name(),
        wait: rt.wait.name(),
        ended,
        answered: lp.answered,
        skipped_samples: lp.sequence.skipped,
        refused_samples: lp.refused,
        resets: lp.sequence.resets,
        event_deadline_overruns: lp.overruns,
        port_errors: lp.port_errors,
        clock_source: CLOCK_SOURCE,
        scheduling,
        execution: lp.execution.summary(),
        sensor_latency: lp.sensor_latency.summary(),
        receive_to_publish: lp.receive_to_publish.summary(),
        faults: InjectedCounts {
            injected: inj.injected,
            dropped: inj.dropped,
            corrupted: inj.corrupted,
            delayed: inj.delayed,
            frozen: inj.frozen,
        },
        rule_names,
    })
}
