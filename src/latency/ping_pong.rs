//! The bare iceoryx2 ping-pong: what the wire contract's round trip costs with no plant and
//! no controller behind it. Two processes, the contract's payloads (`SensorSample` out,
//! `ActuatorSample` back) on the contract's services and QoS, paced at the loop's rate and
//! waiting as the loop does (spinning, or blocking on the event services), at the scheduling
//! the loop gets: the round trip of the loop is judged against this one.

use hil_runtime::WaitStrategy;
use hil_runtime::clock::{monotonic_ns, sleep_until_ns, wait_until_ns};
use hil_runtime::stats::{LatencyRecorder, LatencySummary};
use iceoryx2::prelude::PortFactory;
use serde::Serialize;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use wire_contract::ports::{self, NODE_CONTROLLER, NODE_PLANT};
use wire_contract::{ActuatorSample, CONTRACT_VERSION, SensorSample, Stream};

/// One ping-pong segment: who, how fast, how long.
#[derive(Debug, Clone, PartialEq)]
pub struct PingPongSpec {
    /// A fresh iceoryx2 instance of its own.
    pub instance: String,
    /// Period, ns.
    pub period_ns: u64,
    /// An answer later than this after its tick is late, ns (the loop's deadline).
    pub deadline_ns: u64,
    /// The ping sleeps to this long before each tick and spins the rest (the plant's
    /// margin); a SCHED_FIFO busy-polling pong sleeps to it before the next ping, ns.
    pub spin_margin_ns: u64,
    /// Length, s.
    pub seconds: f64,
    /// Spin or block on the event services.
    pub wait: WaitStrategy,
    /// SCHED_FIFO at this priority for both ends; `None`: SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// CPU of the ping (the plant's) and of the pong (the controller's).
    pub cpus: (Option<usize>, Option<usize>),
}

/// The round trips of one segment and, counted like the loop's misses, the answers later
/// than the deadline and those that never came before the next ping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PingPong {
    /// Ping published to pong received back, ns.
    pub round_trip: LatencySummary,
    /// Answers after the deadline.
    pub late: u64,
    /// Pings never answered before the next one.
    pub missing: u64,
}

/// The pong's command line after the executable: `latency-pong` of the `testbench` binary.
pub fn pong_args(spec: &PingPongSpec) -> Vec<String> {
    let mut a = vec![
        "latency-pong".to_string(),
        spec.instance.clone(),
        match spec.wait {
            WaitStrategy::BusyPoll => "busy-poll",
            WaitStrategy::Event => "event",
        }
        .to_string(),
        spec.period_ns.to_string(),
        spec.spin_margin_ns.to_string(),
    ];
    if let Some(p) = spec.fifo_priority {
        a.extend(["--rt-priority".into(), p.to_string()]);
    }
    if let Some(c) = spec.cpus.1 {
        a.extend(["--cpu".into(), c.to_string()]);
    }
    a
}

/// The pong: answers every ping with its measured value until a ping with flags set.
pub fn pong(
    instance: &str,
    wait: WaitStrategy,
    period_ns: u64,
    spin_margin_ns: u64,
    fifo_priority: Option<i32>,
    cpu: Option<usize>,
) -> anyhow::Result<()> {
    let sched = hil_runtime::os::prepare("latency-pong", fifo_priority.is_some(), fifo_priority.unwrap_or(1), cpu);
    let fifo = sched.policy == "SCHED_FIFO";
    let node = ports::create_node(instance, NODE_CONTROLLER)?;
    let s_svc = ports::open_stream::<SensorSample>(&node, instance, Stream::Sensor)?;
    let sub = ports::subscriber(&s_svc, instance, Stream::Sensor, ports::LOOP_SUBSCRIBER_BUFFER)?;
    let sr = ports::open_event(&node, instance, Stream::SensorReady, None)?;
    let listener = ports::listener(&sr, instance, Stream::SensorReady)?;
    let ar = ports::open_event(&node, instance, Stream::ActuatorReady, None)?;
    let notifier = ports::notifier(&ar, instance, Stream::ActuatorReady)?;
    let a_svc = ports::open_stream::<ActuatorSample>(&node, instance, Stream::Actuator)?;
    let publisher = ports::publisher(&a_svc, instance, Stream::Actuator)?;
    let event = wait == WaitStrategy::Event;
    loop {
        let Some(s) = sub.receive()? else {
            if event {
                listener.timed_wait(|_| {}, Duration::from_millis(100))?;
            } else {
                std::hint::spin_loop();
            }
            continue;
        };
        let s = *s.payload();
        if s.flags != 0 {
            return Ok(());
        }
        let now = monotonic_ns();
        publisher
            .loan_uninit()?
            .write_payload(ActuatorSample {
                contract_version: CONTRACT_VERSION,
                flags: 0,
                answers_sequence: s.sequence,
                u_command_n: s.y_measured_m,
                sensor_published_monotonic_ns: s.published_monotonic_ns,
                received_monotonic_ns: now,
                published_monotonic_ns: now,
            })
            .send()?;
        let _ = notifier.notify();
        // As controller-rt: a SCHED_FIFO spinner sleeps until shortly before the next ping
        // (the kernel throttles a real-time task that spins 95 % of a second).
        if fifo && !event {
            let next = s.published_monotonic_ns + period_ns;
            if next > spin_margin_ns {
                sleep_until_ns(next - spin_margin_ns);
            }
        }
    }
}

