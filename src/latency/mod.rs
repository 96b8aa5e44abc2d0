//! `testbench latency`: is this host, this controller, this configuration good enough for a
//! loop at this rate? In one run, interleaved in rounds so that a host that drifts between
//! fast and slow states affects every part alike: the host's floor ([`floor`]: cyclictest or
//! the same measurement of the project's own), the bare iceoryx2 ping-pong ([`ping_pong`])
//! and the full loop (plant-rt and controller-rt, or an external controller, the monitor off,
//! on, or both in turn). The loop is judged as ratios to the floors measured beside it
//! ([`report`]), and, with `--check`, against thresholds ([`check`]). docs/latency.md.

pub mod check;
pub mod floor;
pub mod ping_pong;
pub mod report;

use anyhow::Context;
use hil_runtime::run_config::RunConfig;
use hil_runtime::run_summary::{Misses, Scheduling};
use hil_runtime::stats::LatencySummary;
use hil_runtime::{RealtimeConfig, WaitStrategy};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Who answers the loop's sensor samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerChoice {
    /// controller-rt with the config's controller.
    Internal,
    /// An external controller (node `controller`) joins the instance given by --instance.
    External,
}

/// Whether the loop runs with the monitor recording it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MonitorChoice {
    /// No monitor.
    Off,
    /// The monitor records every loop segment.
    On,
    /// Each round runs the loop twice, without and with the monitor.
    Both,
}

/// `testbench latency`.
#[derive(Debug, Clone, clap::Args)]
pub struct LatencyArgs {
    /// Run config whose controller, plant and [realtime] section are measured (default:
    /// configs/default.toml).
    pub config: Option<PathBuf>,
    /// Length of each measurement (floor, ping-pong, loop), s, split over the rounds.
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Loop rate, Hz (default: 1 / run.controller_period_s of the config). The plant step
    /// becomes the period when the config's is longer; the period must be a whole number of
    /// plant steps.
    #[arg(long)]
    pub rate: Option<f64>,
    /// SCHED_FIFO (at realtime.rt_priority) and mlockall for the loop, the floor and the
    /// ping-pong alike, plant and ping on one CPU, controller and pong on another.
    #[arg(long)]
    pub rt: bool,
    /// Override [realtime].wait: busy-poll or event.
    #[arg(long, value_enum)]
    pub wait: Option<WaitStrategy>,
    /// controller-rt (internal) or an external controller on --instance.
    #[arg(long, value_enum, default_value = "internal")]
    pub controller: ControllerChoice,
    /// The monitor during the loop: off, on, or both (each round runs the loop twice).
    #[arg(long, value_enum, default_value = "off")]
    pub monitor: MonitorChoice,
    /// Rounds of (floor, ping-pong, loop); each judged on its own, the ratios' median reported.
    #[arg(long, default_value_t = 3)]
    pub rounds: u32,
    /// Hold the run against the thresholds of FILE (TOML; docs/latency.md) and exit with
    /// status 3 when one fails.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
    /// Output folder: latency.json, latency.svg, and each loop segment's run folder
    /// (default: runs/latency_<pid>_<unix seconds>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instance name of the loop (needed with --controller external: the controller joins
    /// it); default: a fresh one per segment.
    #[arg(long)]
    pub instance: Option<String>,
}

/// The loop's rate, deadline and scheduling, resolved from the config and the options.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setup {
    /// The config measured.
    pub config_file: String,
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// Period, s.
    pub period_s: f64,
    /// Plant integration step, s.
    pub plant_step_s: f64,
    /// Answer deadline after each tick, s.
    pub deadline_s: f64,
    /// The plant's spin margin, s.
    pub spin_margin_s: f64,
    /// How plant and controller wait.
    pub wait: WaitStrategy,
    /// SCHED_FIFO priority asked for; `None`: SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// CPUs of the plant side and the controller side.
    pub cpus: (Option<usize>, Option<usize>),
    /// Length of each segment, s.
    pub segment_s: f64,
    /// Rounds.
    pub rounds: u32,
    /// Who answers.
    pub controller: ControllerChoice,
    /// The monitor.
    pub monitor: MonitorChoice,
    /// What was changed in the config, one line each.
    pub notes: Vec<String>,
    /// The kernel's real-time throttling: SCHED_FIFO tasks may run `runtime` of every
    /// `period` us (`/proc/sys/kernel/sched_rt_{runtime,period}_us`; runtime -1: never
    /// throttled); `None` where unreadable.
    pub rt_throttling_us: Option<(i64, i64)>,
}

/// `/proc/sys/kernel/sched_rt_runtime_us` and `sched_rt_period_us`.
fn rt_throttling_us() -> Option<(i64, i64)> {
    let read = |name: &str| -> Option<i64> {
        std::fs::read_to_string(format!("/proc/sys/kernel/{name}"))
            .ok()?
            .trim()
            .parse()
            .ok()
    };
    Some((read("sched_rt_runtime_us")?, read("sched_rt_period_us")?))
}

