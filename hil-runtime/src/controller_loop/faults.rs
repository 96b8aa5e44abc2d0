//! The controller side of fault injection: between the controller and the wire, controller-rt
//! drops, delays or corrupts answers and freezes, as `crate::faults` specs say. The
//! faults and their texts are prepared at start; per step the injector only compares step
//! numbers (no allocation), and it formats an event text only at an injection.

use crate::faults::{FaultKind, FaultSpec, fault_event};
use wire_contract::EventKind;
use wire_contract::{Event, SensorSample};

/// One fault of the run's list, with its index in that list (the `#index` of its events).
#[derive(Debug, Clone)]
struct Armed {
    index: usize,
    spec: FaultSpec,
    description: String,
    /// A window announced and not yet cleared.
    open: bool,
    /// The next point occurrence that may fire (set at the first sample this process sees:
    /// a restarted controller does not replay the faults of steps before it joined).
    next: Option<u64>,
}

impl Armed {
    /// The occurrence that hits `seq`: a window's if `seq` is in it; for `step`/`every`, the
    /// latest one due at or before `seq` that has not fired yet (a controller that skipped
    /// the exact step, being behind, still gets it at the next sample it answers).
    fn due(&mut self, seq: u64) -> Option<u64> {
        if self.spec.from.is_some() {
            return self.spec.occurrence(seq);
        }
        let last = self.last_due(seq);
        let spec = &self.spec;
        let next = *self.next.get_or_insert_with(|| match last {
            // The first occurrence at or after the first sample seen.
            None => 0,
            Some(k) if spec.step_of(k) == Some(seq) => k,
            Some(k) => k.saturating_add(1),
        });
        let k = last?;
        if k < next {
            return None;
        }
        self.next = Some(k.saturating_add(1));
        Some(k)
    }

    /// The latest occurrence whose step is at or before `seq` (arithmetic: any `seq` a peer
    /// sends costs the same).
    fn last_due(&self, seq: u64) -> Option<u64> {
        let first = self.spec.step?;
        if seq < first {
            return None;
        }
        let k = match self.spec.every {
            None => 0,
            Some(e) if e > 0 => (seq - first) / e,
            Some(_) => return None,
        };
        match self.spec.count {
            Some(c) => Some(k.min(c.checked_sub(1)?)),
            None => Some(k),
        }
    }
}

/// What to do with the answer of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnswerPlan {
    /// Do not send it.
    pub drop: bool,
    /// Send this command instead of the controller's.
    pub replace_n: Option<f64>,
    /// Hold it back this long before sending, ns.
    pub delay_ns: u64,
}

impl AnswerPlan {
    /// Send the controller's command now.
    pub const NORMAL: AnswerPlan = AnswerPlan {
        drop: false,
        replace_n: None,
        delay_ns: 0,
    };
}

/// The faults controller-rt injects in one run.
#[derive(Debug, Clone, Default)]
pub struct Injector {
    armed: Vec<Armed>,
    /// Injections made (events announced).
    pub injected: u64,
    /// Answers not sent.
    pub dropped: u64,
    /// Answers sent with a replaced command.
    pub corrupted: u64,
    /// Answers held back.
    pub delayed: u64,
    /// Freezes.
    pub frozen: u64,
}

fn ms_to_ns(ms: f64) -> u64 {
    (ms * 1e6).round().clamp(0.0, u64::MAX as f64) as u64
}

impl Injector {
    /// The controller's faults of a run's list (`(index, spec)`); kills are the launcher's
    /// and are left out.
    pub fn new(faults: &[(usize, FaultSpec)]) -> Self {
        Self {
            armed: faults
                .iter()
                .filter(|(_, f)| f.kind.in_controller())
                .map(|(i, f)| Armed {
                    index: *i,
                    spec: f.clone(),
                    description: f.description(),
                    open: false,
                    next: None,
                })
                .collect(),
            ..Default::default()
        }
    }

    /// Whether there is anything to inject.
    pub fn is_empty(&self) -> bool {
        self.armed.is_empty()
    }

