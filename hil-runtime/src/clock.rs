//! The loop's clock: when ticks happen and how long the plant waits for an answer.
//!
//! [`Clock`] is what the plant loop asks of time. [`MonotonicClock`] ticks on absolute
//! CLOCK_MONOTONIC deadlines (real-time mode); [`LockstepClock`] has no ticks, the pace is
//! the answers' (lockstep mode, bit for bit equal to `testbench simulate`); [`ManualClock`]
//! is set by hand, for tests of the logic that reads the time (settle, miss policy,
//! liveness). Every timestamp of the wire contract is CLOCK_MONOTONIC
//! ([`wire_contract::clock`]).

pub use wire_contract::clock::{CLOCK_SOURCE, monotonic_ns};

/// Sleeps until the absolute CLOCK_MONOTONIC time `t_ns` (clock_nanosleep with
/// TIMER_ABSTIME, resumed after signals), so that sleeps do not accumulate drift.
#[inline]
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with
        // TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Waits until `t_ns`: sleeps to `t_ns - spin_margin_ns`, then spins the rest. Returns the
/// time of the wake-up (>= `t_ns`), ns. Sleeping most of the period keeps a SCHED_FIFO
/// thread clear of the kernel's real-time throttling; spinning only the tail removes the
/// sleep's wake-up latency from the tick.
#[inline]
pub fn wait_until_ns(t_ns: u64, spin_margin_ns: u64) -> u64 {
    let now = monotonic_ns();
    if now + spin_margin_ns < t_ns {
        sleep_until_ns(t_ns - spin_margin_ns);
    }
    loop {
        let now = monotonic_ns();
        if now >= t_ns {
            return now;
        }
        std::hint::spin_loop();
    }
}

/// Seconds to whole nanoseconds (rounded).
pub fn s_to_ns(s: f64) -> u64 {
    (s * 1e9).round().max(0.0) as u64
}

/// A tick of the loop: when it was due and how late the process woke for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// When the tick was due (real time) or happened (lockstep), CLOCK_MONOTONIC ns.
    pub at_ns: u64,
    /// Wake-up minus due time, ns; `None` for a clock without ticks.
    pub wakeup_error_ns: Option<u64>,
}

/// What the plant loop asks of time. Every method is cheap and allocation-free: it runs on
/// the per-step path.
pub trait Clock {
    /// Now, ns.
    fn now_ns(&self) -> u64;
    /// Fixes tick 0 at `t0_ns`; a clock without ticks waits until then (the same settling
    /// time before sample 0 in every mode).
    fn start(&mut self, t0_ns: u64);
    /// Waits for tick `n` and returns it.
    fn tick(&mut self, n: u64) -> Tick;
    /// When the wait for the answer to the sample of `tick`, published at `published_ns`,
    /// gives up.
    fn answer_deadline_ns(&self, tick: Tick, published_ns: u64) -> u64;
    /// When a step missed, for its miss event: its deadline (real time), or the tick that
    /// settled it (lockstep).
    fn missed_at_ns(&self, missed_tick: Tick, settling_tick: Tick) -> u64;
    /// Whether an answer that comes after the wait gave up, before the next tick, is taken
    /// as a late answer (real time); a lockstep wait only ends with the answer or a timeout.
    fn takes_late_answers(&self) -> bool;
}

/// Real time: tick `n` at `t0 + n T` on CLOCK_MONOTONIC, slept to `spin_margin` before it
/// and spun the rest; the answer is due `deadline` after the tick.
#[derive(Debug, Clone)]
pub struct MonotonicClock {
    t0_ns: u64,
    period_ns: u64,
    spin_margin_ns: u64,
    deadline_ns: u64,
}

impl MonotonicClock {
    /// A clock of period `period_ns` whose answers are due `deadline_ns` after each tick.
    pub fn new(period_ns: u64, deadline_ns: u64, spin_margin_ns: u64) -> Self {
        Self {
            t0_ns: 0,
            period_ns,
            spin_margin_ns,
            deadline_ns,
        }
    }
}

impl Clock for MonotonicClock {
    #[inline]
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }
    fn start(&mut self, t0_ns: u64) {
        self.t0_ns = t0_ns;
    }
    #[inline]
    fn tick(&mut self, n: u64) -> Tick {
        let at_ns = self.t0_ns + n * self.period_ns;
        let woke = wait_until_ns(at_ns, self.spin_margin_ns);
        Tick {
            at_ns,
            wakeup_error_ns: Some(woke - at_ns),
        }
    }
    #[inline]
    fn answer_deadline_ns(&self, tick: Tick, _published_ns: u64) -> u64 {
        tick.at_ns + self.deadline_ns
    }
    fn missed_at_ns(&self, missed_tick: Tick, _settling_tick: Tick) -> u64 {
        missed_tick.at_ns + self.deadline_ns
    }
    fn takes_late_answers(&self) -> bool {
        true
    }
}

/// Lockstep: no ticks; a step starts when the previous answer is in, and the wait for an
/// answer gives up only after `timeout` (a dead or hung peer).
#[derive(Debug, Clone)]
pub struct LockstepClock {
    timeout_ns: u64,
    spin_margin_ns: u64,
}

