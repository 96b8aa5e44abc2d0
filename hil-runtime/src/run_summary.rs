//! `summary.json`: one typed layout for every command that runs the loop (`testbench
//! simulate`, `testbench run`), documented field by field in `docs/run-summary.md`.
//!
//! The common part (`schema_version`, `command`, `config_file`, `mode`, `ok`, `ended`,
//! `steps`, `metrics`, `recordings`, `config`) is at the same path for every command, so a tool
//! reads the metrics of an in-process run and of a real-time run the same way. What only one
//! command knows ([`SimulateDetails`], [`LauncherDetails`]) sits beside it at the top level.
//! A value a run does not have (no plant report, no controller report, no faults, no
//! recording) is left out, not written as `null` or named.
//!
//! The summary is written by serde from these structs; [`SCHEMA_VERSION`] changes when a field
//! is renamed, moved or removed or changes its meaning (adding a field does not change it).

use crate::closed_loop::RunOutcome;
use crate::faults::{FaultKind, FaultTarget, SupervisionConfig};
use crate::run_config::RunConfig;
use crate::stats::LatencySummary;
use crate::{LoopMode, WaitStrategy};
use plant_rt::metrics::Metrics;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Version of the layout written in `schema_version`.
pub const SCHEMA_VERSION: u32 = 1;

/// The summary's file name in a run folder.
pub const FILE_NAME: &str = "summary.json";

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The command that ran the loop (and wrote this file).
    pub command: SummaryCommand,
    /// The run config as given on the command line.
    pub config_file: String,
    /// How the loop was paced.
    pub mode: SummaryMode,
    /// The run went well: every process ended well and nothing interrupted it (`simulate`:
    /// always true; a diverged loop is a result, not a failure).
    pub ok: bool,
    /// Why the loop ended.
    pub ended: Ended,
    /// Controller steps settled (answered or missed).
    pub steps: u64,
    /// The paper's metrics of the simulated plant; absent when the plant is external
    /// (`testbench run --no-plant`: its metrics are its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Metrics>,
    /// What only the command that wrote the summary knows.
    #[serde(flatten)]
    pub details: CommandDetails,
    /// Recordings written (`.rrd`, in order: the first, then one per restart of the monitor);
    /// absent when there is none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub recordings: Vec<String>,
    /// The whole run config as loaded (`simulate --seed` applied).
    pub config: RunConfig,
}

/// Which command wrote the summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SummaryCommand {
    /// `testbench simulate`: the in-process loop.
    Simulate,
    /// `testbench run`: plant, controller and monitor as processes.
    Run,
    /// `testbench replay`: a recorded run replayed in process.
    Replay,
}

/// How the loop was paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SummaryMode {
    /// In one process, as fast as the machine allows (`simulate`).
    InProcess,
    /// Wall-clock ticks with deadlines.
    Realtime,
    /// The plant waited for every answer.
    Lockstep,
}

impl From<LoopMode> for SummaryMode {
    fn from(m: LoopMode) -> Self {
        match m {
            LoopMode::Realtime => SummaryMode::Realtime,
            LoopMode::Lockstep => SummaryMode::Lockstep,
        }
    }
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ended {
    /// Every step of the scenario ran.
    Completed,
    /// The plant stopped safely after too many consecutive misses.
    SafeStop,
    /// The plant was stopped by SIGINT or SIGTERM.
    Interrupted,
    /// The state diverged (`metrics.diverged_at_s` says when).
    Diverged,
    /// The plant itself failed (an FMU's `doStep` returned an error; plant.json's
    /// `plant_fault` says why).
    PlantFailed,
    /// External plant: it announced the end of the run (`RUN_ENDED` on `events`).
    RunEndedEvent,
    /// External plant: no `RUN_ENDED` was seen.
    NoRunEndedEvent,
}

impl Ended {
    /// The name written in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Ended::Completed => "completed",
            Ended::SafeStop => "safe_stop",
            Ended::Interrupted => "interrupted",
            Ended::Diverged => "diverged",
            Ended::PlantFailed => "plant_failed",
            Ended::RunEndedEvent => "run_ended_event",
            Ended::NoRunEndedEvent => "no_run_ended_event",
        }
    }
}

