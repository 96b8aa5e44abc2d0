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
//! - [`faults`]: drop, delay, corrupt and freeze injected between the controller and the wire.

pub mod config;
pub mod faults;

use crate::clock::{CLOCK_SOURCE, monotonic_ns, s_to_ns, sleep_until_ns};
use crate::faults::FaultSpec;
use crate::os::{self, SchedulingReport};
use crate::stats::{LatencyRecorder, LatencySummary};
use crate::{LoopMode, WaitStrategy};
use config::ControllerProcessConfig;
use controller_rt::Controller;
use faults::Injector;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::update_connections::UpdateConnections;
use plant_rt::SensorReading;
use serde::Serialize;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use wire_contract::ports::{self, NODE_CONTROLLER, NODE_PLANT, PeerStatus, PortError};
use wire_contract::validate::{SensorRefusal, check_sensor};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, ControllerInfo, ControllerTelemetry, Event, MAX_RULES, SENSOR_FLAG_END_OF_RUN,
    SensorSample, Stream, event_kind,
};

/// Answers between two deliveries of the controller info to new subscribers.
const INFO_CONNECT_EVERY: u64 = 64;

/// Poll interval of a real-time busy-polling controller whose sample is overdue, ns.
const LATE_POLL_NS: u64 = 20_000;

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

/// What the fault injector did.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct InjectedCounts {
    /// Injections announced on `events`.
    pub injected: u64,
    /// Answers not sent (`drop`).
    pub dropped: u64,
    /// Answers sent with a replaced command (`corrupt`).
    pub corrupted: u64,
    /// Answers held back (`delay`).
    pub delayed: u64,
    /// Freezes.
    pub frozen: u64,
}

/// Why the controller ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerEnd {
    /// The plant sent its end-of-run sample.
    EndOfRun,
    /// The plant's process died (node dead).
    PlantDead,
    /// The plant's node disappeared without an end-of-run sample.
    PlantGone,
    /// No plant published within the start-up time.
    NoPlant,
    /// Stopped by SIGINT or SIGTERM.
    Interrupted,
}

impl ControllerEnd {
    /// Process exit status for this end: 0 for a normal end or a stop by signal, 3 when the
    /// plant is lost, 4 when no plant appeared.
    pub fn exit_status(self) -> u8 {
        match self {
            ControllerEnd::EndOfRun | ControllerEnd::Interrupted => 0,
            ControllerEnd::PlantDead | ControllerEnd::PlantGone => 3,
            ControllerEnd::NoPlant => 4,
        }
    }
}

