//! Latency benchmark, in one run:
//!
//! 1. a bare iceoryx2 ping-pong between two processes with the wire contract's payloads
//!    (`SensorSample` out, `ActuatorSample` back, same services and QoS), paced at 1 kHz like
//!    the loop, the pong spinning (busy-poll) or blocking on the event service;
//! 2. the testbench's sensor-to-actuator round trip: plant-rt and controller-rt with the
//!    config's controller, in real-time mode, busy-poll and event;
//! 3. with `--rt`, the machine's own floor (`cyclictest`, 30 s, if installed: Debian `rt-tests`),
//!    then a 60 s busy-poll run with SCHED_FIFO: misses and wake-up error.
//!
//! `cargo bench --bench latency -- [--seconds N] [--repeat N] [--config FILE]
//! [--realtime 'KEY = VALUE']... [--wait busy-poll|event] [--rt | --rt-only]` (default config: `configs/default.toml`, the
//! QRC B controller with its PFI filter; 10 s, 3 repetitions; `--realtime` adds a line to the
//! loop's `[realtime]` section); prints a table and writes `target/latency.json`.

use hil_runtime::WaitStrategy;
use hil_runtime::stats::LatencySummary;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use testbench::latency::{floor, ping_pong, report};

/// The bare ping-pong at 1 kHz with the default deadline and spin margin (half the period,
/// 150 us), SCHED_OTHER, unpinned: `testbench latency`'s own measurement.
fn ping(seconds: f64, event: bool) -> anyhow::Result<ping_pong::PingPong> {
    let spec = ping_pong::PingPongSpec {
        instance: format!("bench_pp_{}_{}", std::process::id(), event as u8),
        period_ns: 1_000_000,
        deadline_ns: 500_000,
        spin_margin_ns: 150_000,
        seconds,
        wait: if event {
            WaitStrategy::Event
        } else {
            WaitStrategy::BusyPoll
        },
        fifo_priority: None,
        cpus: (None, None),
    };
    ping_pong::measure(Path::new(env!("CARGO_BIN_EXE_testbench")), &spec)
}