/// What only one command knows, written at the top level beside the common fields.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum CommandDetails {
    /// `testbench simulate`.
    Simulate(SimulateDetails),
    /// `testbench run`.
    Run(Box<LauncherDetails>),
    /// `testbench replay`.
    Replay(Box<ReplayDetails>),
}

impl CommandDetails {
    /// The command these details belong to.
    pub fn command(&self) -> SummaryCommand {
        match self {
            CommandDetails::Simulate(_) => SummaryCommand::Simulate,
            CommandDetails::Run(_) => SummaryCommand::Run,
            CommandDetails::Replay(_) => SummaryCommand::Replay,
        }
    }
}

/// What `testbench simulate` adds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimulateDetails {
    /// Counts of the in-process loop.
    pub simulation: SimulationCounts,
}

/// Counts of the in-process loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SimulationCounts {
    /// Plant integration steps run.
    pub plant_steps: u64,
    /// Commands that were not finite and were replaced by the last finite one.
    pub non_finite_commands: u64,
}

/// What `testbench replay` adds. The common `metrics` are the replay's; `original` holds the
/// recorded controller's replay, which is the recorded run itself when
/// `reproduces_recording` has no `first_differing_step`.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayDetails {
    /// SOURCE as given: a run folder or a recording.
    pub source: String,
    /// The recording read.
    pub recording: String,
    /// `recorded`, or the run config whose controller was replayed.
    pub controller: String,
    /// Open-loop replay (the recorded sensor samples into the controller).
    pub open_loop: bool,
    /// The recorded controller, replayed closed loop with the recorded misses and faults.
    pub original: ReplayedRun,
    /// That replay against the recorded true state, step by step.
    pub reproduces_recording: crate::replay::Divergence,
    /// The replay against `original` (closed loop only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub divergence: Option<crate::replay::Divergence>,
    /// Open loop: the replayed commands against the recorded ones.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_loop_commands: Option<OpenLoopCommands>,
    /// What the recording lacked, one line each (absent: nothing).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<String>,
    /// The `--tolerance` checks (absent: none given).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tolerances: Vec<Tolerance>,
    /// Reading the recording, s.
    pub read_recording_s: f64,
    /// The replays themselves, s.
    pub replay_s: f64,
}

/// One replayed run's outcome.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReplayedRun {
    /// The paper's metrics.
    pub metrics: Metrics,
    /// Steps replayed.
    pub steps: u64,
    /// Steps settled by the miss policy.
    pub misses: u64,
    /// Of those, answers of the replayed controller the plant would have refused.
    pub refused_answers: u64,
}

impl ReplayedRun {
    /// The outcome of a replay.
    pub fn of(o: &crate::replay::ReplayOutcome) -> Self {
        ReplayedRun {
            metrics: o.metrics,
            steps: o.steps,
            misses: o.misses,
            refused_answers: o.refused_answers,
        }
    }
}

/// Open-loop replay: the replayed commands against the recorded ones.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OpenLoopCommands {
    /// Recorded commands compared.
    pub compared: u64,
    /// Of those, bit for bit equal.
    pub identical: u64,
    /// The first step whose command differs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_differing_step: Option<u64>,
    /// Largest |delta u|, N.
    pub max_abs_delta_u_n: f64,
}

/// One `--tolerance` check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerance {
    /// The metric (`t_y`, `t_l`, `y_max`, `u_max`, `effort`, `delta_y`, `delta_u`).
    pub name: String,
    /// Its value in the original (absent: a settling time that is not reached).
    pub original: Option<f64>,
    /// Its value in the replay.
    pub replay: Option<f64>,
    /// The largest allowed |replay - original|.
    pub tolerance: f64,
    /// Within it.
    pub ok: bool,
}

