//! When the controller looks for its next sample: the plant's liveness while it waits
//! ([`PlantWatch`]) and, in real time with busy-polling, the sleep between answers
//! ([`Pacing`]). Pure logic on times handed in, tested without processes.

use super::report::ControllerEnd;
use wire_contract::ports::{PeerStatus, PortError};

/// Poll interval of a real-time busy-polling controller whose sample is overdue, ns.
pub const LATE_POLL_NS: u64 = 20_000;

/// What to do while no sample is there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Idle {
    /// Spin (busy-poll).
    Spin,
    /// Sleep until this time, ns: the sample is overdue and a SCHED_FIFO controller must
    /// not starve a plant sharing its CPU.
    SleepUntil(u64),
}

/// The sleep plan of a real-time busy-polling controller: spin the whole period, or (under
/// SCHED_FIFO, or when configured) sleep after each answer until `margin` before the next
/// sample is due, spin around the due time, and poll with short sleeps once it is overdue.
#[derive(Debug, Clone)]
pub struct Pacing {
    sleep_margin_ns: Option<u64>,
    period_ns: u64,
    deadline_ns: u64,
    spin_until_ns: u64,
}

impl Pacing {
    /// A plan: `sleep_margin_ns` `None` spins (or waits on events) all the time.
    pub fn new(sleep_margin_ns: Option<u64>, period_ns: u64, deadline_ns: u64) -> Self {
        Self {
            sleep_margin_ns,
            period_ns,
            deadline_ns,
            spin_until_ns: u64::MAX,
        }
    }

    /// After answering the sample published at `sample_published_ns`, at `now_ns`: when to
    /// sleep until, if at all.
    pub fn after_answer(&mut self, sample_published_ns: u64, now_ns: u64) -> Option<u64> {
        let margin_ns = self.sleep_margin_ns?;
        let due = sample_published_ns.saturating_add(self.period_ns);
        self.spin_until_ns = due.saturating_add(self.deadline_ns);
        (due > margin_ns && now_ns + margin_ns < due).then(|| due - margin_ns)
    }

    /// No sample at `now_ns`: spin, or sleep a little when the sample is overdue or when
    /// nothing says when it is due (before the first sample, after a freeze): a paced
    /// (SCHED_FIFO) controller that spun from its start until the plant's first sample could
    /// use up the kernel's real-time budget of the second (950 ms by default) and be throttled
    /// tens of milliseconds into the run.
    pub fn idle(&self, now_ns: u64) -> Idle {
        if self.sleep_margin_ns.is_some() && (self.spin_until_ns == u64::MAX || now_ns > self.spin_until_ns) {
            Idle::SleepUntil(now_ns + LATE_POLL_NS)
        } else {
            Idle::Spin
        }
    }

    /// Forgets when the next sample was due (after a freeze: the plant went on without us).
    pub fn forget_due(&mut self) {
        self.spin_until_ns = u64::MAX;
    }
}

/// The plant as the controller sees it while waiting: silence longer than `silence_ns`
/// makes it ask iceoryx2 whether the plant's node lives, at most every `interval_ns`.
#[derive(Debug, Clone)]
pub struct PlantWatch {
    silence_ns: u64,
    interval_ns: u64,
    no_plant_after_ns: u64,
    next_check_ns: u64,
    last_rx_ns: u64,
    seen: bool,
}

impl PlantWatch {
    /// Started at `started_ns`; no plant at all by `no_plant_after_ns` ends the run.
    pub fn new(silence_ns: u64, interval_ns: u64, started_ns: u64, no_plant_after_ns: u64) -> Self {
        Self {
            silence_ns,
            interval_ns,
            no_plant_after_ns,
            next_check_ns: 0,
            last_rx_ns: started_ns,
            seen: false,
        }
    }

    /// Silence after which the plant is checked, ns.
    pub fn silence_ns(&self) -> u64 {
        self.silence_ns
    }

    /// A sample arrived at `at_ns`.
    pub fn received(&mut self, at_ns: u64) {
        self.seen = true;
        self.last_rx_ns = at_ns;
    }

    /// Silence from now on counts from `at_ns` (after a freeze).
    pub fn quiet_since(&mut self, at_ns: u64) {
        self.last_rx_ns = at_ns;
    }

