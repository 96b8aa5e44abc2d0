//! What the controller learns from the sensor sequence numbers: samples it never saw (a
//! newer one replaced them in its one-sample queue) and new runs (the sequence went back).

/// What a sample's sequence number says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceVerdict {
    /// The first sample, or the next one (perhaps after skipped ones).
    Continues,
    /// The sequence went back or repeated: the plant started a new run.
    NewRun,
}

/// The sequence numbers seen so far.
#[derive(Debug, Clone, Copy, Default)]
pub struct SequenceTracker {
    last: Option<u64>,
    /// Samples never seen (gaps), saturating.
    pub skipped: u64,
    /// New runs seen.
    pub resets: u64,
}

impl SequenceTracker {
    /// Takes the sequence number of a received sample.
    pub fn see(&mut self, seq: u64) -> SequenceVerdict {
        let verdict = match self.last {
            Some(prev) if seq <= prev => {
                self.resets += 1;
                SequenceVerdict::NewRun
            }
            Some(prev) => {
                self.skipped = self.skipped.saturating_add(seq - prev - 1);
                SequenceVerdict::Continues
            }
            None => SequenceVerdict::Continues,
        };
        self.last = Some(seq);
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_skipped_samples_and_a_step_back_is_a_new_run() {
        let mut t = SequenceTracker::default();
        assert_eq!(t.see(5), SequenceVerdict::Continues, "a late joiner starts anywhere");
        assert_eq!(t.see(6), SequenceVerdict::Continues);
        assert_eq!(t.see(10), SequenceVerdict::Continues);
        assert_eq!(t.skipped, 3);
        assert_eq!(t.see(0), SequenceVerdict::NewRun);
        assert_eq!(t.see(0), SequenceVerdict::NewRun, "a repeated sample is a new run too");
        assert_eq!(t.resets, 2);
        assert_eq!(t.see(u64::MAX), SequenceVerdict::Continues);
        assert_eq!(t.skipped, u64::MAX, "a forged sequence saturates, never overflows");
    }
}
