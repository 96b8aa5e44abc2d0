//! What a plant run reports: why it ended, its misses by kind, the events it published and
//! its timing. Serialized as `plant.json`.

use crate::os::SchedulingReport;
use crate::stats::LatencySummary;
use plant_rt::metrics::Metrics;
use plant_rt::rig::StepRecord;
use serde::{Deserialize, Serialize};
use wire_contract::Answer;

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Every step of the scenario ran.
    Completed,
    /// Stopped safely after too many consecutive misses.
    SafeStop,
    /// Stopped by SIGINT or SIGTERM.
    Interrupted,
    /// The state diverged (the metrics say when).
    Diverged,
    /// The plant itself failed (an FMU's `doStep` returned an error): `plant_fault` says why.
    PlantFailed,
}

/// Miss counts by kind (also summary.json's `misses`, [`crate::run_summary::Misses`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissCounts {
    /// Every miss.
    pub total: u64,
    /// Answer arrived after the deadline.
    pub late: u64,
    /// No answer.
    pub missing: u64,
    /// Only answers to other steps.
    pub wrong_sequence: u64,
    /// Command not finite.
    pub not_finite: u64,
    /// Command outside the plausibility range.
    pub out_of_range: u64,
    /// Only answers of another contract version.
    pub bad_version: u64,
    /// Longest run of consecutive misses.
    pub max_consecutive: u64,
}

impl MissCounts {
    /// Counts one miss of kind `code` (`OnTime` counts nothing); `max_consecutive` is the
    /// caller's.
    pub fn add(&mut self, code: Answer) {
        let kind = match code {
            Answer::OnTime => return,
            Answer::Late => &mut self.late,
            Answer::Missing => &mut self.missing,
            Answer::WrongSequence => &mut self.wrong_sequence,
            Answer::NotFinite => &mut self.not_finite,
            Answer::OutOfRange => &mut self.out_of_range,
            Answer::BadVersion => &mut self.bad_version,
        };
        *kind += 1;
        self.total += 1;
    }
}

/// An event the plant published, kept for the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EventRecord {
    /// [`event_kind`] code.
    pub kind: u32,
    /// Step.
    pub step: u64,
    /// CLOCK_MONOTONIC, ns.
    pub monotonic_ns: u64,
    /// Kind-dependent value.
    pub value: f64,
    /// Static text.
    pub text: &'static str,
}

/// Timing of the run.
#[derive(Debug, Clone, Serialize)]
pub struct PlantTiming {
    /// `CLOCK_MONOTONIC`.
    pub clock_source: &'static str,
    /// Scheduling actually in force.
    pub scheduling: SchedulingReport,
    /// Controller period, s.
    pub period_s: f64,
    /// Answer deadline after each tick, s.
    pub deadline_s: f64,
    /// Sleep-to-this-before-the-tick margin, s.
    pub spin_margin_s: f64,
    /// Wake-up minus tick (real-time mode only).
    pub wakeup_error: Option<LatencySummary>,
    /// Sensor publish to the plant's receipt of the answer (on-time and late answers; a late
    /// answer's receipt is seen at the next tick, an upper bound).
    pub round_trip: LatencySummary,
    /// The answers' `published - received` (controller execution).
    pub controller_execution: LatencySummary,
    /// Duration of the node-liveness checks made at misses.
    pub liveness_check: LatencySummary,
    /// Notifications on `sensor_ready` that iceoryx2 reported past the event service's
    /// deadline (the plant itself overran), the first one after creation not counted.
    pub event_deadline_overruns: u64,
    /// Wall time from the first tick to the end, s.
    pub wall_time_s: f64,
}

/// What a plant run produced.
#[derive(Debug, Clone, Serialize)]
pub struct PlantReport {
    /// Instance name.
    pub instance: String,
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// `busy_poll` or `event`.
    pub wait: &'static str,
    /// `hold_last` or `zero`.
    pub on_miss: &'static str,
    /// Why the run ended.
    pub ended: EndReason,
    /// Why the plant failed, when `ended` is `plant_failed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_fault: Option<String>,
    /// Steps settled (answered or missed).
    pub steps: u64,
    /// Steps of the scenario.
    pub total_steps: u64,
    /// The paper's metrics of the simulated run.
    pub metrics: Metrics,
    /// Misses by kind.
    pub misses: MissCounts,
    /// Samples refused (bad version, impossible sequence).
    pub refused_samples: u64,
    /// Answers to earlier steps that arrived after their step was settled (discarded).
    pub stale_answers: u64,
    /// Failed `receive` calls.
    pub receive_errors: u64,
    /// Failed iceoryx2 node listings (liveness checks).
    pub liveness_errors: u64,
    /// Failed loans or sends.
    pub publish_errors: u64,
    /// Events published (the first 4096).
    pub events: Vec<EventRecord>,
    /// Timing.
    pub timing: PlantTiming,
    /// Every settled step (empty unless requested).
    #[serde(skip)]
    pub recorded: Vec<StepRecord>,
}
