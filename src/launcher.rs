//! `testbench run`: one real-time run as child processes.
//!
//! Validates the whole config, makes a fresh instance name, starts the monitor (when its
//! binary sits next to this one), controller-rt and plant-rt as children, prints one progress
//! line per second from the plant's `timing` stream, stops everything on Ctrl-C or when the
//! scenario ends, writes the run folder (config copy, summary.json, the children's reports
//! and logs, the recording) and removes the instance's shared-memory leftovers.
//!
//! It also injects the `kill` faults of the run (SIGKILL to a process once the plant reached
//! a step), restarts the roles of `[supervision]` / `--restart` when they die, collects every
//! event of the run from the `events` stream and writes, per injected fault, when it was
//! injected, detected and recovered from (docs/faults.md).

use anyhow::{Context, anyhow};
use hil_runtime::faults::{FaultKind, FaultSpec, FaultTarget, SupervisionConfig};
use hil_runtime::stats::LatencyRecorder;
use hil_runtime::{LoopMode, WaitStrategy};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use testbench::config::RunConfig;
use wire_contract::clock::monotonic_ns;
use wire_contract::ports::{self, Ipc, NODE_LAUNCHER};
use wire_contract::{Event, StepTiming, Stream, answer, event_kind};

/// What `testbench run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Run config.
    pub config: PathBuf,
    /// Override of `[realtime].mode`.
    pub mode: Option<LoopMode>,
    /// Override of `[realtime].wait`.
    pub wait: Option<WaitStrategy>,
    /// Run folder (default `runs/<instance>`).
    pub out: Option<PathBuf>,
    /// SCHED_FIFO and mlockall for the children.
    pub rt: bool,
    /// Instance name (default: a fresh one).
    pub instance: Option<String>,
    /// Start no controller: wait for an external one.
    pub no_controller: bool,
    /// Start no plant: an external plant (a rig adapter) runs the loop.
    pub no_plant: bool,
    /// Do not start the monitor even if it is there.
    pub no_monitor: bool,
    /// Faults of the command line (after those of the config's `[[faults]]`).
    pub faults: Vec<FaultSpec>,
    /// Roles to restart when they die (added to the config's `[supervision].restart`).
    pub restart: Vec<FaultTarget>,
    /// plant-rt keeps no time series (plant.json only): long and soak runs.
    pub no_timeseries: bool,
}

struct Proc {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
    /// We asked it to stop (its exit by signal is then no failure).
    stopped_by_us: bool,
    /// An injected fault killed it (an expected end, no failure).
    killed_by_fault: bool,
    /// When the launcher saw it end, CLOCK_MONOTONIC ns.
    ended_ns: Option<u64>,
}

impl Proc {
    fn poll(&mut self) -> bool {
        if self.status.is_none()
            && let Ok(Some(s)) = self.child.try_wait()
        {
            self.status = Some(s);
            self.ended_ns = Some(monotonic_ns());
        }
        self.status.is_some()
    }

    fn signal(&mut self, sig: libc::c_int) {
        if self.status.is_none() {
            // SAFETY: kill(2) on our own child's pid; no memory is touched.
            unsafe { libc::kill(self.child.id() as libc::pid_t, sig) };
            self.stopped_by_us = true;
        }
    }

    fn ok(&self) -> bool {
        match self.status {
            Some(s) => {
                s.success()
                    || (self.stopped_by_us && s.code().is_none_or(|c| c == 130))
                    || (self.killed_by_fault && s.code().is_none())
            }
            None => false,
        }
    }

    fn describe(&self) -> String {
        match self.status {
            None => "still running".into(),
            Some(s) => match (s.code(), std::os::unix::process::ExitStatusExt::signal(&s)) {
                (Some(c), _) => format!("exit status {c}"),
                (None, Some(sig)) => format!("killed by signal {sig}"),
                _ => "ended".into(),
            },
        }
    }
}

/// Steps whose answer codes the launcher keeps for the fault report (50 MB).
const MAX_TRACKED_STEPS: usize = 50_000_000;

/// Stops a set of processes: `first` signal, then SIGKILL after `grace`.
fn stop_all(procs: &mut [&mut Proc], first: libc::c_int, grace: Duration) {
    for p in procs.iter_mut() {
        p.signal(first);
    }
    let until = Instant::now() + grace;
    while Instant::now() < until && procs.iter_mut().any(|p| !p.poll()) {
        std::thread::sleep(Duration::from_millis(10));
    }
    for p in procs.iter_mut() {
        if !p.poll() {
            p.signal(libc::SIGKILL);
            if let Ok(s) = p.child.wait() {
                p.status = Some(s);
                p.ended_ns = Some(monotonic_ns());
            }
        }
    }
}

fn fresh_instance() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("run_{}_{secs}", std::process::id())
}

fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the testbench executable")?;
    let dir = exe
        .parent()
        .ok_or_else(|| anyhow!("the testbench executable has no folder"))?;
    Ok(dir.join(name))
}

fn spawn(name: &'static str, exe: &Path, args: &[String], dir: &Path) -> anyhow::Result<Proc> {
    use std::os::unix::process::CommandExt;
    // A restarted process appends to the log of its predecessor.
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join(format!("{name}.log")))
        .with_context(|| format!("creating {name}.log"))?;
    let mut cmd = Command::new(exe);
    cmd.args(args).stdin(Stdio::null()).stdout(log).stderr(Stdio::inherit());
    // SAFETY: the closure runs in the child between fork and exec and only calls prctl,
    // which is async-signal-safe. A launcher killed with SIGKILL takes its children along
    // (they get SIGTERM and end cleanly) instead of leaving them running.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = cmd.spawn().with_context(|| format!("starting {}", exe.display()))?;
    Ok(Proc {
        name,
        child,
        status: None,
        stopped_by_us: false,
        killed_by_fault: false,
        ended_ns: None,
    })
}

