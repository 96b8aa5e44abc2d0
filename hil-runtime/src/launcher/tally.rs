//! What the launcher keeps of the run's `timing` and `events` streams: every step's answer
//! code and the plant side's counts and latencies (the summary's plant side when there is no
//! plant.json), and the events (deadline misses up to a cap).

use super::summary::PlantSide;
use crate::plant_loop::MissCounts;
use crate::run_summary::BridgeTimingSummary;
use crate::run_summary::{Ended, Events, PlantSource, ReceivedEvent};
use crate::stats::LatencyRecorder;
use wire_contract::{Answer, BridgeTiming, Event, EventKind, StepTiming, answer, event_kind};

/// Steps whose answer codes the launcher keeps for the fault report (50 MB).
pub(super) const MAX_TRACKED_STEPS: usize = 50_000_000;

/// Deadline misses kept as events (the rest are counted; the recording and the per-step
/// answer codes have every one), so a long run with many misses does not grow the launcher.
pub(super) const MAX_MISS_EVENTS: usize = 20_000;

/// The answer code of a step the timing stream did not tell.
pub(super) const NOT_SEEN: u8 = u8::MAX;

/// The plant side as the `timing` stream tells it, step by step: what summary.json reports
/// when there is no plant.json (`--no-plant`: an external plant or rig adapter, which keeps
/// its own report). plant-rt's own report, when there is one, is the authority.
#[derive(Debug, Default)]
pub(super) struct TimingTally {
    /// Answer code of every settled step ([`NOT_SEEN`]: not seen), for the fault report.
    pub codes: Vec<u8>,
    steps: u64,
    /// Sequence numbers skipped (samples overwritten in a full queue): the tally is short.
    lost: u64,
    next_sequence: u64,
    misses: MissCounts,
    consecutive: u64,
    wakeup_error: LatencyRecorder,
    round_trip: LatencyRecorder,
    controller_execution: LatencyRecorder,
}

impl TimingTally {
    /// A tally that keeps the answer codes of the first `tracked_steps` steps.
    pub fn new(tracked_steps: usize) -> Self {
        Self {
            codes: vec![NOT_SEEN; tracked_steps],
            ..Default::default()
        }
    }

    /// A tally for a run of `total_steps` steps (the codes of at most [`MAX_TRACKED_STEPS`]).
    pub fn for_run(total_steps: u64) -> Self {
        Self::new((total_steps as usize).min(MAX_TRACKED_STEPS) + 1)
    }

    /// Counts one step's timing sample.
    pub fn add(&mut self, t: &StepTiming) {
        if let Some(c) = self.codes.get_mut(t.sequence as usize) {
            *c = t.answer.min(254) as u8;
        }
        self.steps += 1;
        self.lost += t.sequence.saturating_sub(self.next_sequence);
        self.next_sequence = self.next_sequence.max(t.sequence + 1);
        if t.answer == answer::ON_TIME {
            self.consecutive = 0;
        } else {
            match Answer::from_code(t.answer) {
                Some(a) => self.misses.add(a),
                // A code this contract does not define: a miss of no known kind.
                None => self.misses.total += 1,
            }
            self.consecutive += 1;
            self.misses.max_consecutive = self.misses.max_consecutive.max(self.consecutive);
        }
        if t.wakeup_error_ns > 0 {
            self.wakeup_error.record(t.wakeup_error_ns.unsigned_abs());
        }
        if t.round_trip_ns > 0 {
            self.round_trip.record(t.round_trip_ns);
            self.controller_execution.record(t.controller_execution_ns);
        }
    }

    /// The summary's plant side from the stream (no plant.json): no metrics, clock or
    /// scheduling; the deadline and the wake-up error in real-time mode only.
    pub fn plant_side(&self, realtime: bool, period_s: f64, deadline_s: f64, run_ended: bool) -> PlantSide {
        PlantSide {
            source: PlantSource::TimingStream,
            ended: if run_ended {
                Ended::RunEndedEvent
            } else {
                Ended::NoRunEndedEvent
            },
            steps: self.steps,
            metrics: None,
            misses: self.misses,
            refused_samples: None,
            timing_samples_lost: Some(self.lost),
            clock_source: None,
            scheduling: None,
            period_s,
            deadline_s: realtime.then_some(deadline_s),
            wakeup_error: realtime.then(|| self.wakeup_error.summary()),
            round_trip: self.round_trip.summary(),
            controller_execution: self.controller_execution.summary(),
        }
    }
}

