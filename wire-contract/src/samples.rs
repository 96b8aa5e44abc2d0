//! Payload types. Field order is chosen so that there is no padding anywhere.

use iceoryx2::prelude::ZeroCopySend;

/// A payload of the contract: its iceoryx2 type name (which carries the contract version)
/// and its `contract_version` field.
pub trait WirePayload: ZeroCopySend + Copy + core::fmt::Debug + 'static {
    /// The iceoryx2 type name, `acc_hil_v<N>_<Type>`.
    const TYPE_NAME: &'static str;
    /// The sample's `contract_version` field.
    fn contract_version(&self) -> u32;
}

macro_rules! wire_payload {
    ($($t:ident => $name:literal),* $(,)?) => {
        $(impl WirePayload for $t {
            const TYPE_NAME: &'static str = $name;
            fn contract_version(&self) -> u32 {
                self.contract_version
            }
        })*
    };
}

wire_payload!(
    SensorSample => "acc_hil_v1_SensorSample",
    ActuatorSample => "acc_hil_v1_ActuatorSample",
    ControllerTelemetry => "acc_hil_v1_ControllerTelemetry",
    GroundTruth => "acc_hil_v1_GroundTruth",
    StepTiming => "acc_hil_v1_StepTiming",
    Event => "acc_hil_v1_Event",
    ControllerInfo => "acc_hil_v1_ControllerInfo",
    PlantInfo => "acc_hil_v1_PlantInfo",
    PlantOutputs => "acc_hil_v1_PlantOutputs",
    BridgeTiming => "acc_hil_v1_BridgeTiming",
);

/// Maximum number of fuzzy rules whose firing strengths a telemetry sample carries.
pub const MAX_RULES: usize = 32;
/// Bytes of UTF-8 text in an [`Event`] (NUL-padded).
pub const EVENT_TEXT_BYTES: usize = 112;

/// Bytes of a name in [`ControllerInfo`] and [`PlantInfo`] (UTF-8, NUL-padded).
pub const NAME_BYTES: usize = 96;

/// Maximum number of named plant outputs a [`PlantOutputs`] sample carries.
pub const MAX_PLANT_OUTPUTS: usize = 32;

/// `text` as UTF-8 in a NUL-padded buffer of `N` bytes, cut on a character boundary.
pub fn padded_text<const N: usize>(text: &str) -> [u8; N] {
    let mut buf = [0u8; N];
    let mut end = text.len().min(N);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    buf[..end].copy_from_slice(&text.as_bytes()[..end]);
    buf
}

