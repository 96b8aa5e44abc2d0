//! The recorder: wire-contract samples in, a Rerun `.rrd` file out.
//!
//! Samples are appended to per-stream column buffers (no allocation per sample once the
//! buffers have grown to one window) and sent with `send_columns`, one chunk per entity per
//! window. A window closes after [`RecorderOptions::batch_rows`] rows of a stream or
//! [`RecorderOptions::flush_interval`] of wall time, whichever comes first, and every close
//! also asks the SDK to flush to the file: a writer killed mid-run leaves a readable file that
//! misses at most the last `flush_interval` plus the SDK's own 200 ms batching tick.

use crate::blueprint::default_blueprint;
use crate::clock;
use crate::paths::{self, Series};
use crate::sink::{BoundedFileSink, FooterPolicy, SinkState};
use rerun::components::{Color, MediaType, Text, TextLogLevel};
use rerun::{
    AnyValues, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TextLog, TimeColumn,
};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use wire_contract::{
    ActuatorSample, BridgeTiming, CONTRACT_VERSION, ControllerInfo, ControllerTelemetry, Event, EventKind, GroundTruth,
    MAX_PLANT_OUTPUTS, MAX_RULES, PlantInfo, PlantOutputs, SensorSample, StepTiming, event_kind,
};

/// Rerun application id of every testbench recording: recordings of the same application
/// open side by side in one viewer, so a real-time and a lockstep run can be compared.
pub const APPLICATION_ID: &str = "acc_hil_testbench";

/// Where the samples of a recording come from; decides which streams exist.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// `testbench simulate`: the in-process lockstep loop. It has sensor (the measured full
    /// state included), actuator, ground truth and controller telemetry, and of the timing
    /// only the controller's execution time (measured around its step); no held command (the
    /// command is applied as computed), no round trip, wake-up error or misses (nothing
    /// travels, nothing waits, nothing can be late).
    InProcess,
    /// The monitor process listening to a testbench instance over iceoryx2: every stream.
    Ipc {
        /// The instance name.
        instance: String,
    },
}

/// What is known about the run: written as static data, and used to name rules and to give
/// streams without a simulated time of their own (actuator, telemetry, timing, events) one.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Where the samples come from.
    pub source: Source,
    /// Path of the run config, as given.
    pub config_file: Option<String>,
    /// The run config text (TOML).
    pub config_text: Option<String>,
    /// The files the config names (`*_file`: the QRC rule bases), `(path as named, text)`,
    /// recorded so that the recording alone replays (docs/replay.md).
    pub config_files: Vec<(String, String)>,
    /// Noise seed of the run.
    pub seed: Option<u64>,
    /// Git revision of the testbench that ran.
    pub git_revision: Option<String>,
    /// Controller period, s; if unknown it is learnt from the sensor samples.
    pub controller_period_s: Option<f64>,
    /// Names of the rules in telemetry order; missing ones become `rule_NN`.
    pub rule_names: Vec<String>,
    /// Display name of the recording (e.g. the config's `run.name`).
    pub name: Option<String>,
    /// The plant has named outputs (an FMU plant): the layout gets a panel for them.
    pub plant_outputs: bool,
}

impl RunInfo {
    /// Info with nothing but the source.
    pub fn new(source: Source) -> Self {
        Self {
            source,
            config_file: None,
            config_text: None,
            config_files: Vec::new(),
            seed: None,
            git_revision: None,
            controller_period_s: None,
            rule_names: Vec::new(),
            name: None,
            plant_outputs: false,
        }
    }
}

/// Batching of the recorder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderOptions {
    /// Rows of one stream after which its window is sent.
    pub batch_rows: usize,
    /// Wall time after which every window is sent and the file flushed.
    pub flush_interval: Duration,
    /// When the file's footer (chunk manifest, about 1 KiB of memory per chunk until the
    /// end) is given up to bound memory.
    pub footer: FooterPolicy,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            batch_rows: 1000,
            flush_interval: Duration::from_millis(800),
            footer: FooterPolicy::default(),
        }
    }
}

/// Errors of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The Rerun SDK refused to create or write the recording.
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    /// A batch could not be serialized.
    #[error("rerun serialization: {0}")]
    Serialization(#[from] rerun::SerializationError),
    /// The `RERUN` environment variable disables the Rerun SDK.
    #[error(
        "the RERUN environment variable disables the Rerun SDK (RERUN=0/false/no/off): unset it to write recordings"
    )]
    Disabled,
    /// Flushing to the file failed.
    #[error("flushing the recording: {0}")]
    Flush(String),
    /// Creating or writing the file failed.
    #[error("{0}")]
    File(String),
}

