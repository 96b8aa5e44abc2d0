//! Per injected fault: when it was injected, how and when the plant side detected it, and
//! when the loop recovered; and totals with the detection latencies (docs/faults.md).

use super::tally::NOT_SEEN;
use crate::faults::{FaultKind, FaultSpec, FaultTarget};
use crate::run_summary::{
    FaultEntry, FaultSignal, FaultTotals, FaultsReport, KillNotDone, MsStats, PlantLost, ReceivedEvent, Recovery,
    Restart,
};
use wire_contract::{answer, event_kind};

/// A kill the launcher carried out.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct KillDone {
    pub fault: usize,
    pub occurrence: u64,
    pub target: FaultTarget,
    /// The plant's step when it was killed.
    pub step: u64,
    pub killed_ns: u64,
    pub pid: u32,
    /// When the launcher saw it end.
    pub reaped_ns: Option<u64>,
}

/// How the processes that outlive a plant kill ended.
#[derive(Debug, Clone, Default)]
pub(super) struct ProcEnds {
    pub controller: Option<String>,
    pub monitor: Option<String>,
}

/// What the fault report is made from.
pub(super) struct FaultInputs<'a> {
    /// The run's faults, in their numbering.
    pub faults: &'a [FaultSpec],
    pub kills: &'a [KillDone],
    pub kills_not_done: Vec<KillNotDone>,
    /// The run's events, in time order.
    pub events: &'a [ReceivedEvent],
    /// Answer code of every step (`NOT_SEEN`: not seen).
    pub codes: &'a [u8],
    pub restarts: &'a [Restart],
    pub ends: &'a ProcEnds,
}

/// Counts and latencies gathered entry by entry.
#[derive(Default)]
struct Totals {
    injected: u64,
    detected: u64,
    recovered: u64,
    after_kill: Vec<f64>,
    after_reap: Vec<f64>,
    since_answer: Vec<f64>,
    freeze_latency: Vec<f64>,
}

impl Totals {
    fn finish(self) -> FaultTotals {
        FaultTotals {
            injected: self.injected,
            detected: self.detected,
            recovered: self.recovered,
            kill_detection_after_kill_ms: MsStats::of(&self.after_kill),
            kill_detection_after_reap_ms: MsStats::of(&self.after_reap),
            kill_detection_since_last_answer_ms: MsStats::of(&self.since_answer),
            freeze_detection_after_injection_ms: MsStats::of(&self.freeze_latency),
        }
    }
}

/// The fault report of a run: the launcher's kills, then the faults controller-rt announced.
pub(super) fn fault_report(input: FaultInputs<'_>) -> FaultsReport {
    let mut totals = Totals::default();
    let mut injected: Vec<FaultEntry> = input
        .kills
        .iter()
        .map(|k| kill_entry(k, &input.faults[k.fault], &input, &mut totals))
        .collect();
    injected.extend(controller_entries(&input, &mut totals));
    FaultsReport {
        injected,
        totals: totals.finish(),
        kills_not_done: input.kills_not_done,
    }
}

/// ns to ms, rounded to 1 us.
fn ms(ns: f64) -> f64 {
    (ns * 1e-6 * 1000.0).round() / 1000.0
}

/// The first event of `kind` at or after `after_ns`.
fn first(events: &[ReceivedEvent], kind: u32, after_ns: u64) -> Option<&ReceivedEvent> {
    events.iter().find(|e| e.kind == kind && e.monotonic_ns >= after_ns)
}

/// Whether a step's answer code is a miss (a step not seen is none).
fn is_miss(code: u8) -> bool {
    code != NOT_SEEN && u32::from(code) != answer::ON_TIME
}

/// The first step at or after `from` that was answered on time.
fn first_on_time(codes: &[u8], from: u64) -> Option<u64> {
    codes
        .iter()
        .enumerate()
        .skip(from as usize)
        .find(|(_, c)| u32::from(**c) == answer::ON_TIME)
        .map(|(i, _)| i as u64)
}

/// Misses among steps `from..to`.
fn misses_in(codes: &[u8], from: u64, to: u64) -> usize {
    let to = (to as usize).min(codes.len());
    let from = (from as usize).min(to);
    codes[from..to].iter().filter(|c| is_miss(**c)).count()
}

