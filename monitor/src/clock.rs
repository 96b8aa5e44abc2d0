//! Clocks: CLOCK_MONOTONIC stamps of the wire contract mapped to wall-clock time.

pub use wire_contract::clock::{monotonic_ns, realtime_ns};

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
            let a = monotonic_ns() as i64;
            let r = realtime_ns();
            let b = monotonic_ns() as i64;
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
        // The mapping is off by at most the time WallClock::now took between its two clock
        // reads, which lies within [before, after]: so is the mapped stamp, within that span.
        let before = realtime_ns();
        let c = WallClock::now();
        let mapped = c.wall_of_monotonic_ns(monotonic_ns());
        let after = realtime_ns();
        let span = after - before;
        assert!(
            (before - span..=after + span).contains(&mapped),
            "mapped {mapped} outside [{before}, {after}] +- {span}"
        );
    }
}
