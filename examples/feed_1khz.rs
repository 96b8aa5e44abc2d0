//! Benchmark of the monitor process: feeds it a run at 1 kHz on every stream and reports its
//! CPU use (getrusage of the monitor, from its `--report`), the file size per minute and the
//! drops.
//!
//! The feeder plays plant and controller in one process, paced on absolute CLOCK_MONOTONIC
//! ticks: it steps the in-process rig and the config's controller (QRC by default, so the
//! telemetry carries real rule firing strengths), and publishes per step what plant-rt and
//! controller-rt publish: sensor, ground truth, actuator, telemetry and timing samples, plus
//! events. The monitor is the real binary, started as a child process.
//!
//!     cargo build --release -p testbench --bin monitor
//!     cargo run --release --example feed_1khz -- [CONFIG] [SECONDS]
//!
//! Default: configs/scenario1_qrc_b_pfi.toml (27 rules), 60 s.

use controller_rt::Controller;
use hil_runtime::plant_loop::config::PlantProcessConfig;
use iceoryx2::prelude::PortFactory as _;
use plant_rt::SimulatedRig;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use wire_contract::ports::{self, NODE_PLANT};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, ControllerTelemetry, Event, EventKind, GroundTruth, MAX_RULES,
    SENSOR_FLAG_END_OF_RUN, SensorSample, StepTiming, Stream, answer,
};