/// Counts of what was recorded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Sensor samples recorded.
    pub sensor: u64,
    /// Actuator samples recorded.
    pub actuator: u64,
    /// Ground-truth samples recorded.
    pub ground_truth: u64,
    /// Telemetry samples recorded.
    pub telemetry: u64,
    /// Timing samples recorded.
    pub timing: u64,
    /// Bridge timing samples recorded (runs with a remote controller).
    pub bridge_timing: u64,
    /// Plant-output samples recorded (plants with named outputs only).
    pub plant_outputs: u64,
    /// Events recorded.
    pub events: u64,
    /// Deadline-miss events recorded.
    pub deadline_misses: u64,
    /// Chunks sent (one per entity per window).
    pub chunks: u64,
    /// The footer was given up to bound memory ([`FooterPolicy`]): the file has none.
    pub footer_dropped: bool,
}

/// Time columns of a run of rows.
#[derive(Default)]
struct Times {
    step: Vec<i64>,
    sim_ns: Vec<i64>,
    wall_ns: Vec<i64>,
}

/// The three timelines of one row: step, simulated time (ns), wall time (ns since epoch).
#[derive(Debug, Clone, Copy)]
struct At {
    step: u64,
    sim_ns: i64,
    wall_ns: i64,
}

impl Times {
    fn with_capacity(rows: usize) -> Self {
        Self {
            step: Vec::with_capacity(rows),
            sim_ns: Vec::with_capacity(rows),
            wall_ns: Vec::with_capacity(rows),
        }
    }

    #[inline]
    fn push(&mut self, at: At) {
        self.step.push(at.step as i64);
        self.sim_ns.push(at.sim_ns);
        self.wall_ns.push(at.wall_ns);
    }

    fn len(&self) -> usize {
        self.step.len()
    }

    fn columns(&self) -> [TimeColumn; 3] {
        [
            TimeColumn::new_sequence(paths::TIMELINE_STEP, self.step.iter().copied()),
            TimeColumn::new_duration_nanos(paths::TIMELINE_SIM_TIME, self.sim_ns.iter().copied()),
            TimeColumn::new_timestamp_nanos_since_epoch(paths::TIMELINE_WALL_TIME, self.wall_ns.iter().copied()),
        ]
    }

    fn clear(&mut self) {
        self.step.clear();
        self.sim_ns.clear();
        self.wall_ns.clear();
    }
}

/// One entity's buffered values: one row per sample, `width` values per row, sharing the
/// stream's time columns (every series has one row per step it has a sample for).
struct Column {
    path: String,
    width: usize,
    values: Vec<f64>,
}

impl Column {
    fn new(path: String, width: usize, rows: usize) -> Self {
        Self {
            path,
            width,
            values: Vec::with_capacity(rows * width),
        }
    }
}

/// A stream's rows: the time columns its columns share, and the columns (all written;
/// telemetry gains its rule-group columns when the first rules are announced).
struct StreamBuf {
    times: Times,
    columns: Vec<Column>,
}

impl StreamBuf {
    fn new(columns: Vec<(String, usize)>, rows: usize) -> Self {
        Self {
            times: Times::with_capacity(rows),
            columns: columns.into_iter().map(|(p, w)| Column::new(p, w, rows)).collect(),
        }
    }

    /// Rows waiting in this stream's window.
    fn pending(&self) -> usize {
        self.times.len()
    }
}

/// Recent sensor samples by sequence: simulated time and wall time of a step, for the
/// streams that do not carry them.
const RING: usize = 8192;

/// Writes one run into an `.rrd` file.
pub struct Recorder {
    rec: RecordingStream,
    options: RecorderOptions,
    source: Source,
    clock: clock::WallClock,
    period_s: Option<f64>,
    ring_seq: Box<[u64; RING]>,
    ring_sim_ns: Box<[i64; RING]>,
    ring_wall_ns: Box<[i64; RING]>,
    sensor: StreamBuf,
    truth: StreamBuf,
    actuator: StreamBuf,
    telemetry: StreamBuf,
    timing: StreamBuf,
    /// The bridge's timing ([`paths::BRIDGE_SERIES`]); its series styled at its first sample,
    /// so that a run without a bridge has no such entities.
    bridge: StreamBuf,
    /// The plant's named outputs: one column per output, built by the first sample or info.
    outputs: StreamBuf,
    /// Their names from `plant_info` (empty before it; missing ones are `output_NN`).
    output_names: Vec<String>,
    events: EventBuf,
    monitor_log: EventBuf,
    rule_names: Vec<String>,
    rules_announced: usize,
    /// Telemetry rule indices of each rule-group column (`FIRST_RULE + g`), in value order.
    rule_groups: Vec<Vec<usize>>,
    last_flush: Instant,
    stats: RecorderStats,
    sink: Arc<SinkState>,
    /// The newest step seen on the sensor stream (0 before any).
    last_sensor_step: u64,
}

