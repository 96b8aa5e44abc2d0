//! CLOCK_MONOTONIC in nanoseconds, absolute sleeps and the spun tail of a tick.
//!
//! Every timestamp of the wire contract is CLOCK_MONOTONIC, the clock every process of the
//! machine shares and that no time adjustment moves.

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
}
