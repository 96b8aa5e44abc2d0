//! The launcher's own iceoryx2 ports (the plant's `timing` stream, the `events` stream in
//! both directions, the plant's bridge's `bridge_timing` with a remote controller) and the
//! progress line it prints once a second.

use super::tally::{BridgeTally, EventLog, TimingTally};
use crate::stats::LatencyRecorder;
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use std::time::{Duration, Instant};
use wire_contract::ports::{self, Ipc, NODE_LAUNCHER, PubSub};
use wire_contract::{BridgeTiming, Event, StepTiming, Stream};

/// The launcher's node and ports; dropped ports first, the node last (field order).
pub(super) struct Streams {
    events_pub: Publisher<Ipc, Event, ()>,
    events_sub: Subscriber<Ipc, Event, ()>,
    _events_service: PubSub<Event>,
    timing: Subscriber<Ipc, StepTiming, ()>,
    _timing_service: PubSub<StepTiming>,
    /// With a remote controller only.
    bridge: Option<(Subscriber<Ipc, BridgeTiming, ()>, PubSub<BridgeTiming>)>,
    _node: Node<Ipc>,
}

impl Streams {
    /// Opens the ports: before the plant starts, so that no step is missed; `bridge_timing`
    /// only with a remote controller (`remote_controller`).
    pub fn open(instance: &str, remote_controller: bool) -> anyhow::Result<Self> {
        let node = ports::create_node(instance, NODE_LAUNCHER)?;
        let timing_service = ports::open_stream::<StepTiming>(&node, instance, Stream::Timing)?;
        let timing = ports::subscriber(
            &timing_service,
            instance,
            Stream::Timing,
            ports::STREAM_QOS.subscriber_max_buffer_size,
        )?;
        let events_service = ports::open_stream::<Event>(&node, instance, Stream::Events)?;
        let events_sub = ports::subscriber(
            &events_service,
            instance,
            Stream::Events,
            ports::STREAM_QOS.subscriber_max_buffer_size,
        )?;
        let events_pub = ports::publisher(&events_service, instance, Stream::Events)?;
        let bridge = if remote_controller {
            let service = ports::open_stream::<BridgeTiming>(&node, instance, Stream::BridgeTiming)?;
            let sub = ports::subscriber(
                &service,
                instance,
                Stream::BridgeTiming,
                ports::STREAM_QOS.subscriber_max_buffer_size,
            )?;
            Some((sub, service))
        } else {
            None
        };
        Ok(Streams {
            events_pub,
            events_sub,
            _events_service: events_service,
            timing,
            _timing_service: timing_service,
            bridge,
            _node: node,
        })
    }

    /// Hands every waiting bridge timing sample to `each` (none without a remote controller).
    pub fn drain_bridge(&self, each: impl FnMut(&BridgeTiming)) {
        if let Some((sub, _)) = &self.bridge {
            drain_current(sub, each);
        }
    }

    /// Hands every waiting timing sample to `each`.
    pub fn drain_timing(&self, each: impl FnMut(&StepTiming)) {
        drain_current(&self.timing, each);
    }

    /// Keeps every waiting event in `log`.
    pub fn drain_events(&self, log: &mut EventLog) {
        drain_current(&self.events_sub, |e| log.keep(e));
    }

    /// Publishes an event of the launcher (a fault it injected, a restart); false if it
    /// could not.
    pub fn publish(&self, e: &Event) -> bool {
        match self.events_pub.loan_uninit() {
            Ok(s) => s.write_payload(*e).send().is_ok(),
            Err(_) => false,
        }
    }
}

/// Hands every sample of our contract version waiting on `sub` to `each` (others are
/// skipped: the plant and the monitor count refused ones).
fn drain_current<T: wire_contract::WirePayload>(sub: &Subscriber<Ipc, T, ()>, mut each: impl FnMut(&T)) {
    while let Ok(Some(s)) = sub.receive() {
        let p = *s.payload();
        if p.contract_version() == wire_contract::CONTRACT_VERSION {
            each(&p);
        }
    }
}