struct EventBuf {
    times: Times,
    text: Vec<String>,
    level: Vec<&'static str>,
}

impl EventBuf {
    fn new() -> Self {
        Self {
            times: Times::default(),
            text: Vec::new(),
            level: Vec::new(),
        }
    }
}

fn has_full_streams(source: &Source) -> bool {
    matches!(source, Source::Ipc { .. })
}

fn sensor_series() -> Vec<Series> {
    vec![paths::Y_MEASURED, paths::REFERENCE]
}

fn truth_series(source: &Source) -> Vec<Series> {
    let mut v = vec![paths::Y, paths::SPRING_LENGTH];
    v.extend(paths::STATE);
    v.push(paths::U_APPLIED);
    if has_full_streams(source) {
        v.push(paths::U_HELD);
    }
    v
}

fn telemetry_series() -> Vec<Series> {
    let mut v = vec![paths::Q_L];
    v.extend(paths::ESTIMATE);
    v
}

fn timing_series(source: &Source) -> Vec<Series> {
    if has_full_streams(source) {
        vec![
            paths::ROUND_TRIP_US,
            paths::WAKEUP_ERROR_US,
            paths::CONTROLLER_EXEC_US,
            paths::MISSES_TOTAL,
        ]
    } else {
        vec![paths::CONTROLLER_EXEC_US]
    }
}

/// Columns of one value per row (path, width 1), one per series.
fn dense(series: &[Series]) -> Vec<(String, usize)> {
    series.iter().map(|s| (s.path.to_string(), 1)).collect()
}

/// Index of the first rule-group column in the telemetry stream.
const FIRST_RULE: usize = 5;

impl Recorder {
    /// Creates `path` and writes the static data and the default blueprint.
    pub fn create(path: &Path, info: &RunInfo, options: RecorderOptions) -> Result<Self, RecorderError> {
        // `RERUN=off` in the environment disables the SDK, and the 0.36.3 SDK then panics while
        // building the blueprint: refuse with a message instead.
        if !rerun::decide_logging_enabled(true) {
            return Err(RecorderError::Disabled);
        }
        let mut builder =
            RecordingStreamBuilder::new(APPLICATION_ID).with_blueprint(default_blueprint(info.plant_outputs));
        if let Some(name) = &info.name {
            builder = builder.recording_name(name.clone());
        }
        // Our own file sink: Rerun's keeps the footer's per-chunk manifest in memory without
        // bound (see `crate::sink`). The static data and blueprint sent while the stream is
        // buffered go to the file first when the sink is set.
        let sink = BoundedFileSink::new(path, options.footer).map_err(RecorderError::File)?;
        let sink_state = sink.state();
        let rec = builder.buffered()?;
        rec.set_sink(Box::new(sink));
        let rows = options.batch_rows.max(1);

        let mut sensor_cols = dense(&sensor_series());
        sensor_cols.push((paths::MEASURED_STATE.path.to_string(), 4));
        // The rule groups are added by the first telemetry that carries rules.
        let telemetry_cols = dense(&telemetry_series());
        let timing_cols = dense(&timing_series(&info.source));

        let mut me = Self {
            rec,
            options: RecorderOptions {
                batch_rows: rows,
                ..options
            },
            source: info.source.clone(),
            clock: clock::WallClock::now(),
            period_s: info.controller_period_s.filter(|p| p.is_finite() && *p > 0.0),
            ring_seq: Box::new([u64::MAX; RING]),
            ring_sim_ns: Box::new([0; RING]),
            ring_wall_ns: Box::new([0; RING]),
            sensor: StreamBuf::new(sensor_cols, rows),
            truth: StreamBuf::new(dense(&truth_series(&info.source)), rows),
            actuator: StreamBuf::new(dense(&[paths::U_CMD]), rows),
            telemetry: StreamBuf::new(telemetry_cols, rows),
            timing: StreamBuf::new(timing_cols, rows),
            bridge: StreamBuf::new(dense(&paths::BRIDGE_SERIES), rows),
            outputs: StreamBuf::new(Vec::new(), rows),
            output_names: Vec::new(),
            events: EventBuf::new(),
            monitor_log: EventBuf::new(),
            rule_names: info.rule_names.clone(),
            rules_announced: 0,
            rule_groups: Vec::new(),
            last_flush: Instant::now(),
            stats: RecorderStats::default(),
            sink: sink_state,
            last_sensor_step: 0,
        };
        me.write_static(info)?;
        Ok(me)
    }