/// A fault entry with what every entry has.
fn entry(fault: usize, occurrence: u64, kind: FaultKind, spec: &FaultSpec, step: u64, at_ns: u64) -> FaultEntry {
    FaultEntry {
        id: format!("{fault}.{occurrence}"),
        fault,
        occurrence,
        kind,
        target: None,
        spec: spec.to_arg(),
        step,
        injected_monotonic_ns: at_ns,
        pid: None,
        reaped_after_kill_ms: None,
        detected: None,
        silent: None,
        cleared: None,
        recovered: None,
        misses: None,
        outcome: None,
    }
}

/// A kill, as the launcher did it, and what followed.
fn kill_entry(k: &KillDone, spec: &FaultSpec, input: &FaultInputs<'_>, totals: &mut Totals) -> FaultEntry {
    totals.injected += 1;
    let mut e = entry(k.fault, k.occurrence, FaultKind::Kill, spec, k.step, k.killed_ns);
    e.target = Some(k.target);
    e.pid = Some(k.pid);
    e.reaped_after_kill_ms = k.reaped_ns.map(|r| ms(r.saturating_sub(k.killed_ns) as f64));
    match k.target {
        FaultTarget::Controller => {
            if !killed_a_joined_controller(k, input) {
                // A restarted controller killed before it joined: the plant never knew it, so
                // no PEER_DEAD can be its detection (the next one belongs to a later kill).
                // The launcher saw it end and restarted it; the next join recovers.
                totals.detected += 1;
                e.detected = Some(FaultSignal::note(
                    "killed before it joined the loop: invisible to the plant; the launcher saw it end",
                ));
                if let Some(j) = first(input.events, event_kind::PEER_JOINED, k.killed_ns) {
                    totals.recovered += 1;
                    e.recovered = Some(Recovery::Signal(FaultSignal {
                        after_kill_ms: Some(ms(j.monotonic_ns.saturating_sub(k.killed_ns) as f64)),
                        ..j.into()
                    }));
                    e.misses = Some(misses_in(input.codes, k.step.saturating_sub(1), j.step));
                }
                return e;
            }
            let next_kill_ns = controller_kills(input)
                .filter(|&t| t > k.killed_ns)
                .min()
                .unwrap_or(u64::MAX);
            let Some(d) =
                first(input.events, event_kind::PEER_DEAD, k.killed_ns).filter(|d| d.monotonic_ns < next_kill_ns)
            else {
                return e;
            };
            totals.detected += 1;
            let after_kill = ms(d.monotonic_ns.saturating_sub(k.killed_ns) as f64);
            let after_reap = k.reaped_ns.map(|r| ms(d.monotonic_ns as f64 - r as f64));
            let since_answer = (d.value * 1e6).round() / 1e3;
            totals.after_kill.push(after_kill);
            totals.after_reap.extend(after_reap);
            totals.since_answer.push(since_answer);
            e.detected = Some(FaultSignal {
                after_kill_ms: Some(after_kill),
                after_reap_ms: after_reap,
                since_last_answer_ms: Some(since_answer),
                ..d.into()
            });
            if let Some(j) = first(input.events, event_kind::PEER_JOINED, d.monotonic_ns) {
                totals.recovered += 1;
                e.recovered = Some(Recovery::Signal(FaultSignal {
                    after_kill_ms: Some(ms(j.monotonic_ns.saturating_sub(k.killed_ns) as f64)),
                    ..j.into()
                }));
                e.misses = Some(misses_in(input.codes, k.step.saturating_sub(1), j.step));
            }
        }
        FaultTarget::Monitor => {
            // Nothing in the loop notices; the launcher's restart is the recovery.
            totals.detected += 1;
            e.detected = Some(FaultSignal::note("launcher saw the monitor end"));
            if let Some(r) = input
                .restarts
                .iter()
                .find(|r| r.process == "monitor" && r.monotonic_ns >= k.killed_ns)
            {
                totals.recovered += 1;
                e.recovered = Some(Recovery::Restart(r.clone()));
            }
        }
        FaultTarget::Plant => {
            totals.detected += 1;
            e.detected = Some(FaultSignal::note("launcher saw plant-rt end"));
            e.outcome = Some(PlantLost {
                controller: input.ends.controller.clone(),
                monitor: input.ends.monitor.clone(),
                note: "the plant is lost: the run cannot go on and is not restarted",
            });
        }
    }
    e
}

/// When each controller kill happened, ns.
fn controller_kills<'a>(input: &'a FaultInputs<'_>) -> impl Iterator<Item = u64> + 'a {
    input
        .kills
        .iter()
        .filter(|o| o.target == FaultTarget::Controller)
        .map(|o| o.killed_ns)
}

