//! Checks of received samples. A receiver applies nothing it has not checked here; every
//! refusal has an [`Answer`] code and is counted by the receiver.

use crate::samples::{ActuatorSample, Answer, SensorSample};

/// What an actuator sample means for the step the plant is waiting on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorVerdict {
    /// A valid answer to the expected step: the command, N.
    Answer(f64),
    /// An answer to an earlier step (it arrived after that step was settled): discarded.
    Stale,
    /// An answer to a step not yet published: impossible, refused.
    Future,
    /// `contract_version` is not ours: refused.
    BadVersion,
    /// The answer to the expected step, but its command is NaN or infinite: a miss.
    NotFinite,
    /// The answer to the expected step, but `|u| > limit`: a miss.
    OutOfRange,
}

impl ActuatorVerdict {
    /// The [`Answer`] of this verdict.
    pub fn code(self) -> Answer {
        match self {
            ActuatorVerdict::Answer(_) => Answer::OnTime,
            ActuatorVerdict::Stale => Answer::Late,
            ActuatorVerdict::Future => Answer::WrongSequence,
            ActuatorVerdict::BadVersion => Answer::BadVersion,
            ActuatorVerdict::NotFinite => Answer::NotFinite,
            ActuatorVerdict::OutOfRange => Answer::OutOfRange,
        }
    }
}

/// Judges an actuator sample against the step `expected` the plant waits on and the
/// plausibility limit `|u| <= limit_n`.
#[inline]
pub fn check_actuator(s: &ActuatorSample, expected: u64, limit_n: f64) -> ActuatorVerdict {
    if s.contract_version != crate::CONTRACT_VERSION {
        return ActuatorVerdict::BadVersion;
    }
    if s.answers_sequence < expected {
        return ActuatorVerdict::Stale;
    }
    if s.answers_sequence > expected {
        return ActuatorVerdict::Future;
    }
    let u = s.u_command_n;
    if !u.is_finite() {
        ActuatorVerdict::NotFinite
    } else if u.abs() > limit_n {
        ActuatorVerdict::OutOfRange
    } else {
        ActuatorVerdict::Answer(u)
    }
}

/// Largest magnitude of a measured value or reference a sensor sample may carry, m or m/s:
/// a plant that far out has diverged long before (the in-process loop stops at
/// `metrics.divergence_limit`).
pub const SENSOR_VALUE_LIMIT: f64 = 1e9;

/// Why a sensor sample was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorRefusal {
    /// `contract_version` is not ours.
    BadVersion,
    /// A measured value, the reference or the time is NaN or infinite.
    NotFinite,
    /// Impossible for a plant: a value beyond [`SENSOR_VALUE_LIMIT`], a negative time, or a
    /// flag bit the contract does not define.
    Impossible,
}

impl SensorRefusal {
    /// The [`Answer`] code used when the refusal is reported.
    pub fn code(self) -> Answer {
        match self {
            SensorRefusal::BadVersion => Answer::BadVersion,
            SensorRefusal::NotFinite => Answer::NotFinite,
            SensorRefusal::Impossible => Answer::OutOfRange,
        }
    }
}

/// Checks a sensor sample before a controller sees it.
#[inline]
pub fn check_sensor(s: &SensorSample) -> Result<(), SensorRefusal> {
    if s.contract_version != crate::CONTRACT_VERSION {
        return Err(SensorRefusal::BadVersion);
    }
    let finite = s.sim_time_s.is_finite()
        && s.y_measured_m.is_finite()
        && s.reference_m.is_finite()
        && s.state_measured.iter().all(|v| v.is_finite());
    if !finite {
        return Err(SensorRefusal::NotFinite);
    }
    let in_range = |v: f64| v.abs() <= SENSOR_VALUE_LIMIT;
    let possible = s.sim_time_s >= 0.0
        && s.flags & !crate::SENSOR_FLAG_END_OF_RUN == 0
        && in_range(s.y_measured_m)
        && in_range(s.reference_m)
        && s.state_measured.iter().all(|v| in_range(*v));
    if possible {
        Ok(())
    } else {
        Err(SensorRefusal::Impossible)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer_to(seq: u64, u: f64) -> ActuatorSample {
        ActuatorSample {
            contract_version: crate::CONTRACT_VERSION,
            flags: 0,
            answers_sequence: seq,
            u_command_n: u,
            sensor_published_monotonic_ns: 0,
            received_monotonic_ns: 0,
            published_monotonic_ns: 0,
        }
    }

    #[test]
    fn every_kind_of_bad_answer_is_told_apart() {
        assert_eq!(
            check_actuator(&answer_to(5, 1.5), 5, 10.0),
            ActuatorVerdict::Answer(1.5)
        );
        assert_eq!(check_actuator(&answer_to(4, 1.5), 5, 10.0), ActuatorVerdict::Stale);
        assert_eq!(check_actuator(&answer_to(6, 1.5), 5, 10.0), ActuatorVerdict::Future);
        assert_eq!(
            check_actuator(&answer_to(5, f64::NAN), 5, 10.0),
            ActuatorVerdict::NotFinite
        );
        assert_eq!(
            check_actuator(&answer_to(5, f64::INFINITY), 5, 10.0),
            ActuatorVerdict::NotFinite
        );
        assert_eq!(
            check_actuator(&answer_to(5, -11.0), 5, 10.0),
            ActuatorVerdict::OutOfRange
        );
        let mut bad = answer_to(5, 1.0);
        bad.contract_version = 99;
        assert_eq!(check_actuator(&bad, 5, 10.0), ActuatorVerdict::BadVersion);
    }

    #[test]
    fn sensor_samples_need_our_version_and_finite_values() {
        let mut s = SensorSample {
            contract_version: crate::CONTRACT_VERSION,
            flags: 0,
            sequence: 0,
            sim_time_s: 0.0,
            published_monotonic_ns: 0,
            y_measured_m: 0.1,
            state_measured: [0.0; 4],
            reference_m: 0.0,
        };
        assert_eq!(check_sensor(&s), Ok(()));
        s.state_measured[2] = f64::NAN;
        assert_eq!(check_sensor(&s), Err(SensorRefusal::NotFinite));
        s.state_measured[2] = 1e12;
        assert_eq!(check_sensor(&s), Err(SensorRefusal::Impossible));
        s.state_measured[2] = 0.0;
        s.flags = 2;
        assert_eq!(check_sensor(&s), Err(SensorRefusal::Impossible));
        s.flags = crate::SENSOR_FLAG_END_OF_RUN;
        assert_eq!(check_sensor(&s), Ok(()));
        s.sim_time_s = -1.0;
        assert_eq!(check_sensor(&s), Err(SensorRefusal::Impossible));
        s.sim_time_s = 0.0;
        s.contract_version = 2;
        assert_eq!(check_sensor(&s), Err(SensorRefusal::BadVersion));
    }
}
