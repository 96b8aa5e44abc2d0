//! The monitor process: a pure listener on every stream of an instance, writing a recording.
//!
//! It opens the instance's services the way every peer does (`wire_contract::ports`), with
//! the largest subscriber queue the contract allows (4096 samples, 4 s at 1 kHz), and polls
//! them. It never publishes and never blocks a publisher: the services overwrite the oldest
//! queued sample when a queue is full (safe overflow). If it falls behind it says so (stderr
//! and the `monitor/log` entity) and counts what it lost from gaps in the step sequence of
//! the plant's streams, which carry every step (sensor, ground truth, timing).
//!
//! It ends when the run ends (the `END_OF_RUN` sensor sample or a `RUN_ENDED` event, then a
//! short grace period to drain the last samples, whether or not the plant is still there),
//! when the plant's node disappears after it was seen without an end, or on SIGINT/SIGTERM;
//! then it closes the file with its footer. Killed with SIGKILL, it leaves a readable file
//! that misses at most the last flush interval.

use crate::recorder::{NoteLevel, Recorder, RecorderError, RecorderOptions, RecorderStats, RunInfo, Source};
use iceoryx2::port::subscriber::Subscriber;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use wire_contract::ports::{self, Ipc, PeerStatus, STREAM_QOS};
use wire_contract::{
    ActuatorSample, BridgeTiming, CONTRACT_VERSION, ControllerInfo, ControllerTelemetry, Event, GroundTruth, PlantInfo,
    PlantOutputs, SENSOR_FLAG_END_OF_RUN, SensorSample, StepTiming, Stream, WirePayload, event_kind,
};

/// How the monitor runs.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    /// Instance to listen to.
    pub instance: String,
    /// The `.rrd` file to write.
    pub out: PathBuf,
    /// Run config (TOML): rule names, seed, controller period and the config text.
    pub config: Option<PathBuf>,
    /// Git revision to record; `None`: asked from git at start.
    pub git_revision: Option<String>,
    /// Sleep between two polls of every stream.
    pub poll_interval: Duration,
    /// End if no plant showed up within this time; `None`: wait until stopped.
    pub startup_timeout: Option<Duration>,
    /// After the end of the run is seen, keep draining this long for the last samples.
    pub end_grace: Duration,
    /// How often the plant's node liveness is checked.
    pub liveness_interval: Duration,
    /// Batching of the recorder.
    pub recorder: RecorderOptions,
    /// Print a line on stderr when falling behind or dropping (always recorded too).
    pub verbose: bool,
}

impl MonitorOptions {
    /// Defaults for an instance and an output file.
    pub fn new(instance: impl Into<String>, out: impl Into<PathBuf>) -> Self {
        Self {
            instance: instance.into(),
            out: out.into(),
            config: None,
            git_revision: None,
            poll_interval: Duration::from_millis(5),
            startup_timeout: None,
            end_grace: Duration::from_millis(300),
            liveness_interval: Duration::from_millis(250),
            recorder: RecorderOptions::default(),
            verbose: true,
        }
    }
}

/// Why the monitor ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndReason {
    /// The run ended (`END_OF_RUN` sample or `RUN_ENDED` event).
    RunEnded,
    /// The plant's node was seen and then disappeared (or died).
    PlantGone,
    /// SIGINT/SIGTERM (or the caller's stop flag).
    Stopped,
    /// No plant within the startup timeout.
    StartupTimeout,
}

impl EndReason {
    /// A short description.
    pub fn describe(self) -> &'static str {
        match self {
            EndReason::RunEnded => "the run ended",
            EndReason::PlantGone => "the plant's node disappeared",
            EndReason::Stopped => "stopped by a signal",
            EndReason::StartupTimeout => "no plant within the startup timeout",
        }
    }
}

/// Samples lost per stream, from gaps in the step sequence (streams with one sample per step).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Drops {
    /// Sensor samples.
    pub sensor: u64,
    /// Ground-truth samples.
    pub ground_truth: u64,
    /// Timing samples.
    pub timing: u64,
}