/// Runs one segment: starts the pong (`pong_exe` with [`pong_args`]), pings it at the period
/// from a thread at the plant's scheduling, and ends it.
pub fn measure(pong_exe: &Path, spec: &PingPongSpec) -> anyhow::Result<PingPong> {
    let _ = wire_contract::instance::remove_leftovers(&spec.instance);
    let mut child = Command::new(pong_exe)
        .args(pong_args(spec))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()?;
    let s = spec.clone();
    let result = std::thread::Builder::new()
        .name("ping".into())
        .spawn(move || ping(&s))?
        .join()
        .map_err(|_| anyhow::anyhow!("the ping thread panicked"));
    if !matches!(result, Ok(Ok(_))) {
        let _ = child.kill();
    }
    let status = child.wait()?;
    let _ = wire_contract::instance::remove_leftovers(&spec.instance);
    let out = result??;
    anyhow::ensure!(status.success(), "the ping-pong's pong ended with {status}");
    Ok(out)
}

fn ping(spec: &PingPongSpec) -> anyhow::Result<PingPong> {
    let instance = spec.instance.as_str();
    let _sched = hil_runtime::os::prepare(
        "latency-ping",
        spec.fifo_priority.is_some(),
        spec.fifo_priority.unwrap_or(1),
        spec.cpus.0,
    );
    let node = ports::create_node(instance, NODE_PLANT)?;
    let s_svc = ports::open_stream::<SensorSample>(&node, instance, Stream::Sensor)?;
    let publisher = ports::publisher(&s_svc, instance, Stream::Sensor)?;
    let a_svc = ports::open_stream::<ActuatorSample>(&node, instance, Stream::Actuator)?;
    let sub = ports::subscriber(&a_svc, instance, Stream::Actuator, ports::LOOP_SUBSCRIBER_BUFFER)?;
    let sr = ports::open_event(&node, instance, Stream::SensorReady, None)?;
    let notifier = ports::notifier(&sr, instance, Stream::SensorReady)?;
    let ar = ports::open_event(&node, instance, Stream::ActuatorReady, None)?;
    let listener = ports::listener(&ar, instance, Stream::ActuatorReady)?;
    let joined_by = monotonic_ns() + 10_000_000_000;
    while a_svc.dynamic_config().number_of_publishers() == 0 {
        anyhow::ensure!(monotonic_ns() < joined_by, "the pong did not join within 10 s");
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    let period = spec.period_ns;
    let n = (spec.seconds * 1e9 / period as f64).round().max(1.0) as u64;
    let mut rec = LatencyRecorder::new();
    let t0 = monotonic_ns() + 1_000_000;
    let sample = |seq: u64, flags: u32| SensorSample {
        contract_version: CONTRACT_VERSION,
        flags,
        sequence: seq,
        sim_time_s: seq as f64 * period as f64 * 1e-9,
        published_monotonic_ns: monotonic_ns(),
        y_measured_m: 0.5,
        state_measured: [0.0; 4],
        reference_m: 0.0,
    };
    let event = spec.wait == WaitStrategy::Event;
    let (mut late, mut missing) = (0u64, 0u64);
    for seq in 0..n {
        let tick = t0 + seq * period;
        wait_until_ns(tick, spec.spin_margin_ns);
        let s = sample(seq, 0);
        publisher.loan_uninit()?.write_payload(s).send()?;
        let _ = notifier.notify();
        // As the plant does: a late answer still counts (its round trip is recorded) if it
        // comes before the next tick's wait begins.
        let give_up = tick + period - spec.spin_margin_ns.min(period / 2);
        'answer: loop {
            // Drain: stale answers (to pings given up on) come before this one in the queue.
            while let Some(a) = sub.receive()? {
                if a.payload().answers_sequence == seq {
                    let now = monotonic_ns();
                    rec.record(now - s.published_monotonic_ns);
                    if now > tick + spec.deadline_ns {
                        late += 1;
                    }
                    break 'answer;
                }
            }
            let now = monotonic_ns();
            if now > give_up {
                missing += 1;
                break;
            }
            if event {
                ports::wait_notified(&listener, Duration::from_nanos(give_up - now))?;
            } else {
                std::hint::spin_loop();
            }
        }
    }
    publisher.loan_uninit()?.write_payload(sample(n, 1)).send()?;
    let _ = notifier.notify();
    Ok(PingPong {
        round_trip: rec.summary(),
        late,
        missing,
    })
}