/// What `testbench run` adds.
#[derive(Debug, Clone, Serialize)]
pub struct LauncherDetails {
    /// The iceoryx2 instance name of the run.
    pub instance: String,
    /// How plant and controller waited for their samples.
    pub wait: WaitStrategy,
    /// `--rt` was given (what was granted: `timing.plant_scheduling`, `timing.controller_scheduling`).
    pub rt_requested: bool,
    /// Stopped by Ctrl-C (SIGINT) or SIGTERM of the launcher.
    pub interrupted: bool,
    /// Deadline misses by kind (the plant's verdicts).
    pub misses: Misses,
    /// Samples the plant refused (bad version, impossible sequence); from `plant.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused_samples: Option<u64>,
    /// Samples of the `timing` stream the launcher never saw (overwritten in its full queue):
    /// the plant side built from the stream is short by this many steps; only when the plant
    /// side comes from the stream.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing_samples_lost: Option<u64>,
    /// Timing of the loop.
    pub timing: Timing,
    /// Where the plant side and the controller side of this summary come from.
    pub sources: Sources,
    /// How each process the launcher started ended, by name (a restarted process: its last
    /// incarnation).
    pub processes: BTreeMap<String, ProcessEnd>,
    /// The events of the run.
    pub events: Events,
    /// The injected faults; absent when the run had none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultsReport>,
    /// Restarts of processes.
    pub supervision: Supervision,
    /// Shared-memory files of the instance removed at the end.
    pub shm_leftovers_removed: usize,
}

/// Deadline misses by kind: the plant loop's own counts.
pub type Misses = crate::plant_loop::MissCounts;

/// How a process ended up being scheduled (`crate::os::SchedulingReport` as the
/// processes write it).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Scheduling {
    /// `SCHED_FIFO` or `SCHED_OTHER` (what the kernel reported after the request).
    pub policy: String,
    /// The SCHED_FIFO priority, if granted.
    pub priority: Option<i32>,
    /// Whether mlockall succeeded.
    pub memory_locked: bool,
    /// The CPU the process was pinned to, if any.
    pub cpu: Option<usize>,
    /// One line per refused request.
    pub warnings: Vec<String>,
}

/// Timing of a `testbench run` (latencies in ns, with hdrhistogram buckets).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// The plant's clock (`CLOCK_MONOTONIC`); from `plant.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clock_source: Option<String>,
    /// plant-rt's scheduling; from `plant.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_scheduling: Option<Scheduling>,
    /// controller-rt's scheduling; from `controller.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_scheduling: Option<Scheduling>,
    /// Controller period, s.
    pub period_s: f64,
    /// Answer deadline after each tick, s (from the timing stream: real-time mode only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deadline_s: Option<f64>,
    /// The plant's wake-up minus its tick; real-time mode only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wakeup_error: Option<LatencySummary>,
    /// Sensor sample published to the plant's receipt of the answer.
    pub round_trip: LatencySummary,
    /// Wall time of controller-rt's `Controller::step`; from `controller.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_execution: Option<LatencySummary>,
    /// The answers' `published - received` timestamps, as the plant saw them (any controller).
    pub controller_receive_to_publish: LatencySummary,
    /// Sensor sample published to received by controller-rt; from `controller.json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_latency: Option<LatencySummary>,
    /// What the Zenoh bridge added, from the plant's bridge's `bridge_timing` stream; only in
    /// a run with a remote controller (`[bridge] remote_controller = true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge: Option<BridgeTimingSummary>,
}

/// The `bridge_timing` stream of a run with a remote controller, summarized
/// (docs/cross-host.md, "Timing of the bridge"; latencies in ns). In the JSON, `samples` and
/// `turnaround_known` are followed by one key per [`wire_contract::BRIDGE_MEASURES`], in its
/// order:
/// - `one_way`: the one-way latency estimate, half the network round trip (a symmetric link
///   assumed);
/// - `network_round_trip`: the plant's bridge's put of a sensor sample to its receipt of the
///   answer, less the controller's bridge's turnaround;
/// - `outbound_queueing`: the sensor sample's publish to the plant's bridge's put into Zenoh;
/// - `inbound_queueing`: the answer's arrival from Zenoh to its republication on the plant's
///   host;
/// - `bridge_cost`: the plant's bridge's own work per step (the sensor sample out, the answer
///   in);
/// - `remote_turnaround`: the controller's bridge's turnaround (steps with it only);
/// - `remote_bridge_cost`: the controller's bridge's own work per step (steps with it only);
/// - `bridge_cpu`: the CPU time of the plant's bridge's thread in `bridge_cost` (preemption
///   not counted);
/// - `remote_bridge_cpu`: the same for the controller's bridge (steps with its turnaround
///   only).
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeTimingSummary {
    /// `bridge_timing` samples the launcher received (one per step answered over the bridge).
    pub samples: u64,
    /// Of those, steps whose answer carried the controller's bridge's turnaround; the others
    /// (a foreign Zenoh controller) count the controller's host in the network round trip.
    pub turnaround_known: u64,
    /// One per [`wire_contract::BRIDGE_MEASURES`], in its order.
    pub measures: [LatencySummary; 9],
}