    /// A freeze that starts at `sample`: its length in ns, after announcing it through
    /// `publish`.
    pub fn freeze_at(&mut self, sample: &SensorSample, now_ns: u64, publish: &mut impl FnMut(&Event)) -> Option<u64> {
        let seq = sample.sequence;
        for a in self.armed.iter_mut().filter(|a| a.spec.kind == FaultKind::Freeze) {
            if let Some(k) = a.due(seq) {
                self.injected += 1;
                self.frozen += 1;
                publish(&fault_event(
                    EventKind::FaultInjected,
                    seq,
                    now_ns,
                    a.spec.kind,
                    a.index,
                    k,
                    &a.description,
                ));
                return Some(ms_to_ns(a.spec.for_ms.unwrap_or(0.0)));
            }
        }
        None
    }

    /// The end of the freeze that started at step `seq`.
    pub fn thawed(&mut self, seq: u64, now_ns: u64, publish: &mut impl FnMut(&Event)) {
        for a in self.armed.iter().filter(|a| a.spec.kind == FaultKind::Freeze) {
            if let Some(k) = a
                .next
                .and_then(|n| n.checked_sub(1))
                .filter(|k| a.spec.step_of(*k).is_some_and(|s| s <= seq))
            {
                publish(&fault_event(
                    EventKind::FaultCleared,
                    seq,
                    now_ns,
                    a.spec.kind,
                    a.index,
                    k,
                    &a.description,
                ));
                return;
            }
        }
    }

    /// What to do with the answer to step `seq`; announces injections (a window once, at the
    /// first step of it this process answers) and the end of windows.
    pub fn plan(&mut self, seq: u64, now_ns: u64, publish: &mut impl FnMut(&Event)) -> AnswerPlan {
        let mut plan = AnswerPlan::NORMAL;
        for a in self.armed.iter_mut() {
            let window = a.spec.from.is_some();
            if matches!(a.spec.kind, FaultKind::Freeze | FaultKind::Kill) {
                continue;
            }
            match a.due(seq) {
                Some(k) => {
                    match a.spec.kind {
                        FaultKind::Drop => plan.drop = true,
                        FaultKind::Corrupt => plan.replace_n = Some(a.spec.corrupt_value()),
                        FaultKind::Delay => plan.delay_ns = plan.delay_ns.max(ms_to_ns(a.spec.by_ms.unwrap_or(0.0))),
                        FaultKind::Freeze | FaultKind::Kill => continue,
                    }
                    if !(window && a.open) {
                        a.open = window;
                        self.injected += 1;
                        publish(&fault_event(
                            EventKind::FaultInjected,
                            seq,
                            now_ns,
                            a.spec.kind,
                            a.index,
                            k,
                            &a.description,
                        ));
                    }
                }
                None if a.open && a.spec.to.is_some_and(|to| seq >= to) => {
                    a.open = false;
                    publish(&fault_event(
                        EventKind::FaultCleared,
                        seq,
                        now_ns,
                        a.spec.kind,
                        a.index,
                        0,
                        &a.description,
                    ));
                }
                None => {}
            }
        }
        if plan.drop {
            self.dropped += 1;
        } else {
            if plan.replace_n.is_some() {
                self.corrupted += 1;
            }
            if plan.delay_ns > 0 {
                self.delayed += 1;
            }
        }
        plan
    }