/// The `bridge_timing` stream of a run with a remote controller, sample by sample.
#[derive(Debug, Default)]
pub(super) struct BridgeTally {
    samples: u64,
    turnaround_known: u64,
    /// One per [`wire_contract::BRIDGE_MEASURES`], each recording the steps that know it.
    measures: [LatencyRecorder; 9],
}

impl BridgeTally {
    /// Counts one step's bridge timing.
    pub fn add(&mut self, t: &BridgeTiming) {
        self.samples += 1;
        self.turnaround_known += u64::from(t.turnaround_known());
        for (r, v) in self.measures.iter_mut().zip(t.measures()) {
            if let Some(ns) = v {
                r.record(ns);
            }
        }
    }

    /// The summary's `timing.bridge`.
    pub fn summary(&self) -> BridgeTimingSummary {
        BridgeTimingSummary {
            samples: self.samples,
            turnaround_known: self.turnaround_known,
            measures: self.measures.each_ref().map(LatencyRecorder::summary),
        }
    }
}

/// The events of the run as the launcher received them.
#[derive(Debug, Default)]
pub(super) struct EventLog {
    /// Every event but the deadline misses beyond [`MAX_MISS_EVENTS`].
    pub events: Vec<ReceivedEvent>,
    misses_kept: usize,
    misses_not_kept: u64,
}

impl EventLog {
    /// Keeps an event (a deadline miss only up to the cap).
    pub fn keep(&mut self, e: &Event) {
        if e.kind == event_kind::DEADLINE_MISS {
            if self.misses_kept >= MAX_MISS_EVENTS {
                self.misses_not_kept += 1;
                return;
            }
            self.misses_kept += 1;
        }
        self.events.push(ReceivedEvent {
            kind: e.kind,
            kind_name: kind_name(e.kind),
            step: e.sequence,
            monotonic_ns: e.monotonic_ns,
            value: e.value,
            text: e.text(),
        });
    }

    /// Whether the plant announced the end of the run.
    pub fn run_ended(&self) -> bool {
        self.events.iter().any(|e| e.kind == event_kind::RUN_ENDED)
    }

    /// Puts the events in time order (they come from several publishers).
    pub fn sort(&mut self) {
        self.events.sort_by_key(|e| e.monotonic_ns);
    }

    /// The summary's `events`.
    pub fn into_summary(self) -> Events {
        Events {
            received: self.events,
            deadline_misses_not_kept: self.misses_not_kept,
        }
    }
}