    fn write_static(&mut self, info: &RunInfo) -> Result<(), RecorderError> {
        let source = match &info.source {
            Source::InProcess => "in-process lockstep (testbench simulate)".to_string(),
            Source::Ipc { instance } => format!("monitor of instance {instance}"),
        };
        let unknown = "unknown".to_string();
        let seed = info.seed.map(|s| s.to_string()).unwrap_or_else(|| unknown.clone());
        let git = info.git_revision.clone().unwrap_or_else(|| unknown.clone());
        let file = info.config_file.clone().unwrap_or_else(|| unknown.clone());
        let contract = CONTRACT_VERSION.to_string();
        let doc = format!(
            "# Run\n\n| | |\n|---|---|\n| name | {} |\n| source | {source} |\n| config file | `{file}` |\n\
             | seed | {seed} |\n| git revision | `{git}` |\n| wire contract version | {contract} |\n\
             | recorder | monitor {} |\n",
            info.name.as_deref().unwrap_or("-"),
            env!("CARGO_PKG_VERSION"),
        );
        self.rec.log_static(
            paths::RUN_INFO,
            &[
                &TextDocument::new(doc).with_media_type(MediaType::markdown()) as &dyn rerun::AsComponents,
                &AnyValues::default()
                    .with_component::<Text>("source", [source])
                    .with_component::<Text>("config_file", [file])
                    .with_component::<Text>("seed", [seed])
                    .with_component::<Text>("git_revision", [git])
                    .with_component::<Text>("contract_version", [contract]),
            ],
        )?;
        if let Some(text) = &info.config_text {
            self.rec.log_static(
                paths::RUN_CONFIG,
                &TextDocument::new(text.as_str()).with_media_type(MediaType::plain_text()),
            )?;
        }
        for (i, (named, text)) in info.config_files.iter().enumerate() {
            self.rec.log_static(
                format!("{}/{i}", paths::RUN_FILES),
                &[
                    &TextDocument::new(text.as_str()).with_media_type(MediaType::plain_text())
                        as &dyn rerun::AsComponents,
                    &AnyValues::default().with_component::<Text>("path", [named.as_str()]),
                ],
            )?;
        }
        let mut series = sensor_series();
        series.extend(truth_series(&info.source));
        series.push(paths::U_CMD);
        series.extend(telemetry_series());
        series.extend(timing_series(&info.source));
        for s in &series {
            self.log_series_style(s.path, &[s.name], &[s.rgb])?;
        }
        let g = paths::MEASURED_STATE;
        self.log_series_style(g.path, &g.names, &g.rgb)?;
        Ok(())
    }

    fn log_series_style(&self, path: &str, names: &[&str], rgb: &[[u8; 3]]) -> Result<(), RecorderError> {
        self.rec.log_static(
            path,
            &SeriesLines::new()
                .with_names(names.iter().copied())
                .with_colors(rgb.iter().map(|c| Color::from_rgb(c[0], c[1], c[2]))),
        )?;
        Ok(())
    }

    /// Counts so far.
    pub fn stats(&self) -> RecorderStats {
        self.stats
    }

    /// The source given at creation.
    pub fn source(&self) -> &Source {
        &self.source
    }

    #[inline]
    fn slot(seq: u64) -> usize {
        (seq % RING as u64) as usize
    }

    /// Simulated time of step `seq`, ns: from its sensor sample if still known, else
    /// `seq * period`.
    #[inline]
    fn sim_ns_of(&self, seq: u64) -> i64 {
        let i = Self::slot(seq);
        if self.ring_seq[i] == seq {
            return self.ring_sim_ns[i];
        }
        match self.period_s {
            Some(p) => secs_to_ns(seq as f64 * p),
            None => 0,
        }
    }

    /// Wall time of step `seq`: from its sensor sample if known, else now.
    #[inline]
    fn wall_ns_of(&self, seq: u64) -> i64 {
        let i = Self::slot(seq);
        if self.ring_seq[i] == seq {
            self.ring_wall_ns[i]
        } else {
            self.clock.now_ns()
        }
    }

    /// Wall time of a CLOCK_MONOTONIC stamp; 0 means "not stamped": now.
    #[inline]
    fn wall_of_monotonic(&self, monotonic_ns: u64) -> i64 {
        if monotonic_ns == 0 {
            self.clock.now_ns()
        } else {
            self.clock.wall_of_monotonic_ns(monotonic_ns)
        }
    }