/// What a controller run produced.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerReport {
    /// Instance name.
    pub instance: String,
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// `busy_poll` or `event`.
    pub wait: &'static str,
    /// Why it ended.
    pub ended: ControllerEnd,
    /// Sensor samples answered.
    pub answered: u64,
    /// Sensor samples never answered because a newer one replaced them in the one-sample
    /// queue before this process took them (gaps in the sequence numbers).
    pub skipped_samples: u64,
    /// Samples refused (bad version, non-finite values).
    pub refused_samples: u64,
    /// Controller resets (the plant's sequence went backwards: a new run).
    pub resets: u64,
    /// Notifications on `actuator_ready` that iceoryx2 reported past the service's deadline
    /// (the controller was silent too long), the first one after creation not counted.
    pub event_deadline_overruns: u64,
    /// Failed loans, sends or receives.
    pub port_errors: u64,
    /// `CLOCK_MONOTONIC`.
    pub clock_source: &'static str,
    /// Scheduling actually in force.
    pub scheduling: SchedulingReport,
    /// Wall time of `Controller::step`.
    pub execution: LatencySummary,
    /// Sensor sample published (plant) to received (controller).
    pub sensor_latency: LatencySummary,
    /// Received to answer published (check, step, loan, write).
    pub receive_to_publish: LatencySummary,
    /// What the fault injector did.
    pub faults: InjectedCounts,
    /// Names of the rules whose firing strengths the telemetry carries, in order (the first
    /// [`MAX_RULES`]; empty for controllers without rules).
    pub rule_names: Vec<String>,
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
    let period_ns = s_to_ns(period_s);
    let mut controller: Controller = cfg
        .controller()
        .map_err(|e| ControllerRunError::Controller(e.to_string()))?;
    let mut rule_names = controller.rule_names();
    rule_names.truncate(MAX_RULES);
    let node = ports::create_node(instance, NODE_CONTROLLER)?;
    let iox_config = node.config().clone();
    let ev_deadline = Some(rt.event_service_deadline(period_s));
    let realtime = rt.mode == LoopMode::Realtime;
    // Order matters: the sensor subscriber (and listener) exist before the actuator
    // publisher, whose appearance tells the plant that it may start.
    let sensor_service = ports::open_stream::<SensorSample>(&node, instance, Stream::Sensor)?;
    let sensor = ports::subscriber(&sensor_service, instance, Stream::Sensor, ports::NEWEST_SAMPLE_BUFFER)?;
    let sensor_ready_service = ports::open_event(&node, instance, Stream::SensorReady, ev_deadline)?;
    let sensor_ready = match rt.wait {
        WaitStrategy::Event => Some(ports::listener(&sensor_ready_service, instance, Stream::SensorReady)?),
        WaitStrategy::BusyPoll => None,
    };
    let telemetry_service = ports::open_stream::<ControllerTelemetry>(&node, instance, Stream::Telemetry)?;
    let telemetry = ports::publisher(&telemetry_service, instance, Stream::Telemetry)?;
    let events_service = ports::open_stream::<Event>(&node, instance, Stream::Events)?;
    let events = ports::publisher(&events_service, instance, Stream::Events)?;
    let actuator_ready_service = ports::open_event(&node, instance, Stream::ActuatorReady, ev_deadline)?;
    let actuator_ready = ports::notifier(&actuator_ready_service, instance, Stream::ActuatorReady)?;
    // Who this controller is and what its rules are called, once, kept by the service for
    // recorders that join later (they receive it at the next update_connections).
    let info_service = ports::open_stream::<ControllerInfo>(&node, instance, Stream::ControllerInfo)?;
    let info = ports::publisher(&info_service, instance, Stream::ControllerInfo)?;
    let info_sample = ControllerInfo::new(cfg.controller.kind(), &rule_names, monotonic_ns());
    let info_sent = match info.loan_uninit() {
        Ok(s) => s.write_payload(info_sample).send().is_ok(),
        Err(_) => false,
    };
    let actuator_service = ports::open_stream::<ActuatorSample>(&node, instance, Stream::Actuator)?;
    let actuator = ports::publisher(&actuator_service, instance, Stream::Actuator)?;

    let scheduling = os::prepare("controller-rt", opts.rt, rt.rt_priority, rt.controller_cpu);
    // Silence longer than this makes the controller check the plant's liveness: the event
    // service's deadline in real-time mode, the liveness interval in lockstep.
    let silence_ns = if realtime {
        s_to_ns(period_s + rt.deadline_s(period_s))
    } else {
        s_to_ns(rt.liveness_check_interval_s)
    };
    let liveness_interval_ns = s_to_ns(rt.liveness_check_interval_s);
    // Busy-polling in real time: spin the whole period, or (SCHED_FIFO, or when configured)
    // sleep after each answer until this long before the next sample is due.
    let sleep_margin_ns = if realtime && rt.wait == WaitStrategy::BusyPoll {
        rt.controller_spin_margin_ns(period_s, scheduling.policy == "SCHED_FIFO")
    } else {
        None
    };
    let started = monotonic_ns();
    let no_plant_after_ns = started + 2 * s_to_ns(rt.startup_timeout_s);

    let mut execution = LatencyRecorder::new();
    let mut sensor_latency = LatencyRecorder::new();
    let mut receive_to_publish = LatencyRecorder::new();
    let mut answered = 0u64;
    let mut skipped = 0u64;
    let mut refused = 0u64;
    let mut resets = 0u64;
    let mut overruns = 0u64;
    let mut notify_calls = 0u64;
    let mut port_errors = u64::from(!info_sent);
    let mut last_seq: Option<u64> = None;
    let mut last_rx_ns = started;
    let mut next_liveness_ns = 0u64;
    let mut seen_plant = false;
    let deadline_ns = s_to_ns(rt.deadline_s(period_s));
    let mut spin_until_ns = u64::MAX;
    // The next answer's sample, loaned while waiting (a failed loan is retried at the answer).
    let mut next_answer = actuator.loan_uninit().ok();

    let event_errors = Cell::new(0u64);
    let publish_raw = |e: &Event| {
        let sent = match events.loan_uninit() {
            Ok(s) => s.write_payload(*e).send().is_ok(),
            Err(_) => false,
        };
        if !sent {
            event_errors.set(event_errors.get() + 1);
        }
    };
    let publish_event = |kind: u32, seq: u64, value: f64, text: &'static str| -> bool {
        match events.loan_uninit() {
            Ok(s) => s
                .write_payload(Event::new(kind, seq, monotonic_ns(), value, text))
                .send()
                .is_ok(),
            Err(_) => false,
        }
    };
    let mut injector = Injector::new(&opts.faults);
    let mut publish_fault = |e: &Event| publish_raw(e);

    let ended = 'run: loop {
        // Wait for the newest valid sensor sample.
        let (sample, received_ns) = loop {
            // The queue holds one sample, the newest (ports::NEWEST_SAMPLE_BUFFER).
            let mut newest: Option<SensorSample> = None;
            match sensor.receive() {
                Ok(Some(s)) => {
                    let s = *s.payload();
                    match check_sensor(&s) {
                        Ok(()) => newest = Some(s),
                        Err(why) => {
                            refused += 1;
                            if !publish_event(
                                event_kind::SAMPLE_REFUSED,
                                s.sequence,
                                f64::from(why.code()),
                                match why {
                                    SensorRefusal::BadVersion => "sensor sample of another contract version refused",
                                    SensorRefusal::NotFinite => "sensor sample with a non-finite value refused",
                                    SensorRefusal::Impossible => {
                                        "sensor sample with an impossible value, time or flag refused"
                                    }
                                },
                            ) {
                                port_errors += 1;
                            }
                        }
                    }
                }
                Ok(None) => {}
                Err(_) => port_errors += 1,
            }
            let now = monotonic_ns();
            if let Some(s) = newest {
                break (s, now);
            }
            if stop.load(Ordering::Relaxed) {
                break 'run ControllerEnd::Interrupted;
            }
            if now.saturating_sub(last_rx_ns) > silence_ns && now >= next_liveness_ns {
                next_liveness_ns = now + liveness_interval_ns;
                match ports::peer_status(&iox_config, NODE_PLANT) {
                    Ok(PeerStatus::Dead) => break 'run ControllerEnd::PlantDead,
                    Ok(PeerStatus::Absent) if seen_plant => break 'run ControllerEnd::PlantGone,
                    Ok(PeerStatus::Absent) if now > no_plant_after_ns => break 'run ControllerEnd::NoPlant,
                    Ok(PeerStatus::Alive) => seen_plant = true,
                    _ => {}
                }
            }
            match &sensor_ready {
                Some(l) => {
                    if l.timed_wait(|_| {}, Duration::from_nanos(silence_ns)).is_err() {
                        port_errors += 1;
                    }
                }
                // Real time: spin only around the sample's due time; when the plant is late,
                // poll with short sleeps so that a SCHED_FIFO controller never starves a
                // plant sharing its CPU.
                None if sleep_margin_ns.is_some() && now > spin_until_ns => sleep_until_ns(now + LATE_POLL_NS),
                None => std::hint::spin_loop(),
            }
        };
        seen_plant = true;
        last_rx_ns = received_ns;
        sensor_latency.record(received_ns.saturating_sub(sample.published_monotonic_ns));
        if sample.flags & SENSOR_FLAG_END_OF_RUN != 0 {
            injector.finish(sample.sequence, received_ns, &mut publish_fault);
            break 'run ControllerEnd::EndOfRun;
        }
        if let Some(freeze_ns) = injector.freeze_at(&sample, received_ns, &mut publish_fault) {
            // Alive and silent: no answer, no receive, until the freeze is over (or a stop).
            let until = received_ns.saturating_add(freeze_ns);
            while monotonic_ns() < until && !stop.load(Ordering::Relaxed) {
                sleep_until_ns(until.min(monotonic_ns() + 10_000_000));
            }
            injector.thawed(sample.sequence, monotonic_ns(), &mut publish_fault);
            last_rx_ns = monotonic_ns();
            spin_until_ns = u64::MAX;
            continue 'run;
        }
        match last_seq {
            Some(prev) if sample.sequence <= prev => {
                // The plant started a new run: start the controller afresh.
                controller.reset();
                resets += 1;
            }
            // Samples overwritten by newer ones before this process took them.
            Some(prev) => skipped = skipped.saturating_add(sample.sequence - prev - 1),
            None => {}
        }
        last_seq = Some(sample.sequence);
        let reading = SensorReading {
            step: sample.sequence,
            time_s: sample.sim_time_s,
            y_m: sample.y_measured_m,
            state_measured: sample.state_measured,
            reference_m: sample.reference_m,
        };
        let t_step = monotonic_ns();
        let mut u = controller.step(&reading);
        let t_done = monotonic_ns();
        let plan = if injector.is_empty() {
            faults::AnswerPlan::NORMAL
        } else {
            injector.plan(sample.sequence, t_done, &mut publish_fault)
        };
        if let Some(v) = plan.replace_n {
            u = v;
        }
        if plan.delay_ns > 0 {
            sleep_until_ns(monotonic_ns() + plan.delay_ns);
        }
        // The answer's sample was loaned after the previous answer, off this path.
        let slot = match next_answer.take() {
            Some(s) => Ok(s),
            None => actuator.loan_uninit(),
        };
        match slot {
            Ok(s) if plan.drop => next_answer = Some(s),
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
                    port_errors += 1;
                }
                receive_to_publish.record(published - received_ns);
            }
            Err(_) => port_errors += 1,
        }
        notify_calls += 1;
        if let Err(NotifierNotifyError::MissedDeadline) = actuator_ready.notify() {
            // The deadline clock starts at the service's creation: the first notification
            // may report a miss that is none; in lockstep mode none is one.
            if notify_calls > 1 && realtime {
                overruns += 1;
            }
        }
        execution.record(t_done - t_step);
        answered += 1;
        match telemetry.loan_uninit() {
            Ok(s) => {
                let t = telemetry_of(&controller, sample.sequence, t_done - t_step);
                if s.write_payload(t).send().is_err() {
                    port_errors += 1;
                }
            }
            Err(_) => port_errors += 1,
        }
        if next_answer.is_none() {
            next_answer = actuator.loan_uninit().ok();
        }
        if answered % INFO_CONNECT_EVERY == 1 && info.update_connections().is_err() {
            // Hands the kept info sample to recorders that subscribed since.
            port_errors += 1;
        }
        if let Some(margin_ns) = sleep_margin_ns {
            let due = sample.published_monotonic_ns.saturating_add(period_ns);
            spin_until_ns = due.saturating_add(deadline_ns);
            if due > margin_ns && monotonic_ns() + margin_ns < due {
                sleep_until_ns(due - margin_ns);
            }
        }
    };

    Ok(ControllerReport {
        instance: instance.to_string(),
        mode: rt.mode.name(),
        wait: rt.wait.name(),
        ended,
        answered,
        skipped_samples: skipped,
        refused_samples: refused,
        resets,
        event_deadline_overruns: overruns,
        port_errors: port_errors + event_errors.get(),
        clock_source: CLOCK_SOURCE,
        scheduling,
        execution: execution.summary(),
        sensor_latency: sensor_latency.summary(),
        receive_to_publish: receive_to_publish.summary(),
        faults: InjectedCounts {
            injected: injector.injected,
            dropped: injector.dropped,
            corrupted: injector.corrupted,
            delayed: injector.delayed,
            frozen: injector.frozen,
        },
        rule_names,
    })
}