/// What one loop segment measured, read back from its summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopSegment {
    /// With the monitor recording.
    #[serde(default)]
    pub monitor: bool,
    /// Every process ended well.
    pub ok: bool,
    /// How the plant ended.
    pub ended: String,
    /// Deadline misses.
    pub misses: Misses,
    /// The loop's timing.
    pub timing: LoopTiming,
    /// Its run folder.
    #[serde(default)]
    pub dir: String,
}

/// The part of summary.json's `timing` the latency report reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopTiming {
    /// plant-rt's scheduling.
    pub plant_scheduling: Option<Scheduling>,
    /// controller-rt's scheduling.
    pub controller_scheduling: Option<Scheduling>,
    /// The plant's wake-up minus its tick.
    pub wakeup_error: Option<LatencySummary>,
    /// Sensor sample published to the plant's receipt of the answer.
    pub round_trip: LatencySummary,
}

/// One round: the floor, the ping-pong and the loop (once or twice) next to each other.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    /// The host's floor.
    pub floor: floor::Floor,
    /// The bare ping-pong.
    pub ping_pong: ping_pong::PingPong,
    /// The loop segments (without, then with the monitor for `--monitor both`).
    pub loops: Vec<LoopSegment>,
}

/// Resolves rate, plant step, deadline and scheduling; one line naming the file, the field
/// or option and what was expected on error.
pub fn setup(args: &LatencyArgs, config_file: &Path, config: &RunConfig) -> anyhow::Result<Setup> {
    let file = config_file.display();
    anyhow::ensure!(
        args.duration.is_finite() && args.duration > 0.0,
        "--duration: expected a number of seconds > 0, got {}",
        args.duration
    );
    anyhow::ensure!(args.rounds >= 1, "--rounds: expected a whole number >= 1, got 0");
    let mut notes = Vec::new();
    let period_s = match args.rate {
        Some(r) => {
            anyhow::ensure!(r.is_finite() && r > 0.0, "--rate: expected a rate in Hz > 0, got {r}");
            1.0 / r
        }
        None => config.run.controller_period_s,
    };
    let mut plant_step_s = config.run.plant_step_s;
    if plant_step_s > period_s * (1.0 + 1e-9) {
        notes.push(format!(
            "run.plant_step_s = {} us (the config's {} us is longer than the period)",
            period_s * 1e6,
            plant_step_s * 1e6
        ));
        plant_step_s = period_s;
    }
    let steps = period_s / plant_step_s;
    anyhow::ensure!(
        (steps - steps.round()).abs() <= 1e-9 * steps.max(1.0),
        "{file}: run.plant_step_s: the period {:.3} us (--rate {:.6} Hz) is not a whole number of plant steps of {} us: \
         expected a rate whose period the plant step divides",
        period_s * 1e6,
        1.0 / period_s,
        plant_step_s * 1e6
    );
    let mut realtime: RealtimeConfig = config.realtime.clone();
    if let Some(w) = args.wait {
        realtime.wait = w;
    }
    realtime.validate(period_s).map_err(|e| {
        anyhow::anyhow!(
            "{file}: {}: {} (at the period {} us of --rate)",
            e.field,
            e.message,
            period_s * 1e6
        )
    })?;
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pinned = (realtime.plant_cpu, realtime.controller_cpu);
    let cpus = if pinned != (None, None) {
        pinned
    } else if args.rt && cpus >= 2 {
        (Some(1), Some(0))
    } else {
        (None, None)
    };
    let rounds = match args.controller {
        ControllerChoice::External if args.rounds > 1 => {
            notes.push("one round: an external controller serves one instance".into());
            1
        }
        _ => args.rounds,
    };
    anyhow::ensure!(
        args.controller == ControllerChoice::Internal || args.instance.is_some(),
        "--controller external: expected --instance NAME, the instance the external controller joins"
    );
    Ok(Setup {
        config_file: file.to_string(),
        rate_hz: 1.0 / period_s,
        period_s,
        plant_step_s,
        deadline_s: realtime.deadline_s(period_s),
        spin_margin_s: realtime.spin_margin_s(period_s),
        wait: realtime.wait,
        fifo_priority: args.rt.then_some(realtime.rt_priority),
        cpus,
        segment_s: args.duration / f64::from(rounds),
        rounds,
        controller: args.controller,
        monitor: args.monitor,
        notes,
        rt_throttling_us: rt_throttling_us(),
    })
}

fn ns(s: f64) -> u64 {
    (s * 1e9).round().max(1.0) as u64
}

/// The loop's config: the measured one with the rate, the plant step, the segment's length
/// and the mode set.
fn loop_config_text(config_file: &Path, s: &Setup) -> anyhow::Result<String> {
    let abs = std::fs::canonicalize(config_file).with_context(|| format!("{}", config_file.display()))?;
    Ok(format!(
        "# testbench latency: {} at {} Hz, {} s per segment\nextends = [{:?}]\n\n[run]\nduration_s = {:?}\n\
         controller_period_s = {:?}\nplant_step_s = {:?}\n\n[realtime]\nmode = \"realtime\"\nwait = \"{}\"\n",
        s.config_file,
        s.rate_hz,
        s.segment_s,
        abs.display().to_string(),
        s.segment_s,
        s.period_s,
        s.plant_step_s,
        s.wait.name()
    ))
}