/// The name of an event code (`UNKNOWN` for a kind of a newer contract).
pub(super) fn kind_name(kind: u32) -> &'static str {
    EventKind::from_code(kind).map_or("UNKNOWN", EventKind::name)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A timing sample of step `sequence` with answer code `answer` and a round trip.
    pub(in crate::launcher) fn timing(sequence: u64, answer: u32, round_trip_ns: u64) -> StepTiming {
        StepTiming {
            contract_version: wire_contract::CONTRACT_VERSION,
            answer,
            sequence,
            tick_monotonic_ns: 0,
            wakeup_error_ns: 1_000,
            round_trip_ns,
            controller_execution_ns: round_trip_ns / 2,
            misses_total: 0,
        }
    }

    #[test]
    fn the_tally_counts_misses_by_kind_streaks_and_lost_samples() {
        let mut t = TimingTally::new(10);
        for (seq, code) in [
            (0, answer::ON_TIME),
            (1, answer::MISSING),
            (2, answer::NOT_FINITE),
            (3, answer::NOT_FINITE),
            (4, answer::ON_TIME),
            // 5 and 6 lost
            (7, answer::LATE),
        ] {
            let rtt = if code == answer::ON_TIME { 50_000 } else { 0 };
            t.add(&timing(seq, code, rtt));
        }
        let side = t.plant_side(true, 1e-3, 5e-4, true);
        assert_eq!(side.source, PlantSource::TimingStream);
        assert_eq!(side.ended, Ended::RunEndedEvent);
        assert_eq!(side.steps, 6);
        assert_eq!(side.timing_samples_lost, Some(2));
        let m = side.misses;
        assert_eq!(
            (m.total, m.missing, m.not_finite, m.late, m.max_consecutive),
            (4, 1, 2, 1, 3)
        );
        assert_eq!(side.round_trip.count, 2);
        assert_eq!(side.controller_execution.count, 2);
        assert_eq!(side.wakeup_error.map(|w| w.count), Some(6));
        assert_eq!(side.deadline_s, Some(5e-4));
        assert_eq!(
            t.codes[..8],
            [
                answer::ON_TIME as u8,
                answer::MISSING as u8,
                answer::NOT_FINITE as u8,
                answer::NOT_FINITE as u8,
                answer::ON_TIME as u8,
                NOT_SEEN,
                NOT_SEEN,
                answer::LATE as u8
            ]
        );
    }

    #[test]
    fn lockstep_has_no_deadline_or_wakeup_error_and_steps_past_the_tracked_ones_still_count() {
        let mut t = TimingTally::new(1);
        t.add(&timing(0, answer::ON_TIME, 1));
        t.add(&timing(1, answer::MISSING, 0));
        let side = t.plant_side(false, 1e-3, 5e-4, false);
        assert_eq!(side.ended, Ended::NoRunEndedEvent);
        assert_eq!((side.deadline_s, side.wakeup_error), (None, None));
        assert_eq!((side.steps, side.misses.total), (2, 1));
        assert_eq!(t.codes, [answer::ON_TIME as u8]);
        assert_eq!(TimingTally::for_run(5).codes.len(), 6);
    }

    #[test]
    fn an_answer_code_the_contract_does_not_define_is_a_miss_of_no_known_kind() {
        let mut t = TimingTally::new(2);
        t.add(&timing(0, 99, 0));
        let m = t.plant_side(false, 1e-3, 5e-4, false).misses;
        assert_eq!((m.total, m.max_consecutive), (1, 1));
        assert_eq!(
            m.late + m.missing + m.wrong_sequence + m.not_finite + m.out_of_range + m.bad_version,
            0
        );
        assert_eq!(t.codes[0], 99);
    }

    fn event(kind: wire_contract::EventKind, step: u64, at_ns: u64) -> Event {
        Event::new(kind, step, at_ns, 0.0, "text")
    }

    #[test]
    fn deadline_misses_are_kept_up_to_the_cap_and_counted_beyond() {
        let mut log = EventLog::default();
        for k in 0..MAX_MISS_EVENTS as u64 + 3 {
            log.keep(&event(wire_contract::EventKind::DeadlineMiss, k, k));
        }
        log.keep(&event(wire_contract::EventKind::RunEnded, 9, 0));
        assert!(log.run_ended());
        log.sort();
        assert_eq!(log.events.len(), MAX_MISS_EVENTS + 1, "other events are always kept");
        assert_eq!(log.events[1].kind_name, "RUN_ENDED", "in time order");
        assert_eq!(log.events[1].text, "text");
        let events = log.into_summary();
        assert_eq!(events.deadline_misses_not_kept, 3);
    }

    #[test]
    fn every_event_kind_has_its_name() {
        for k in EventKind::ALL {
            assert_eq!(kind_name(k.code()), k.name());
        }
        assert_eq!(kind_name(event_kind::PEER_DEAD), "PEER_DEAD");
        assert_eq!(kind_name(9_999), "UNKNOWN");
    }

    #[test]
    fn each_bridge_measure_lands_under_its_key_and_an_unknown_one_is_no_sample() {
        let step = |flags| BridgeTiming {
            contract_version: wire_contract::CONTRACT_VERSION,
            flags,
            sequence: 0,
            sensor_put_monotonic_ns: 0,
            actuator_received_monotonic_ns: 0,
            one_way_latency_ns: 1_000,
            network_round_trip_ns: 2_000,
            outbound_queueing_ns: 3_000,
            inbound_queueing_ns: 4_000,
            bridge_cost_ns: 5_000,
            remote_turnaround_ns: 6_000,
            remote_bridge_cost_ns: 7_000,
            bridge_cpu_ns: 8_000,
            remote_bridge_cpu_ns: 9_000,
        };
        let mut t = BridgeTally::default();
        let all = wire_contract::BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN | wire_contract::BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN;
        t.add(&step(all));
        t.add(&step(0));
        let v = serde_json::to_value(t.summary()).expect("json");
        assert_eq!(
            (v["samples"].as_u64(), v["turnaround_known"].as_u64()),
            (Some(2), Some(1))
        );
        for (i, (key, _)) in wire_contract::BRIDGE_MEASURES.iter().enumerate() {
            let m = &v[*key];
            assert_eq!(m["min_ns"].as_u64(), Some(1_000 * (i as u64 + 1)), "{key}: {m}");
            let steps = if key.starts_with("remote_") || *key == "outbound_queueing" {
                1
            } else {
                2
            };
            assert_eq!(m["count"].as_u64(), Some(steps), "{key}: {m}");
        }
    }
}
