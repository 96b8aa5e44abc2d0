//! Settling a step: the answer that came (or did not), the miss policy that replaces a
//! missing one, the miss counts and the safe stop after too many consecutive misses. Pure
//! logic, no clock and no IPC: the loop hands it each step's answer.

use super::report::MissCounts;
use crate::MissPolicy;
use wire_contract::Answer;

/// How the answer to the step being waited on came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepAnswer {
    /// `OnTime`, or the kind of miss.
    pub code: Answer,
    /// The command, N (meaningful when `code` is `ON_TIME`).
    pub u_n: f64,
    /// Sensor publish to the plant's receipt of the answer, ns (0: no answer).
    pub round_trip_ns: u64,
    /// The answer's `published - received`, ns.
    pub execution_ns: u64,
}

impl StepAnswer {
    /// No answer (yet).
    pub const NONE: StepAnswer = StepAnswer {
        code: Answer::Missing,
        u_n: 0.0,
        round_trip_ns: 0,
        execution_ns: 0,
    };
}

/// A settled step: the command the plant holds over the next period, and what it cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settled {
    /// The command applied, N: the answer, or the miss policy's replacement.
    pub applied_n: f64,
    /// Whether the step missed (its answer code is not `ON_TIME`).
    pub missed: bool,
    /// Consecutive misses reached `stop_after_consecutive_misses`: stop safely now.
    pub safe_stop: bool,
}

/// The miss policy and its state across steps.
#[derive(Debug, Clone)]
pub struct Settler {
    policy: MissPolicy,
    stop_after: Option<u64>,
    last_applied_n: f64,
    consecutive: u64,
    /// Misses by kind so far.
    pub misses: MissCounts,
}

impl Settler {
    /// A settler with `policy`, stopping after `stop_after` consecutive misses if given.
    pub fn new(policy: MissPolicy, stop_after: Option<u64>) -> Self {
        Self {
            policy,
            stop_after,
            last_applied_n: 0.0,
            consecutive: 0,
            misses: MissCounts::default(),
        }
    }

    /// Misses in a row up to the last settled step.
    pub fn consecutive(&self) -> u64 {
        self.consecutive
    }

    /// Settles one step with the answer `a`: an on-time answer is applied; a miss is counted
    /// and replaced by the policy (the last applied command, or zero).
    pub fn settle(&mut self, a: &StepAnswer) -> Settled {
        let missed = a.code.is_miss();
        let applied_n = if missed {
            self.misses.add(a.code);
            self.consecutive += 1;
            self.misses.max_consecutive = self.misses.max_consecutive.max(self.consecutive);
            match self.policy {
                MissPolicy::HoldLast => self.last_applied_n,
                MissPolicy::Zero => 0.0,
            }
        } else {
            self.consecutive = 0;
            a.u_n
        };
        let safe_stop = self.stop_after.is_some_and(|k| self.consecutive >= k);
        if !safe_stop {
            self.last_applied_n = applied_n;
        }
        Settled {
            applied_n,
            missed,
            safe_stop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_time(u: f64) -> StepAnswer {
        StepAnswer {
            code: Answer::OnTime,
            u_n: u,
            round_trip_ns: 10,
            execution_ns: 5,
        }
    }

    fn miss(code: Answer) -> StepAnswer {
        StepAnswer {
            code,
            ..StepAnswer::NONE
        }
    }

    #[test]
    fn hold_last_repeats_the_last_applied_command_through_a_streak() {
        let mut s = Settler::new(MissPolicy::HoldLast, None);
        assert_eq!(s.settle(&on_time(0.25)).applied_n, 0.25);
        for code in [Answer::Missing, Answer::Late, Answer::NotFinite] {
            let st = s.settle(&miss(code));
            assert!(st.missed && !st.safe_stop);
            assert_eq!(st.applied_n, 0.25);
        }
        assert_eq!(s.consecutive(), 3);
        assert_eq!(s.settle(&on_time(-0.5)).applied_n, -0.5);
        assert_eq!(s.consecutive(), 0);
        assert_eq!(s.settle(&miss(Answer::OutOfRange)).applied_n, -0.5);
        let m = s.misses;
        assert_eq!(
            (m.total, m.missing, m.late, m.not_finite, m.out_of_range),
            (4, 1, 1, 1, 1)
        );
        assert_eq!(m.max_consecutive, 3);
    }

    #[test]
    fn zero_applies_no_force_and_a_first_miss_holds_zero_too() {
        let mut s = Settler::new(MissPolicy::Zero, None);
        assert_eq!(s.settle(&miss(Answer::Missing)).applied_n, 0.0);
        assert_eq!(s.settle(&on_time(1.5)).applied_n, 1.5);
        assert_eq!(s.settle(&miss(Answer::WrongSequence)).applied_n, 0.0);
        assert_eq!(s.misses.wrong_sequence, 1);
        let mut h = Settler::new(MissPolicy::HoldLast, None);
        assert_eq!(h.settle(&miss(Answer::BadVersion)).applied_n, 0.0, "nothing held yet");
        assert_eq!(h.misses.bad_version, 1);
    }

    #[test]
    fn the_safe_stop_comes_exactly_at_the_configured_streak() {
        let mut s = Settler::new(MissPolicy::HoldLast, Some(3));
        s.settle(&on_time(2.0));
        assert!(!s.settle(&miss(Answer::Missing)).safe_stop);
        assert!(!s.settle(&miss(Answer::Missing)).safe_stop);
        s.settle(&on_time(2.0));
        assert!(!s.settle(&miss(Answer::Missing)).safe_stop, "the streak starts again");
        assert!(!s.settle(&miss(Answer::Missing)).safe_stop);
        assert!(s.settle(&miss(Answer::Missing)).safe_stop);
    }
}