/// The text of a NUL-padded buffer, up to the first NUL (invalid UTF-8 is replaced).
pub fn text_of(buf: &[u8]) -> String {
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

/// Up to `N` names in NUL-padded slots, and how many were kept (the rest are dropped, long
/// names cut to [`NAME_BYTES`]).
fn padded_names<const N: usize>(names: &[String]) -> (u32, [[u8; NAME_BYTES]; N]) {
    let mut slots = [[0u8; NAME_BYTES]; N];
    for (slot, name) in slots.iter_mut().zip(names) {
        *slot = padded_text(name);
    }
    (names.len().min(N) as u32, slots)
}

/// The first `count` names of NUL-padded slots (a count beyond the slots is cut to them).
fn names_of(slots: &[[u8; NAME_BYTES]], count: u32) -> Vec<String> {
    let n = (count as usize).min(slots.len());
    slots[..n].iter().map(|b| text_of(b)).collect()
}

/// `SensorSample.flags`: this is the last sample of the run; no answer is expected.
pub const SENSOR_FLAG_END_OF_RUN: u32 = 1;

/// Plant to controller, once per controller period: what the sensors measured.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_SensorSample")]
pub struct SensorSample {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Bit set of `SENSOR_FLAG_*`.
    pub flags: u32,
    /// Step sequence number, 0 for the first sample of a run, +1 per controller period.
    pub sequence: u64,
    /// Simulated time of the measurement, s.
    pub sim_time_s: f64,
    /// CLOCK_MONOTONIC when the sample was published, ns.
    pub published_monotonic_ns: u64,
    /// Measured position of m2 (`y = x2` plus noise), m.
    pub y_measured_m: f64,
    /// Measured `[x1, x2, x1_dot, x2_dot]` plus noise, m and m/s (for full-state feedback).
    pub state_measured: [f64; 4],
    /// Reference for y, m.
    pub reference_m: f64,
}

/// Controller to plant: the command answering one sensor sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_ActuatorSample")]
pub struct ActuatorSample {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// `sequence` of the sensor sample this command answers.
    pub answers_sequence: u64,
    /// Commanded force on m1, N. Must be finite.
    pub u_command_n: f64,
    /// Echo of the answered sample's `published_monotonic_ns`.
    pub sensor_published_monotonic_ns: u64,
    /// CLOCK_MONOTONIC when the controller received the sensor sample, ns.
    pub received_monotonic_ns: u64,
    /// CLOCK_MONOTONIC when this command was published, ns.
    pub published_monotonic_ns: u64,
}

/// Controller to monitor: what the controller believes and why it acted.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_ControllerTelemetry")]
pub struct ControllerTelemetry {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Number of valid entries in `rule_firing`.
    pub rule_count: u32,
    /// Sequence of the sensor sample this step answered.
    pub sequence: u64,
    /// State estimate `[x1, x2, x1_dot, x2_dot]`; NaN where the controller has none.
    pub estimate: [f64; 4],
    /// Qualitative spring state `Q_L` in [-1, 1]; NaN for controllers without one.
    pub q_l: f64,
    /// Wall time the controller step took, ns.
    pub execution_ns: u64,
    /// Firing strength of each rule in [0, 1], in the order of the rule base.
    pub rule_firing: [f64; MAX_RULES],
}

/// Plant to monitor: the true state, which no controller may read.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_GroundTruth")]
pub struct GroundTruth {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Sequence of the sensor sample published with this state.
    pub sequence: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// True `[x1, x2, x1_dot, x2_dot]`, m and m/s.
    pub state: [f64; 4],
    /// True spring length `L = x2 - x1`, m.
    pub spring_length_m: f64,
    /// The command the plant held over the previous period (after miss policy and
    /// saturation), N.
    pub u_held_n: f64,
    /// Force acting on m1 now (actuator output), N.
    pub u_applied_n: f64,
}

/// How the answer to a sensor sample arrived: `StepTiming.answer`, and the `value` of
/// `DEADLINE_MISS` and `SAMPLE_REFUSED` events. On the wire a `u32`; received codes are
/// read with [`Answer::from_code`], which refuses the ones this contract does not define.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Answer {
    /// On time, right sequence, finite, in range.
    OnTime = 0,
    /// Arrived after the deadline.
    Late = 1,
    /// Did not arrive by the time the plant needed it.
    Missing = 2,
    /// Answered another sensor sample.
    WrongSequence = 3,
    /// The command was NaN or infinite.
    NotFinite = 4,
    /// The command exceeded the configured plausibility limit.
    OutOfRange = 5,
    /// The sample's `contract_version` was not ours.
    BadVersion = 6,
}

impl Answer {
    /// Every answer, in code order.
    pub const ALL: [Answer; 7] = [
        Answer::OnTime,
        Answer::Late,
        Answer::Missing,
        Answer::WrongSequence,
        Answer::NotFinite,
        Answer::OutOfRange,
        Answer::BadVersion,
    ];

    /// The code on the wire.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The answer of a received code; `None` for a code this contract does not define.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    /// The name of the code in docs/wire-contract.md (`ON_TIME`, `LATE`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Answer::OnTime => "ON_TIME",
            Answer::Late => "LATE",
            Answer::Missing => "MISSING",
            Answer::WrongSequence => "WRONG_SEQUENCE",
            Answer::NotFinite => "NOT_FINITE",
            Answer::OutOfRange => "OUT_OF_RANGE",
            Answer::BadVersion => "BAD_VERSION",
        }
    }

    /// Every answer but `OnTime` is a miss.
    pub fn is_miss(self) -> bool {
        self != Answer::OnTime
    }
}

/// The [`Answer`] codes as `u32`, for comparing received fields and for foreign peers.
pub mod answer {
    use super::Answer;
    /// [`Answer::OnTime`].
    pub const ON_TIME: u32 = Answer::OnTime.code();
    /// [`Answer::Late`].
    pub const LATE: u32 = Answer::Late.code();
    /// [`Answer::Missing`].
    pub const MISSING: u32 = Answer::Missing.code();
    /// [`Answer::WrongSequence`].
    pub const WRONG_SEQUENCE: u32 = Answer::WrongSequence.code();
    /// [`Answer::NotFinite`].
    pub const NOT_FINITE: u32 = Answer::NotFinite.code();
    /// [`Answer::OutOfRange`].
    pub const OUT_OF_RANGE: u32 = Answer::OutOfRange.code();
    /// [`Answer::BadVersion`].
    pub const BAD_VERSION: u32 = Answer::BadVersion.code();
}

