//! Clocks: CLOCK_MONOTONIC stamps of the wire contract mapped to wall-clock time.

/// Reads a clock, ns.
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

/// CLOCK_MONOTONIC now, ns (the clock of every wire-contract stamp).
pub fn monotonic_ns() -> u64 {
    read_ns(libc::CLOCK_MONOTONIC).max(0) as u64
}

/// CLOCK_REALTIME now, ns since the Unix epoch.
pub fn realtime_ns() -> i64 {
    read_ns(libc::CLOCK_REALTIME)
}

/// The offset between CLOCK_REALTIME and CLOCK_MONOTONIC, measured once.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    realtime_minus_monotonic_ns: i64,
}

impl WallClock {
    /// Measures the offset now (the smallest of a few paired readings' spans).
    pub fn now() -> Self {
        let mut best = (i64::MAX, 0i64);
        for _ in 0..5 {
            let a = read_ns(libc::CLOCK_MONOTONIC);
            let r = read_ns(libc::CLOCK_REALTIME);
            let b = read_ns(libc::CLOCK_MONOTONIC);
            let span = b - a;
            if span < best.0 {
                best = (span, r - (a + span / 2));
            }
        }
        Self {
            realtime_minus_monotonic_ns: best.1,
        }
    }

    /// Wall time of a CLOCK_MONOTONIC stamp, ns since the epoch.
    #[inline]
    pub fn wall_of_monotonic_ns(&self, monotonic_ns: u64) -> i64 {
        (monotonic_ns as i64).saturating_add(self.realtime_minus_monotonic_ns)
    }

    /// Wall time now, ns since the epoch.
    #[inline]
    pub fn now_ns(&self) -> i64 {
        realtime_ns()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_stamps_map_to_now() {
        let c = WallClock::now();
        let mapped = c.wall_of_monotonic_ns(monotonic_ns());
        let now = realtime_ns();
        assert!((now - mapped).abs() < 50_000_000, "mapped {mapped} vs now {now}");
    }
}