/// An event of the run as the launcher received it from the `events` stream.
#[derive(Debug, Clone, serde::Serialize)]
struct SeenEvent {
    kind: u32,
    kind_name: &'static str,
    step: u64,
    monotonic_ns: u64,
    value: f64,
    text: String,
}

/// Deadline misses kept as events (the rest are counted; the recording and the per-step
/// answer codes have every one), so a long run with many misses does not grow the launcher.
const MAX_MISS_EVENTS: usize = 20_000;

/// Counts of deadline-miss events kept and not kept.
#[derive(Debug, Default, Clone, Copy)]
struct MissEvents {
    kept: usize,
    not_kept: u64,
}

/// The plant side as the `timing` stream tells it, step by step: what summary.json reports
/// when there is no plant.json (`--no-plant`: an external plant or rig adapter, which keeps
/// its own report). plant-rt's own report, when there is one, is the authority.
#[derive(Debug, Default)]
struct TimingTally {
    /// Answer code of every settled step (u8::MAX: not seen), for the fault report.
    codes: Vec<u8>,
    steps: u64,
    /// Sequence numbers skipped (samples overwritten in a full queue): the tally is short.
    lost: u64,
    next_sequence: u64,
    misses: hil_runtime::plant_loop::MissCounts,
    consecutive: u64,
    wakeup_error: LatencyRecorder,
    round_trip: LatencyRecorder,
    controller_execution: LatencyRecorder,
}

impl TimingTally {
    /// A tally that keeps the answer codes of the first `tracked_steps` steps.
    fn new(tracked_steps: usize) -> Self {
        Self {
            codes: vec![u8::MAX; tracked_steps],
            ..Default::default()
        }
    }

    fn add(&mut self, t: &StepTiming) {
        if let Some(c) = self.codes.get_mut(t.sequence as usize) {
            *c = t.answer.min(254) as u8;
        }
        self.steps += 1;
        self.lost += t.sequence.saturating_sub(self.next_sequence);
        self.next_sequence = self.next_sequence.max(t.sequence + 1);
        if t.answer == answer::ON_TIME {
            self.consecutive = 0;
        } else {
            match wire_contract::Answer::from_code(t.answer) {
                Some(a) => self.misses.add(a),
                // A code of a newer contract: a miss of no known kind.
                None => self.misses.total += 1,
            }
            self.consecutive += 1;
            self.misses.max_consecutive = self.misses.max_consecutive.max(self.consecutive);
        }
        if t.wakeup_error_ns > 0 {
            self.wakeup_error.record(t.wakeup_error_ns.unsigned_abs());
        }
        if t.round_trip_ns > 0 {
            self.round_trip.record(t.round_trip_ns);
            self.controller_execution.record(t.controller_execution_ns);
        }
    }

    /// A stand-in for plant.json's fields that summary.json uses.
    fn plant_report(&self, realtime: bool, period_s: f64, deadline_s: f64, run_ended: bool) -> Value {
        json!({
            "source": "timing stream (no plant.json: external plant)",
            "ended": if run_ended { "run_ended_event" } else { "no_run_ended_event" },
            "steps": self.steps,
            "timing_samples_lost": self.lost,
            "metrics": Value::Null,
            "misses": self.misses,
            "refused_samples": Value::Null,
            "timing": {
                "clock_source": Value::Null,
                "scheduling": Value::Null,
                "period_s": period_s,
                "deadline_s": if realtime { json!(deadline_s) } else { Value::Null },
                "wakeup_error": if realtime { json!(self.wakeup_error.summary()) } else { Value::Null },
                "round_trip": self.round_trip.summary(),
                "controller_execution": self.controller_execution.summary(),
            },
        })
    }
}

/// Hands every sample of our contract version waiting on `sub` to `each` (others are
/// skipped: the plant and the monitor count refused ones).
fn drain_current<T: wire_contract::WirePayload>(sub: &Subscriber<Ipc, T, ()>, mut each: impl FnMut(&T)) {
    while let Ok(Some(s)) = sub.receive() {
        let p = *s.payload();
        if p.contract_version() == wire_contract::CONTRACT_VERSION {
            each(&p);
        }
    }
}

fn keep_event(seen: &mut Vec<SeenEvent>, misses: &mut MissEvents, e: &Event) {
    if e.kind == event_kind::DEADLINE_MISS {
        if misses.kept >= MAX_MISS_EVENTS {
            misses.not_kept += 1;
            return;
        }
        misses.kept += 1;
    }
    seen.push(SeenEvent {
        kind: e.kind,
        kind_name: kind_name(e.kind),
        step: e.sequence,
        monotonic_ns: e.monotonic_ns,
        value: e.value,
        text: e.text(),
    });
}

fn kind_name(kind: u32) -> &'static str {
    match kind {
        event_kind::DEADLINE_MISS => "DEADLINE_MISS",
        event_kind::FAULT_INJECTED => "FAULT_INJECTED",
        event_kind::PEER_DEAD => "PEER_DEAD",
        event_kind::PEER_JOINED => "PEER_JOINED",
        event_kind::SAFE_STOP => "SAFE_STOP",
        event_kind::SAMPLE_REFUSED => "SAMPLE_REFUSED",
        event_kind::RUN_STARTED => "RUN_STARTED",
        event_kind::RUN_ENDED => "RUN_ENDED",
        event_kind::PEER_SILENT => "PEER_SILENT",
        event_kind::FAULT_CLEARED => "FAULT_CLEARED",
        event_kind::PROCESS_RESTARTED => "PROCESS_RESTARTED",
        _ => "UNKNOWN",
    }
}

/// A kill the launcher carried out.
#[derive(Debug, Clone)]
struct KillDone {
    fault: usize,
    occurrence: u64,
    target: FaultTarget,
    step: u64,
    killed_ns: u64,
    pid: u32,
    reaped_ns: Option<u64>,
}