    /// Records a sensor sample.
    #[inline]
    pub fn sensor(&mut self, s: &SensorSample) -> Result<(), RecorderError> {
        let sim_ns = secs_to_ns(s.sim_time_s);
        let wall_ns = self.wall_of_monotonic(s.published_monotonic_ns);
        let i = Self::slot(s.sequence);
        self.ring_seq[i] = s.sequence;
        self.ring_sim_ns[i] = sim_ns;
        self.ring_wall_ns[i] = wall_ns;
        if self.period_s.is_none() && s.sequence > 0 && s.sim_time_s > 0.0 {
            self.period_s = Some(s.sim_time_s / s.sequence as f64);
        }
        let b = &mut self.sensor;
        b.times.push(At {
            step: s.sequence,
            sim_ns,
            wall_ns,
        });
        b.columns[0].values.push(s.y_measured_m);
        b.columns[1].values.push(s.reference_m);
        b.columns[2].values.extend_from_slice(&s.state_measured);
        self.last_sensor_step = self.last_sensor_step.max(s.sequence);
        self.stats.sensor += 1;
        self.after_push(StreamId::Sensor)
    }

    /// Records a ground-truth sample.
    #[inline]
    pub fn ground_truth(&mut self, g: &GroundTruth) -> Result<(), RecorderError> {
        let at = At {
            step: g.sequence,
            sim_ns: secs_to_ns(g.sim_time_s),
            wall_ns: self.wall_ns_of(g.sequence),
        };
        let b = &mut self.truth;
        b.times.push(at);
        b.columns[0].values.push(g.state[1]);
        b.columns[1].values.push(g.spring_length_m);
        b.columns[2].values.push(g.state[0]);
        b.columns[3].values.push(g.state[2]);
        b.columns[4].values.push(g.state[3]);
        b.columns[5].values.push(g.u_applied_n);
        if let Some(c) = b.columns.get_mut(6) {
            c.values.push(g.u_held_n);
        }
        self.stats.ground_truth += 1;
        self.after_push(StreamId::Truth)
    }

    /// Records an actuator sample (at the step it answers).
    #[inline]
    pub fn actuator(&mut self, a: &ActuatorSample) -> Result<(), RecorderError> {
        let seq = a.answers_sequence;
        let at = At {
            step: seq,
            sim_ns: self.sim_ns_of(seq),
            wall_ns: self.wall_of_monotonic(a.published_monotonic_ns),
        };
        self.actuator.times.push(at);
        self.actuator.columns[0].values.push(a.u_command_n);
        self.stats.actuator += 1;
        self.after_push(StreamId::Actuator)
    }

    /// The controller told who it is ([`ControllerInfo`], on the wire at its start): its rule
    /// names label the `controller/rules/*` series from now on. Rules already announced
    /// under other names (telemetry came first) are announced again with these, after the
    /// open window is sent.
    pub fn controller_info(&mut self, info: &ControllerInfo) -> Result<(), RecorderError> {
        let names = info.rule_names();
        if names == self.rule_names {
            return Ok(());
        }
        self.rule_names = names;
        if self.rules_announced > 0 {
            self.send_stream(StreamId::Telemetry)?;
            self.announce_rules(self.rules_announced)?;
        }
        Ok(())
    }

    /// Records a telemetry sample: Q_L, the estimate and each rule's firing strength.
    #[inline]
    pub fn telemetry(&mut self, t: &ControllerTelemetry) -> Result<(), RecorderError> {
        let seq = t.sequence;
        let at = At {
            step: seq,
            sim_ns: self.sim_ns_of(seq),
            wall_ns: self.wall_ns_of(seq),
        };
        let rules = (t.rule_count as usize).min(MAX_RULES);
        if rules > self.rules_announced {
            // The new rule columns start with this row: close the window first, so every
            // column of the next one has a value for each of its rows.
            self.send_stream(StreamId::Telemetry)?;
            self.announce_rules(rules)?;
        }
        let b = &mut self.telemetry;
        b.times.push(at);
        b.columns[0].values.push(t.q_l);
        for k in 0..4 {
            b.columns[1 + k].values.push(t.estimate[k]);
        }
        // One row per rule base, its rules in telemetry order. Rules beyond this sample's
        // count (never, for a controller whose rule base is fixed) read as NaN.
        for (g, group) in self.rule_groups.iter().enumerate() {
            let values = &mut b.columns[FIRST_RULE + g].values;
            for &r in group {
                values.push(if r < rules { t.rule_firing[r] } else { f64::NAN });
            }
        }
        self.stats.telemetry += 1;
        self.after_push(StreamId::Telemetry)
    }