impl Serialize for BridgeTimingSummary {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(2 + self.measures.len()))?;
        map.serialize_entry("samples", &self.samples)?;
        map.serialize_entry("turnaround_known", &self.turnaround_known)?;
        for ((key, _), m) in wire_contract::BRIDGE_MEASURES.iter().zip(&self.measures) {
            map.serialize_entry(key, m)?;
        }
        map.end()
    }
}

/// Where the plant side and the controller side of a summary come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Sources {
    /// The plant side (`ended`, `steps`, `metrics`, `misses`, the plant's timing).
    pub plant: PlantSource,
    /// The controller's report in the run folder; absent when controller-rt wrote none
    /// (`--no-controller`, or it could not start).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSource>,
}

/// Where the plant side of a summary comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PlantSource {
    /// plant-rt's report in the run folder.
    #[serde(rename = "plant.json")]
    PlantJson,
    /// No plant.json (an external plant): the `timing` stream, step by step.
    #[serde(rename = "timing stream (no plant.json: external plant)")]
    TimingStream,
}

/// The controller's report a summary read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ControllerSource {
    /// controller-rt's report in the run folder.
    #[serde(rename = "controller.json")]
    ControllerJson,
}

/// How a process ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ProcessEnd {
    /// `exit status N`, `killed by signal N` or `still running`.
    pub status: String,
    /// Exit status; absent when it ended by a signal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exit_code: Option<i32>,
    /// Ended well (or as expected: stopped by the launcher, killed by an injected fault).
    pub ok: bool,
}

/// The events of a run, as the launcher received them from the `events` stream.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Events {
    /// Every event (plant, controller, launcher), in time order; deadline misses only up to a
    /// cap (every one is in the recording and in the misses' counts).
    pub received: Vec<ReceivedEvent>,
    /// Deadline-miss events beyond the cap, counted only.
    pub deadline_misses_not_kept: u64,
}

/// An event of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReceivedEvent {
    /// Event code (`wire_contract::event_kind`).
    pub kind: u32,
    /// Its name (`DEADLINE_MISS`, `PEER_DEAD`, ...; `UNKNOWN` for a code this build does not know).
    pub kind_name: &'static str,
    /// Step.
    pub step: u64,
    /// CLOCK_MONOTONIC, ns.
    pub monotonic_ns: u64,
    /// Kind-dependent value (a miss: its answer code).
    pub value: f64,
    /// Text.
    pub text: String,
}

/// The injected faults of a run: when each was injected, detected and recovered from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultsReport {
    /// One entry per injection: the launcher's kills, then the faults controller-rt announced.
    pub injected: Vec<FaultEntry>,
    /// Counts and detection latencies.
    pub totals: FaultTotals,
    /// Kills that could not be done (the target was not running and no restart was coming).
    pub kills_not_done: Vec<KillNotDone>,
}

/// One injection of a fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultEntry {
    /// `<fault>.<occurrence>`, as in the event texts (`#0.3 kill: ...`).
    pub id: String,
    /// Index of the fault in the run's list (the config's `[[faults]]`, then `--fault`).
    pub fault: usize,
    /// Occurrence of a repeated fault, from 0.
    pub occurrence: u64,
    /// What the fault does.
    pub kind: FaultKind,
    /// The process a kill killed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<FaultTarget>,
    /// The fault as `--fault` spells it.
    pub spec: String,
    /// The step it was injected at.
    pub step: u64,
    /// When it was injected, CLOCK_MONOTONIC ns.
    pub injected_monotonic_ns: u64,
    /// The pid a kill killed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pid: Option<u32>,
    /// SIGKILL to the launcher's reaping of the process, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reaped_after_kill_ms: Option<f64>,
    /// How and when it was detected; absent when it was not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detected: Option<FaultSignal>,
    /// A freeze: the plant's `PEER_SILENT`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub silent: Option<FaultSignal>,
    /// The controller's `FAULT_CLEARED`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cleared: Option<FaultSignal>,
    /// How and when the loop recovered; absent when it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovered: Option<Recovery>,
    /// Steps missed from the fault to its recovery.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misses: Option<usize>,
    /// A kill of plant-rt: how the other processes ended.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outcome: Option<PlantLost>,
}