    /// At `now_ns` with no sample: checks the plant's node when due (`status` is asked only
    /// then) and says whether the run is over for lack of a plant.
    pub fn check(
        &mut self,
        now_ns: u64,
        status: impl FnOnce() -> Result<PeerStatus, PortError>,
    ) -> Option<ControllerEnd> {
        if now_ns.saturating_sub(self.last_rx_ns) <= self.silence_ns || now_ns < self.next_check_ns {
            return None;
        }
        self.next_check_ns = now_ns + self.interval_ns;
        match status() {
            Ok(PeerStatus::Dead) => Some(ControllerEnd::PlantDead),
            Ok(PeerStatus::Absent) if self.seen => Some(ControllerEnd::PlantGone),
            Ok(PeerStatus::Absent) if now_ns > self.no_plant_after_ns => Some(ControllerEnd::NoPlant),
            Ok(PeerStatus::Alive) => {
                self.seen = true;
                None
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_paced_controller_sleeps_to_the_margin_and_polls_gently_when_the_sample_is_late() {
        let mut p = Pacing::new(Some(150_000), MS, MS / 2);
        assert_eq!(
            p.idle(5 * MS),
            Idle::SleepUntil(5 * MS + LATE_POLL_NS),
            "nothing answered yet: when the first sample comes is unknown, poll gently"
        );
        assert_eq!(p.after_answer(10 * MS, 10 * MS + 50_000), Some(11 * MS - 150_000));
        assert_eq!(
            p.after_answer(10 * MS, 11 * MS - 100_000),
            None,
            "inside the margin: spin"
        );
        assert_eq!(p.idle(11 * MS), Idle::Spin, "around the due time");
        assert_eq!(
            p.idle(11 * MS + MS / 2 + 1),
            Idle::SleepUntil(11 * MS + MS / 2 + 1 + LATE_POLL_NS)
        );
        p.forget_due();
        assert_eq!(
            p.idle(20 * MS),
            Idle::SleepUntil(20 * MS + LATE_POLL_NS),
            "after a freeze too"
        );
        let mut spin = Pacing::new(None, MS, MS / 2);
        assert_eq!(spin.after_answer(10 * MS, 10 * MS), None);
        assert_eq!(spin.idle(100 * MS), Idle::Spin);
    }

    #[test]
    fn the_plant_is_checked_only_after_silence_and_at_most_every_interval() {
        let mut w = PlantWatch::new(2 * MS, 100 * MS, 0, 20_000 * MS);
        let mut asked = 0;
        let mut alive = || {
            asked += 1;
            Ok(PeerStatus::Alive)
        };
        assert_eq!(w.check(MS, &mut alive), None);
        assert_eq!(w.check(3 * MS, &mut alive), None);
        assert_eq!(w.check(50 * MS, &mut alive), None);
        assert_eq!(asked, 1, "silent, but the next check is an interval away");
        assert_eq!(
            w.check(104 * MS, || Ok(PeerStatus::Dead)),
            Some(ControllerEnd::PlantDead)
        );
    }

    #[test]
    fn absent_means_gone_once_seen_and_no_plant_only_after_the_startup_time() {
        let mut w = PlantWatch::new(2 * MS, MS, 0, 1000 * MS);
        assert_eq!(w.check(10 * MS, || Ok(PeerStatus::Absent)), None, "not yet come");
        assert_eq!(
            w.check(1001 * MS, || Ok(PeerStatus::Absent)),
            Some(ControllerEnd::NoPlant)
        );
        let mut w = PlantWatch::new(2 * MS, MS, 0, 1000 * MS);
        w.received(5 * MS);
        assert_eq!(
            w.check(6 * MS, || Ok(PeerStatus::Absent)),
            None,
            "not silent long enough"
        );
        assert_eq!(
            w.check(8 * MS, || Ok(PeerStatus::Absent)),
            Some(ControllerEnd::PlantGone)
        );
        let mut w = PlantWatch::new(2 * MS, MS, 0, 1000 * MS);
        let failed = || {
            Err(PortError::Iceoryx {
                what: "listing nodes for",
                service: "plant".into(),
                detail: "scripted".into(),
            })
        };
        assert_eq!(w.check(10 * MS, failed), None, "a failed check ends nothing");
    }
}