impl LockstepClock {
    /// A lockstep clock that gives up on an answer after `timeout_ns`.
    pub fn new(timeout_ns: u64, spin_margin_ns: u64) -> Self {
        Self {
            timeout_ns,
            spin_margin_ns,
        }
    }
}

impl Clock for LockstepClock {
    #[inline]
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }
    fn start(&mut self, t0_ns: u64) {
        wait_until_ns(t0_ns, self.spin_margin_ns);
    }
    #[inline]
    fn tick(&mut self, _n: u64) -> Tick {
        Tick {
            at_ns: monotonic_ns(),
            wakeup_error_ns: None,
        }
    }
    #[inline]
    fn answer_deadline_ns(&self, _tick: Tick, published_ns: u64) -> u64 {
        published_ns + self.timeout_ns
    }
    fn missed_at_ns(&self, _missed_tick: Tick, settling_tick: Tick) -> u64 {
        settling_tick.at_ns
    }
    fn takes_late_answers(&self) -> bool {
        false
    }
}

/// A clock set by hand, for tests: `now_ns` is what was last set; ticks are `period_ns`
/// apart from `start` and never wait; answers are due `deadline_ns` after their tick.
#[derive(Debug, Default)]
pub struct ManualClock {
    now_ns: std::cell::Cell<u64>,
    t0_ns: u64,
    period_ns: u64,
    deadline_ns: u64,
}

impl ManualClock {
    /// A manual clock at time 0 with this period and deadline.
    pub fn new(period_ns: u64, deadline_ns: u64) -> Self {
        Self {
            period_ns,
            deadline_ns,
            ..Self::default()
        }
    }

    /// Sets now.
    pub fn set_ns(&self, now_ns: u64) {
        self.now_ns.set(now_ns);
    }

    /// Moves now forward.
    pub fn advance_ns(&self, by_ns: u64) {
        self.now_ns.set(self.now_ns.get() + by_ns);
    }
}

impl Clock for ManualClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.get()
    }
    fn start(&mut self, t0_ns: u64) {
        self.t0_ns = t0_ns;
        self.now_ns.set(self.now_ns.get().max(t0_ns));
    }
    fn tick(&mut self, n: u64) -> Tick {
        let at_ns = self.t0_ns + n * self.period_ns;
        self.now_ns.set(self.now_ns.get().max(at_ns));
        Tick {
            at_ns,
            wakeup_error_ns: Some(self.now_ns.get() - at_ns),
        }
    }
    fn answer_deadline_ns(&self, tick: Tick, _published_ns: u64) -> u64 {
        tick.at_ns + self.deadline_ns
    }
    fn missed_at_ns(&self, missed_tick: Tick, _settling_tick: Tick) -> u64 {
        missed_tick.at_ns + self.deadline_ns
    }
    fn takes_late_answers(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waiting_reaches_the_tick_and_never_wakes_early() {
        let start = monotonic_ns();
        for k in 1..=20u64 {
            let tick = start + k * 1_000_000;
            let woke = wait_until_ns(tick, 100_000);
            assert!(woke >= tick);
        }
        assert!(monotonic_ns() - start >= 20_000_000);
    }

    #[test]
    fn real_time_ticks_are_absolute_and_lockstep_ones_are_now() {
        let mut rt = MonotonicClock::new(1_000_000, 500_000, 100_000);
        let t0 = monotonic_ns() + 1_000_000;
        rt.start(t0);
        for n in 0..5 {
            let tick = rt.tick(n);
            assert_eq!(tick.at_ns, t0 + n * 1_000_000);
            assert!(tick.wakeup_error_ns.is_some());
            assert_eq!(rt.answer_deadline_ns(tick, tick.at_ns + 7), tick.at_ns + 500_000);
        }
        let mut ls = LockstepClock::new(2_000_000_000, 100_000);
        let t0 = monotonic_ns() + 2_000_000;
        ls.start(t0);
        assert!(monotonic_ns() >= t0, "lockstep waits for the settling time once");
        let tick = ls.tick(17);
        assert_eq!(tick.wakeup_error_ns, None);
        assert_eq!(ls.answer_deadline_ns(tick, 5), 2_000_000_005);
        let later = Tick {
            at_ns: tick.at_ns + 9,
            wakeup_error_ns: None,
        };
        assert_eq!(ls.missed_at_ns(tick, later), later.at_ns);
        assert!(!ls.takes_late_answers() && rt.takes_late_answers());
    }

    #[test]
    fn a_manual_clock_only_moves_when_told() {
        let mut c = ManualClock::new(1000, 400);
        c.start(10_000);
        assert_eq!(c.now_ns(), 10_000);
        c.advance_ns(250);
        let t = c.tick(0);
        assert_eq!((t.at_ns, t.wakeup_error_ns), (10_000, Some(250)));
        let t = c.tick(3);
        assert_eq!((t.at_ns, c.now_ns()), (13_000, 13_000));
        assert_eq!(c.missed_at_ns(t, t), 13_400);
    }
}