fn sleep_until_ns(t: u64) {
    let ts = libc::timespec {
        tv_sec: (t / 1_000_000_000) as libc::time_t,
        tv_nsec: (t % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: a valid timespec; an interrupted sleep just returns early.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut());
    }
}

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("configs/scenario1_qrc_b_pfi.toml"));
    let seconds: f64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(60.0);
    let plant_cfg = PlantProcessConfig::load(&config).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut controller: Controller =
        hil_runtime::controller_loop::config::ControllerProcessConfig::load(&config)?.controller()?;
    let run = &plant_cfg.run;
    let mut run_section = run.clone();
    run_section.duration_s = seconds;
    let mut rig = SimulatedRig::new(
        &run_section,
        plant_cfg
            .plant
            .benchmark()
            .ok_or_else(|| anyhow::anyhow!("this example feeds the benchmark plant, not an FMU"))?,
        plant_cfg.scenario,
        &plant_cfg.noise,
        plant_cfg.metrics,
    )
    .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    let period_ns = (run.controller_period_s * 1e9).round() as u64;

    let instance = format!("bench_{}", std::process::id());
    let exe = std::env::current_exe()?;
    let monitor_exe = exe
        .parent()
        .and_then(|p| p.parent())
        .map(|p| p.join("monitor"))
        .ok_or_else(|| anyhow::anyhow!("no target dir"))?;
    anyhow::ensure!(
        monitor_exe.exists(),
        "{} not built: cargo build --release -p testbench --bin monitor",
        monitor_exe.display()
    );
    let dir = std::env::temp_dir().join(format!("monitor-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let rrd = dir.join("bench.rrd");
    let report = dir.join("monitor.json");

    let node = ports::create_node(&instance, NODE_PLANT)?;
    let s_sensor = ports::open_stream::<SensorSample>(&node, &instance, Stream::Sensor)?;
    let s_truth = ports::open_stream::<GroundTruth>(&node, &instance, Stream::GroundTruth)?;
    let s_act = ports::open_stream::<ActuatorSample>(&node, &instance, Stream::Actuator)?;
    let s_tel = ports::open_stream::<ControllerTelemetry>(&node, &instance, Stream::Telemetry)?;
    let s_timing = ports::open_stream::<StepTiming>(&node, &instance, Stream::Timing)?;
    let s_events = ports::open_stream::<Event>(&node, &instance, Stream::Events)?;
    let p_sensor = ports::publisher(&s_sensor, &instance, Stream::Sensor)?;
    let p_truth = ports::publisher(&s_truth, &instance, Stream::GroundTruth)?;
    let p_act = ports::publisher(&s_act, &instance, Stream::Actuator)?;
    let p_tel = ports::publisher(&s_tel, &instance, Stream::Telemetry)?;
    let p_timing = ports::publisher(&s_timing, &instance, Stream::Timing)?;
    let p_events = ports::publisher(&s_events, &instance, Stream::Events)?;

    let mut child = Command::new(&monitor_exe)
        .args(["--instance", &instance])
        .arg("--out")
        .arg(&rrd)
        .arg("--config")
        .arg(&config)
        .arg("--report")
        .arg(&report)
        .spawn()?;
    let wait_start = Instant::now();
    while s_truth.dynamic_config().number_of_subscribers() < 1 {
        anyhow::ensure!(
            wait_start.elapsed() < Duration::from_secs(30),
            "the monitor did not subscribe"
        );
        std::thread::sleep(Duration::from_millis(1));
    }

    let steps = rig.total_samples();
    println!(
        "feeding {} steps at {:.0} Hz on every stream of instance {instance} ({} rules) from {}",
        steps,
        1.0 / run.controller_period_s,
        controller.rule_names().len(),
        config.display()
    );
    let t0 = monitor::clock::monotonic_ns() + 10 * period_ns;
    let started = Instant::now();
    p_events.send_copy(Event::new(EventKind::RunStarted, 0, t0, 0.0, "feeder started the run"))?;
    let mut late_ticks = 0u64;
    let mut n = 0u64;
    loop {
        let tick = t0 + n * period_ns;
        sleep_until_ns(tick);
        let woke = monitor::clock::monotonic_ns();
        if woke > tick + period_ns / 2 {
            late_ticks += 1;
        }
        let reading = rig.reading();
        let truth = rig.true_state();
        let end = rig.finished();
        let published = monitor::clock::monotonic_ns();
        p_sensor.send_copy(SensorSample {
            contract_version: CONTRACT_VERSION,
            flags: if end { SENSOR_FLAG_END_OF_RUN } else { 0 },
            sequence: reading.step,
            sim_time_s: reading.time_s,
            published_monotonic_ns: published,
            y_measured_m: reading.y_m,
            state_measured: reading.state_measured,
            reference_m: reading.reference_m,
        })?;
        p_truth.send_copy(GroundTruth {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            sequence: truth.step,
            sim_time_s: truth.time_s,
            state: truth.state,
            spring_length_m: truth.spring_length_m,
            u_held_n: truth.u_held_n,
            u_applied_n: truth.u_applied_n,
        })?;
        if end {
            p_events.send_copy(Event::new(
                EventKind::RunEnded,
                n,
                published,
                0.0,
                "feeder ended the run",
            ))?;
            break;
        }
        let received = monitor::clock::monotonic_ns();
        let u = controller.step(&reading);
        let sent = monitor::clock::monotonic_ns();
        p_act.send_copy(ActuatorSample {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            answers_sequence: reading.step,
            u_command_n: u,
            sensor_published_monotonic_ns: published,
            received_monotonic_ns: received,
            published_monotonic_ns: sent,
        })?;
        let intro = controller.introspection();
        let mut firing = [0.0; MAX_RULES];
        let rules = intro.rule_firing.len().min(MAX_RULES);
        firing[..rules].copy_from_slice(&intro.rule_firing[..rules]);
        p_tel.send_copy(ControllerTelemetry {
            contract_version: CONTRACT_VERSION,
            rule_count: rules as u32,
            sequence: reading.step,
            estimate: intro.estimate.unwrap_or([f64::NAN; 4]),
            q_l: intro.q_l.unwrap_or(f64::NAN),
            execution_ns: sent - received,
            rule_firing: firing,
        })?;
        p_timing.send_copy(StepTiming {
            contract_version: CONTRACT_VERSION,
            answer: answer::ON_TIME,
            sequence: reading.step,
            tick_monotonic_ns: tick,
            wakeup_error_ns: woke as i64 - tick as i64,
            round_trip_ns: sent - published,
            controller_execution_ns: sent - received,
            misses_total: 0,
        })?;
        rig.advance(u);
        n += 1;
    }
    let fed = started.elapsed();
    let status = child.wait()?;
    anyhow::ensure!(status.success(), "monitor exited with {status}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report)?)?;
    let cpu_s = r["cpu_s"].as_f64().unwrap_or(f64::NAN);
    let elapsed_s = r["elapsed_s"].as_f64().unwrap_or(f64::NAN);
    let bytes = r["file_bytes"].as_f64().unwrap_or(f64::NAN);
    let minutes = seconds / 60.0;
    println!(
        "fed {} steps in {:.1} s ({late_ticks} ticks more than half a period late)",
        n + 1,
        fed.as_secs_f64()
    );
    println!(
        "monitor: cpu {cpu_s:.2} s over {elapsed_s:.1} s = {:.1} % of one core ({:.1} % over the fed run); \
         file {:.1} MB = {:.1} MB per minute; dropped {}; largest backlog {}",
        100.0 * cpu_s / elapsed_s,
        100.0 * cpu_s / fed.as_secs_f64(),
        bytes / 1e6,
        bytes / 1e6 / minutes,
        r["dropped"]["total"],
        r["max_backlog"]
    );
    println!("recording: {}", rrd.display());
    drop((p_sensor, p_truth, p_act, p_tel, p_timing, p_events));
    drop((s_sensor, s_truth, s_act, s_tel, s_timing, s_events));
    drop(node);
    let _ = wire_contract::instance::remove_leftovers(&instance);
    Ok(())
}