fn loop_run(
    config: &Path,
    realtime_extra: &[String],
    seconds: f64,
    wait: &str,
    rt: bool,
    dir: &Path,
) -> anyhow::Result<Value> {
    let instance = format!("bench_loop_{}_{wait}_{}", std::process::id(), rt as u8);
    // The resolved config (bases merged, `*_file` paths relative to `config`'s folder).
    let text = config_file::resolved_text(config)?;
    let mut out = String::new();
    // Absolute: the processes run in the copy's folder.
    let base = std::fs::canonicalize(config)?
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    for line in text.lines() {
        let t = line.trim_start();
        // The copy lives elsewhere: files it names (rule bases) are made absolute.
        let file_value = t
            .split_once('=')
            .filter(|(k, _)| k.trim_end().ends_with("_file"))
            .and_then(|(k, v)| Some((k.trim_end(), v.trim().strip_prefix('"')?.split('"').next()?)));
        if t.starts_with("duration_s") {
            out.push_str(&format!("duration_s = {seconds}\n"));
        } else if t.starts_with("[realtime]") {
            out.push_str("[realtime]\n");
            for extra in realtime_extra {
                out.push_str(extra);
                out.push('\n');
            }
        } else if let Some((key, rel)) = file_value {
            out.push_str(&format!("{key} = {:?}\n", base.join(rel).display().to_string()));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if !realtime_extra.is_empty() && !text.lines().any(|l| l.trim_start().starts_with("[realtime]")) {
        out.push_str("[realtime]\n");
        for extra in realtime_extra {
            out.push_str(extra);
            out.push('\n');
        }
    }
    std::fs::create_dir_all(dir)?;
    let cfg = dir.join("config.toml");
    std::fs::write(&cfg, out)?;
    let mut args = vec![
        "--instance".to_string(),
        instance.clone(),
        "--config".into(),
        cfg.display().to_string(),
        "--out".into(),
        dir.display().to_string(),
        "--mode".into(),
        "realtime".into(),
        "--wait".into(),
        wait.into(),
    ];
    if rt {
        args.push("--rt".into());
    }
    // With --rt the two spinning SCHED_FIFO processes get a CPU each (as `testbench run --rt`).
    let pin = |cpu: &str| {
        if rt {
            vec!["--cpu".to_string(), cpu.to_string()]
        } else {
            Vec::new()
        }
    };
    let mut controller = Command::new(env!("CARGO_BIN_EXE_controller-rt"))
        .args(&args)
        .args(pin("0"))
        .stdout(Stdio::null())
        .spawn()?;
    let st = Command::new(env!("CARGO_BIN_EXE_plant-rt"))
        .args(&args)
        .args(pin("1"))
        .stdout(Stdio::null())
        .status()?;
    controller.wait()?;
    let _ = wire_contract::instance::remove_leftovers(&instance);
    anyhow::ensure!(st.success(), "plant-rt failed: {st}");
    Ok(serde_json::from_str(&std::fs::read_to_string(dir.join("plant.json"))?)?)
}

/// The machine's floor for `seconds` on CPU 1 at SCHED_FIFO 80 with a 1 ms interval:
/// `testbench latency`'s measurement (cyclictest if installed); `None` if cyclictest is
/// missing, as before (the bench reports the machine's floor only from cyclictest).
fn cyclictest_floor(seconds: u64) -> Option<LatencySummary> {
    let spec = floor::FloorSpec {
        period_ns: 1_000_000,
        seconds: seconds as f64,
        fifo_priority: Some(80),
        cpu: Some(1),
        controller_cpu: None,
        deadline_ns: 500_000,
    };
    match floor::measure(&spec).ok()? {
        floor::Floor {
            method: floor::FloorMethod::Cyclictest { .. },
            latency,
            ..
        } => Some(latency),
        _ => None,
    }
}

/// Time the hypervisor ran something else while each vCPU wanted to run (`steal` of
/// `/proc/stat`, in clock ticks of `sysconf(_SC_CLK_TCK)`), ms per CPU; empty if unreadable.
fn steal_ms() -> Vec<f64> {
    // SAFETY: sysconf reads a constant of the C library; no pointers.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    let text = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    text.lines()
        .filter(|l| l.starts_with("cpu") && l.as_bytes().get(3).is_some_and(u8::is_ascii_digit))
        .filter_map(|l| l.split_whitespace().nth(8)?.parse::<f64>().ok())
        .map(|ticks| ticks * 1e3 / hz)
        .collect()
}

fn steal_since(before: &[f64]) -> Vec<f64> {
    steal_ms().iter().zip(before).map(|(a, b)| a - b).collect()
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seconds: f64 = arg("--seconds").map_or(Ok(10.0), |s| s.parse())?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = arg("--config").map_or_else(|| root.join("configs/default.toml"), PathBuf::from);
    let rt = args.iter().any(|a| a == "--rt" || a == "--rt-only");
    let work = root.join("target/latency-bench");
    let _ = std::fs::remove_dir_all(&work);

    let repeat: usize = arg("--repeat").map_or(Ok(3), |s| s.parse())?;
    anyhow::ensure!(repeat >= 1, "--repeat: expected a whole number >= 1");
    // Extra `[realtime]` lines for the loop's config (`--realtime 'key = value'`, repeatable).
    let realtime_extra: Vec<String> = args
        .windows(2)
        .filter(|w| w[0] == "--realtime")
        .map(|w| w[1].clone())
        .collect();

    let mut results = serde_json::Map::new();
    let only_wait = arg("--wait");
    let modes: Vec<(&str, &str)> = if args.iter().any(|a| a == "--rt-only") {
        Vec::new()
    } else {
        [("busy-poll", "busy-poll"), ("event", "event")]
            .into_iter()
            .filter(|(mode, _)| only_wait.as_deref().is_none_or(|w| w == *mode))
            .collect()
    };
    anyhow::ensure!(
        !modes.is_empty() || args.iter().any(|a| a == "--rt-only"),
        "--wait: expected busy-poll or event"
    );
    println!(
        "latency, {seconds} s at 1 kHz each, {repeat} repetitions of (bare ping-pong, testbench) per wait mode, controller from {}{}",
        config.display(),
        if realtime_extra.is_empty() {
            String::new()
        } else {
            format!(", [realtime] + {realtime_extra:?}")
        }
    );
    println!(
        "| wait | rep | bare ping-pong p50 / p99 (us) | testbench round trip p50 / p99 (us) | ratio p50 / p99 | late / missing, bare | late / missing, testbench |"
    );
    println!("|---|---|---|---|---|---|---|");
    for &(mode, wait) in &modes {
        // Bare and testbench alternate: this VM drifts between fast and slow states over
        // minutes, so each ratio compares neighbours in time; the median ratio is reported.
        let mut reps = Vec::new();
        let (mut r50, mut r99) = (Vec::new(), Vec::new());
        for rep in 1..=repeat {
            let ping_pong::PingPong {
                round_trip: bare,
                late,
                missing,
            } = ping(seconds, mode == "event")?;
            let plant = loop_run(
                &config,
                &realtime_extra,
                seconds,
                wait,
                false,
                &work.join(format!("{mode}-{rep}")),
            )?;
            let rtt: LatencySummary = serde_json::from_value(plant["timing"]["round_trip"].clone())?;
            let ratio50 = rtt.p50_ns as f64 / bare.p50_ns.max(1) as f64;
            let ratio99 = rtt.p99_ns as f64 / bare.p99_ns.max(1) as f64;
            println!(
                "| {mode} | {rep} | {} / {} | {} / {} | {ratio50:.2} / {ratio99:.2} | {late} / {missing} | {} / {} |",
                us(bare.p50_ns),
                us(bare.p99_ns),
                us(rtt.p50_ns),
                us(rtt.p99_ns),
                plant["misses"]["late"],
                plant["misses"]["missing"]
            );
            r50.push(ratio50);
            r99.push(ratio99);
            reps.push(
                json!({"bare_ping_pong": bare, "bare_late": late, "bare_missing": missing, "testbench_round_trip": rtt, "misses": plant["misses"],
                   "wakeup_error": plant["timing"]["wakeup_error"], "scheduling": plant["timing"]["scheduling"],
                   "ratio_p50": ratio50, "ratio_p99": ratio99}),
            );
        }
        let (m50, m99) = (report::median(&r50), report::median(&r99));
        println!("| {mode} | median of {repeat} | | | {m50:.2} / {m99:.2} | | |");
        results.insert(
            mode.into(),
            json!({"repetitions": reps, "median_ratio_p50": m50, "median_ratio_p99": m99}),
        );
    }
    if rt {
        // The machine's own floor in the same run: cyclictest (Debian rt-tests) on the
        // plant's CPU at the plant's priority, nothing else running.
        let steal0 = steal_ms();
        let floor = cyclictest_floor(30);
        let floor_steal = steal_since(&steal0);
        match floor {
            Some(c) => {
                println!(
                    "cyclictest 30 s, SCHED_FIFO 80, CPU 1, 1 ms interval (the machine alone): p50 {} p99 {} p99.9 {} max {} us (n = {})",
                    us(c.p50_ns),
                    us(c.p99_ns),
                    us(c.p999_ns),
                    us(c.max_ns),
                    c.count
                );
                results.insert("cyclictest_30s".into(), json!(c));
            }
            None => println!("cyclictest not found (Debian package rt-tests): no machine floor measured"),
        }
        let steal0 = steal_ms();
        let plant = loop_run(&config, &realtime_extra, 60.0, "busy-poll", true, &work.join("rt60"))?;
        let rt_steal = steal_since(&steal0);
        println!(
            "hypervisor steal time per CPU (/proc/stat), ms: during cyclictest {floor_steal:?}, during the --rt run {rt_steal:?}"
        );
        let w: LatencySummary = serde_json::from_value(plant["timing"]["wakeup_error"].clone())?;
        let rtt: LatencySummary = serde_json::from_value(plant["timing"]["round_trip"].clone())?;
        println!(
            "--rt 60 s busy-poll: {} misses, scheduling {}, wake-up error p99 {} p99.9 {} max {} us, round trip p50 {} p99 {} p99.9 {} us",
            plant["misses"]["total"],
            plant["timing"]["scheduling"]["policy"],
            us(w.p99_ns),
            us(w.p999_ns),
            us(w.max_ns),
            us(rtt.p50_ns),
            us(rtt.p99_ns),
            us(rtt.p999_ns)
        );
        results.insert(
            "rt_60s".into(),
            json!({"misses": plant["misses"], "wakeup_error": w, "round_trip": rtt, "scheduling": plant["timing"]["scheduling"],
                   "steal_ms_per_cpu": rt_steal, "cyclictest_steal_ms_per_cpu": floor_steal}),
        );
    }
    std::fs::write(
        root.join("target/latency.json"),
        serde_json::to_string_pretty(&Value::Object(results))?,
    )?;
    Ok(())
}