impl Drops {
    /// All drops.
    pub fn total(&self) -> u64 {
        self.sensor + self.ground_truth + self.timing
    }
}

/// What a monitor run did.
#[derive(Debug, Clone)]
pub struct MonitorReport {
    /// Why it ended.
    pub ended: EndReason,
    /// What was recorded.
    pub stats: RecorderStats,
    /// What was lost.
    pub drops: Drops,
    /// Samples refused for a wrong `contract_version`.
    pub refused: u64,
    /// iceoryx2 receive errors.
    pub receive_errors: u64,
    /// Largest number of samples taken from one queue in one poll (4096 is a full queue).
    pub max_backlog: usize,
    /// Times a poll found a queue more than half full (falling behind).
    pub behind_polls: u64,
    /// Size of the file, bytes.
    pub file_bytes: u64,
    /// Wall time from start to end.
    pub elapsed: Duration,
}

/// Errors of the monitor.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// Reading or parsing the config.
    #[error("{0}")]
    Config(String),
    /// Opening services or ports.
    #[error(transparent)]
    Port(#[from] ports::PortError),
    /// Writing the recording.
    #[error("{path}: {error}")]
    Recorder {
        /// The recording.
        path: String,
        /// What failed.
        error: RecorderError,
    },
}

/// What the monitor takes from a run config: `run.name`, `run.seed` and
/// `run.controller_period_s` (read from the TOML directly, so a config that only part of the
/// testbench understands still records) and the config's text with its `extends` resolved
/// ([`config_file::resolved_text`]): the values that ran, whatever files they came from. The
/// rule names come from the controller itself, on `<instance>/controller_info` (rules stay
/// `rule_NN` until it says).
pub fn run_info_from_config(path: &Path, source: Source) -> Result<RunInfo, String> {
    /// The part of a run config the monitor reads; everything else is left to the others.
    #[derive(serde::Deserialize)]
    struct Lenient {
        run: Option<LenientRun>,
        plant: Option<LenientPlant>,
    }
    #[derive(serde::Deserialize)]
    struct LenientPlant {
        kind: Option<String>,
    }
    #[derive(serde::Deserialize)]
    struct LenientRun {
        name: Option<String>,
        seed: Option<u64>,
        controller_period_s: Option<f64>,
    }
    let doc = config_file::resolve(path).map_err(|e| e.to_string())?;
    let mut info = RunInfo::new(source);
    let lenient: Lenient = doc.deserialize().map_err(|e| e.to_string())?;
    if let Some(run) = lenient.run {
        if let Some(p) = run.controller_period_s
            && !(p.is_finite() && p > 0.0)
        {
            return Err(doc
                .error("run.controller_period_s", format!("expected a number > 0, got {p}"))
                .to_string());
        }
        info.name = run.name;
        info.seed = run.seed;
        info.controller_period_s = run.controller_period_s;
    }
    // An FMU plant publishes its outputs by name: the layout gets their panel.
    info.plant_outputs = lenient.plant.and_then(|p| p.kind).as_deref() == Some("fmu");
    info.config_file = Some(doc.file().to_string());
    info.config_text = Some(doc.text().map_err(|e| e.to_string())?);
    info.config_files = named_files(path, &doc);
    Ok(info)
}

/// The files a resolved config names (`*_file`), `(path as named, text)`, read relative to
/// the config's folder; one that cannot be read is left out (the process that needs it says
/// why).
pub fn named_files(path: &Path, doc: &config_file::Resolved) -> Vec<(String, String)> {
    let folder = path.parent().unwrap_or(Path::new("."));
    doc.file_refs()
        .into_iter()
        .filter_map(|named| {
            let text = std::fs::read_to_string(folder.join(&named)).ok()?;
            Some((named, text))
        })
        .collect()
}