/// An event a fault entry cites (or what the launcher saw), with the latencies measured to it.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FaultSignal {
    /// The event's kind name (`PEER_DEAD`, `DEADLINE_MISS`, ...) or what was seen instead.
    pub event: String,
    /// Step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<u64>,
    /// CLOCK_MONOTONIC, ns.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monotonic_ns: Option<u64>,
    /// The event's value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The event's text.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// A miss: its answer code.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub answer: Option<f64>,
    /// Since the SIGKILL, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after_kill_ms: Option<f64>,
    /// Since the launcher reaped the killed process, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after_reap_ms: Option<f64>,
    /// Since the last valid answer (the `PEER_DEAD` event's value), ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub since_last_answer_ms: Option<f64>,
    /// Since the controller announced the injection, ms (negative when the controller
    /// received the sample after its deadline already).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after_injection_ms: Option<f64>,
}

impl FaultSignal {
    /// A note of what the launcher saw, with no event behind it.
    pub fn note(text: &str) -> Self {
        FaultSignal {
            event: text.to_string(),
            ..Default::default()
        }
    }
}

impl From<&ReceivedEvent> for FaultSignal {
    fn from(e: &ReceivedEvent) -> Self {
        FaultSignal {
            event: e.kind_name.to_string(),
            step: Some(e.step),
            monotonic_ns: Some(e.monotonic_ns),
            value: Some(e.value),
            text: Some(e.text.clone()),
            ..Default::default()
        }
    }
}

/// How the loop recovered from a fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Recovery {
    /// An event (`PEER_JOINED`) or the first answer on time.
    Signal(FaultSignal),
    /// The launcher restarted the monitor.
    Restart(Restart),
}

/// A kill of plant-rt: the run is lost.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PlantLost {
    /// How controller-rt ended.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
    /// How the monitor ended.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monitor: Option<String>,
    /// Why nothing is restarted.
    pub note: &'static str,
}

/// Counts and detection latencies of a run's faults.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultTotals {
    /// Injections.
    pub injected: u64,
    /// Injections detected.
    pub detected: u64,
    /// Injections recovered from.
    pub recovered: u64,
    /// Controller kills: detection after the SIGKILL.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kill_detection_after_kill_ms: Option<MsStats>,
    /// Controller kills: detection after the launcher reaped the process.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kill_detection_after_reap_ms: Option<MsStats>,
    /// Controller kills: detection after the last valid answer.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kill_detection_since_last_answer_ms: Option<MsStats>,
    /// Freezes: the first miss after the injection.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub freeze_detection_after_injection_ms: Option<MsStats>,
}

/// Min, mean and max of some latencies, ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MsStats {
    /// Values.
    pub count: usize,
    /// Smallest, ms.
    pub min: f64,
    /// Mean, ms (rounded to 1 us).
    pub mean: f64,
    /// Largest, ms.
    pub max: f64,
}

impl MsStats {
    /// The statistics of `v`; `None` if it is empty.
    pub fn of(v: &[f64]) -> Option<Self> {
        if v.is_empty() {
            return None;
        }
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        Some(MsStats {
            count: v.len(),
            min,
            mean: (mean * 1000.0).round() / 1000.0,
            max,
        })
    }
}

/// A kill the launcher could not do.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct KillNotDone {
    /// Index of the fault.
    pub fault: usize,
    /// Occurrence.
    pub occurrence: u64,
    /// The step it was due at.
    pub step: u64,
    /// Why not.
    pub reason: String,
}

/// The restarts of a run, with the supervision that asked for them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Supervision {
    /// The supervision in force (the config's `[supervision]` with `--restart` added).
    #[serde(flatten)]
    pub config: SupervisionConfig,
    /// Every restart, in order.
    pub restarts: Vec<Restart>,
    /// How each restarted process had ended, in the order of `restarts`.
    pub ended_before_restart: Vec<EndedBeforeRestart>,
}

