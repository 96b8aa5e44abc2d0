//! What the plant knows of its controller: unknown, answering, silent or dead, from the
//! answers it gets and, at misses, from liveness checks ([`crate::liveness`]). Reads time
//! only through a [`Clock`] and the peer only through a [`PeerProbe`], so the logic is
//! tested with a manual clock and a scripted peer.

use crate::clock::Clock;
use crate::liveness::PeerWatch;
use crate::stats::LatencyRecorder;
use wire_contract::EventKind;
use wire_contract::ports::{PeerStatus, PortError};

/// How the plant learns whether its peer lives.
pub trait PeerProbe {
    /// The cheap check: `None` if no live process is known, else whether it still runs.
    fn process_running(&self) -> Option<bool>;
    /// The full check (lists nodes, allocates): learns the live process, if any.
    fn refresh(&mut self) -> Result<PeerStatus, PortError>;
    /// Forgets the known process as dead.
    fn mark_dead(&mut self);
}

impl PeerProbe for PeerWatch {
    fn process_running(&self) -> Option<bool> {
        PeerWatch::process_running(self)
    }
    fn refresh(&mut self) -> Result<PeerStatus, PortError> {
        PeerWatch::refresh(self)
    }
    fn mark_dead(&mut self) {
        PeerWatch::mark_dead(self)
    }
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

/// A change of the peer's state, to be published as an event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerNews {
    /// [`event_kind`] code: `PEER_JOINED`, `PEER_SILENT` or `PEER_DEAD`.
    pub kind: EventKind,
    /// When it was seen, ns.
    pub at_ns: u64,
    /// Seconds since the peer's last valid answer (0 for a join).
    pub since_s: f64,
    /// Static text.
    pub text: &'static str,
}

/// The controller's state as the plant sees it.
#[derive(Debug)]
pub struct PeerTracker<P> {
    probe: P,
    peer: Peer,
    last_valid_ns: u64,
    next_liveness_ns: u64,
    interval_ns: u64,
    /// Failed liveness checks.
    pub liveness_errors: u64,
    /// Duration of the liveness checks, ns.
    pub cost: LatencyRecorder,
}

impl<P: PeerProbe> PeerTracker<P> {
    /// A tracker that checks liveness at most every `interval_ns` at misses.
    pub fn new(probe: P, interval_ns: u64) -> Self {
        Self {
            probe,
            peer: Peer::Unknown,
            last_valid_ns: 0,
            next_liveness_ns: 0,
            interval_ns,
            liveness_errors: 0,
            cost: LatencyRecorder::new(),
        }
    }

    /// Before the first tick, with the controller present: learns its process now, so that
    /// the first answer does not pay for the full check inside the loop (a node listing:
    /// 0.67 ms measured, seven ticks at 10 kHz). Not counted in [`Self::cost`], which is
    /// the checks made inside the loop.
    pub fn learn_before_start(&mut self) {
        self.learn();
    }

    /// Learns the live process unless one is known; whether it had to (the full check ran).
    fn learn(&mut self) -> bool {
        if self.probe.process_running() == Some(true) {
            return false;
        }
        if self.probe.refresh().is_err() {
            self.liveness_errors += 1;
        }
        true
    }

    /// A valid answer arrived at `answered_ns`. A (re)joining controller's process is
    /// learned now, once per join, so that its death is seen by the cheap kernel check at the
    /// first miss after it.
    pub fn answered(&mut self, answered_ns: u64, clock: &impl Clock) -> Option<PeerNews> {
        self.last_valid_ns = answered_ns;
        self.next_liveness_ns = 0;
        if self.peer == Peer::Connected {
            return None;
        }
        let first = self.peer == Peer::Unknown;
        self.peer = Peer::Connected;
        let t0 = clock.now_ns();
        if self.learn() {
            self.cost.record(clock.now_ns().saturating_sub(t0));
        }
        Some(PeerNews {
            kind: EventKind::PeerJoined,
            at_ns: answered_ns,
            since_s: 0.0,
            text: if first {
                "controller answering"
            } else {
                "controller rejoined"
            },
        })
    }