/// A kill fault waiting for its step.
#[derive(Debug, Clone)]
struct KillPlan {
    fault: usize,
    spec: FaultSpec,
    next: u64,
}

/// Checks the faults and the supervision against what this run starts: one line each.
fn check_faults(
    file: &Path,
    faults: &[FaultSpec],
    supervision: &SupervisionConfig,
    opts: &RunOptions,
    monitor_available: bool,
) -> anyhow::Result<()> {
    let f = file.display();
    for (i, spec) in faults.iter().enumerate() {
        let what = format!("fault #{i} ({})", spec.to_arg());
        if spec.kind.in_controller() && opts.no_controller {
            anyhow::bail!(
                "{f}: {what}: {} is injected by controller-rt, which --no-controller does not start",
                spec.kind.name()
            );
        }
        if spec.kind == FaultKind::Kill {
            let missing = match spec.kill_target() {
                FaultTarget::Controller if opts.no_controller => Some("--no-controller starts no controller-rt"),
                FaultTarget::Plant if opts.no_plant => Some("--no-plant starts no plant-rt"),
                FaultTarget::Monitor if !monitor_available => {
                    Some("no monitor runs (--no-monitor or no monitor binary)")
                }
                _ => None,
            };
            if let Some(why) = missing {
                anyhow::bail!("{f}: {what}: cannot kill {}: {why}", spec.kill_target().name());
            }
        }
    }
    if supervision.restarts(FaultTarget::Monitor) && !monitor_available {
        anyhow::bail!("{f}: supervision.restart: monitor: no monitor runs (--no-monitor or no monitor binary)");
    }
    if supervision.restarts(FaultTarget::Controller) && opts.no_controller {
        anyhow::bail!("{f}: supervision.restart: controller: --no-controller starts no controller-rt");
    }
    Ok(())
}

/// The roles the launcher does not start (`--no-plant`, `--no-controller`).
fn external_roles(opts: &RunOptions) -> Vec<&'static str> {
    [
        (opts.no_plant, ports::NODE_PLANT),
        (opts.no_controller, ports::NODE_CONTROLLER),
    ]
    .into_iter()
    .filter_map(|(external, name)| external.then_some(name))
    .collect()
}