/// The git revision of the source tree this binary was built from (`git rev-parse HEAD`,
/// `-dirty` if tracked files changed), or `None` without git or outside a checkout.
pub fn git_revision() -> Option<String> {
    let dir = env!("CARGO_MANIFEST_DIR");
    let out = std::process::Command::new("git")
        .args(["-C", dir, "rev-parse", "HEAD"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let rev = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let dirty = std::process::Command::new("git")
        .args(["-C", dir, "status", "--porcelain", "--untracked-files=no"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()
        .is_some_and(|o| o.status.success() && !o.stdout.is_empty());
    Some(if dirty { format!("{rev}-dirty") } else { rev })
}

/// Step-sequence gap counter of one stream.
#[derive(Debug, Default)]
struct SeqTracker {
    last: Option<u64>,
    dropped: u64,
}

impl SeqTracker {
    /// Returns the number of samples missing before `seq`.
    #[inline]
    fn see(&mut self, seq: u64) -> u64 {
        let gap = match self.last {
            Some(l) if seq > l + 1 => seq - l - 1,
            _ => 0,
        };
        self.dropped += gap;
        self.last = Some(self.last.map_or(seq, |l| l.max(seq)));
        gap
    }
}

struct Subs {
    sensor: Subscriber<Ipc, SensorSample, ()>,
    actuator: Subscriber<Ipc, ActuatorSample, ()>,
    telemetry: Subscriber<Ipc, ControllerTelemetry, ()>,
    timing: Subscriber<Ipc, StepTiming, ()>,
    events: Subscriber<Ipc, Event, ()>,
    ground_truth: Subscriber<Ipc, GroundTruth, ()>,
    controller_info: Subscriber<Ipc, ControllerInfo, ()>,
    plant_info: Subscriber<Ipc, PlantInfo, ()>,
    plant_outputs: Subscriber<Ipc, PlantOutputs, ()>,
    bridge_timing: Subscriber<Ipc, BridgeTiming, ()>,
}

/// Counters of one poll loop.
#[derive(Default)]
struct Counters {
    refused: u64,
    receive_errors: u64,
    max_backlog: usize,
    behind_polls: u64,
}

/// Takes everything queued on `sub`, at most one queue's worth, handing each valid payload
/// to `f`. Returns how many samples it took.
fn drain<T: WirePayload>(
    sub: &Subscriber<Ipc, T, ()>,
    counters: &mut Counters,
    mut f: impl FnMut(&T) -> Result<(), RecorderError>,
) -> Result<usize, RecorderError> {
    let mut n = 0;
    while n < STREAM_QOS.subscriber_max_buffer_size {
        match sub.receive() {
            Ok(Some(sample)) => {
                n += 1;
                let p = *sample.payload();
                drop(sample);
                if p.contract_version() != CONTRACT_VERSION {
                    counters.refused += 1;
                    continue;
                }
                f(&p)?;
            }
            Ok(None) => break,
            Err(_) => {
                counters.receive_errors += 1;
                break;
            }
        }
    }
    counters.max_backlog = counters.max_backlog.max(n);
    Ok(n)
}

/// Runs the monitor until the run ends, the plant disappears or `stop` is raised.
pub fn run(opts: &MonitorOptions, stop: &AtomicBool) -> Result<MonitorReport, MonitorError> {
    let started = Instant::now();
    let instance = opts.instance.as_str();
    let source = Source::Ipc {
        instance: instance.to_string(),
    };
    let mut info = match &opts.config {
        Some(path) => run_info_from_config(path, source).map_err(MonitorError::Config)?,
        None => RunInfo::new(source),
    };
    info.git_revision = opts.git_revision.clone().or_else(git_revision);
    let out = opts.out.display().to_string();
    let rec_err = |error| MonitorError::Recorder {
        path: out.clone(),
        error,
    };

    let node = ports::create_node(instance, ports::NODE_MONITOR)?;
    let iox_config = wire_contract::instance::iceoryx_config(instance)
        .map_err(|e| MonitorError::Port(ports::PortError::Instance(e)))?;
    let buffer = STREAM_QOS.subscriber_max_buffer_size;
    let s_sensor = ports::open_stream::<SensorSample>(&node, instance, Stream::Sensor)?;
    let s_actuator = ports::open_stream::<ActuatorSample>(&node, instance, Stream::Actuator)?;
    let s_telemetry = ports::open_stream::<ControllerTelemetry>(&node, instance, Stream::Telemetry)?;
    let s_timing = ports::open_stream::<StepTiming>(&node, instance, Stream::Timing)?;
    let s_events = ports::open_stream::<Event>(&node, instance, Stream::Events)?;
    let s_truth = ports::open_stream::<GroundTruth>(&node, instance, Stream::GroundTruth)?;
    let s_info = ports::open_stream::<ControllerInfo>(&node, instance, Stream::ControllerInfo)?;
    let s_plant_info = ports::open_stream::<PlantInfo>(&node, instance, Stream::PlantInfo)?;
    let s_outputs = ports::open_stream::<PlantOutputs>(&node, instance, Stream::PlantOutputs)?;
    let s_bridge = ports::open_stream::<BridgeTiming>(&node, instance, Stream::BridgeTiming)?;

    // The recording exists before the first sample can arrive.
    let mut rec = Recorder::create(&opts.out, &info, opts.recorder).map_err(rec_err)?;

    // The plant waits for a subscriber on ground_truth (when a recorder is expected): create
    // it last, so every other queue already exists when sample 0 is published.
    let subs = Subs {
        sensor: ports::subscriber(&s_sensor, instance, Stream::Sensor, buffer)?,
        actuator: ports::subscriber(&s_actuator, instance, Stream::Actuator, buffer)?,
        telemetry: ports::subscriber(&s_telemetry, instance, Stream::Telemetry, buffer)?,
        timing: ports::subscriber(&s_timing, instance, Stream::Timing, buffer)?,
        events: ports::subscriber(&s_events, instance, Stream::Events, buffer)?,
        controller_info: ports::subscriber(
            &s_info,
            instance,
            Stream::ControllerInfo,
            ports::CONTROLLER_INFO_HISTORY,
        )?,
        plant_info: ports::subscriber(
            &s_plant_info,
            instance,
            Stream::PlantInfo,
            ports::CONTROLLER_INFO_HISTORY,
        )?,
        plant_outputs: ports::subscriber(&s_outputs, instance, Stream::PlantOutputs, buffer)?,
        bridge_timing: ports::subscriber(&s_bridge, instance, Stream::BridgeTiming, buffer)?,
        ground_truth: ports::subscriber(&s_truth, instance, Stream::GroundTruth, buffer)?,
    };
    rec.monitor_note(
        0,
        NoteLevel::Info,
        &format!("monitor listening on instance {instance}, queues of {buffer} samples"),
    )
    .map_err(rec_err)?;

    let mut counters = Counters::default();
    let mut gaps = Gaps::default();
    let mut end_seen: Option<Instant> = None;
    let mut plant_seen = false;
    let mut next_liveness = Instant::now();
    let mut last_behind_note: Option<Instant> = None;
    let mut last_step: u64 = 0;
    let mut any_sample = false;
    let half = buffer / 2;

    let ended = loop {
        let stopping = stop.load(Ordering::Relaxed);

        let Poll {
            new_drops,
            end_now,
            fullest,
            fullest_stream,
        } = poll_streams(&subs, &mut rec, &mut counters, &mut gaps, &mut last_step).map_err(rec_err)?;
        if fullest > 0 {
            any_sample = true;
        }

        if fullest >= half {
            counters.behind_polls += 1;
            let due = last_behind_note.is_none_or(|t| t.elapsed() >= Duration::from_secs(1));
            if due {
                last_behind_note = Some(Instant::now());
                let msg = format!(
                    "monitor falling behind: {fullest} of {buffer} queued samples taken from {fullest_stream} in one poll"
                );
                if opts.verbose {
                    eprintln!("monitor: {msg}");
                }
                rec.monitor_note(last_step, NoteLevel::Warn, &msg).map_err(rec_err)?;
            }
        }
        if new_drops > 0 {
            let msg = format!(
                "monitor dropped samples: {new_drops} missing before step {last_step} (total sensor {}, ground truth {}, timing {})",
                gaps.sensor.dropped, gaps.truth.dropped, gaps.timing.dropped
            );
            if opts.verbose {
                eprintln!("monitor: {msg}");
            }
            rec.monitor_note(last_step, NoteLevel::Warn, &msg).map_err(rec_err)?;
        }
        rec.flush_if_due().map_err(rec_err)?;

        if end_now && end_seen.is_none() {
            end_seen = Some(Instant::now());
        }
        if let Some(t) = end_seen
            && t.elapsed() >= opts.end_grace
        {
            break EndReason::RunEnded;
        }
        if stopping {
            break EndReason::Stopped;
        }
        if Instant::now() >= next_liveness {
            next_liveness = Instant::now() + opts.liveness_interval;
            match ports::peer_status(&iox_config, ports::NODE_PLANT) {
                Ok(PeerStatus::Alive) => plant_seen = true,
                // The plant exits right after its last sample, while the controller's last
                // telemetry (published after its answer) and a bridge's last timing rows may
                // still come: the grace above ends the run.
                Ok(PeerStatus::Dead | PeerStatus::Absent) if end_seen.is_some() => {}
                Ok(PeerStatus::Dead | PeerStatus::Absent) if plant_seen || any_sample => {
                    // One last drain happens below, after the loop.
                    break EndReason::PlantGone;
                }
                Ok(_) => {}
                Err(_) => counters.receive_errors += 1,
            }
            if !plant_seen
                && !any_sample
                && let Some(limit) = opts.startup_timeout
                && started.elapsed() >= limit
            {
                break EndReason::StartupTimeout;
            }
        }
        std::thread::sleep(opts.poll_interval);
    };

    // Whatever is still queued belongs to the run. The plant publishes its end-of-run sample
    // and exits: a poll can find its node gone before it drains that sample, so an end found
    // here is still a normal end.
    let last = poll_streams(&subs, &mut rec, &mut counters, &mut gaps, &mut last_step).map_err(rec_err)?;
    let ended = if ended == EndReason::PlantGone && last.end_now {
        EndReason::RunEnded
    } else {
        ended
    };

    let drops = Drops {
        sensor: gaps.sensor.dropped,
        ground_truth: gaps.truth.dropped,
        timing: gaps.timing.dropped,
    };
    let level = if ended == EndReason::RunEnded || ended == EndReason::Stopped {
        NoteLevel::Info
    } else {
        NoteLevel::Warn
    };
    rec.monitor_note(
        last_step,
        level,
        &format!(
            "monitor ended: {}; dropped {} samples, refused {}, largest backlog {} of {buffer}",
            ended.describe(),
            drops.total(),
            counters.refused,
            counters.max_backlog
        ),
    )
    .map_err(rec_err)?;
    let stats = rec.finish().map_err(rec_err)?;
    drop(subs);
    let file_bytes = std::fs::metadata(&opts.out).map(|m| m.len()).unwrap_or(0);
    Ok(MonitorReport {
        ended,
        stats,
        drops,
        refused: counters.refused,
        receive_errors: counters.receive_errors,
        max_backlog: counters.max_backlog,
        behind_polls: counters.behind_polls,
        file_bytes,
        elapsed: started.elapsed(),
    })
}

/// Sequence-gap trackers of the streams that carry every step.
#[derive(Debug, Default)]
struct Gaps {
    sensor: SeqTracker,
    truth: SeqTracker,
    timing: SeqTracker,
    outputs: SeqTracker,
}

/// What one poll of every stream found.
#[derive(Debug, Default)]
struct Poll {
    /// Samples newly found missing (sequence gaps).
    new_drops: u64,
    /// The end-of-run sensor sample or the `RUN_ENDED` event came.
    end_now: bool,
    /// The most samples one stream had queued, and which.
    fullest: usize,
    fullest_stream: &'static str,
}

/// Drains every stream once into the recorder: sensor first (the other streams take their
/// step's simulated and wall time from it). Used by every poll and by the last drain after
/// the loop, so both see gaps and ends alike.
fn poll_streams(
    subs: &Subs,
    rec: &mut Recorder,
    counters: &mut Counters,
    gaps: &mut Gaps,
    last_step: &mut u64,
) -> Result<Poll, RecorderError> {
    let mut p = Poll::default();
    // Before any telemetry: the rule names its legends need.
    drain(&subs.controller_info, counters, |i| rec.controller_info(i))?;
    let n = drain(&subs.sensor, counters, |s| {
        p.new_drops += gaps.sensor.see(s.sequence);
        *last_step = (*last_step).max(s.sequence);
        if s.flags & SENSOR_FLAG_END_OF_RUN != 0 {
            p.end_now = true;
        }
        rec.sensor(s)
    })?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "sensor");
    let n = drain(&subs.ground_truth, counters, |g| {
        p.new_drops += gaps.truth.see(g.sequence);
        rec.ground_truth(g)
    })?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "ground_truth");
    // Before the outputs: the names of their entities.
    drain(&subs.plant_info, counters, |i| rec.plant_info(i))?;
    let n = drain(&subs.plant_outputs, counters, |o| {
        p.new_drops += gaps.outputs.see(o.sequence);
        rec.plant_outputs(o)
    })?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "plant_outputs");
    let n = drain(&subs.actuator, counters, |a| rec.actuator(a))?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "actuator");
    let n = drain(&subs.telemetry, counters, |t| rec.telemetry(t))?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "telemetry");
    let n = drain(&subs.timing, counters, |t| {
        p.new_drops += gaps.timing.see(t.sequence);
        rec.timing(t)
    })?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "timing");
    let n = drain(&subs.bridge_timing, counters, |t| rec.bridge_timing(t))?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "bridge_timing");
    let n = drain(&subs.events, counters, |e| {
        if e.kind == event_kind::RUN_ENDED {
            p.end_now = true;
        }
        rec.event(e)
    })?;
    track(&mut p.fullest, &mut p.fullest_stream, n, "events");
    Ok(p)
}