/// Whether the controller `k` killed had joined the loop: a `PEER_JOINED` after the previous
/// controller kill (or the start) and before this one.
fn killed_a_joined_controller(k: &KillDone, input: &FaultInputs<'_>) -> bool {
    let since = controller_kills(input).filter(|&t| t < k.killed_ns).max().unwrap_or(0);
    input
        .events
        .iter()
        .any(|e| e.kind == event_kind::PEER_JOINED && e.monotonic_ns >= since && e.monotonic_ns < k.killed_ns)
}

/// The faults controller-rt injected, as it announced them (the first announcement of each).
fn controller_entries(input: &FaultInputs<'_>, totals: &mut Totals) -> Vec<FaultEntry> {
    let mut announced: Vec<(usize, u64)> = Vec::new();
    let mut out = Vec::new();
    for e in input.events.iter().filter(|e| e.kind == event_kind::FAULT_INJECTED) {
        let Some((i, k)) = crate::faults::parse_event_id(&e.text) else {
            continue;
        };
        let Some(spec) = input.faults.get(i).filter(|f| f.kind.in_controller()) else {
            continue;
        };
        if announced.contains(&(i, k)) {
            continue;
        }
        announced.push((i, k));
        out.push(controller_entry(e, (i, k), spec, input, totals));
    }
    out
}