/// Which of `roles` have a live node in the instance (none if the instance has no iceoryx2
/// files yet).
fn live_roles(instance: &str, roles: &[&'static str]) -> Vec<&'static str> {
    let Ok(config) = wire_contract::instance::iceoryx_config(instance) else {
        return Vec::new();
    };
    roles
        .iter()
        .copied()
        .filter(|name| matches!(ports::peer_status(&config, name), Ok(ports::PeerStatus::Alive)))
        .collect()
}

/// The external peers whose node is still alive after waiting up to `grace` for them to end.
fn external_peers_alive(instance: &str, opts: &RunOptions, grace: Duration) -> Vec<&'static str> {
    let roles = external_roles(opts);
    let until = Instant::now() + grace;
    loop {
        let alive = live_roles(instance, &roles);
        if alive.is_empty() || Instant::now() >= until {
            return alive;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn publish_event(events: &Publisher<Ipc, Event, ()>, e: &Event) -> bool {
    match events.loan_uninit() {
        Ok(s) => s.write_payload(*e).send().is_ok(),
        Err(_) => false,
    }
}

fn read_json(path: &Path) -> Value {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}

fn us(v: &Value) -> String {
    v.as_f64().map_or("-".into(), |ns| format!("{:.1}", ns / 1e3))
}

fn summary_line(label: &str, s: &Value) {
    if s.is_null() || s["count"].as_u64().unwrap_or(0) == 0 {
        return;
    }
    println!(
        "  {label:<22} min {}  mean {}  p50 {}  p99 {}  p99.9 {}  max {} us  (n = {})",
        us(&s["min_ns"]),
        us(&s["mean_ns"]),
        us(&s["p50_ns"]),
        us(&s["p99_ns"]),
        us(&s["p999_ns"]),
        us(&s["max_ns"]),
        s["count"]
    );
}

/// Runs one instance; returns the exit status for the CLI (0: every process ended well).
pub fn run(opts: &RunOptions) -> anyhow::Result<u8> {
    anyhow::ensure!(
        !(opts.no_plant && opts.no_controller),
        "--no-plant and --no-controller together leave nothing to run"
    );
    let stop = hil_runtime::os::stop_flag()?;
    let config = RunConfig::load(&opts.config)?;
    let total_steps = (config.run.duration_s / config.run.controller_period_s).round() as u64;
    // The config's faults first, then the command line's: one numbering (#0, #1, ...).
    let mut faults = config.faults.clone();
    for f in &opts.faults {
        f.validate(faults.len(), total_steps)
            .map_err(|e| anyhow!("--fault {} (fault #{}): {}", f.to_arg(), faults.len(), e.message))?;
        faults.push(f.clone());
    }
    let mut supervision = config.supervision.clone();
    for r in &opts.restart {
        if !supervision.restart.contains(r) {
            supervision.restart.push(*r);
        }
    }
    supervision
        .validate()
        .map_err(|(field, message)| anyhow!("--restart: {field}: {message}"))?;
    let monitor_exe = sibling("monitor")?;
    let monitor_available = !opts.no_monitor && monitor_exe.exists();
    check_faults(&opts.config, &faults, &supervision, opts, monitor_available)?;
    let mut rt_cfg = config.realtime.clone();
    if let Some(m) = opts.mode {
        rt_cfg.mode = m;
    }
    if let Some(w) = opts.wait {
        rt_cfg.wait = w;
    }
    let instance = match &opts.instance {
        Some(i) => i.clone(),
        None => fresh_instance(),
    };
    wire_contract::validate_instance(&instance)?;
    let dir = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&instance));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let config_copy = dir.join("config.toml");
    std::fs::copy(&opts.config, &config_copy)
        .with_context(|| format!("copying {} to {}", opts.config.display(), config_copy.display()))?;
    // Leftovers of an earlier crash of the same instance name never prevent a start, and
    // those of other crashed instances (no live node, files older than a minute) go too. A
    // live node of a role this run starts means the instance is in use; an external peer
    // that is already up keeps its shared memory.
    let all_roles = [
        ports::NODE_PLANT,
        ports::NODE_CONTROLLER,
        ports::NODE_MONITOR,
        NODE_LAUNCHER,
    ];
    let live = live_roles(&instance, &all_roles);
    let external = external_roles(opts);
    let in_use: Vec<&str> = live.iter().copied().filter(|r| !external.contains(r)).collect();
    anyhow::ensure!(
        in_use.is_empty(),
        "instance {instance} is in use: a live {} node runs on it (another run?); choose another --instance",
        in_use.join(" and ")
    );
    if live.is_empty() {
        let _ = wire_contract::instance::remove_leftovers(&instance);
    } else {
        println!(
            "the external {} is already up on {instance}: its shared memory is kept",
            live.join(" and ")
        );
    }
    let stale = wire_contract::instance::remove_stale_instances(Duration::from_secs(60), &instance);
    if !stale.is_empty() {
        println!(
            "removed the shared memory of {} crashed earlier instance(s)",
            stale.len()
        );
    }

    let mut common = vec![
        "--instance".to_string(),
        instance.clone(),
        // The original file, not the copy: paths in it (rule bases) are relative to it.
        "--config".into(),
        opts.config.display().to_string(),
        "--out".into(),
        dir.display().to_string(),
        "--mode".into(),
        rt_cfg.mode.name().into(),
        "--wait".into(),
        rt_cfg.wait.name().replace('_', "-"),
    ];
    if opts.rt {
        common.push("--rt".into());
    }
    // Every fault, kills included (controller-rt ignores them), so that both number them alike.
    let mut controller_args = common.clone();
    for f in &faults {
        controller_args.extend(["--fault".to_string(), f.to_arg()]);
    }
    // Two SCHED_FIFO processes that spin must not share a CPU (the one spinning would starve
    // the other): with --rt and no pinning in the config, plant-rt goes to CPU 1 and
    // controller-rt to CPU 0.
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let auto_pin = opts.rt && cpus >= 2 && rt_cfg.plant_cpu.is_none() && rt_cfg.controller_cpu.is_none();
    println!(
        "testbench run {} ({}): instance {instance}, {} mode, {}{}, folder {}",
        config.display_name(),
        opts.config.display(),
        rt_cfg.mode.name(),
        rt_cfg.wait.name(),
        if opts.rt { ", --rt" } else { "" },
        dir.display()
    );

    // Progress comes from the plant's timing stream: subscribe before the plant starts.
    let node = ports::create_node(&instance, NODE_LAUNCHER)?;
    let timing_service = ports::open_stream::<StepTiming>(&node, &instance, Stream::Timing)?;
    let timing = ports::subscriber(
        &timing_service,
        &instance,
        Stream::Timing,
        ports::STREAM_QOS.subscriber_max_buffer_size,
    )?;
    let events_service = ports::open_stream::<Event>(&node, &instance, Stream::Events)?;
    let events_sub = ports::subscriber(
        &events_service,
        &instance,
        Stream::Events,
        ports::STREAM_QOS.subscriber_max_buffer_size,
    )?;
    let events_pub = ports::publisher(&events_service, &instance, Stream::Events)?;

    let mut monitor = None;
    let recording = dir.join("recording.rrd");
    let mut recordings: Vec<PathBuf> = Vec::new();
    let monitor_args = |file: &Path| {
        vec![
            "--instance".to_string(),
            instance.clone(),
            "--config".into(),
            opts.config.display().to_string(),
            "--out".into(),
            file.display().to_string(),
        ]
    };
    if !opts.no_monitor {
        if monitor_available {
            monitor = Some(spawn("monitor", &monitor_exe, &monitor_args(&recording), &dir)?);
            recordings.push(recording.clone());
        } else {
            println!(
                "monitor: not found at {}; running without a recording",
                monitor_exe.display()
            );
        }
    }
    let mut controller = None;
    if opts.no_controller {
        println!(
            "waiting up to {} s for an external controller: a node named `controller` publishing on {instance}/actuator (docs/wire-contract.md)",
            rt_cfg.startup_timeout_s
        );
    } else {
        if auto_pin {
            controller_args.extend(["--cpu".to_string(), "0".to_string()]);
        }
        controller = Some(spawn(
            "controller-rt",
            &sibling("controller-rt")?,
            &controller_args,
            &dir,
        )?);
    }
    let mut plant = None;
    if opts.no_plant {
        println!("no plant started: waiting for an external plant (a node named `plant`) on {instance}/sensor");
    } else {
        let mut args = common.clone();
        if monitor.is_some() {
            args.push("--await-recorder".into());
        }
        if auto_pin {
            args.extend(["--cpu".to_string(), "1".to_string()]);
        }
        if opts.no_timeseries {
            args.push("--no-timeseries".into());
        }
        plant = Some(spawn("plant-rt", &sibling("plant-rt")?, &args, &dir)?);
    }

    // Supervise.
    let mut window = LatencyRecorder::new();
    let mut last_step: Option<u64> = None;
    let mut misses = 0u64;
    let mut next_line = Instant::now() + Duration::from_secs(1);
    let started = Instant::now();
    let mut interrupted = false;
    let mut plant_done_at: Option<Instant> = None;
    let mut seen: Vec<SeenEvent> = Vec::new();
    let mut miss_events = MissEvents::default();
    let mut tally = TimingTally::new((total_steps as usize).min(MAX_TRACKED_STEPS) + 1);
    let mut kill_plans: Vec<KillPlan> = faults
        .iter()
        .enumerate()
        .filter(|(_, f)| f.kind == FaultKind::Kill)
        .map(|(i, f)| KillPlan {
            fault: i,
            spec: f.clone(),
            next: 0,
        })
        .collect();
    let mut kills: Vec<KillDone> = Vec::new();
    let mut skipped_kills: Vec<Value> = Vec::new();
    let mut restarts: Vec<Value> = Vec::new();
    let mut restart_count = [0u32; 3];
    let mut ended_before: Vec<Value> = Vec::new();
    loop {
        drain_current(&timing, |t: &StepTiming| {
            tally.add(t);
            last_step = Some(t.sequence);
            misses = t.misses_total;
            if t.round_trip_ns > 0 {
                window.record(t.round_trip_ns);
            }
        });
        drain_current(&events_sub, |e| keep_event(&mut seen, &mut miss_events, e));
        if Instant::now() >= next_line {
            next_line += Duration::from_secs(1);
            match last_step {
                Some(step) => println!(
                    "  t = {:>4.0} s  step {:>7} / {total_steps}  misses {misses}  round trip p99 {:.1} us",
                    started.elapsed().as_secs_f64(),
                    step.saturating_add(1),
                    window.quantile_ns(0.99) as f64 / 1e3
                ),
                None => println!(
                    "  t = {:>4.0} s  waiting for the first step",
                    started.elapsed().as_secs_f64()
                ),
            }
            window.reset();
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            println!("interrupted: stopping every process");
            let mut all: Vec<&mut Proc> = [&mut plant, &mut controller, &mut monitor]
                .into_iter()
                .filter_map(|p| p.as_mut())
                .collect();
            stop_all(&mut all, libc::SIGINT, Duration::from_secs(3));
            break;
        }
        let plant_running = plant.as_mut().is_some_and(|p| !p.poll());
        // Kills due: the plant is at or past the step and the target runs.
        let now_step = last_step.map_or(0, |s| s.saturating_add(1));
        for plan in kill_plans.iter_mut() {
            let Some(step) = plan.spec.step_of(plan.next) else {
                continue;
            };
            if now_step < step || !plant_running {
                continue;
            }
            let target = plan.spec.kill_target();
            let slot = match target {
                FaultTarget::Controller => &mut controller,
                FaultTarget::Plant => &mut plant,
                FaultTarget::Monitor => &mut monitor,
            };
            let running = slot.as_mut().is_some_and(|p| !p.poll());
            let Some(p) = slot.as_mut().filter(|_| running) else {
                // Not running now: wait for a restart, or give up if none will come.
                if !supervision.restarts(target) {
                    skipped_kills.push(json!({
                        "fault": plan.fault, "occurrence": plan.next, "step": step,
                        "reason": format!("{} was not running", target.name()),
                    }));
                    plan.next += 1;
                }
                continue;
            };
            let killed_ns = monotonic_ns();
            // SAFETY: kill(2) on our own running child's pid.
            unsafe { libc::kill(p.child.id() as libc::pid_t, libc::SIGKILL) };
            p.killed_by_fault = true;
            let desc = plan.spec.description();
            let e = hil_runtime::faults::fault_event(
                event_kind::FAULT_INJECTED,
                now_step,
                killed_ns,
                FaultKind::Kill,
                plan.fault,
                plan.next,
                &desc,
            );
            if !publish_event(&events_pub, &e) {
                eprintln!(
                    "testbench: could not publish the FAULT_INJECTED event of fault #{}",
                    plan.fault
                );
            }
            kills.push(KillDone {
                fault: plan.fault,
                occurrence: plan.next,
                target,
                step: now_step,
                killed_ns,
                pid: p.child.id(),
                reaped_ns: None,
            });
            plan.next += 1;
        }
        // Reaps and restarts.
        for (role, slot) in [
            (FaultTarget::Controller, &mut controller),
            (FaultTarget::Monitor, &mut monitor),
        ] {
            let Some(p) = slot.as_mut() else { continue };
            if !p.poll() {
                continue;
            }
            if let Some(k) = kills
                .iter_mut()
                .rev()
                .find(|k| k.target == role && k.pid == p.child.id() && k.reaped_ns.is_none())
            {
                k.reaped_ns = p.ended_ns;
            }
            let failed = p.status.is_some_and(|s| !s.success());
            let idx = role as usize;
            if !(failed && plant_running && !p.stopped_by_us && supervision.restarts(role)) {
                continue;
            }
            if restart_count[idx] >= supervision.max_restarts {
                continue;
            }
            restart_count[idx] += 1;
            let n = restart_count[idx];
            ended_before.push(json!({"process": p.name, "status": p.describe(), "killed_by_fault": p.killed_by_fault}));
            let (new, file) = match role {
                FaultTarget::Monitor => {
                    let file = dir.join(format!("recording.{n}.rrd"));
                    (spawn("monitor", &monitor_exe, &monitor_args(&file), &dir)?, Some(file))
                }
                _ => (
                    spawn("controller-rt", &sibling("controller-rt")?, &controller_args, &dir)?,
                    None,
                ),
            };
            let at_ns = monotonic_ns();
            let text = format!(
                "{} restarted by the launcher (restart {n}, pid {})",
                new.name,
                new.child.id()
            );
            let e = Event::new(event_kind::PROCESS_RESTARTED, now_step, at_ns, f64::from(n), &text);
            if !publish_event(&events_pub, &e) {
                eprintln!("testbench: could not publish the PROCESS_RESTARTED event");
            }
            restarts.push(json!({
                "process": new.name, "restart": n, "step": now_step, "monotonic_ns": at_ns,
                "pid": new.child.id(), "recording": file.as_ref().map(|f| f.display().to_string()),
            }));
            if let Some(f) = file {
                recordings.push(f);
            }
            *slot = Some(new);
        }
        let plant_ended = plant.as_mut().is_none_or(|p| p.poll());
        let controller_ended = controller.as_mut().is_none_or(|p| p.poll());
        if let Some(p) = plant.as_mut()
            && p.poll()
            && !p.ok()
            && plant_done_at.is_none()
        {
            println!("plant-rt failed ({}): stopping the others", p.describe());
        }
        if let Some(p) = plant.as_mut()
            && p.poll()
            && p.killed_by_fault
            && plant_done_at.is_none()
        {
            println!(
                "plant-rt killed by an injected fault at step {now_step}: controller-rt and the monitor end on their own (plant lost)"
            );
        }
        if opts.no_plant {
            if controller_ended && !opts.no_controller {
                break;
            }
        } else if plant_ended {
            // The scenario ended (or the plant failed): the controller got the end-of-run
            // sample, or sees the plant gone; give it a moment, then stop what is left.
            let at = *plant_done_at.get_or_insert_with(Instant::now);
            if controller_ended || at.elapsed() > Duration::from_secs(2) {
                if let Some(c) = controller.as_mut() {
                    stop_all(&mut [c], libc::SIGTERM, Duration::from_secs(2));
                }
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // The monitor records until the end: let it finish its file.
    if let Some(m) = monitor.as_mut() {
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until && !m.poll() {
            std::thread::sleep(Duration::from_millis(10));
        }
        stop_all(&mut [m], libc::SIGINT, Duration::from_secs(10));
    }
    // The last events (the plant's RUN_ENDED, a controller's last words).
    std::thread::sleep(Duration::from_millis(20));
    drain_current(&events_sub, |e| keep_event(&mut seen, &mut miss_events, e));
    drain_current(&timing, |t| tally.add(t));
    drop(events_pub);
    drop(events_sub);
    drop(events_service);
    drop(timing);
    drop(timing_service);
    drop(node);
    // An external peer (`--no-plant`, `--no-controller`) may still hold its node: its shared
    // memory is not ours to remove while it lives. Give it a moment to end, then leave it.
    let external = external_peers_alive(&instance, opts, Duration::from_secs(3));
    let leftovers = if external.is_empty() {
        wire_contract::instance::remove_leftovers(&instance)?
    } else {
        println!(
            "the external {} still runs: its shared memory is left to it (removed by the next run of this instance)",
            external.join(" and ")
        );
        wire_contract::instance::Leftovers::default()
    };
    seen.sort_by_key(|e| e.monotonic_ns);
    let end_states = ProcEnds {
        controller: controller.as_ref().map(|p| p.describe()),
        monitor: monitor.as_ref().map(|p| p.describe()),
    };
    let (fault_list, fault_totals) = fault_report(&faults, &kills, &seen, &tally.codes, &restarts, &end_states);
    if !fault_list.is_empty() {
        println!(
            "faults: {} injected, {} detected, {} recovered{}",
            fault_totals["injected"],
            fault_totals["detected"],
            fault_totals["recovered"],
            fault_totals["kill_detection_after_kill_ms"]["max"]
                .as_f64()
                .map(|m| format!("; controller kills detected within {m:.2} ms of the SIGKILL"))
                .unwrap_or_default()
        );
    }

    // Report.
    let mut plant_report = read_json(&dir.join("plant.json"));
    if plant_report.is_null() {
        let period_s = config.run.controller_period_s;
        let run_ended = seen.iter().any(|e| e.kind == event_kind::RUN_ENDED);
        plant_report = tally.plant_report(
            rt_cfg.mode == LoopMode::Realtime,
            period_s,
            rt_cfg.deadline_s(period_s),
            run_ended,
        );
    }
    let controller_report = read_json(&dir.join("controller.json"));
    let procs: Vec<&Proc> = [&plant, &controller, &monitor].into_iter().flatten().collect();
    let all_ok = procs.iter().all(|p| p.ok());
    let processes: serde_json::Map<String, Value> = procs
        .iter()
        .map(|p| {
            (
                p.name.to_string(),
                json!({"status": p.describe(), "exit_code": p.status.and_then(|s| s.code()), "ok": p.ok()}),
            )
        })
        .collect();
    let summary = json!({
        "instance": instance,
        "config_file": opts.config.display().to_string(),
        "config": config,
        "mode": rt_cfg.mode.name(),
        "wait": rt_cfg.wait.name(),
        "rt_requested": opts.rt,
        "interrupted": interrupted,
        "ok": all_ok && !interrupted,
        "processes": processes,
        "ended": plant_report["ended"],
        "steps": plant_report["steps"],
        "metrics": plant_report["metrics"],
        "misses": plant_report["misses"],
        "refused_samples": plant_report["refused_samples"],
        "timing_samples_lost": plant_report["timing_samples_lost"],
        "timing": {
            "clock_source": plant_report["timing"]["clock_source"],
            "plant_scheduling": plant_report["timing"]["scheduling"],
            "controller_scheduling": controller_report["scheduling"],
            "period_s": plant_report["timing"]["period_s"],
            "deadline_s": plant_report["timing"]["deadline_s"],
            "wakeup_error": plant_report["timing"]["wakeup_error"],
            "round_trip": plant_report["timing"]["round_trip"],
            "controller_execution": controller_report["execution"],
            "controller_receive_to_publish": plant_report["timing"]["controller_execution"],
            "sensor_latency": controller_report["sensor_latency"],
        },
        "events": seen,
        "deadline_miss_events_not_kept": miss_events.not_kept,
        "faults": fault_list,
        "faults_summary": fault_totals,
        "kills_not_done": skipped_kills,
        "restarts": restarts,
        "ended_before_restart": ended_before,
        "supervision": supervision,
        "recording": monitor.as_ref().map(|_| recording.display().to_string()),
        "recordings": recordings.iter().map(|r| r.display().to_string()).collect::<Vec<_>>(),
        "plant_report": plant_report.get("source").map_or(json!("plant.json"), Clone::clone),
        "controller_report": "controller.json",
        "shm_leftovers_removed": leftovers.shm_files,
    });
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")
        .context("writing summary.json")?;

    let m = &plant_report["metrics"];
    if !m.is_null() {
        let settle = |v: &Value| match v["status"].as_str() {
            Some("settled") => format!("{:.1}", v["time_s"].as_f64().unwrap_or(f64::NAN)),
            Some("above_horizon") => format!(">{:.0}", v["horizon_s"].as_f64().unwrap_or(f64::NAN)),
            Some(other) => other.to_string(),
            None => "-".into(),
        };
        println!(
            "  t_y = {} s   t_L = {} s   y_max = {:.3} m   effort |u| = {:.3} N s   ended: {}",
            settle(&m["t_y"]),
            settle(&m["t_l"]),
            m["y_max_m"].as_f64().unwrap_or(f64::NAN),
            m["effort_abs_n_s"].as_f64().unwrap_or(f64::NAN),
            plant_report["ended"].as_str().unwrap_or("-")
        );
    }
    let t = &summary["timing"];
    println!(
        "timing ({}; plant {}, controller {}):",
        t["clock_source"].as_str().unwrap_or("CLOCK_MONOTONIC"),
        t["plant_scheduling"]["policy"].as_str().unwrap_or("-"),
        t["controller_scheduling"]["policy"].as_str().unwrap_or("-")
    );
    summary_line("wake-up error", &t["wakeup_error"]);
    summary_line("round trip", &t["round_trip"]);
    summary_line("controller step", &t["controller_execution"]);
    summary_line("controller rx->tx", &t["controller_receive_to_publish"]);
    let mi = &plant_report["misses"];
    if !mi.is_null() {
        println!(
            "  misses {} (late {}, missing {}, wrong sequence {}, not finite {}, out of range {}, bad version {}; longest streak {})",
            mi["total"],
            mi["late"],
            mi["missing"],
            mi["wrong_sequence"],
            mi["not_finite"],
            mi["out_of_range"],
            mi["bad_version"],
            mi["max_consecutive"]
        );
    }
    for p in &procs {
        if !p.ok() {
            println!(
                "  {} failed: {} (log: {})",
                p.name,
                p.describe(),
                dir.join(format!("{}.log", p.name)).display()
            );
        }
    }
    println!("  wrote {}", dir.join("summary.json").display());
    if interrupted {
        return Ok(130);
    }
    if plant.as_ref().is_some_and(|p| p.killed_by_fault) {
        // The run could not complete: the plant is lost (exit status 3, like controller-rt's).
        return Ok(3);
    }
    if all_ok {
        return Ok(0);
    }
    let code = procs
        .iter()
        .filter(|p| !p.ok())
        .find_map(|p| p.status.and_then(|s| s.code()))
        .filter(|&c| c > 0 && c < 256)
        .unwrap_or(1);
    Ok(code as u8)
}

/// How the processes that outlive a plant kill ended.
struct ProcEnds {
    controller: Option<String>,
    monitor: Option<String>,
}

fn ms(ns: f64) -> f64 {
    (ns * 1e-6 * 1000.0).round() / 1000.0
}

fn stats_ms(v: &[f64]) -> Value {
    if v.is_empty() {
        return Value::Null;
    }
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    json!({"count": v.len(), "min": min, "mean": (mean * 1000.0).round() / 1000.0, "max": max})
}

fn event_json(e: &SeenEvent) -> Value {
    json!({"event": e.kind_name, "step": e.step, "monotonic_ns": e.monotonic_ns, "value": e.value, "text": e.text})
}

/// The first step at or after `from` that was answered on time.
fn first_on_time(codes: &[u8], from: u64) -> Option<u64> {
    codes
        .iter()
        .enumerate()
        .skip(from as usize)
        .find(|(_, c)| u32::from(**c) == answer::ON_TIME)
        .map(|(i, _)| i as u64)
}

fn misses_in(codes: &[u8], from: u64, to: u64) -> usize {
    let to = (to as usize).min(codes.len());
    let from = (from as usize).min(to);
    codes[from..to]
        .iter()
        .filter(|c| **c != u8::MAX && u32::from(**c) != answer::ON_TIME)
        .count()
}

/// Per injected fault: when it was injected, how and when the plant side detected it, and
/// when the loop recovered; and totals with the detection latencies.
fn fault_report(
    faults: &[FaultSpec],
    kills: &[KillDone],
    seen: &[SeenEvent],
    codes: &[u8],
    restarts: &[Value],
    ends: &ProcEnds,
) -> (Vec<Value>, Value) {
    let mut out = Vec::new();
    let (mut injected, mut detected, mut recovered) = (0u64, 0u64, 0u64);
    let mut after_kill = Vec::new();
    let mut after_reap = Vec::new();
    let mut since_answer = Vec::new();
    let mut freeze_latency = Vec::new();
    let first = |kind: u32, after_ns: u64| seen.iter().find(|e| e.kind == kind && e.monotonic_ns >= after_ns);
    // Kills, as the launcher did them.
    for k in kills {
        injected += 1;
        let spec = &faults[k.fault];
        let mut entry = json!({
            "id": format!("{}.{}", k.fault, k.occurrence),
            "fault": k.fault, "occurrence": k.occurrence, "kind": "kill", "target": k.target.name(),
            "spec": spec.to_arg(), "step": k.step, "injected_monotonic_ns": k.killed_ns, "pid": k.pid,
            "reaped_after_kill_ms": k.reaped_ns.map(|r| ms(r.saturating_sub(k.killed_ns) as f64)),
        });
        match k.target {
            FaultTarget::Controller => {
                if let Some(d) = first(event_kind::PEER_DEAD, k.killed_ns) {
                    detected += 1;
                    let a = ms(d.monotonic_ns.saturating_sub(k.killed_ns) as f64);
                    let r = k.reaped_ns.map(|r| ms(d.monotonic_ns as f64 - r as f64));
                    let l = (d.value * 1e6).round() / 1e3;
                    after_kill.push(a);
                    if let Some(r) = r {
                        after_reap.push(r);
                    }
                    since_answer.push(l);
                    entry["detected"] = event_json(d);
                    entry["detected"]["after_kill_ms"] = json!(a);
                    entry["detected"]["after_reap_ms"] = json!(r);
                    entry["detected"]["since_last_answer_ms"] = json!(l);
                    if let Some(j) = first(event_kind::PEER_JOINED, d.monotonic_ns) {
                        recovered += 1;
                        entry["recovered"] = event_json(j);
                        entry["recovered"]["after_kill_ms"] =
                            json!(ms(j.monotonic_ns.saturating_sub(k.killed_ns) as f64));
                        entry["misses"] = json!(misses_in(codes, k.step.saturating_sub(1), j.step));
                    }
                }
            }
            FaultTarget::Monitor => {
                // Nothing in the loop notices; the launcher's restart is the recovery.
                detected += 1;
                entry["detected"] = json!({"event": "launcher saw the monitor end"});
                if let Some(r) = restarts
                    .iter()
                    .find(|r| r["process"] == "monitor" && r["monotonic_ns"].as_u64().is_some_and(|t| t >= k.killed_ns))
                {
                    recovered += 1;
                    entry["recovered"] = r.clone();
                }
            }
            FaultTarget::Plant => {
                detected += 1;
                entry["detected"] = json!({"event": "launcher saw plant-rt end"});
                entry["outcome"] = json!({
                    "controller": ends.controller, "monitor": ends.monitor,
                    "note": "the plant is lost: the run cannot go on and is not restarted",
                });
            }
        }
        out.push(entry);
    }
    // Faults controller-rt injected, as it announced them (first announcement of each).
    let mut announced: Vec<(usize, u64)> = Vec::new();
    for e in seen.iter().filter(|e| e.kind == event_kind::FAULT_INJECTED) {
        let Some((i, k)) = hil_runtime::faults::parse_event_id(&e.text) else {
            continue;
        };
        let Some(spec) = faults.get(i).filter(|f| f.kind.in_controller()) else {
            continue;
        };
        if announced.contains(&(i, k)) {
            continue;
        }
        announced.push((i, k));
        injected += 1;
        let mut entry = json!({
            "id": format!("{i}.{k}"), "fault": i, "occurrence": k, "kind": spec.kind.name(),
            "spec": spec.to_arg(), "step": e.step, "injected_monotonic_ns": e.monotonic_ns,
        });
        let last_step = spec.to.map_or(e.step, |t| t.saturating_sub(1));
        let miss = seen.iter().find(|m| {
            m.kind == event_kind::DEADLINE_MISS && m.step >= e.step && m.step <= last_step.max(e.step).saturating_add(1)
        });
        let cleared = seen.iter().find(|c| {
            c.kind == event_kind::FAULT_CLEARED
                && c.monotonic_ns >= e.monotonic_ns
                && hil_runtime::faults::parse_event_id(&c.text) == Some((i, k))
        });
        match (spec.kind, miss) {
            (_, Some(m)) => {
                detected += 1;
                let lat = ms(m.monotonic_ns as f64 - e.monotonic_ns as f64);
                entry["detected"] = event_json(m);
                entry["detected"]["answer"] = json!(m.value);
                entry["detected"]["after_injection_ms"] = json!(lat);
                if spec.kind == FaultKind::Freeze {
                    freeze_latency.push(lat);
                    if let Some(sil) = first(event_kind::PEER_SILENT, e.monotonic_ns)
                        .filter(|sil| cleared.is_none_or(|c| sil.monotonic_ns <= c.monotonic_ns + 1_000_000_000))
                    {
                        entry["silent"] = event_json(sil);
                    }
                }
            }
            (kind, None) => {
                // Beyond the miss events kept, the timing stream's answer codes still tell.
                let end = last_step.max(e.step).saturating_add(2).min(codes.len() as u64);
                let from_codes = (e.step..end).find(|&k| {
                    codes
                        .get(k as usize)
                        .is_some_and(|c| *c != u8::MAX && u32::from(*c) != answer::ON_TIME)
                });
                match from_codes {
                    Some(k) => {
                        detected += 1;
                        entry["detected"] = json!({
                            "event": "DEADLINE_MISS (answer code of the timing stream)", "step": k,
                            "answer": codes.get(k as usize).map(|c| f64::from(*c)),
                        });
                    }
                    None if kind == FaultKind::Corrupt => {
                        entry["detected"] =
                            json!({"event": "none: the value was within the plausibility range and was applied"});
                    }
                    None => {}
                }
            }
        }
        if let Some(c) = cleared {
            entry["cleared"] = event_json(c);
        }
        // A freeze lasts until the first answer on time after its step; a window or a
        // single step until the first one after it.
        let after = if spec.kind == FaultKind::Freeze {
            e.step.saturating_add(1)
        } else {
            last_step.saturating_add(1)
        };
        let recovered_step = first_on_time(codes, after);
        if let Some(step) = recovered_step {
            recovered += 1;
            entry["recovered"] = json!({"event": "first answer on time", "step": step});
            if spec.kind == FaultKind::Freeze
                && let Some(j) = first(event_kind::PEER_JOINED, e.monotonic_ns)
            {
                entry["recovered"] = event_json(j);
            }
        }
        entry["misses"] = json!(misses_in(codes, e.step, recovered_step.unwrap_or(codes.len() as u64)));
        out.push(entry);
    }
    let totals = json!({
        "injected": injected, "detected": detected, "recovered": recovered,
        "kill_detection_after_kill_ms": stats_ms(&after_kill),
        "kill_detection_after_reap_ms": stats_ms(&after_reap),
        "kill_detection_since_last_answer_ms": stats_ms(&since_answer),
        "freeze_detection_after_injection_ms": stats_ms(&freeze_latency),
    });
    (out, totals)
}