    /// First telemetry with more rules than before (its window already sent): group them by
    /// rule base ([`paths::rule_groups`]), one entity per base with one value per rule in each
    /// row, style each with the rule names, and write them from now on. Rare (once per run),
    /// so it may allocate.
    fn announce_rules(&mut self, rules: usize) -> Result<(), RecorderError> {
        let groups = paths::rule_groups(&self.rule_names, rules);
        let rows = self.options.batch_rows;
        self.telemetry.columns.truncate(FIRST_RULE);
        for g in &groups {
            // Colours by telemetry index, so the rules of different bases in the one panel
            // differ where the palette allows.
            let rgb: Vec<[u8; 3]> = g
                .rules
                .iter()
                .map(|&r| paths::RULE_COLORS[r % paths::RULE_COLORS.len()])
                .collect();
            let names: Vec<&str> = g.names.iter().map(String::as_str).collect();
            self.log_series_style(&g.path, &names, &rgb)?;
            self.telemetry
                .columns
                .push(Column::new(g.path.clone(), g.rules.len(), rows));
        }
        self.rule_groups = groups.into_iter().map(|g| g.rules).collect();
        self.rules_announced = rules;
        Ok(())
    }

    /// The plant told what it is ([`PlantInfo`], on the wire at its start): its output names
    /// label the `plant/outputs/*` entities from now on. Outputs already recorded under other
    /// names (their samples came first) go on under the new ones after the open window.
    pub fn plant_info(&mut self, info: &PlantInfo) -> Result<(), RecorderError> {
        let names = info.output_names();
        if names == self.output_names {
            return Ok(());
        }
        self.output_names = names;
        let count = self.outputs.columns.len();
        if count > 0 {
            self.send_stream(StreamId::Outputs)?;
            self.announce_outputs(count)?;
        }
        Ok(())
    }

    /// Records the plant's named outputs of one step, each on its own entity.
    #[inline]
    pub fn plant_outputs(&mut self, o: &PlantOutputs) -> Result<(), RecorderError> {
        let values = o.valid();
        if values.len() != self.outputs.columns.len() {
            // First sample, or a plant that changed its count (never, for one run's plant):
            // close the window, then one column per output.
            self.send_stream(StreamId::Outputs)?;
            self.announce_outputs(values.len())?;
        }
        let at = At {
            step: o.sequence,
            sim_ns: secs_to_ns(o.sim_time_s),
            wall_ns: self.wall_ns_of(o.sequence),
        };
        let b = &mut self.outputs;
        b.times.push(at);
        for (c, v) in b.columns.iter_mut().zip(values) {
            c.values.push(*v);
        }
        self.stats.plant_outputs += 1;
        self.after_push(StreamId::Outputs)
    }

    /// `count` output columns named from the plant info (`output_NN` where it names none),
    /// each styled with its name. Rare (once per run), so it may allocate.
    fn announce_outputs(&mut self, count: usize) -> Result<(), RecorderError> {
        let rows = self.options.batch_rows;
        self.outputs.columns.clear();
        for i in 0..count.min(MAX_PLANT_OUTPUTS) {
            let name = self
                .output_names
                .get(i)
                .filter(|n| !n.trim().is_empty())
                .cloned()
                .unwrap_or_else(|| paths::fallback_output_name(i));
            let mut path = paths::plant_output_path(&name, i);
            // Two names that clean to one path part stay two entities.
            if self.outputs.columns.iter().any(|c| c.path == path) {
                path = format!("{path}_{}", i + 1);
            }
            let rgb = paths::RULE_COLORS[i % paths::RULE_COLORS.len()];
            self.log_series_style(&path, &[name.as_str()], &[rgb])?;
            self.outputs.columns.push(Column::new(path, 1, rows));
        }
        Ok(())
    }

    /// Records a timing sample.
    #[inline]
    pub fn timing(&mut self, t: &StepTiming) -> Result<(), RecorderError> {
        let seq = t.sequence;
        let at = At {
            step: seq,
            sim_ns: self.sim_ns_of(seq),
            wall_ns: self.wall_of_monotonic(t.tick_monotonic_ns),
        };
        // The values in the order of `timing_series`, which chose the columns by the source
        // (in-process, only the controller's execution time exists).
        let exec_us = t.controller_execution_ns as f64 / 1e3;
        let full = [
            t.round_trip_ns as f64 / 1e3,
            t.wakeup_error_ns as f64 / 1e3,
            exec_us,
            t.misses_total as f64,
        ];
        let values: &[f64] = if has_full_streams(&self.source) {
            &full
        } else {
            std::slice::from_ref(&exec_us)
        };
        let b = &mut self.timing;
        b.times.push(at);
        for (c, &v) in b.columns.iter_mut().zip(values) {
            c.values.push(v);
        }
        self.stats.timing += 1;
        self.after_push(StreamId::Timing)
    }