/// Plant to monitor, once per step, published as soon as the step's answer is settled (at the
/// next tick in real-time mode, right after the answer in lockstep mode).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_StepTiming")]
pub struct StepTiming {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// The [`Answer`] code of the answer to sensor sample `sequence`.
    pub answer: u32,
    /// The step: the sequence of the sensor sample this timing describes.
    pub sequence: u64,
    /// The step's tick on CLOCK_MONOTONIC, ns (real-time mode: the absolute deadline the
    /// plant slept to; lockstep: when it published the sensor sample).
    pub tick_monotonic_ns: u64,
    /// Actual wake-up minus the tick, ns (real-time mode; 0 in lockstep).
    pub wakeup_error_ns: i64,
    /// Sensor publish to the plant's receipt of the answer, ns; 0 if no answer arrived.
    pub round_trip_ns: u64,
    /// Controller execution time from its answer (its publish minus its receipt of the
    /// sensor sample), ns; 0 if unknown.
    pub controller_execution_ns: u64,
    /// Misses counted since the start of the run, this step included.
    pub misses_total: u64,
}

/// What an [`Event`] tells (`Event.kind`). On the wire a `u32`; received kinds are read with
/// [`EventKind::from_code`]: a kind of a newer contract revision is `None`, still recorded.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// A miss of step `sequence` (its [`Answer`] code is in `value`); `monotonic_ns` is the
    /// step's deadline.
    DeadlineMiss = 1,
    /// A fault was injected; `value`: the fault's code (`FaultKind::code` of the runtime,
    /// docs/faults.md), text `#<fault>.<occurrence> <kind>: ...`.
    FaultInjected = 2,
    /// A peer process was found dead (node liveness); `value`: seconds since its last valid
    /// sample.
    PeerDead = 3,
    /// A peer (re)joined: its first valid sample after a start or a gap.
    PeerJoined = 4,
    /// The plant stopped safely (policy).
    SafeStop = 5,
    /// A sample was refused (bad version or impossible value); `value`: the [`Answer`] code
    /// of the reason.
    SampleRefused = 6,
    /// Run started.
    RunStarted = 7,
    /// Run ended.
    RunEnded = 8,
    /// A peer is alive but silent for longer than the liveness interval (stalled); `value`:
    /// seconds since its last valid sample.
    PeerSilent = 9,
    /// A fault that lasted (a window of steps, a freeze) is over; `value`: the fault's code.
    FaultCleared = 10,
    /// The launcher restarted a process (supervision); `value`: restarts of that role so far.
    ProcessRestarted = 11,
    /// A bridge refused a network peer a session (docs/cross-host.md): a second controller
    /// while the configured one has the session, or a peer whose certificate the configured
    /// authority did not sign; `value`: peers refused by this bridge so far, the text says
    /// which and why.
    PeerRefused = 12,
}

impl EventKind {
    /// Every kind, in code order.
    pub const ALL: [EventKind; 12] = [
        EventKind::DeadlineMiss,
        EventKind::FaultInjected,
        EventKind::PeerDead,
        EventKind::PeerJoined,
        EventKind::SafeStop,
        EventKind::SampleRefused,
        EventKind::RunStarted,
        EventKind::RunEnded,
        EventKind::PeerSilent,
        EventKind::FaultCleared,
        EventKind::ProcessRestarted,
        EventKind::PeerRefused,
    ];

    /// The code on the wire.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The kind of a received code; `None` for a code this contract does not define.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.get((code as usize).checked_sub(1)?).copied()
    }

    /// The name of the kind in docs/wire-contract.md (`DEADLINE_MISS`, ...).
    pub fn name(self) -> &'static str {
        match self {
            EventKind::DeadlineMiss => "DEADLINE_MISS",
            EventKind::FaultInjected => "FAULT_INJECTED",
            EventKind::PeerDead => "PEER_DEAD",
            EventKind::PeerJoined => "PEER_JOINED",
            EventKind::SafeStop => "SAFE_STOP",
            EventKind::SampleRefused => "SAMPLE_REFUSED",
            EventKind::RunStarted => "RUN_STARTED",
            EventKind::RunEnded => "RUN_ENDED",
            EventKind::PeerSilent => "PEER_SILENT",
            EventKind::FaultCleared => "FAULT_CLEARED",
            EventKind::ProcessRestarted => "PROCESS_RESTARTED",
            EventKind::PeerRefused => "PEER_REFUSED",
        }
    }
}