    /// A step missed. While a live controller process is known, only the kernel is asked
    /// whether it still runs (cheap, no allocation, at every miss of a streak however long);
    /// a process that exited or began to exit is reported dead at once. The iceoryx2 node
    /// check runs when no process is known, and for the silence report, at most every
    /// liveness interval.
    pub fn missed(&mut self, clock: &impl Clock) -> Option<PeerNews> {
        let now = clock.now_ns();
        let silent_ns = if self.last_valid_ns == 0 {
            0
        } else {
            now.saturating_sub(self.last_valid_ns)
        };
        let since_s = silent_ns as f64 * 1e-9;
        let news = |kind, at_ns, text| {
            Some(PeerNews {
                kind,
                at_ns,
                since_s,
                text,
            })
        };
        let running = self.probe.process_running();
        if running == Some(false) {
            self.probe.mark_dead();
            if self.peer == Peer::Dead {
                return None;
            }
            self.peer = Peer::Dead;
            return news(
                EventKind::PeerDead,
                clock.now_ns(),
                "controller process died (exiting or exited)",
            );
        }
        let due = now >= self.next_liveness_ns;
        let full = match running {
            Some(_) => due && self.peer == Peer::Connected && silent_ns >= self.interval_ns,
            None => due,
        };
        if !full {
            return None;
        }
        self.next_liveness_ns = now + self.interval_ns;
        let status = self.probe.refresh();
        let done = clock.now_ns();
        self.cost.record(done.saturating_sub(now));
        match status {
            Ok(PeerStatus::Dead) if self.peer != Peer::Dead => {
                self.peer = Peer::Dead;
                news(EventKind::PeerDead, done, "controller process died (node dead)")
            }
            Ok(PeerStatus::Absent) if self.peer != Peer::Dead && self.peer != Peer::Unknown => {
                self.peer = Peer::Dead;
                news(EventKind::PeerDead, done, "controller gone (no controller node)")
            }
            Ok(PeerStatus::Alive) if self.peer == Peer::Connected && silent_ns >= self.interval_ns => {
                self.peer = Peer::Silent;
                news(EventKind::PeerSilent, done, "controller alive but not answering")
            }
            Err(_) => {
                self.liveness_errors += 1;
                None
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ManualClock;
    use std::cell::Cell;

    /// A peer whose answers to the two checks are set by the test; counts full checks.
    #[derive(Default)]
    struct Scripted {
        running: Option<bool>,
        status: Option<PeerStatus>,
        refreshes: Cell<u32>,
        /// A full check of a live peer learns its process (as `PeerWatch` does).
        learns: bool,
    }

    impl PeerProbe for &mut Scripted {
        fn process_running(&self) -> Option<bool> {
            self.running
        }
        fn refresh(&mut self) -> Result<PeerStatus, PortError> {
            self.refreshes.set(self.refreshes.get() + 1);
            if self.learns && self.status == Some(PeerStatus::Alive) {
                self.running = Some(true);
            }
            self.status.ok_or(PortError::Iceoryx {
                what: "listing nodes for",
                service: "controller".into(),
                detail: "scripted failure".into(),
            })
        }
        fn mark_dead(&mut self) {
            self.running = None;
        }
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn a_join_is_news_once_and_a_rejoin_is_told_as_such() {
        let clock = ManualClock::new(MS, MS / 2);
        let mut peer = Scripted {
            running: Some(true),
            status: Some(PeerStatus::Alive),
            ..Scripted::default()
        };
        let mut t = PeerTracker::new(&mut peer, 500 * MS);
        let first = t.answered(5 * MS, &clock).expect("join");
        assert_eq!(
            (first.kind, first.text),
            (EventKind::PeerJoined, "controller answering")
        );
        assert!(t.answered(6 * MS, &clock).is_none());
        // Silent for longer than the interval while alive: reported silent once.
        clock.set_ns(6 * MS + 600 * MS);
        let silent = t.missed(&clock).expect("silent");
        assert_eq!(silent.kind, EventKind::PeerSilent);
        assert!((silent.since_s - 0.6).abs() < 1e-12);
        clock.advance_ns(MS);
        assert!(t.missed(&clock).is_none(), "the next full check is an interval away");
        let back = t.answered(clock.now_ns(), &clock).expect("rejoin");
        assert_eq!(back.text, "controller rejoined");
    }

    #[test]
    fn the_controller_learnt_before_the_first_tick_costs_the_first_answer_no_node_listing() {
        let clock = ManualClock::new(MS, MS / 2);
        let mut peer = Scripted {
            status: Some(PeerStatus::Alive),
            learns: true,
            ..Scripted::default()
        };
        let mut t = PeerTracker::new(&mut peer, 500 * MS);
        t.learn_before_start();
        assert_eq!(t.probe.refreshes.get(), 1);
        let first = t.answered(MS, &clock).expect("join");
        assert_eq!(first.text, "controller answering");
        assert_eq!(t.probe.refreshes.get(), 1, "no full check inside the loop");
        assert_eq!(t.cost.count(), 0);
        // Without it, the first answer makes the full check.
        let mut late = Scripted {
            status: Some(PeerStatus::Alive),
            learns: true,
            ..Scripted::default()
        };
        let mut u = PeerTracker::new(&mut late, 500 * MS);
        u.answered(MS, &clock);
        assert_eq!((u.probe.refreshes.get(), u.cost.count()), (1, 1));
    }

    #[test]
    fn a_dead_process_is_reported_at_the_first_miss_without_a_node_listing() {
        let clock = ManualClock::new(MS, MS / 2);
        let mut peer = Scripted {
            running: Some(true),
            status: Some(PeerStatus::Alive),
            ..Scripted::default()
        };
        let mut t = PeerTracker::new(&mut peer, 500 * MS);
        t.answered(MS, &clock);
        t.probe.running = Some(false);
        let before = t.probe.refreshes.get();
        clock.set_ns(2 * MS);
        let dead = t.missed(&clock).expect("dead");
        assert_eq!(
            (dead.kind, dead.text),
            (EventKind::PeerDead, "controller process died (exiting or exited)")
        );
        assert_eq!(t.probe.refreshes.get(), before, "the kernel check alone told");
        assert!(t.missed(&clock).is_none(), "dead is told once");
    }

    #[test]
    fn without_a_known_process_the_node_check_runs_at_most_every_interval() {
        let clock = ManualClock::new(MS, MS / 2);
        let mut peer = Scripted {
            running: None,
            status: Some(PeerStatus::Absent),
            ..Scripted::default()
        };
        let mut t = PeerTracker::new(&mut peer, 100 * MS);
        // Never answered and absent: nothing to report (the controller has not come yet).
        for k in 0..50 {
            clock.set_ns(k * MS);
            assert!(t.missed(&clock).is_none());
        }
        assert_eq!(t.probe.refreshes.get(), 1, "one listing in 50 ms of misses");
        t.probe.running = Some(true);
        t.answered(60 * MS, &clock);
        t.probe.running = None;
        t.probe.status = Some(PeerStatus::Dead);
        clock.set_ns(61 * MS);
        let dead = t.missed(&clock).expect("node dead");
        assert_eq!(dead.text, "controller process died (node dead)");
        t.probe.status = None;
        clock.set_ns(500 * MS);
        assert!(t.missed(&clock).is_none());
        assert_eq!(t.liveness_errors, 1, "a failed listing is counted");
    }
}