    /// Records a bridge timing sample (the plant's bridge, one per step answered over it), at
    /// its step and the wall time of the answer's arrival at the plant's bridge.
    #[inline]
    pub fn bridge_timing(&mut self, t: &BridgeTiming) -> Result<(), RecorderError> {
        if self.stats.bridge_timing == 0 {
            for s in &paths::BRIDGE_SERIES {
                self.log_series_style(s.path, &[s.name], &[s.rgb])?;
            }
        }
        let seq = t.sequence;
        let at = At {
            step: seq,
            sim_ns: self.sim_ns_of(seq),
            wall_ns: self.wall_of_monotonic(t.actuator_received_monotonic_ns),
        };
        // A value the step does not know is a gap (NaN), not a zero: the run summary
        // leaves those steps out of its figures too. The columns are paths::BRIDGE_SERIES,
        // in the order of BridgeTiming::measures.
        let b = &mut self.bridge;
        b.times.push(at);
        for (c, v) in b.columns.iter_mut().zip(t.measures()) {
            c.values.push(v.map_or(f64::NAN, |ns| ns as f64 / 1e3));
        }
        self.stats.bridge_timing += 1;
        self.after_push(StreamId::Bridge)
    }

    /// Records an event as a text-log line at its step. Events are rare, so this formats.
    pub fn event(&mut self, e: &Event) -> Result<(), RecorderError> {
        let (label, level) = event_label(e.kind);
        let text = if label == "event" {
            format!("event kind {}: {} (value {})", e.kind, e.text(), e.value)
        } else {
            format!("{label}: {} (value {})", e.text(), e.value)
        };
        let seq = e.sequence;
        let at = At {
            step: seq,
            sim_ns: self.sim_ns_of(seq),
            wall_ns: self.wall_of_monotonic(e.monotonic_ns),
        };
        push_event(&mut self.events, at, text, level);
        self.stats.events += 1;
        if e.kind == event_kind::DEADLINE_MISS {
            self.stats.deadline_misses += 1;
        }
        Ok(())
    }

    /// Records a line of the monitor's own (falling behind, drops, start and end) at a step.
    pub fn monitor_note(&mut self, sequence: u64, level: NoteLevel, text: &str) -> Result<(), RecorderError> {
        let at = At {
            step: sequence,
            sim_ns: self.sim_ns_of(sequence),
            wall_ns: self.clock.now_ns(),
        };
        push_event(&mut self.monitor_log, at, text.to_string(), level.as_str());
        Ok(())
    }

    #[inline]
    fn after_push(&mut self, id: StreamId) -> Result<(), RecorderError> {
        if self.stream(id).pending() >= self.options.batch_rows {
            self.send_stream(id)?;
        }
        self.flush_if_due()
    }

    fn stream(&mut self, id: StreamId) -> &mut StreamBuf {
        match id {
            StreamId::Sensor => &mut self.sensor,
            StreamId::Truth => &mut self.truth,
            StreamId::Actuator => &mut self.actuator,
            StreamId::Telemetry => &mut self.telemetry,
            StreamId::Timing => &mut self.timing,
            StreamId::Bridge => &mut self.bridge,
            StreamId::Outputs => &mut self.outputs,
        }
    }

    fn send_stream(&mut self, id: StreamId) -> Result<(), RecorderError> {
        let rec = self.rec.clone();
        let b = self.stream(id);
        let rows = b.times.len();
        // Every value is pushed with its row's times: no rows, no values either.
        if rows == 0 {
            return Ok(());
        }
        let times = b.times.columns();
        for c in &mut b.columns {
            let lengths = std::iter::repeat_n(c.width, rows);
            rec.send_columns(
                c.path.as_str(),
                times.clone(),
                Scalars::new(c.values.iter().copied()).columns(lengths)?,
            )?;
            c.values.clear();
        }
        b.times.clear();
        let chunks = b.columns.len() as u64;
        self.stats.chunks += chunks;
        Ok(())
    }

    fn send_events(rec: &RecordingStream, path: &str, buf: &mut EventBuf) -> Result<u64, RecorderError> {
        if buf.times.len() == 0 {
            return Ok(0);
        }
        let times = buf.times.columns();
        buf.times.clear();
        let levels: Vec<TextLogLevel> = buf.level.drain(..).map(TextLogLevel::from).collect();
        let texts: Vec<Text> = buf.text.drain(..).map(Text::from).collect();
        rec.send_columns(
            path,
            times,
            TextLog::update_fields()
                .with_many_text(texts)
                .with_many_level(levels)
                .columns_of_unit_batches()?,
        )?;
        Ok(1)
    }