/// The [`EventKind`] codes as `u32`, for comparing received fields and for foreign peers.
pub mod event_kind {
    use super::EventKind;
    /// [`EventKind::DeadlineMiss`].
    pub const DEADLINE_MISS: u32 = EventKind::DeadlineMiss.code();
    /// [`EventKind::FaultInjected`].
    pub const FAULT_INJECTED: u32 = EventKind::FaultInjected.code();
    /// [`EventKind::PeerDead`].
    pub const PEER_DEAD: u32 = EventKind::PeerDead.code();
    /// [`EventKind::PeerJoined`].
    pub const PEER_JOINED: u32 = EventKind::PeerJoined.code();
    /// [`EventKind::SafeStop`].
    pub const SAFE_STOP: u32 = EventKind::SafeStop.code();
    /// [`EventKind::SampleRefused`].
    pub const SAMPLE_REFUSED: u32 = EventKind::SampleRefused.code();
    /// [`EventKind::RunStarted`].
    pub const RUN_STARTED: u32 = EventKind::RunStarted.code();
    /// [`EventKind::RunEnded`].
    pub const RUN_ENDED: u32 = EventKind::RunEnded.code();
    /// [`EventKind::PeerSilent`].
    pub const PEER_SILENT: u32 = EventKind::PeerSilent.code();
    /// [`EventKind::FaultCleared`].
    pub const FAULT_CLEARED: u32 = EventKind::FaultCleared.code();
    /// [`EventKind::ProcessRestarted`].
    pub const PROCESS_RESTARTED: u32 = EventKind::ProcessRestarted.code();
    /// [`EventKind::PeerRefused`].
    pub const PEER_REFUSED: u32 = EventKind::PeerRefused.code();
}

/// Anyone to monitor: something happened at a step.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_Event")]
pub struct Event {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// One of [`event_kind`]'s codes.
    pub kind: u32,
    /// Step sequence the event belongs to.
    pub sequence: u64,
    /// CLOCK_MONOTONIC of the event, ns.
    pub monotonic_ns: u64,
    /// A number whose meaning depends on `kind`.
    pub value: f64,
    /// Human-readable text, UTF-8, NUL-padded.
    pub text: [u8; EVENT_TEXT_BYTES],
}

impl Event {
    /// An event with `text` truncated to fit (on a character boundary).
    pub fn new(kind: EventKind, sequence: u64, monotonic_ns: u64, value: f64, text: &str) -> Self {
        Self {
            contract_version: crate::CONTRACT_VERSION,
            kind: kind.code(),
            sequence,
            monotonic_ns,
            value,
            text: padded_text(text),
        }
    }

    /// The text up to the first NUL (invalid UTF-8 is replaced).
    pub fn text(&self) -> String {
        text_of(&self.text)
    }

    /// The kind, if this contract defines it.
    pub fn event_kind(&self) -> Option<EventKind> {
        EventKind::from_code(self.kind)
    }
}

/// Controller to anyone, once at start: what the controller is and the names of the rules
/// whose firing strengths its telemetry carries, so that a recorder can label them. The
/// service keeps the last sample for subscribers that join later (history 1).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_ControllerInfo")]
pub struct ControllerInfo {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Number of valid entries in `rule_names` (at most [`MAX_RULES`]).
    pub rule_count: u32,
    /// CLOCK_MONOTONIC when the controller published this sample, ns.
    pub published_monotonic_ns: u64,
    /// What the controller is (`qrc`, `comp1`, `my-python-pd`), UTF-8, NUL-padded.
    pub controller_name: [u8; NAME_BYTES],
    /// `rule_names[i]` names `ControllerTelemetry.rule_firing[i]`, UTF-8, NUL-padded.
    pub rule_names: [[u8; NAME_BYTES]; MAX_RULES],
}