fn run_loop(
    s: &Setup,
    args: &LatencyArgs,
    cfg: &Path,
    dir: &Path,
    instance: String,
    monitor: bool,
) -> anyhow::Result<LoopSegment> {
    let opts = hil_runtime::launcher::RunOptions {
        config: cfg.to_path_buf(),
        mode: Some(hil_runtime::LoopMode::Realtime),
        wait: Some(s.wait),
        out: Some(dir.to_path_buf()),
        rt: args.rt,
        instance: Some(instance),
        no_controller: s.controller == ControllerChoice::External,
        no_plant: false,
        no_monitor: !monitor,
        faults: Vec::new(),
        restart: Vec::new(),
        no_timeseries: true,
        quiet: true,
    };
    hil_runtime::launcher::run(&opts)?;
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}", path.display()))?;
    let mut seg: LoopSegment =
        serde_json::from_str(&text).with_context(|| format!("{}: not a run summary", path.display()))?;
    seg.monitor = monitor;
    seg.dir = dir.display().to_string();
    Ok(seg)
}

/// Runs `testbench latency`; the exit status: 0, or 3 when a check failed.
pub fn latency(args: &LatencyArgs) -> anyhow::Result<u8> {
    let config_file = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from("configs/default.toml"));
    let config = RunConfig::load(&config_file)?;
    let check = args.check.as_deref().map(check::Check::load).transpose()?;
    let s = setup(args, &config_file, &config)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from("runs").join(format!("latency_{}_{secs}", std::process::id()))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let cfg = out.join("loop.toml");
    std::fs::write(&cfg, loop_config_text(&config_file, &s)?).with_context(|| format!("{}", cfg.display()))?;
    RunConfig::load(&cfg)?;
    report::print_setup(&s);
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if let Some(w) = hil_runtime::os::load_warning(args.rt, cpus) {
        eprintln!("{w}");
    }
    let pong_exe = std::env::current_exe()?;
    let floor_spec = floor::FloorSpec {
        period_ns: ns(s.period_s),
        seconds: s.segment_s,
        fifo_priority: s.fifo_priority,
        cpu: s.cpus.0,
        controller_cpu: s.cpus.1,
        deadline_ns: ns(s.deadline_s),
    };
    let tag = format!("lat{}", std::process::id());
    let mut rounds = Vec::new();
    let monitors: &[bool] = match s.monitor {
        MonitorChoice::Off => &[false],
        MonitorChoice::On => &[true],
        MonitorChoice::Both => &[false, true],
    };
    // A segment that fails (a process that did not start, a run that broke off) ends the
    // measurement, but the rounds measured before it are still reported and written.
    let mut failure = None;
    for r in 1..=s.rounds {
        let round = || -> anyhow::Result<Round> {
            let floor = floor::measure(&floor_spec)?;
            report::print_progress(r, &s, "floor", &floor.latency);
            let pp = ping_pong::measure(
                &pong_exe,
                &ping_pong::PingPongSpec {
                    instance: format!("{tag}_pp{r}"),
                    period_ns: ns(s.period_s),
                    deadline_ns: ns(s.deadline_s),
                    spin_margin_ns: ns(s.spin_margin_s),
                    seconds: s.segment_s,
                    wait: s.wait,
                    fifo_priority: s.fifo_priority,
                    cpus: s.cpus,
                },
            )?;
            report::print_progress(r, &s, "bare ping-pong round trip", &pp.round_trip);
            let mut loops = Vec::new();
            for &monitor in monitors {
                let name = if monitor { "loop-monitor" } else { "loop" };
                let instance = args
                    .instance
                    .clone()
                    .unwrap_or_else(|| format!("{tag}_{name}{r}").replace('-', "_"));
                let seg = run_loop(
                    &s,
                    args,
                    &cfg,
                    &out.join(format!("round{r}")).join(name),
                    instance,
                    monitor,
                )?;
                report::print_progress(r, &s, &format!("{name} round trip"), &seg.timing.round_trip);
                loops.push(seg);
            }
            Ok(Round {
                floor,
                ping_pong: pp,
                loops,
            })
        };
        match round() {
            Ok(done) => rounds.push(done),
            Err(e) => {
                failure = Some(e.context(format!("round {r} of {}", s.rounds)));
                break;
            }
        }
    }
    if rounds.is_empty()
        && let Some(e) = failure
    {
        return Err(e);
    }
    let rep_rounds = rounds.len();
    let rep = report::Report::new(s, rounds, check.as_ref());
    rep.print();
    let json = out.join("latency.json");
    std::fs::write(&json, serde_json::to_string_pretty(&rep)?).with_context(|| format!("{}", json.display()))?;
    let svg = out.join("latency.svg");
    report::histogram_svg(&rep, &svg)?;
    println!("wrote {}, {}", json.display(), svg.display());
    if let Some(e) = failure {
        return Err(e.context(format!(
            "the measurement stopped; {} holds the {} complete round(s)",
            json.display(),
            rep_rounds
        )));
    }
    Ok(if rep.checks.iter().all(|c| c.ok) { 0 } else { 3 })
}