/// What the launcher learns from the streams while the run goes.
pub(super) struct Observed {
    pub tally: TimingTally,
    pub events: EventLog,
    pub progress: Progress,
    /// The bridge's timing (a run with a remote controller).
    pub bridge: BridgeTally,
}

impl Observed {
    /// Nothing seen yet of a run of `total_steps` steps.
    pub fn new(total_steps: u64) -> Self {
        Observed {
            tally: TimingTally::for_run(total_steps),
            events: EventLog::default(),
            progress: Progress::new(total_steps),
            bridge: BridgeTally::default(),
        }
    }

    /// Takes in what waits on the streams.
    pub fn drain(&mut self, streams: &Streams) {
        let (tally, progress) = (&mut self.tally, &mut self.progress);
        streams.drain_timing(|t| {
            tally.add(t);
            progress.add(t);
        });
        streams.drain_events(&mut self.events);
        streams.drain_bridge(|t| self.bridge.add(t));
    }

    /// The last samples after the run: into the tally and the events only.
    pub fn drain_last(&mut self, streams: &Streams) {
        streams.drain_events(&mut self.events);
        streams.drain_timing(|t| self.tally.add(t));
        streams.drain_bridge(|t| self.bridge.add(t));
    }
}

/// The progress line: step, misses and the round trip's p99 of the last second.
pub(super) struct Progress {
    total_steps: u64,
    window: LatencyRecorder,
    last_step: Option<u64>,
    misses: u64,
    started: Instant,
    next_line: Instant,
}

impl Progress {
    fn new(total_steps: u64) -> Self {
        let now = Instant::now();
        Progress {
            total_steps,
            window: LatencyRecorder::new(),
            last_step: None,
            misses: 0,
            started: now,
            next_line: now + Duration::from_secs(1),
        }
    }

    fn add(&mut self, t: &StepTiming) {
        self.last_step = Some(t.sequence);
        self.misses = t.misses_total;
        if t.round_trip_ns > 0 {
            self.window.record(t.round_trip_ns);
        }
    }

    /// The step the plant is at (0 before the first).
    pub fn now_step(&self) -> u64 {
        self.last_step.map_or(0, |s| s.saturating_add(1))
    }

    /// Prints the line when a second has passed since the last one.
    pub fn print_when_due(&mut self) {
        if Instant::now() < self.next_line {
            return;
        }
        self.next_line += Duration::from_secs(1);
        let p99_us = self.window.quantile_ns(0.99) as f64 / 1e3;
        println!(
            "{}",
            progress_line(
                self.started.elapsed().as_secs_f64(),
                self.last_step,
                self.total_steps,
                self.misses,
                p99_us
            )
        );
        self.window.reset();
    }
}

fn progress_line(elapsed_s: f64, last_step: Option<u64>, total_steps: u64, misses: u64, p99_us: f64) -> String {
    match last_step {
        Some(step) => format!(
            "  t = {elapsed_s:>4.0} s  step {:>7} / {total_steps}  misses {misses}  round trip p99 {p99_us:.1} us",
            step.saturating_add(1),
        ),
        None => format!("  t = {elapsed_s:>4.0} s  waiting for the first step"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launcher::tally::tests::timing;
    use wire_contract::answer;

    #[test]
    fn the_progress_line_says_the_step_misses_and_p99() {
        assert_eq!(
            progress_line(3.2, Some(2999), 10_000, 4, 61.24),
            "  t =    3 s  step    3000 / 10000  misses 4  round trip p99 61.2 us"
        );
        assert_eq!(
            progress_line(1.0, None, 10, 0, 0.0),
            "  t =    1 s  waiting for the first step"
        );
    }

    #[test]
    fn the_plant_is_at_the_step_after_the_last_one_seen() {
        let mut p = Progress::new(100);
        assert_eq!(p.now_step(), 0);
        let mut t = timing(41, answer::ON_TIME, 50_000);
        t.misses_total = 3;
        p.add(&t);
        assert_eq!((p.now_step(), p.misses), (42, 3));
        assert_eq!(p.window.count(), 1);
    }
}