impl ControllerInfo {
    /// The info of a controller called `controller_name` with these rules (names beyond
    /// [`MAX_RULES`] are dropped, long names cut to [`NAME_BYTES`]).
    pub fn new(controller_name: &str, rule_names: &[String], published_monotonic_ns: u64) -> Self {
        let (rule_count, rule_names) = padded_names(rule_names);
        Self {
            contract_version: crate::CONTRACT_VERSION,
            rule_count,
            published_monotonic_ns,
            controller_name: padded_text(controller_name),
            rule_names,
        }
    }

    /// The controller's name.
    pub fn controller_name(&self) -> String {
        text_of(&self.controller_name)
    }

    /// The rule names, `rule_count` of them (a count beyond [`MAX_RULES`] is cut to it).
    pub fn rule_names(&self) -> Vec<String> {
        names_of(&self.rule_names, self.rule_count)
    }
}

/// Plant to recorder, once at start (before its first sensor sample): what the plant is and
/// the names of the outputs its [`PlantOutputs`] samples carry (an FMU's output variables).
/// Optional: a plant without outputs of its own beyond [`GroundTruth`] (the native benchmark
/// plant) publishes none. Like [`ControllerInfo`], the service keeps the last sample for
/// subscribers that join later (history 1).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_PlantInfo")]
pub struct PlantInfo {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Number of valid entries in `output_names` (at most [`MAX_PLANT_OUTPUTS`]).
    pub output_count: u32,
    /// CLOCK_MONOTONIC when the plant published this sample, ns.
    pub published_monotonic_ns: u64,
    /// What the plant is (`acc_benchmark`, an FMU's `modelName`), UTF-8, NUL-padded.
    pub plant_name: [u8; NAME_BYTES],
    /// `output_names[i]` names `PlantOutputs.values[i]`, UTF-8, NUL-padded.
    pub output_names: [[u8; NAME_BYTES]; MAX_PLANT_OUTPUTS],
}

impl PlantInfo {
    /// The info of a plant called `plant_name` with these outputs (names beyond
    /// [`MAX_PLANT_OUTPUTS`] are dropped, long names cut to [`NAME_BYTES`]).
    pub fn new(plant_name: &str, output_names: &[String], published_monotonic_ns: u64) -> Self {
        let (output_count, output_names) = padded_names(output_names);
        Self {
            contract_version: crate::CONTRACT_VERSION,
            output_count,
            published_monotonic_ns,
            plant_name: padded_text(plant_name),
            output_names,
        }
    }

    /// The plant's name.
    pub fn plant_name(&self) -> String {
        text_of(&self.plant_name)
    }

    /// The output names, `output_count` of them (a count beyond [`MAX_PLANT_OUTPUTS`] is
    /// cut to it).
    pub fn output_names(&self) -> Vec<String> {
        names_of(&self.output_names, self.output_count)
    }
}

/// Plant to recorder, with every ground-truth sample of a plant that has named outputs: their
/// true values (no noise) at the step, in [`PlantInfo`] order.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_PlantOutputs")]
pub struct PlantOutputs {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Number of valid entries in `values` (at most [`MAX_PLANT_OUTPUTS`]).
    pub output_count: u32,
    /// The sensor sample published with these values.
    pub sequence: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// `values[i]` is the output `PlantInfo.output_names[i]`, in its own unit; NaN beyond
    /// `output_count`.
    pub values: [f64; MAX_PLANT_OUTPUTS],
}

impl PlantOutputs {
    /// The outputs `values` (at most [`MAX_PLANT_OUTPUTS`] kept) of step `sequence`.
    pub fn new(sequence: u64, sim_time_s: f64, values: &[f64]) -> Self {
        let n = values.len().min(MAX_PLANT_OUTPUTS);
        let mut v = [f64::NAN; MAX_PLANT_OUTPUTS];
        v[..n].copy_from_slice(&values[..n]);
        Self {
            contract_version: crate::CONTRACT_VERSION,
            output_count: n as u32,
            sequence,
            sim_time_s,
            values: v,
        }
    }

    /// The valid values (a count beyond [`MAX_PLANT_OUTPUTS`] is cut to it).
    pub fn valid(&self) -> &[f64] {
        &self.values[..(self.output_count as usize).min(MAX_PLANT_OUTPUTS)]
    }
}