    /// At the end of the run: windows still open are cleared at step `seq`.
    pub fn finish(&mut self, seq: u64, now_ns: u64, publish: &mut impl FnMut(&Event)) {
        for a in self.armed.iter_mut().filter(|a| a.open) {
            a.open = false;
            publish(&fault_event(
                EventKind::FaultCleared,
                seq,
                now_ns,
                a.spec.kind,
                a.index,
                0,
                &a.description,
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seq: u64) -> SensorSample {
        SensorSample {
            contract_version: wire_contract::CONTRACT_VERSION,
            flags: 0,
            sequence: seq,
            sim_time_s: 0.0,
            published_monotonic_ns: 0,
            y_measured_m: 0.0,
            state_measured: [0.0; 4],
            reference_m: 0.0,
        }
    }

    #[test]
    fn a_skipped_step_still_gets_its_fault_and_a_late_joiner_does_not_replay_old_ones() {
        let faults = vec![(0, FaultSpec::parse("drop:step=10,every=10,count=3").expect("spec"))];
        let mut inj = Injector::new(&faults);
        let mut n = 0;
        let mut publish = |_: &Event| n += 1;
        let dropped: Vec<u64> = [5, 9, 11, 12, 19, 35, 40]
            .into_iter()
            .filter(|s| inj.plan(*s, 0, &mut publish).drop)
            .collect();
        // 10 skipped: at 11; 20 skipped: at 35 (30 is due too: only the latest fires).
        assert_eq!(dropped, vec![11, 35]);
        let mut late = Injector::new(&faults);
        let mut publish = |_: &Event| {};
        assert!(!late.plan(25, 0, &mut publish).drop, "joined after 10 and 20");
        assert!(late.plan(30, 0, &mut publish).drop);
        // A peer's impossible sequence costs nothing and fires the last due occurrence once.
        let mut rogue = Injector::new(&[(0, FaultSpec::parse("drop:step=0,every=1").expect("spec"))]);
        assert!(rogue.plan(0, 0, &mut publish).drop);
        assert!(rogue.plan(u64::MAX, 0, &mut publish).drop);
    }

    #[test]
    fn plans_follow_the_specs_and_windows_are_announced_once() {
        let faults: Vec<(usize, FaultSpec)> = [
            "drop:step=5",
            "kill:step=6",
            "corrupt:step=7,value=inf",
            "delay:from=10,to=13,by_ms=2",
            "freeze:step=20,for_ms=50",
        ]
        .iter()
        .enumerate()
        .map(|(i, t)| (i, FaultSpec::parse(t).expect("spec")))
        .collect();
        let mut inj = Injector::new(&faults);
        let mut events: Vec<Event> = Vec::new();
        let mut publish = |e: &Event| events.push(*e);
        let mut plans = Vec::new();
        for seq in 0..25 {
            if let Some(ns) = inj.freeze_at(&sample(seq), 0, &mut publish) {
                assert_eq!((seq, ns), (20, 50_000_000));
                inj.thawed(seq, 1, &mut publish);
                continue;
            }
            plans.push((seq, inj.plan(seq, 0, &mut publish)));
        }
        let p = |s: u64| plans.iter().find(|(q, _)| *q == s).map(|(_, p)| *p).expect("planned");
        assert!(p(5).drop);
        assert_eq!(p(6), AnswerPlan::NORMAL, "kills are the launcher's");
        assert_eq!(p(7).replace_n, Some(f64::INFINITY));
        for s in 10..13 {
            assert_eq!(p(s).delay_ns, 2_000_000);
        }
        assert_eq!(p(13), AnswerPlan::NORMAL);
        let texts: Vec<(u32, u64, String)> = events.iter().map(|e| (e.kind, e.sequence, e.text())).collect();
        let injected: Vec<&(u32, u64, String)> = texts
            .iter()
            .filter(|t| t.0 == EventKind::FaultInjected.code())
            .collect();
        assert_eq!(injected.len(), 4, "{texts:?}");
        assert!(injected[0].2.starts_with("#0.0 drop:"));
        assert!(injected[1].2.starts_with("#2.0 corrupt:"));
        assert!(injected[2].2.starts_with("#3.0 delay:") && injected[2].1 == 10);
        assert!(injected[3].2.starts_with("#4.0 freeze:") && injected[3].1 == 20);
        let cleared: Vec<&(u32, u64, String)> =
            texts.iter().filter(|t| t.0 == EventKind::FaultCleared.code()).collect();
        assert_eq!(cleared.len(), 2, "{texts:?}");
        assert_eq!(cleared[0].1, 13);
        assert_eq!((inj.dropped, inj.corrupted, inj.delayed, inj.frozen), (1, 1, 3, 1));
    }
}