    /// Sends every window if the flush interval has passed.
    #[inline]
    pub fn flush_if_due(&mut self) -> Result<(), RecorderError> {
        if self.last_flush.elapsed() >= self.options.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Once the sink has given up the footer: a `monitor/log` line saying so.
    fn note_footer_dropped(&mut self) {
        if self.sink.footer_dropped() && !self.stats.footer_dropped {
            self.stats.footer_dropped = true;
            let step = self.last_sensor_step;
            let text = format!(
                "file footer given up after {} chunks to bound memory (about 1 KiB per chunk until the end): \
                 the file will be closed without its chunk manifest; `rerun rrd optimize` adds one",
                self.options.footer.max_chunks
            );
            let at = At {
                step,
                sim_ns: self.sim_ns_of(step),
                wall_ns: self.clock.now_ns(),
            };
            push_event(&mut self.monitor_log, at, text, TextLogLevel::WARN);
        }
    }

    /// Sends every window and asks the SDK to write everything to the file (not waiting).
    pub fn flush(&mut self) -> Result<(), RecorderError> {
        self.note_footer_dropped();
        for id in StreamId::ALL {
            self.send_stream(id)?;
        }
        let rec = self.rec.clone();
        self.stats.chunks += Self::send_events(&rec, paths::EVENTS, &mut self.events)?;
        self.stats.chunks += Self::send_events(&rec, paths::MONITOR_LOG, &mut self.monitor_log)?;
        self.rec
            .flush_async()
            .map_err(|e| RecorderError::Flush(e.to_string()))?;
        self.last_flush = Instant::now();
        if let Some(e) = self.sink.error() {
            return Err(RecorderError::File(e));
        }
        Ok(())
    }

    /// Sends every window and waits (up to 30 s) until the SDK has written it all to the file.
    fn flush_and_wait(&mut self) -> Result<(), RecorderError> {
        self.flush()?;
        self.rec
            .flush_with_timeout(Duration::from_secs(30))
            .map_err(|e| RecorderError::Flush(e.to_string()))
    }

    /// Sends everything, waits until it is in the file, and closes it with its footer.
    pub fn finish(mut self) -> Result<RecorderStats, RecorderError> {
        self.flush_and_wait()?;
        if self.sink.footer_dropped() && !self.stats.footer_dropped {
            // Given up by the writer during the last flush: say so in the file too.
            self.flush_and_wait()?;
        }
        let mut stats = self.stats;
        // Dropping the last handle closes the sink: its writer writes the footer and ends.
        drop(self.rec);
        stats.footer_dropped = self.sink.footer_dropped();
        match self.sink.error() {
            Some(e) => Err(RecorderError::File(e)),
            None => Ok(stats),
        }
    }
}

fn push_event(buf: &mut EventBuf, at: At, text: String, level: &'static str) {
    buf.times.push(at);
    buf.text.push(text);
    buf.level.push(level);
}

/// Level of a monitor note.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoteLevel {
    /// Informational.
    Info,
    /// Something was lost or late.
    Warn,
    /// The monitor could not do its job.
    Error,
}

impl NoteLevel {
    fn as_str(self) -> &'static str {
        match self {
            NoteLevel::Info => TextLogLevel::INFO,
            NoteLevel::Warn => TextLogLevel::WARN,
            NoteLevel::Error => TextLogLevel::ERROR,
        }
    }
}

/// Text label and log level of an event kind.
pub fn event_label(kind: u32) -> (&'static str, &'static str) {
    let Some(kind) = EventKind::from_code(kind) else {
        // A kind of a newer contract revision: still recorded, with its code in the text of
        // the line (see `Recorder::event`).
        return ("event", TextLogLevel::WARN);
    };
    match kind {
        EventKind::DeadlineMiss => ("deadline miss", TextLogLevel::WARN),
        EventKind::FaultInjected => ("fault injected", TextLogLevel::WARN),
        EventKind::PeerDead => ("peer dead", TextLogLevel::ERROR),
        EventKind::PeerJoined => ("peer joined", TextLogLevel::INFO),
        EventKind::SafeStop => ("safe stop", TextLogLevel::ERROR),
        EventKind::SampleRefused => ("sample refused", TextLogLevel::WARN),
        EventKind::RunStarted => ("run started", TextLogLevel::INFO),
        EventKind::RunEnded => ("run ended", TextLogLevel::INFO),
        EventKind::PeerSilent => ("peer silent", TextLogLevel::WARN),
        EventKind::FaultCleared => ("fault cleared", TextLogLevel::INFO),
        EventKind::ProcessRestarted => ("process restarted", TextLogLevel::WARN),
        EventKind::PeerRefused => ("peer refused", TextLogLevel::WARN),
    }
}

#[derive(Debug, Clone, Copy)]
enum StreamId {
    Sensor,
    Truth,
    Actuator,
    Telemetry,
    Timing,
    Bridge,
    Outputs,
}

impl StreamId {
    const ALL: [StreamId; 7] = [
        StreamId::Sensor,
        StreamId::Truth,
        StreamId::Actuator,
        StreamId::Telemetry,
        StreamId::Timing,
        StreamId::Bridge,
        StreamId::Outputs,
    ];
}

/// Seconds to integer nanoseconds, as Rerun's duration timelines store them.
#[inline]
pub fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}