/// `BridgeTiming.flags`: the controller's bridge sent its turnaround (a Zenoh attachment on
/// the actuator sample), so `remote_turnaround_ns` and `remote_bridge_cost_ns` are measured
/// and `network_round_trip_ns` excludes the controller's host. Without it (a foreign Zenoh
/// controller, or a malformed attachment) both are 0 and the network round trip is the whole
/// turnaround at the plant's bridge, the controller's host included.
pub const BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN: u32 = 1;
/// `BridgeTiming.flags`: the sensor sample carried a publish time of this host
/// (`published_monotonic_ns`, not 0 and not after the bridge's put), so
/// `outbound_queueing_ns` is measured; otherwise it is 0.
pub const BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN: u32 = 2;

/// Plant's bridge to recorder, on the plant's host, once per step whose answer came over the
/// bridge (one per actuator sample carried in that answers a sensor sample the bridge carried
/// out): what the bridge and the link added to that step's round trip. Optional: only a run
/// with a remote controller has it (docs/cross-host.md, "Timing of the bridge"). Every time is
/// measured on one host's CLOCK_MONOTONIC and only differences travel: the clocks of the two
/// hosts are never compared.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("acc_hil_v1_BridgeTiming")]
pub struct BridgeTiming {
    /// [`crate::CONTRACT_VERSION`].
    pub contract_version: u32,
    /// Bit set of `BRIDGE_TIMING_FLAG_*`.
    pub flags: u32,
    /// The step: the sequence of the sensor sample and of the answer this timing describes.
    pub sequence: u64,
    /// CLOCK_MONOTONIC of the plant's host when its bridge put sensor sample `sequence` into
    /// Zenoh, ns.
    pub sensor_put_monotonic_ns: u64,
    /// CLOCK_MONOTONIC of the plant's host when the answer arrived from Zenoh at the plant's
    /// bridge (with an injected delay: when that delay ended), ns.
    pub actuator_received_monotonic_ns: u64,
    /// The sensor sample's own publish time to the bridge's put into Zenoh, ns (0 if the
    /// sample had no publish time of this host).
    pub outbound_queueing_ns: u64,
    /// The controller's bridge, on its own clock: its receipt of sensor sample `sequence`
    /// from Zenoh to its put of the answer, ns (the controller and both of its host's local
    /// hops included); 0 if unknown.
    pub remote_turnaround_ns: u64,
    /// `actuator_received - sensor_put - remote_turnaround`: the time on the network (and in
    /// both Zenoh stacks) there and back, ns.
    pub network_round_trip_ns: u64,
    /// `network_round_trip / 2`: the one-way latency estimate, ns (assumes a symmetric link).
    pub one_way_latency_ns: u64,
    /// The answer's arrival from Zenoh to its republication on the plant's host, ns.
    pub inbound_queueing_ns: u64,
    /// The plant's bridge's own work on this step: carrying the sensor sample out (read to
    /// put done) and the answer in (republish and notify), ns.
    pub bridge_cost_ns: u64,
    /// The controller's bridge's own work on this step, on its clock: republishing the sensor
    /// sample and notifying there, and its work on the answer up to its put, ns; 0 if unknown.
    pub remote_bridge_cost_ns: u64,
    /// The CPU time of the plant's bridge's thread in `bridge_cost_ns` (its wall time less
    /// any preemption; Zenoh's own I/O threads not included), ns.
    pub bridge_cpu_ns: u64,
    /// The same for the controller's bridge's thread in `remote_bridge_cost_ns`, ns; 0 if
    /// unknown.
    pub remote_bridge_cpu_ns: u64,
}

/// The measures of a [`BridgeTiming`] sample, in the order [`BridgeTiming::measures`] gives
/// them: the run summary's key under `timing.bridge` and a label for people.
pub const BRIDGE_MEASURES: [(&str, &str); 9] = [
    ("one_way", "one-way estimate"),
    ("network_round_trip", "network round trip"),
    ("outbound_queueing", "outbound queueing"),
    ("inbound_queueing", "inbound queueing"),
    ("bridge_cost", "bridge cost"),
    ("remote_turnaround", "remote turnaround"),
    ("remote_bridge_cost", "remote bridge cost"),
    ("bridge_cpu", "bridge CPU"),
    ("remote_bridge_cpu", "remote bridge CPU"),
];