/// A restart of a process by the launcher.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Restart {
    /// `controller-rt` or `monitor`.
    pub process: String,
    /// The how-manieth restart of this role, from 1.
    pub restart: u32,
    /// The plant's step when it was restarted.
    pub step: u64,
    /// When, CLOCK_MONOTONIC ns.
    pub monotonic_ns: u64,
    /// The new process's pid.
    pub pid: u32,
    /// A restarted monitor: the recording segment it writes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
}

/// How a process that was then restarted had ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct EndedBeforeRestart {
    /// The process.
    pub process: String,
    /// `exit status N` or `killed by signal N`.
    pub status: String,
    /// An injected fault killed it.
    pub killed_by_fault: bool,
}

impl RunSummary {
    /// The summary of a `testbench simulate` run of `config` (read from `config_file`), with
    /// the recording it wrote, if any.
    pub fn simulate(config_file: String, config: RunConfig, outcome: &RunOutcome, recording: Option<String>) -> Self {
        let details = CommandDetails::Simulate(SimulateDetails {
            simulation: SimulationCounts {
                plant_steps: outcome.plant_steps,
                non_finite_commands: outcome.non_finite_commands,
            },
        });
        RunSummary {
            schema_version: SCHEMA_VERSION,
            command: details.command(),
            config_file,
            mode: SummaryMode::InProcess,
            ok: outcome.plant_fault.is_none(),
            ended: if outcome.plant_fault.is_some() {
                Ended::PlantFailed
            } else if outcome.metrics.diverged_at_s.is_some() {
                Ended::Diverged
            } else {
                Ended::Completed
            },
            steps: outcome.controller_steps,
            metrics: Some(outcome.metrics),
            details,
            recordings: recording.into_iter().collect(),
            config,
        }
    }

    /// The summary of a `testbench replay` of `source`: the replay's outcome as the common
    /// part, both runs and their divergence in the details.
    pub fn replay(
        source: String,
        config: RunConfig,
        replay: ReplayedRun,
        details: ReplayDetails,
        recordings: Vec<String>,
    ) -> Self {
        let metrics = replay.metrics;
        let details = CommandDetails::Replay(Box::new(details));
        RunSummary {
            schema_version: SCHEMA_VERSION,
            command: details.command(),
            config_file: source,
            mode: SummaryMode::InProcess,
            ok: true,
            ended: if metrics.diverged_at_s.is_some() {
                Ended::Diverged
            } else {
                Ended::Completed
            },
            steps: replay.steps,
            metrics: Some(metrics),
            details,
            recordings,
            config,
        }
    }

    /// The launcher's details, if `testbench run` wrote this summary.
    pub fn launcher(&self) -> Option<&LauncherDetails> {
        match &self.details {
            CommandDetails::Run(d) => Some(d),
            _ => None,
        }
    }

    /// The replay's details, if `testbench replay` wrote this summary.
    pub fn replay_details(&self) -> Option<&ReplayDetails> {
        match &self.details {
            CommandDetails::Replay(d) => Some(d),
            _ => None,
        }
    }