/// One fault controller-rt announced with `e`: the plant's miss that detected it, the end of
/// the fault, the recovery.
fn controller_entry(
    e: &ReceivedEvent,
    (i, k): (usize, u64),
    spec: &FaultSpec,
    input: &FaultInputs<'_>,
    totals: &mut Totals,
) -> FaultEntry {
    let (events, codes) = (input.events, input.codes);
    totals.injected += 1;
    let mut entry = entry(i, k, spec.kind, spec, e.step, e.monotonic_ns);
    let last_step = spec.to.map_or(e.step, |t| t.saturating_sub(1));
    let miss = events.iter().find(|m| {
        m.kind == event_kind::DEADLINE_MISS && m.step >= e.step && m.step <= last_step.max(e.step).saturating_add(1)
    });
    let cleared = events.iter().find(|c| {
        c.kind == event_kind::FAULT_CLEARED
            && c.monotonic_ns >= e.monotonic_ns
            && crate::faults::parse_event_id(&c.text) == Some((i, k))
    });
    if let Some(m) = miss {
        totals.detected += 1;
        let lat = ms(m.monotonic_ns as f64 - e.monotonic_ns as f64);
        entry.detected = Some(FaultSignal {
            answer: Some(m.value),
            after_injection_ms: Some(lat),
            ..m.into()
        });
        if spec.kind == FaultKind::Freeze {
            totals.freeze_latency.push(lat);
            entry.silent = first(events, event_kind::PEER_SILENT, e.monotonic_ns)
                .filter(|sil| cleared.is_none_or(|c| sil.monotonic_ns <= c.monotonic_ns + 1_000_000_000))
                .map(FaultSignal::from);
        }
    } else {
        // Beyond the miss events kept, the timing stream's answer codes still tell.
        let end = last_step.max(e.step).saturating_add(2).min(codes.len() as u64);
        let from_codes = (e.step..end).find(|&s| codes.get(s as usize).is_some_and(|c| is_miss(*c)));
        match from_codes {
            Some(s) => {
                totals.detected += 1;
                entry.detected = Some(FaultSignal {
                    step: Some(s),
                    answer: codes.get(s as usize).map(|c| f64::from(*c)),
                    ..FaultSignal::note("DEADLINE_MISS (answer code of the timing stream)")
                });
            }
            None if spec.kind == FaultKind::Corrupt => {
                entry.detected = Some(FaultSignal::note(
                    "none: the value was within the plausibility range and was applied",
                ));
            }
            None => {}
        }
    }
    entry.cleared = cleared.map(FaultSignal::from);
    // A freeze lasts until the first answer on time after its step; a window or a single
    // step until the first one after it.
    let after = if spec.kind == FaultKind::Freeze {
        e.step.saturating_add(1)
    } else {
        last_step.saturating_add(1)
    };
    let recovered_step = first_on_time(codes, after);
    if let Some(step) = recovered_step {
        totals.recovered += 1;
        let joined = (spec.kind == FaultKind::Freeze)
            .then(|| first(events, event_kind::PEER_JOINED, e.monotonic_ns))
            .flatten();
        entry.recovered = Some(Recovery::Signal(match joined {
            Some(j) => j.into(),
            None => FaultSignal {
                step: Some(step),
                ..FaultSignal::note("first answer on time")
            },
        }));
    }
    entry.misses = Some(misses_in(codes, e.step, recovered_step.unwrap_or(codes.len() as u64)));
    entry
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launcher::tally::{EventLog, kind_name};
    use wire_contract::Event;

    const MS: u64 = 1_000_000;

    fn ev(kind: u32, step: u64, at_ns: u64, value: f64, text: &str) -> ReceivedEvent {
        ReceivedEvent {
            kind,
            kind_name: kind_name(kind),
            step,
            monotonic_ns: at_ns,
            value,
            text: text.into(),
        }
    }

    /// The event controller-rt publishes when it injects occurrence `k` of fault `i`.
    fn announced(
        kind: wire_contract::EventKind,
        i: usize,
        k: u64,
        spec: &FaultSpec,
        step: u64,
        at_ns: u64,
    ) -> ReceivedEvent {
        let e: Event = crate::faults::fault_event(kind, step, at_ns, spec.kind, i, k, &spec.description());
        let mut log = EventLog::default();
        log.keep(&e);
        log.events.remove(0)
    }

    fn codes(n: usize, misses: &[usize]) -> Vec<u8> {
        let mut c = vec![answer::ON_TIME as u8; n];
        for &m in misses {
            c[m] = answer::MISSING as u8;
        }
        c
    }

    fn report(
        faults: &[FaultSpec],
        kills: &[KillDone],
        events: &[ReceivedEvent],
        codes: &[u8],
        restarts: &[Restart],
    ) -> FaultsReport {
        fault_report(FaultInputs {
            faults,
            kills,
            kills_not_done: Vec::new(),
            events,
            codes,
            restarts,
            ends: &ProcEnds::default(),
        })
    }

    #[test]
    fn a_controller_kill_is_detected_by_peer_dead_and_recovered_by_peer_joined() {
        let faults = [FaultSpec::parse("kill:step=10").expect("fault")];
        let kill = KillDone {
            fault: 0,
            occurrence: 0,
            target: FaultTarget::Controller,
            step: 10,
            killed_ns: 100 * MS,
            pid: 42,
            reaped_ns: Some(101 * MS),
        };
        let events = [
            ev(event_kind::PEER_JOINED, 0, 5 * MS, 0.0, "controller answering"),
            ev(event_kind::PEER_DEAD, 11, 104 * MS, 0.0025, "controller dead"),
            ev(event_kind::PEER_JOINED, 40, 250 * MS, 0.0, "controller joined"),
        ];
        let r = report(&faults, &[kill], &events, &codes(50, &[10, 11, 12]), &[]);
        assert_eq!(r.injected.len(), 1);
        let e = &r.injected[0];
        assert_eq!(
            (e.id.as_str(), e.kind, e.target, e.pid),
            ("0.0", FaultKind::Kill, Some(FaultTarget::Controller), Some(42))
        );
        assert_eq!(e.spec, "kill:step=10");
        assert_eq!(e.reaped_after_kill_ms, Some(1.0));
        let d = e.detected.as_ref().expect("detected");
        assert_eq!((d.event.as_str(), d.step), ("PEER_DEAD", Some(11)));
        assert_eq!(
            (d.after_kill_ms, d.after_reap_ms, d.since_last_answer_ms),
            (Some(4.0), Some(3.0), Some(2.5))
        );
        match e.recovered.as_ref().expect("recovered") {
            Recovery::Signal(j) => assert_eq!((j.event.as_str(), j.after_kill_ms), ("PEER_JOINED", Some(150.0))),
            other => panic!("{other:?}"),
        }
        assert_eq!(e.misses, Some(3), "steps 9..40");
        let t = &r.totals;
        assert_eq!((t.injected, t.detected, t.recovered), (1, 1, 1));
        assert_eq!(t.kill_detection_after_kill_ms.map(|s| s.max), Some(4.0));
        assert!(t.freeze_detection_after_injection_ms.is_none());
    }

    #[test]
    fn a_restarted_controller_killed_before_it_joined_is_not_detected_by_the_next_kills_peer_dead() {
        // Kill 0.0 hits the first controller; its restart is killed (0.1) before it joined;
        // the second restart joins and is killed (0.2): one PEER_DEAD, for 0.2 only.
        let faults = [FaultSpec::parse("kill:step=10,every=10,count=3").expect("fault")];
        let kill = |occurrence: u64, step: u64, at_ms: u64| KillDone {
            fault: 0,
            occurrence,
            target: FaultTarget::Controller,
            step,
            killed_ns: at_ms * MS,
            pid: 40 + occurrence as u32,
            reaped_ns: Some((at_ms + 1) * MS),
        };
        let kills = [kill(0, 10, 100), kill(1, 20, 200), kill(2, 30, 300)];
        let events = [
            ev(event_kind::PEER_JOINED, 0, 5 * MS, 0.0, "controller answering"),
            ev(event_kind::PEER_DEAD, 11, 102 * MS, 0.002, "controller dead"),
            ev(event_kind::PEER_JOINED, 28, 280 * MS, 0.0, "controller rejoined"),
            ev(event_kind::PEER_DEAD, 31, 302 * MS, 0.002, "controller dead"),
            ev(event_kind::PEER_JOINED, 40, 400 * MS, 0.0, "controller rejoined"),
        ];
        let r = report(&faults, &kills, &events, &codes(50, &[]), &[]);
        let detected: Vec<(String, Option<u64>)> = r
            .injected
            .iter()
            .map(|e| {
                let d = e.detected.as_ref().expect("accounted for");
                (d.event.clone(), d.step)
            })
            .collect();
        assert_eq!(detected[0], ("PEER_DEAD".to_string(), Some(11)));
        assert!(detected[1].0.starts_with("killed before it joined"), "{detected:?}");
        assert_eq!(detected[2], ("PEER_DEAD".to_string(), Some(31)));
        match r.injected[1].recovered.as_ref().expect("recovered") {
            Recovery::Signal(j) => assert_eq!(j.step, Some(28)),
            other => panic!("{other:?}"),
        }
        // Only real detections enter the kill-detection latencies.
        assert_eq!(r.totals.kill_detection_after_kill_ms.map(|s| s.count), Some(2));
    }

    #[test]
    fn a_monitor_kill_is_recovered_by_its_restart_and_a_plant_kill_is_a_lost_run() {
        let faults = [
            FaultSpec::parse("kill:step=5,target=monitor").expect("fault"),
            FaultSpec::parse("kill:step=8,target=plant").expect("fault"),
        ];
        let kill = |fault, target, at| KillDone {
            fault,
            occurrence: 0,
            target,
            step: 5,
            killed_ns: at,
            pid: 7,
            reaped_ns: None,
        };
        let restart = Restart {
            process: "monitor".into(),
            restart: 1,
            step: 6,
            monotonic_ns: 20 * MS,
            pid: 8,
            recording: Some("d/recording.1.rrd".into()),
        };
        let kills = [
            kill(0, FaultTarget::Monitor, 10 * MS),
            kill(1, FaultTarget::Plant, 30 * MS),
        ];
        let r = report(&faults, &kills, &[], &codes(10, &[]), std::slice::from_ref(&restart));
        assert_eq!(r.injected[0].recovered, Some(Recovery::Restart(restart)));
        assert_eq!(
            r.injected[1].detected.as_ref().map(|d| d.event.as_str()),
            Some("launcher saw plant-rt end")
        );
        assert!(r.injected[1].outcome.is_some());
        assert!(r.injected[1].recovered.is_none());
        assert_eq!((r.totals.injected, r.totals.detected, r.totals.recovered), (2, 2, 1));
        let v = serde_json::to_value(&r.injected[0]).expect("json");
        assert_eq!(v["recovered"]["recording"], "d/recording.1.rrd");
        assert!(v.get("misses").is_none());
    }

    #[test]
    fn a_dropped_answer_is_detected_by_the_miss_at_its_step_and_announced_once() {
        let faults = [FaultSpec::parse("drop:step=20").expect("fault")];
        let inj = announced(wire_contract::EventKind::FaultInjected, 0, 0, &faults[0], 20, 50 * MS);
        let events = [
            inj.clone(),
            inj,
            ev(
                event_kind::DEADLINE_MISS,
                20,
                51 * MS,
                f64::from(answer::MISSING),
                "no answer",
            ),
        ];
        let r = report(&faults, &[], &events, &codes(30, &[20]), &[]);
        assert_eq!(r.injected.len(), 1, "announced twice, one entry");
        let e = &r.injected[0];
        assert_eq!((e.id.as_str(), e.kind, e.step), ("0.0", FaultKind::Drop, 20));
        let d = e.detected.as_ref().expect("detected");
        assert_eq!((d.event.as_str(), d.step), ("DEADLINE_MISS", Some(20)));
        assert_eq!(
            (d.answer, d.after_injection_ms),
            (Some(f64::from(answer::MISSING)), Some(1.0))
        );
        match e.recovered.as_ref().expect("recovered") {
            Recovery::Signal(s) => assert_eq!((s.event.as_str(), s.step), ("first answer on time", Some(21))),
            other => panic!("{other:?}"),
        }
        assert_eq!(e.misses, Some(1));
        assert_eq!((r.totals.injected, r.totals.detected, r.totals.recovered), (1, 1, 1));
    }

    #[test]
    fn beyond_the_kept_miss_events_the_answer_codes_detect_and_a_plausible_corruption_is_said_to_be_applied() {
        let faults = [
            FaultSpec::parse("drop:from=5,to=8").expect("fault"),
            FaultSpec::parse("corrupt:step=15,value=0.5").expect("fault"),
        ];
        let events = [
            announced(wire_contract::EventKind::FaultInjected, 0, 0, &faults[0], 5, 10 * MS),
            announced(wire_contract::EventKind::FaultCleared, 0, 0, &faults[0], 8, 13 * MS),
            announced(wire_contract::EventKind::FaultInjected, 1, 0, &faults[1], 15, 20 * MS),
        ];
        let r = report(&faults, &[], &events, &codes(20, &[6, 7]), &[]);
        let drop = &r.injected[0];
        let d = drop.detected.as_ref().expect("detected");
        assert_eq!(
            (d.event.as_str(), d.step, d.answer),
            (
                "DEADLINE_MISS (answer code of the timing stream)",
                Some(6),
                Some(f64::from(answer::MISSING))
            )
        );
        assert_eq!(drop.cleared.as_ref().map(|c| c.event.as_str()), Some("FAULT_CLEARED"));
        assert_eq!(drop.misses, Some(2), "steps 5..8");
        let corrupt = &r.injected[1];
        assert_eq!(
            corrupt.detected.as_ref().map(|d| d.event.as_str()),
            Some("none: the value was within the plausibility range and was applied")
        );
        assert_eq!((r.totals.injected, r.totals.detected, r.totals.recovered), (2, 1, 2));
    }

    #[test]
    fn a_freeze_is_silent_then_rejoins() {
        let faults = [FaultSpec::parse("freeze:step=100,for_ms=150").expect("fault")];
        let events = [
            announced(
                wire_contract::EventKind::FaultInjected,
                0,
                0,
                &faults[0],
                100,
                1000 * MS,
            ),
            ev(
                event_kind::DEADLINE_MISS,
                100,
                1001 * MS,
                f64::from(answer::MISSING),
                "no answer",
            ),
            ev(event_kind::PEER_SILENT, 200, 1101 * MS, 0.1, "silent"),
            announced(wire_contract::EventKind::FaultCleared, 0, 0, &faults[0], 250, 1150 * MS),
            ev(event_kind::PEER_JOINED, 251, 1151 * MS, 0.0, "joined"),
        ];
        let misses: Vec<usize> = (100..251).collect();
        let r = report(&faults, &[], &events, &codes(300, &misses), &[]);
        let f = &r.injected[0];
        assert_eq!(f.silent.as_ref().map(|s| s.event.as_str()), Some("PEER_SILENT"));
        match f.recovered.as_ref().expect("recovered") {
            Recovery::Signal(s) => assert_eq!(s.event, "PEER_JOINED"),
            other => panic!("{other:?}"),
        }
        assert_eq!(f.misses, Some(151));
        assert_eq!(r.totals.freeze_detection_after_injection_ms.map(|s| s.max), Some(1.0));
    }

    #[test]
    fn miss_counting_skips_steps_not_seen() {
        let mut c = codes(10, &[2, 3]);
        c[4] = NOT_SEEN;
        assert_eq!(misses_in(&c, 0, 10), 2);
        assert_eq!(misses_in(&c, 3, 100), 1);
        assert_eq!(misses_in(&c, 20, 30), 0);
        assert_eq!(first_on_time(&c, 2), Some(5));
        assert_eq!(first_on_time(&c, 10), None);
    }
}
