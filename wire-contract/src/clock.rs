//! The clock of the contract: every `*_monotonic_ns` field of every payload is
//! CLOCK_MONOTONIC in nanoseconds, the clock every process of the machine shares and that no
//! time adjustment moves. A peer in any language stamps its samples with the same clock
//! (`clock_gettime(CLOCK_MONOTONIC)`, Python's `time.monotonic_ns()`).

/// The name of the clock, for reports.
pub const CLOCK_SOURCE: &str = "CLOCK_MONOTONIC";

/// Reads `clock`, ns (0 if the clock cannot be read, which Linux never does for these).
fn read_ns(clock: libc::clockid_t) -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; clock_gettime only writes it.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    if rc != 0 {
        return 0;
    }
    // time_t and c_long are not i64 on every target.
    #[allow(clippy::unnecessary_cast)]
    let ns = ts.tv_sec as i64 * 1_000_000_000 + ts.tv_nsec as i64;
    ns
}

/// Now on CLOCK_MONOTONIC, ns: the clock of every stamp of the contract.
#[inline]
pub fn monotonic_ns() -> u64 {
    read_ns(libc::CLOCK_MONOTONIC).max(0) as u64
}

/// Now on CLOCK_REALTIME, ns since the Unix epoch (for mapping stamps to wall time only).
#[inline]
pub fn realtime_ns() -> i64 {
    read_ns(libc::CLOCK_REALTIME)
}

/// CPU time the calling thread has used, ns (CLOCK_THREAD_CPUTIME_ID: no wall time in it, so
/// a preempted thread's wait does not count; for measuring a piece of work's own cost).
#[inline]
pub fn thread_cpu_ns() -> u64 {
    read_ns(libc::CLOCK_THREAD_CPUTIME_ID).max(0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_monotonic_clock_never_goes_back() {
        let mut last = monotonic_ns();
        assert!(last > 0);
        for _ in 0..1000 {
            let now = monotonic_ns();
            assert!(now >= last);
            last = now;
        }
        assert!(realtime_ns() > 1_600_000_000 * 1_000_000_000);
        let cpu = thread_cpu_ns();
        let mut x = 0u64;
        for i in 0..100_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(thread_cpu_ns() > cpu, "this thread's CPU time grows with its work");
    }
}