#[inline]
fn track(fullest: &mut usize, name: &mut &'static str, n: usize, stream: &'static str) {
    if n > *fullest {
        *fullest = n;
        *name = stream;
    }
}

/// CPU time this process used so far (user + system), from getrusage.
pub fn process_cpu_time() -> Duration {
    // SAFETY: getrusage writes into the zeroed struct we pass; RUSAGE_SELF is always valid.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    if rc != 0 {
        return Duration::ZERO;
    }
    let tv = |t: libc::timeval| Duration::new(t.tv_sec.max(0) as u64, (t.tv_usec.max(0) as u32) * 1000);
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_the_sequence_are_counted_once() {
        let mut t = SeqTracker::default();
        for s in [0, 1, 2, 5, 6, 6, 4, 10] {
            t.see(s);
        }
        assert_eq!(t.dropped, 2 + 3);
    }

    #[test]
    fn config_fields_are_read_and_bad_ones_named() {
        let dir = std::env::temp_dir().join(format!("monitor-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp dir");
        let good = dir.join("good.toml");
        std::fs::write(&good, "[run]\nname = \"x\"\nseed = 7\ncontroller_period_s = 0.002\n").expect("write");
        let info = run_info_from_config(&good, Source::InProcess).expect("reads");
        assert_eq!(info.seed, Some(7));
        assert_eq!(info.controller_period_s, Some(0.002));
        assert_eq!(info.name.as_deref(), Some("x"));
        assert!(info.rule_names.is_empty());
        assert!(info.config_text.as_deref().is_some_and(|t| t.contains("seed = 7")));
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[run]\nseed = -1\n").expect("write");
        let err = run_info_from_config(&bad, Source::InProcess).expect_err("negative seed");
        assert!(err.contains("bad.toml: run.seed (line"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