impl BridgeTiming {
    /// The step's measures in the order of [`BRIDGE_MEASURES`], ns; `None` where the step does
    /// not know one: the outbound queueing without a publish time of this host, the
    /// controller's bridge's turnaround, cost and CPU time without its turnaround. Every
    /// consumer (the run summary, the recording) takes the measures and their gaps from here.
    pub fn measures(&self) -> [Option<u64>; 9] {
        let (outbound, remote) = (self.outbound_known(), self.turnaround_known());
        [
            Some(self.one_way_latency_ns),
            Some(self.network_round_trip_ns),
            outbound.then_some(self.outbound_queueing_ns),
            Some(self.inbound_queueing_ns),
            Some(self.bridge_cost_ns),
            remote.then_some(self.remote_turnaround_ns),
            remote.then_some(self.remote_bridge_cost_ns),
            Some(self.bridge_cpu_ns),
            remote.then_some(self.remote_bridge_cpu_ns),
        ]
    }

    /// Whether the controller's bridge sent its turnaround for this step.
    pub fn turnaround_known(&self) -> bool {
        self.flags & BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN != 0
    }

    /// Whether `outbound_queueing_ns` is known (the sensor sample had a publish time of this
    /// host).
    pub fn outbound_known(&self) -> bool {
        self.flags & BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iceoryx_name<T: WirePayload>() -> &'static str {
        // SAFETY: reading the derived type name has no preconditions.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn type_names_carry_the_contract_version() {
        let prefix = format!("acc_hil_v{}_", crate::CONTRACT_VERSION);
        for (declared, derived) in [
            (SensorSample::TYPE_NAME, iceoryx_name::<SensorSample>()),
            (ActuatorSample::TYPE_NAME, iceoryx_name::<ActuatorSample>()),
            (ControllerTelemetry::TYPE_NAME, iceoryx_name::<ControllerTelemetry>()),
            (GroundTruth::TYPE_NAME, iceoryx_name::<GroundTruth>()),
            (StepTiming::TYPE_NAME, iceoryx_name::<StepTiming>()),
            (Event::TYPE_NAME, iceoryx_name::<Event>()),
            (ControllerInfo::TYPE_NAME, iceoryx_name::<ControllerInfo>()),
            (PlantInfo::TYPE_NAME, iceoryx_name::<PlantInfo>()),
            (PlantOutputs::TYPE_NAME, iceoryx_name::<PlantOutputs>()),
            (BridgeTiming::TYPE_NAME, iceoryx_name::<BridgeTiming>()),
        ] {
            assert_eq!(declared, derived);
            assert!(declared.starts_with(&prefix), "{declared}");
        }
    }

    #[test]
    fn event_text_is_truncated_on_a_char_boundary() {
        let long = "é".repeat(100);
        let e = Event::new(EventKind::PeerDead, 3, 0, 0.0, &long);
        assert!(e.text().chars().all(|c| c == 'é'));
        assert_eq!(e.text().len(), 112);
    }

    #[test]
    fn answer_codes_round_trip_and_unknown_ones_are_refused() {
        for a in Answer::ALL {
            assert_eq!(Answer::from_code(a.code()), Some(a));
        }
        assert_eq!(Answer::from_code(7), None);
        assert_eq!(Answer::from_code(u32::MAX), None);
        assert_eq!(answer::BAD_VERSION, 6);
        assert!(!Answer::OnTime.is_miss() && Answer::Late.is_miss());
    }

    #[test]
    fn event_kinds_round_trip_and_unknown_ones_are_none() {
        for k in EventKind::ALL {
            assert_eq!(EventKind::from_code(k.code()), Some(k));
        }
        assert_eq!(EventKind::from_code(0), None);
        assert_eq!(EventKind::from_code(13), None);
        assert_eq!(event_kind::PROCESS_RESTARTED, 11);
        assert_eq!(event_kind::PEER_REFUSED, 12);
    }

    #[test]
    fn controller_info_round_trips_names_and_cuts_what_does_not_fit() {
        let names: Vec<String> = (0..40).map(|i| format!("spring/rule_{i:02}")).collect();
        let info = ControllerInfo::new("qrc", &names, 1);
        assert_eq!(info.controller_name(), "qrc");
        assert_eq!(info.rule_names(), names[..MAX_RULES].to_vec());
        let long = ControllerInfo::new(&"x".repeat(100), &["é".repeat(60)], 1);
        assert_eq!(long.controller_name().len(), NAME_BYTES);
        assert_eq!(long.rule_names()[0].chars().count(), NAME_BYTES / 2);
        let mut forged = info;
        forged.rule_count = u32::MAX;
        assert_eq!(forged.rule_names().len(), MAX_RULES);
    }
}