    /// The summary as written: pretty JSON with a final newline.
    pub fn to_json(&self) -> serde_json::Result<String> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }

    /// Writes `dir/summary.json`; returns its path.
    pub fn write(&self, dir: &Path) -> std::io::Result<PathBuf> {
        let path = dir.join(FILE_NAME);
        std::fs::write(&path, self.to_json()?)?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant_rt::metrics::Settling;

    fn config() -> RunConfig {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/scenario1_comp1.toml");
        RunConfig::load(Path::new(file)).expect("config")
    }

    fn outcome(diverged: bool) -> RunOutcome {
        RunOutcome {
            metrics: Metrics {
                t_y: Settling::Settled { time_s: 12.5 },
                t_l: Settling::AboveHorizon { horizon_s: 40.0 },
                y_max_m: 0.5,
                y_abs_max_m: 0.5,
                u_abs_max_n: 1.0,
                effort_abs_n_s: 2.0,
                effort_signed_n_s: -1.0,
                overshoot_percent: None,
                diverged_at_s: diverged.then_some(3.0),
                simulated_s: 60.0,
            },
            controller_steps: 60_000,
            plant_steps: 600_000,
            non_finite_commands: 2,
            plant_fault: None,
        }
    }

    #[test]
    fn a_simulate_summary_has_the_common_fields_and_only_its_own() {
        let s = RunSummary::simulate("configs/x.toml".into(), config(), &outcome(false), None);
        let v: serde_json::Value = serde_json::from_str(&s.to_json().expect("json")).expect("parse");
        assert_eq!(v["schema_version"], SCHEMA_VERSION);
        assert_eq!(v["command"], "simulate");
        assert_eq!(v["config_file"], "configs/x.toml");
        assert_eq!(v["mode"], "in_process");
        assert_eq!(v["ok"], true);
        assert_eq!(v["ended"], "completed");
        assert_eq!(v["steps"], 60_000);
        assert_eq!(v["metrics"]["t_y"]["status"], "settled");
        assert_eq!(v["simulation"]["plant_steps"], 600_000);
        assert_eq!(v["simulation"]["non_finite_commands"], 2);
        assert_eq!(v["config"]["run"]["seed"], s.config.run.seed);
        let keys: Vec<&str> = v.as_object().expect("object").keys().map(String::as_str).collect();
        let mut want = [
            "schema_version",
            "command",
            "config_file",
            "mode",
            "ok",
            "ended",
            "steps",
            "metrics",
            "simulation",
            "config",
        ];
        want.sort_unstable();
        let mut got = keys.clone();
        got.sort_unstable();
        assert_eq!(got, want, "no recording: no `recordings`, and nothing of `run`");
        assert!(s.launcher().is_none());
    }

    #[test]
    fn a_diverged_simulation_says_so_and_names_its_recording() {
        let s = RunSummary::simulate("c.toml".into(), config(), &outcome(true), Some("runs/a.rrd".into()));
        assert_eq!(s.ended, Ended::Diverged);
        let v: serde_json::Value = serde_json::to_value(&s).expect("json");
        assert_eq!(v["ended"], "diverged");
        assert_eq!(v["recordings"], serde_json::json!(["runs/a.rrd"]));
    }

    #[test]
    fn ended_names_are_the_serialized_names() {
        for e in [
            Ended::Completed,
            Ended::SafeStop,
            Ended::Interrupted,
            Ended::Diverged,
            Ended::PlantFailed,
            Ended::RunEndedEvent,
            Ended::NoRunEndedEvent,
        ] {
            assert_eq!(serde_json::to_value(e).expect("json"), e.name());
        }
    }

    #[test]
    fn the_plants_end_reasons_read_as_summary_ends() {
        use crate::plant_loop::EndReason;
        // An exhaustive match: a new end reason of the plant must be added here and to `Ended`.
        for r in [
            EndReason::Completed,
            EndReason::SafeStop,
            EndReason::Interrupted,
            EndReason::Diverged,
            EndReason::PlantFailed,
        ] {
            let want = match r {
                EndReason::Completed => Ended::Completed,
                EndReason::SafeStop => Ended::SafeStop,
                EndReason::Interrupted => Ended::Interrupted,
                EndReason::Diverged => Ended::Diverged,
                EndReason::PlantFailed => Ended::PlantFailed,
            };
            let got: Ended = serde_json::from_value(serde_json::to_value(r).expect("json")).expect("an Ended");
            assert_eq!(got, want);
        }
    }

    #[test]
    fn ms_stats_of_nothing_are_absent() {
        assert_eq!(MsStats::of(&[]), None);
        let s = MsStats::of(&[1.0, 2.0, 4.0]).expect("stats");
        assert_eq!((s.count, s.min, s.max), (3, 1.0, 4.0));
        assert_eq!(s.mean, 2.333);
    }

    #[test]
    fn the_plant_source_keeps_its_documented_names() {
        assert_eq!(
            serde_json::to_value(PlantSource::PlantJson).expect("json"),
            "plant.json"
        );
        assert_eq!(
            serde_json::to_value(PlantSource::TimingStream).expect("json"),
            "timing stream (no plant.json: external plant)"
        );
        assert_eq!(
            serde_json::to_value(ControllerSource::ControllerJson).expect("json"),
            "controller.json"
        );
    }
}
