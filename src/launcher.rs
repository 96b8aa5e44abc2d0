//! `testbench run`: one real-time run as child processes.
//!
//! Validates the whole config, makes a fresh instance name, starts the monitor (when its
//! binary sits next to this one), controller-rt and plant-rt as children, prints one progress
//! line per second from the plant's `timing` stream, stops everything on Ctrl-C or when the
//! scenario ends, writes the run folder (config copy, summary.json, the children's reports
//! and logs, the recording) and removes the instance's shared-memory leftovers.

use anyhow::{Context, anyhow};
use plant_rt::process::stats::LatencyRecorder;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use testbench::config::RunConfig;
use wire_contract::ports::{self, NODE_LAUNCHER};
use wire_contract::{LoopMode, StepTiming, Stream, WaitStrategy};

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
}

struct Proc {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
    /// We asked it to stop (its exit by signal is then no failure).
    stopped_by_us: bool,
}

impl Proc {
    fn poll(&mut self) -> bool {
        if self.status.is_none()
            && let Ok(Some(s)) = self.child.try_wait()
        {
            self.status = Some(s);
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
            Some(s) => s.success() || (self.stopped_by_us && s.code().is_none_or(|c| c == 130)),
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
    let log = std::fs::File::create(dir.join(format!("{name}.log"))).with_context(|| format!("creating {name}.log"))?;
    let child = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    Ok(Proc {
        name,
        child,
        status: None,
        stopped_by_us: false,
    })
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
    let stop = plant_rt::process::os::stop_flag()?;
    let config = RunConfig::load(&opts.config)?;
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
    // Leftovers of an earlier crash of the same instance name never prevent a start.
    let _ = wire_contract::instance::remove_leftovers(&instance);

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

    let mut monitor = None;
    let recording = dir.join("recording.rrd");
    if !opts.no_monitor {
        let exe = sibling("monitor")?;
        if exe.exists() {
            let args = vec![
                "--instance".to_string(),
                instance.clone(),
                "--config".into(),
                opts.config.display().to_string(),
                "--out".into(),
                recording.display().to_string(),
            ];
            monitor = Some(spawn("monitor", &exe, &args, &dir)?);
        } else {
            println!("monitor: not found at {}; running without a recording", exe.display());
        }
    }
    let mut controller = None;
    if opts.no_controller {
        println!(
            "waiting up to {} s for an external controller: a node named `controller` publishing on {instance}/actuator (docs/wire-contract.md)",
            rt_cfg.startup_timeout_s
        );
    } else {
        let mut args = common.clone();
        if auto_pin {
            args.extend(["--cpu".to_string(), "0".to_string()]);
        }
        controller = Some(spawn("controller-rt", &sibling("controller-rt")?, &args, &dir)?);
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
        plant = Some(spawn("plant-rt", &sibling("plant-rt")?, &args, &dir)?);
    }

    // Supervise.
    let total_steps = (config.run.duration_s / config.run.controller_period_s).round() as u64;
    let mut window = LatencyRecorder::new();
    let mut last_step: Option<u64> = None;
    let mut misses = 0u64;
    let mut next_line = Instant::now() + Duration::from_secs(1);
    let started = Instant::now();
    let mut interrupted = false;
    let mut plant_done_at: Option<Instant> = None;
    loop {
        while let Ok(Some(s)) = timing.receive() {
            let t = *s.payload();
            last_step = Some(t.sequence);
            misses = t.misses_total;
            if t.round_trip_ns > 0 {
                window.record(t.round_trip_ns);
            }
        }
        if Instant::now() >= next_line {
            next_line += Duration::from_secs(1);
            match last_step {
                Some(step) => println!(
                    "  t = {:>4.0} s  step {:>7} / {total_steps}  misses {misses}  round trip p99 {:.1} us",
                    started.elapsed().as_secs_f64(),
                    step + 1,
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
        let plant_ended = plant.as_mut().is_none_or(|p| p.poll());
        let controller_ended = controller.as_mut().is_none_or(|p| p.poll());
        if let Some(p) = plant.as_mut()
            && p.poll()
            && !p.ok()
            && plant_done_at.is_none()
        {
            println!("plant-rt failed ({}): stopping the others", p.describe());
        }
        if opts.no_plant {
            if controller_ended && !opts.no_controller {
                break;
            }
        } else if plant_ended {
            // The scenario ended (or the plant failed): the controller got the end-of-run
            // sample; give it a moment, then stop what is left.
            let at = *plant_done_at.get_or_insert_with(Instant::now);
            if controller_ended || at.elapsed() > Duration::from_secs(2) {
                if let Some(c) = controller.as_mut() {
                    stop_all(&mut [c], libc::SIGTERM, Duration::from_secs(2));
                }
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // The monitor records until the end: let it finish its file.
    if let Some(m) = monitor.as_mut() {
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until && !m.poll() {
            std::thread::sleep(Duration::from_millis(10));
        }
        stop_all(&mut [m], libc::SIGINT, Duration::from_secs(10));
    }
    drop(timing);
    drop(timing_service);
    drop(node);
    let leftovers = wire_contract::instance::remove_leftovers(&instance)?;

    // Report.
    let plant_report = read_json(&dir.join("plant.json"));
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
        "events": plant_report["events"],
        "recording": monitor.as_ref().map(|_| recording.display().to_string()),
        "plant_report": "plant.json",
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
