//! What a controller run reports: why it ended, its counts and timing. Serialized as
//! `controller.json`.

use crate::os::SchedulingReport;
use crate::stats::LatencySummary;
use serde::Serialize;

/// What the fault injector did.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct InjectedCounts {
    /// Injections announced on `events`.
    pub injected: u64,
    /// Answers not sent (`drop`).
    pub dropped: u64,
    /// Answers sent with a replaced command (`corrupt`).
    pub corrupted: u64,
    /// Answers held back (`delay`).
    pub delayed: u64,
    /// Freezes.
    pub frozen: u64,
}

/// Why the controller ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerEnd {
    /// The plant sent its end-of-run sample.
    EndOfRun,
    /// The plant's process died (node dead).
    PlantDead,
    /// The plant's node disappeared without an end-of-run sample.
    PlantGone,
    /// No plant published within the start-up time.
    NoPlant,
    /// Stopped by SIGINT or SIGTERM.
    Interrupted,
}

impl ControllerEnd {
    /// Process exit status for this end: 0 for a normal end or a stop by signal, 3 when the
    /// plant is lost, 4 when no plant appeared.
    pub fn exit_status(self) -> u8 {
        match self {
            ControllerEnd::EndOfRun | ControllerEnd::Interrupted => 0,
            ControllerEnd::PlantDead | ControllerEnd::PlantGone => 3,
            ControllerEnd::NoPlant => 4,
        }
    }
}

/// What a controller run produced.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerReport {
    /// Instance name.
    pub instance: String,
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// `busy_poll` or `event`.
    pub wait: &'static str,
    /// Why it ended.
    pub ended: ControllerEnd,
    /// Sensor samples answered.
    pub answered: u64,
    /// Sensor samples never answered because a newer one replaced them in the one-sample
    /// queue before this process took them (gaps in the sequence numbers).
    pub skipped_samples: u64,
    /// Samples refused (bad version, non-finite values).
    pub refused_samples: u64,
    /// Controller resets (the plant's sequence went backwards: a new run).
    pub resets: u64,
    /// Notifications on `actuator_ready` that iceoryx2 reported past the service's deadline
    /// (the controller was silent too long), the first one after creation not counted.
    pub event_deadline_overruns: u64,
    /// Failed loans, sends or receives.
    pub port_errors: u64,
    /// `CLOCK_MONOTONIC`.
    pub clock_source: &'static str,
    /// Scheduling actually in force.
    pub scheduling: SchedulingReport,
    /// Wall time of `Controller::step`.
    pub execution: LatencySummary,
    /// Sensor sample published (plant) to received (controller).
    pub sensor_latency: LatencySummary,
    /// Received to answer published (check, step, loan, write).
    pub receive_to_publish: LatencySummary,
    /// What the fault injector did.
    pub faults: InjectedCounts,
    /// Names of the rules whose firing strengths the telemetry carries, in order (the first
    /// [`wire_contract::MAX_RULES`]; empty for controllers without rules).
    pub rule_names: Vec<String>,
}
