//! Plant and controller on two hosts joined by the Zenoh bridge: two network namespaces and
//! a veth pair made by each test (tests/support/netns.rs; the controller's host also has
//! its own /dev/shm, so the two iceoryx2 instances meet only over the link). The plant's
//! host runs `testbench run` with `[bridge] remote_controller = true` (the launcher starts
//! the plant's bridge); the controller's host runs `testbench bridge --side controller` and
//! an unchanged controller-rt. Real processes only.
//!
//! Skipped, with a line saying why, where namespaces cannot be made (not root); a failure
//! instead with `NETNS_REQUIRED` set, as .ci/run does.

#[path = "support/netns.rs"]
mod netns;
#[path = "support/processes.rs"]
mod processes;

use netns::{PLANT_ADDR, TwoHosts};
use processes::{config_variant, json, no_leftovers, scratch, wait};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use wire_contract::{answer, event_kind};

/// The two hosts, or `None` (and a line) where they cannot be made; with `NETNS_REQUIRED`
/// set (CI) that is a failure instead.
fn hosts(tag: &str) -> Option<TwoHosts> {
    match TwoHosts::new(tag) {
        Ok(h) => Some(h),
        Err(why) if std::env::var_os("NETNS_REQUIRED").is_some() => {
            panic!("NETNS_REQUIRED is set but two network namespaces cannot be made here: {why}")
        }
        Err(why) => {
            eprintln!("skipped: cannot make two network namespaces here: {why}");
            None
        }
    }
}

/// Children killed (SIGKILL) and reaped when the test ends, also when it fails: nothing of a
/// test outlives it inside a namespace that is being removed.
#[derive(Default)]
struct Kids(Vec<Child>);

impl Kids {
    fn add(&mut self, c: Child) -> usize {
        self.0.push(c);
        self.0.len() - 1
    }
}

impl Drop for Kids {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn exe(name: &str) -> PathBuf {
    match name {
        "testbench" => PathBuf::from(env!("CARGO_BIN_EXE_testbench")),
        "controller-rt" => PathBuf::from(env!("CARGO_BIN_EXE_controller-rt")),
        "bridge" => PathBuf::from(env!("CARGO_BIN_EXE_bridge")),
        other => panic!("no executable {other}"),
    }
}

const PORT: u16 = 7447;

/// `base` with `replace` applied and a `[bridge]` for a remote controller listening on the
/// plant's address.
fn cross_config(base: &str, dir: &Path, replace: &[(&str, &str)], realtime: &str) -> PathBuf {
    config_variant(
        base,
        dir,
        replace,
        &format!("{realtime}\n[bridge]\nremote_controller = true\nlisten = [\"tcp/{PLANT_ADDR}:{PORT}\"]\n"),
    )
}

/// `testbench run` on the plant's host.
fn plant_run(h: &TwoHosts, cfg: &Path, inst: &str, out: &Path) -> Child {
    plant_run_with(h, cfg, inst, out, &["--no-monitor"])
}

/// `testbench run` on the plant's host with extra options.
fn plant_run_with(h: &TwoHosts, cfg: &Path, inst: &str, out: &Path, extra: &[&str]) -> Child {
    h.plant
        .command(exe("testbench"))
        .arg("run")
        .arg(cfg)
        .args(["--instance", inst])
        .args(extra)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("testbench run")
}

/// The controller's end of the bridge on its host, logging into `log`.
fn controller_bridge(h: &TwoHosts, cfg: &Path, inst: &str, log: &Path, extra: &[&str]) -> Child {
    let f = std::fs::File::create(log).expect("bridge log");
    h.controller
        .command(exe("testbench"))
        .args(["bridge", "--side", "controller", "--instance", inst, "--config"])
        .arg(cfg)
        .args(["--connect", &format!("tcp/{PLANT_ADDR}:{PORT}")])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(f)
        .spawn()
        .expect("testbench bridge")
}

/// controller-rt on the controller's host.
fn controller(h: &TwoHosts, cfg: &Path, inst: &str, extra: &[&str]) -> Child {
    h.controller
        .command(exe("controller-rt"))
        .args(["--instance", inst, "--config"])
        .arg(cfg)
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .expect("controller-rt")
}

/// Waits for `testbench run` and returns its stdout and stderr, asserting success.
fn finished(kids: &mut Kids, i: usize, limit: Duration) -> String {
    let st = wait(&mut kids.0[i], "testbench run", limit);
    let mut out = String::new();
    if let Some(mut o) = kids.0[i].stdout.take() {
        let _ = std::io::Read::read_to_string(&mut o, &mut out);
    }
    if let Some(mut e) = kids.0[i].stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut out);
    }
    assert!(st.success(), "testbench run: {st}\n{out}");
    out
}

/// Stops a bridge by SIGTERM and checks that it ends well.
fn stop_bridge(kids: &mut Kids, i: usize) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(kids.0[i].id() as libc::pid_t, libc::SIGTERM) };
    let st = wait(&mut kids.0[i], "controller's bridge", Duration::from_secs(10));
    assert!(st.success(), "the controller's bridge ends well on SIGTERM: {st}");
}

#[test]
fn lockstep_across_hosts_equals_simulate_bit_for_bit() {
    let Some(h) = hosts("ls") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-lockstep");
    let inst = processes::instance("x", "lockstep");
    let cfg = cross_config(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 5.0")],
        // Event mode: nobody spins on this shared machine while it waits.
        "\n[realtime]\nwait = \"event\"\n",
    );
    processes::simulate(&cfg, &dir.join("sim"));
    let expected = std::fs::read(dir.join("sim/timeseries.csv")).expect("csv");
    let out = dir.join("run");
    let mut kids = Kids::default();
    let b = kids.add(controller_bridge(&h, &cfg, &inst, &dir.join("cbridge.log"), &[]));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(
        h.plant
            .command(exe("testbench"))
            .arg("run")
            .arg(&cfg)
            .args(["--instance", &inst, "--no-monitor", "--mode", "lockstep", "--out"])
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("testbench run"),
    );
    let log = finished(&mut kids, run, Duration::from_secs(120));
    assert!(log.contains("controller on another host"), "{log}");
    let st = wait(&mut kids.0[c], "controller-rt", Duration::from_secs(10));
    assert!(st.success(), "controller-rt ends with the run: {st}");
    stop_bridge(&mut kids, b);
    let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
    assert_eq!(got.iter().filter(|&&x| x == b'\n').count(), 5_001);
    assert!(got == expected, "lockstep across hosts differs from simulate");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["misses"]["total"], 0);
    assert_eq!(s["steps"], 5_000);
    assert_eq!(s["mode"], "lockstep");
    // The bridge timed every step, each with the controller's bridge's turnaround.
    let figures = check_bridge_timing(&s, 5_000, 5_000);
    assert!(
        log.contains("bridge timing: published 5000 (without turnaround 0), malformed attachments 0"),
        "{log}"
    );
    let cb = processes::read(&dir.join("cbridge.log"));
    assert!(cb.contains("turnarounds sent 5000"), "{cb}");
    eprintln!("plant host:\n{log}\ncontroller host:\n{cb}\nbridge timing: {figures}");
    no_leftovers(&inst);
    eprintln!("lockstep across hosts: {:?}", t0.elapsed());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A latency of the summary's `timing.bridge`, ns.
fn bridge_ns(s: &serde_json::Value, what: &str, stat: &str) -> u64 {
    s["timing"]["bridge"][what][stat]
        .as_u64()
        .unwrap_or_else(|| panic!("timing.bridge.{what}.{stat} in {}", s["timing"]))
}

/// The bridge's timing of a run is plausible: `samples` steps timed (`with_turnaround` of
/// them with the controller's bridge's turnaround), a network round trip above 0 and the
/// one-way estimate its half, and the bridge's own cost per step measured. Returns a line
/// with the figures.
fn check_bridge_timing(s: &serde_json::Value, samples: u64, with_turnaround: u64) -> String {
    let b = &s["timing"]["bridge"];
    assert_eq!(b["samples"], samples, "bridge timing samples: {b}");
    assert_eq!(b["turnaround_known"], with_turnaround, "{b}");
    assert_eq!(b["one_way"]["count"], samples);
    assert!(bridge_ns(s, "network_round_trip", "min_ns") > 0, "{b}");
    // One-way = round trip / 2, sample by sample: so are the quantiles (hdrhistogram keeps 3
    // digits, so 0.2 % either way).
    for stat in ["p50_ns", "p99_ns", "max_ns"] {
        let (one, rtt) = (bridge_ns(s, "one_way", stat), bridge_ns(s, "network_round_trip", stat));
        let half = rtt as f64 / 2.0;
        assert!(
            (one as f64 - half).abs() <= half * 0.002 + 1.0,
            "one-way {stat} {one} ns vs round trip {rtt} ns"
        );
    }
    assert_eq!(b["bridge_cost"]["count"], samples);
    assert!(bridge_ns(s, "bridge_cost", "min_ns") > 0);
    assert_eq!(b["remote_turnaround"]["count"], with_turnaround);
    // The CPU time in the bridge's work is at most its wall time.
    assert_eq!(b["bridge_cpu"]["count"], samples);
    assert!(
        bridge_ns(s, "bridge_cpu", "p50_ns") <= bridge_ns(s, "bridge_cost", "p50_ns"),
        "{b}"
    );
    assert_eq!(b["remote_bridge_cpu"]["count"], with_turnaround);
    // The network round trip is part of the plant's round trip (sensor published to answer
    // received), which also has both hosts' local hops and the controller: so are their
    // medians when both count the same steps (every step answered, none stale).
    let plant = &s["timing"]["round_trip"];
    if plant["count"] == samples {
        let plant_p50 = plant["p50_ns"].as_u64().expect("round trip p50");
        assert!(
            bridge_ns(s, "network_round_trip", "p50_ns") <= plant_p50,
            "network p50 above the plant's round trip p50 {plant_p50}: {b}"
        );
    }
    format!(
        "one-way p50 {:.1} us p99 {:.1} us; network round trip p50 {:.1} us; outbound queueing p50 {:.1} us, inbound {:.1} us; bridge cost p50 {:.1} us p99 {:.1} us (CPU p50 {:.1} us), controller's bridge p50 {:.1} us (CPU {:.1} us); controller host turnaround p50 {:.1} us",
        bridge_ns(s, "one_way", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "one_way", "p99_ns") as f64 / 1e3,
        bridge_ns(s, "network_round_trip", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "outbound_queueing", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "inbound_queueing", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "bridge_cost", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "bridge_cost", "p99_ns") as f64 / 1e3,
        bridge_ns(s, "bridge_cpu", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "remote_bridge_cost", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "remote_bridge_cpu", "p50_ns") as f64 / 1e3,
        bridge_ns(s, "remote_turnaround", "p50_ns") as f64 / 1e3,
    )
}

/// The `DEADLINE_MISS` and `RUN_STARTED` events of a run's summary, `(kind, step, monotonic_ns, value)`.
fn events(s: &serde_json::Value) -> Vec<(u64, u64, u64, f64)> {
    s["events"]["received"]
        .as_array()
        .expect("events")
        .iter()
        .map(|e| {
            (
                e["kind"].as_u64().unwrap_or(0),
                e["step"].as_u64().unwrap_or(0),
                e["monotonic_ns"].as_u64().unwrap_or(0),
                e["value"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

#[test]
fn a_realtime_run_at_1_khz_with_the_remote_controller_completes_and_reports_its_misses() {
    let Some(h) = hosts("rt") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-realtime");
    let inst = processes::instance("x", "realtime");
    // Event mode on both sides: nobody spins on this shared machine while it waits.
    let cfg = cross_config(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[
            ("duration_s = 10.0", "duration_s = 3.0"),
            ("wait = \"busy_poll\"", "wait = \"event\""),
        ],
        "",
    );
    let out = dir.join("run");
    let mut kids = Kids::default();
    let b = kids.add(controller_bridge(&h, &cfg, &inst, &dir.join("cbridge.log"), &[]));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    let log = finished(&mut kids, run, Duration::from_secs(60));
    let st = wait(&mut kids.0[c], "controller-rt", Duration::from_secs(10));
    stop_bridge(&mut kids, b);
    assert!(
        st.success(),
        "controller-rt ends with the run: {st}\nplant's host:\n{log}\ncontroller's bridge:\n{}",
        processes::read(&dir.join("cbridge.log"))
    );
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ended"], "completed", "{log}");
    assert_eq!(s["steps"], 3_000);
    assert_eq!(s["mode"], "realtime");
    let misses = s["misses"]["total"].as_u64().expect("misses counted");
    let rtt = &s["timing"]["round_trip"];
    let answered = rtt["count"].as_u64().expect("round trips counted");
    // Every step is either answered or a miss, and the misses are reported as events.
    let miss_events = events(&s)
        .iter()
        .filter(|e| e.0 == u64::from(event_kind::DEADLINE_MISS))
        .count() as u64;
    assert_eq!(miss_events, misses, "every miss is a DEADLINE_MISS event");
    // Every step has its round trip or is a miss without an answer (on this loaded machine
    // the round trip often exceeds the 1 ms period: those answers come after the next tick
    // and are stale, the step MISSING).
    let m = &s["misses"];
    let unanswered: u64 = ["missing", "wrong_sequence", "bad_version"]
        .iter()
        .map(|k| m[*k].as_u64().expect("count"))
        .sum();
    assert_eq!(answered + unanswered, 3_000, "{m}");
    // The bridge carried every sensor sample to the controller's host at 1 kHz, and the
    // controller's answers back.
    let cb = processes::read(&dir.join("cbridge.log"));
    let count = |what: &str| -> u64 {
        cb.split(what)
            .nth(1)
            .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).find(|t| !t.is_empty()))
            .and_then(|n| n.parse().ok())
            .unwrap_or(0)
    };
    assert!(count("sensor: out 0 in ") >= 3_001, "sensor samples carried: {cb}");
    assert!(count("actuator: out ") > 0, "answers carried: {cb}");
    // Every answer the plant saw came over the bridge and was timed (stale ones too).
    let timed = s["timing"]["bridge"]["samples"]
        .as_u64()
        .expect("bridge timing samples");
    assert!(
        (answered..=3_000).contains(&timed),
        "{timed} timed, {answered} answered"
    );
    let figures = check_bridge_timing(&s, timed, timed);
    eprintln!("1 kHz bridge timing: {figures}");
    eprintln!(
        "1 kHz across hosts: {misses} misses in 3000 steps; round trip p50 {} us, p99 {} us, p99.9 {} us; {:?}",
        rtt["p50_ns"].as_u64().unwrap_or(0) / 1000,
        rtt["p99_ns"].as_u64().unwrap_or(0) / 1000,
        rtt["p999_ns"].as_u64().unwrap_or(0) / 1000,
        t0.elapsed()
    );
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_link_delay_in_the_bridge_shows_up_as_late_answers_missed_at_the_deadline() {
    let Some(h) = hosts("dl") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-delay");
    let inst = processes::instance("x", "delay");
    // 10 Hz, deadline 10 ms; the controller's bridge holds each sensor sample 20 ms: every
    // answer comes after its deadline but long before the next tick (LATE). The 80 ms left
    // before the next tick absorb the link's own latency on a loaded machine (at 20 Hz, with
    // 30 ms left, a load average of 2.5 on 2 cores made 14 of 100 answers come after the
    // next tick). Both wait by event (nobody spins).
    let cfg = cross_config(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[
            ("duration_s = 10.0", "duration_s = 5.0"),
            ("controller_period_s = 0.001", "controller_period_s = 0.1"),
            ("wait = \"busy_poll\"", "wait = \"event\"\ndeadline_s = 0.01"),
        ],
        "",
    );
    let out = dir.join("run");
    let mut kids = Kids::default();
    let b = kids.add(controller_bridge(
        &h,
        &cfg,
        &inst,
        &dir.join("cbridge.log"),
        &["--delay-s", "0.02"],
    ));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    let log = finished(&mut kids, run, Duration::from_secs(60));
    let _ = wait(&mut kids.0[c], "controller-rt", Duration::from_secs(10));
    stop_bridge(&mut kids, b);
    let s = json(&out.join("summary.json"));
    assert_eq!(s["steps"], 50, "{log}");
    let m = &s["misses"];
    let late = m["late"].as_u64().expect("late");
    // Nearly all LATE: arrived after the deadline, before the next tick (plant-rt reads a
    // late answer at the next tick). Not quite all on this loaded machine: plant-rt judges
    // an answer it finds when its wait wakes as on time, and that wake-up can come after the
    // answer (plant_loop::await_answer); and an answer can take longer than the period.
    assert!(late >= 45, "the delayed answers are late: {m}");
    assert_eq!(m["total"], late + m["missing"].as_u64().expect("missing"), "{m}");
    let rtt_p50 = s["timing"]["round_trip"]["p50_ns"].as_u64().expect("p50");
    // Each miss is stamped at its step's deadline: t0 + k T + 10 ms.
    let ev = events(&s);
    let started = ev
        .iter()
        .find(|e| e.0 == u64::from(event_kind::RUN_STARTED))
        .expect("RUN_STARTED")
        .2;
    let mut checked = 0;
    for e in ev.iter().filter(|e| e.0 == u64::from(event_kind::DEADLINE_MISS)) {
        let deadline_ns = started + e.1 * 100_000_000 + 10_000_000;
        assert!(
            e.2.abs_diff(deadline_ns) <= 1_000,
            "miss at step {} stamped {} ns from its deadline",
            e.1,
            e.2 as i64 - deadline_ns as i64
        );
        if e.3 == f64::from(answer::LATE) {
            checked += 1;
        }
    }
    assert_eq!(checked, late, "every LATE miss is an event at its deadline");
    // The injected 20 ms stand for the link: in the network round trip (the controller's
    // bridge's turnaround starts when the delay is over), so the one-way estimate is above
    // 10 ms; and not much more on this loaded machine.
    let timed = s["timing"]["bridge"]["samples"]
        .as_u64()
        .expect("bridge timing samples");
    assert!(timed >= 48, "{timed} of 50 steps timed: {}", s["timing"]["bridge"]);
    let figures = check_bridge_timing(&s, timed, timed);
    let rtt = bridge_ns(&s, "network_round_trip", "p50_ns");
    assert!(
        (20_000_000..45_000_000).contains(&rtt),
        "network round trip p50 {rtt} ns with a 20 ms delay"
    );
    assert!(
        bridge_ns(&s, "one_way", "min_ns") >= 10_000_000,
        "{}",
        s["timing"]["bridge"]
    );
    assert!(
        bridge_ns(&s, "remote_turnaround", "p50_ns") < 20_000_000,
        "the delay is not in the turnaround: {}",
        s["timing"]["bridge"]
    );
    eprintln!("delay 20 ms, bridge timing: {figures}");
    eprintln!(
        "delay 20 ms: {late} late of 50, round trip p50 {} us; {:?}",
        rtt_p50 / 1000,
        t0.elapsed()
    );
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_controller_side_bridge_is_a_dead_peer_and_its_restart_a_rejoin() {
    let Some(h) = hosts("kb") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-kill");
    let inst = processes::instance("x", "kill");
    // Lockstep with a short answer timeout: the misses are exactly the steps of the outage,
    // however loaded the machine (in real time its load makes misses of its own).
    let cfg = cross_config(
        "configs/realtime/scenario1_comp1_10s.toml",
        &dir,
        &[
            ("duration_s = 10.0", "duration_s = 3.0"),
            ("mode = \"realtime\"", "mode = \"lockstep\"\nlockstep_timeout_s = 0.3"),
            ("wait = \"busy_poll\"", "wait = \"event\""),
        ],
        "",
    );
    let out = dir.join("run");
    let mut kids = Kids::default();
    let b1 = kids.add(controller_bridge(&h, &cfg, &inst, &dir.join("cbridge1.log"), &[]));
    let c1 = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    // Let the run get going (500 of its 3000 steps answered, however long the start took),
    // then kill the controller's bridge.
    processes::wait_for_step(&inst, 500, Duration::from_secs(60));
    let killed_ns = processes::monotonic_ns();
    kids.0[b1].kill().expect("SIGKILL");
    kids.0[b1].wait().expect("reaped");
    // controller-rt loses its plant with its bridge and ends (as on one host).
    let st = wait(
        &mut kids.0[c1],
        "controller-rt after its bridge died",
        Duration::from_secs(10),
    );
    eprintln!("controller-rt without its bridge: {st}");
    std::thread::sleep(Duration::from_millis(300));
    let restarted_ns = processes::monotonic_ns();
    let b2 = kids.add(controller_bridge(&h, &cfg, &inst, &dir.join("cbridge2.log"), &[]));
    let c2 = kids.add(controller(&h, &cfg, &inst, &[]));
    let log = finished(&mut kids, run, Duration::from_secs(60));
    let st = wait(&mut kids.0[c2], "the second controller-rt", Duration::from_secs(10));
    assert!(st.success(), "the second controller ends with the run: {st}");
    stop_bridge(&mut kids, b2);
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ended"], "completed", "{log}");
    let ev = events(&s);
    let peer: Vec<&(u64, u64, u64, f64)> = ev
        .iter()
        .filter(|e| {
            [event_kind::PEER_DEAD, event_kind::PEER_JOINED, event_kind::PEER_SILENT]
                .map(u64::from)
                .contains(&e.0)
        })
        .collect();
    let kinds: Vec<u64> = peer.iter().map(|e| e.0).collect();
    let (joined, dead) = (u64::from(event_kind::PEER_JOINED), u64::from(event_kind::PEER_DEAD));
    assert_eq!(
        kinds,
        [joined, dead, joined],
        "join, death, rejoin and nothing else (no flapping): {peer:?}\n{log}"
    );
    let detected_ms = (peer[1].2 as f64 - killed_ns as f64) * 1e-6;
    assert!(peer[1].2 > killed_ns, "death detected after the kill");
    assert!(detected_ms < 1000.0, "detected {detected_ms} ms after the kill");
    assert!(peer[2].2 > restarted_ns, "rejoined after the restart");
    // After the rejoin, the rest of the run is answered.
    let misses = s["misses"]["total"].as_u64().expect("misses");
    let rejoin_step = peer[2].1;
    let after = ev
        .iter()
        .filter(|e| e.0 == u64::from(event_kind::DEADLINE_MISS) && e.1 > rejoin_step)
        .count() as u64;
    assert_eq!(after, 0, "misses after the rejoin at step {rejoin_step}");
    eprintln!(
        "controller's bridge killed: PEER_DEAD {detected_ms:.1} ms after the kill, rejoined at step {} ({:.1} ms after the restart), {misses} misses; {:?}",
        peer[2].1,
        (peer[2].2 - restarted_ns) as f64 * 1e-6,
        t0.elapsed()
    );
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

/// PEM files of a test certificate authority and of certificates it signs, made by the test
/// into its scratch folder (removed with it; no key is ever committed).
struct Pki {
    dir: PathBuf,
    ca: rcgen::Certificate,
    ca_key: rcgen::KeyPair,
}

impl Pki {
    fn new(dir: &Path, name: &str) -> Self {
        let ca_key = rcgen::KeyPair::generate().expect("CA key");
        let mut params = rcgen::CertificateParams::new(vec![format!("{name} test CA")]).expect("CA params");
        params.is_ca = rcgen::IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
        params.key_usages = vec![
            rcgen::KeyUsagePurpose::KeyCertSign,
            rcgen::KeyUsagePurpose::DigitalSignature,
        ];
        let ca = params.self_signed(&ca_key).expect("CA certificate");
        let dir = dir.join(name);
        std::fs::create_dir_all(&dir).expect("pki dir");
        std::fs::write(dir.join("ca.pem"), ca.pem()).expect("ca.pem");
        Pki { dir, ca, ca_key }
    }

    fn ca_file(&self) -> PathBuf {
        self.dir.join("ca.pem")
    }

    /// A certificate for `who` (also valid for both link addresses): its (cert, key) files.
    fn issue(&self, who: &str) -> (PathBuf, PathBuf) {
        let key = rcgen::KeyPair::generate().expect("key");
        let names = vec![
            who.to_string(),
            PLANT_ADDR.to_string(),
            netns::CONTROLLER_ADDR.to_string(),
        ];
        let params = rcgen::CertificateParams::new(names).expect("params");
        let cert = params.signed_by(&key, &self.ca, &self.ca_key).expect("signed");
        let (c, k) = (self.dir.join(format!("{who}.pem")), self.dir.join(format!("{who}.key")));
        std::fs::write(&c, cert.pem()).expect("cert");
        std::fs::write(&k, key.serialize_pem()).expect("key");
        (c, k)
    }
}

/// A lockstep config whose plant listens with mutual TLS.
fn tls_config(dir: &Path, pki: &Pki) -> PathBuf {
    tls_config_with(
        dir,
        pki,
        "duration_s = 0.5",
        "startup_timeout_s = 4.0\nlockstep_timeout_s = 0.3\n",
    )
}

/// A lockstep config of `duration` (`duration_s = ...`) whose plant listens with mutual TLS,
/// with `realtime` added to its `[realtime]`.
fn tls_config_with(dir: &Path, pki: &Pki, duration: &str, realtime: &str) -> PathBuf {
    let (cert, key) = pki.issue("plant");
    config_variant(
        "configs/scenario1_comp1.toml",
        dir,
        &[("duration_s = 60.0", duration)],
        &format!(
            "\n[realtime]\nmode = \"lockstep\"\nwait = \"event\"\n{realtime}\n[bridge]\nremote_controller = true\nlisten = [\"tls/{PLANT_ADDR}:{PORT}\"]\ntls_ca_file = {:?}\ntls_certificate_file = {:?}\ntls_private_key_file = {:?}\n",
            pki.ca_file(),
            cert,
            key
        ),
    )
}

/// The controller's bridge connecting with TLS, with the CA and certificate given.
fn tls_controller_bridge(
    h: &TwoHosts,
    cfg: &Path,
    inst: &str,
    log: &Path,
    ca: &Path,
    cert: &(PathBuf, PathBuf),
) -> Child {
    let f = std::fs::File::create(log).expect("bridge log");
    // Its stdout too: zenoh's own log, with RUST_LOG set, goes there.
    let out = f.try_clone().expect("bridge log");
    h.controller
        .command(exe("bridge"))
        .args(["--side", "controller", "--instance", inst, "--config"])
        .arg(cfg)
        .args(["--connect", &format!("tls/{PLANT_ADDR}:{PORT}"), "--tls-ca-file"])
        .arg(ca)
        .arg("--tls-certificate-file")
        .arg(&cert.0)
        .arg("--tls-private-key-file")
        .arg(&cert.1)
        .stdout(out)
        .stderr(f)
        .spawn()
        .expect("bridge")
}

#[test]
fn with_mutual_tls_a_certified_controller_runs_and_one_without_the_certificate_cannot_connect() {
    let Some(h) = hosts("tls") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-tls");
    let pki = Pki::new(&dir, "rig");
    let cfg = tls_config(&dir, &pki);

    // A controller with a certificate of the rig's authority: its session is up and the run
    // completes (that a mutual-TLS run holds its session and equals `simulate` is
    // lockstep_with_mutual_tls_equals_simulate_bit_for_bit_without_a_single_drop).
    let inst = processes::instance("x", "tls_ok");
    let out = dir.join("ok");
    let mut kids = Kids::default();
    let good = pki.issue("controller");
    let b = kids.add(tls_controller_bridge(
        &h,
        &cfg,
        &inst,
        &dir.join("ok.log"),
        &pki.ca_file(),
        &good,
    ));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    finished(&mut kids, run, Duration::from_secs(60));
    assert!(wait(&mut kids.0[c], "controller-rt", Duration::from_secs(10)).success());
    stop_bridge(&mut kids, b);
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ended"], "completed");
    assert_eq!(s["steps"], 500);
    let tls_misses = s["misses"]["total"].as_u64().expect("misses");
    assert!(
        processes::read(&dir.join("ok.log")).contains("remote plant alive"),
        "the certified controller's session came up"
    );
    no_leftovers(&inst);

    // A controller whose certificate another authority signed: no session, the plant waits
    // in vain and fails at its startup timeout; nothing of the plant reaches that host.
    let inst = processes::instance("x", "tls_rogue");
    let rogue_ca = Pki::new(&dir, "rogue");
    let rogue = rogue_ca.issue("controller");
    let log = dir.join("rogue.log");
    let b = kids.add(tls_controller_bridge(&h, &cfg, &inst, &log, &pki.ca_file(), &rogue));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &dir.join("rogue")));
    let st = wait(&mut kids.0[run], "testbench run", Duration::from_secs(60));
    assert!(
        !st.success(),
        "the plant must not run with a controller it cannot trust"
    );
    // ... and the plant's bridge reported each refused handshake.
    let mut plant_said = String::new();
    if let Some(mut e) = kids.0[run].stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut plant_said);
    }
    assert!(plant_said.contains("refused a TLS peer"), "{plant_said}");
    stop_bridge(&mut kids, b);
    let rogue_log = processes::read(&log);
    assert!(!rogue_log.contains("remote plant alive"), "{rogue_log}");
    assert!(
        rogue_log.contains("sensor: out 0 in 0"),
        "no sensor sample reached it: {rogue_log}"
    );
    let _ = kids.0[c].kill();
    let _ = wire_contract::instance::remove_leftovers(&inst);
    eprintln!(
        "mutual TLS: a certified controller ran ({tls_misses} misses in 500 lockstep steps), a foreign one was refused; {:?}",
        t0.elapsed()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `N` of a bridge's `stopped: proxy up N times` line in `log`, for the bridge of `side`;
/// `None` when no such line is there.
fn proxy_ups(log: &str, side: &str) -> Option<u64> {
    let line = log
        .lines()
        .find(|l| l.starts_with(&format!("bridge ({side} side")) && l.contains("stopped: proxy up "))?;
    line.split("stopped: proxy up ").nth(1)?.split(' ').next()?.parse().ok()
}

#[test]
fn lockstep_with_mutual_tls_equals_simulate_bit_for_bit_without_a_single_drop() {
    let Some(h) = hosts("tlsls") else { return };
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-tls-lockstep");
    let pki = Pki::new(&dir, "rig");
    // 3000 steps: before zenoh-link-tls was patched (vendor/README.md) the TLS session
    // dropped 41 times in this run on the test machine (plant's bridge: proxy up 42 times,
    // 15 `TX task failed: handshake not complete` there, 26 closes from the controller's
    // end), each drop a lost sample and a lockstep timeout (docs/cross-host.md, "Access
    // control"). With `RUST_LOG=zenoh_transport=debug` both bridges log why a link closed
    // (the plant's in run/bridge.log, the controller's in cbridge.log).
    let cfg = tls_config_with(&dir, &pki, "duration_s = 3.0", "");
    processes::simulate(&cfg, &dir.join("sim"));
    let expected = std::fs::read(dir.join("sim/timeseries.csv")).expect("csv");
    let inst = processes::instance("x", "tls_lockstep");
    let out = dir.join("run");
    let mut kids = Kids::default();
    let cert = pki.issue("controller");
    let blog = dir.join("cbridge.log");
    let b = kids.add(tls_controller_bridge(&h, &cfg, &inst, &blog, &pki.ca_file(), &cert));
    let c = kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    let log = finished(&mut kids, run, Duration::from_secs(300));
    let st = wait(&mut kids.0[c], "controller-rt", Duration::from_secs(10));
    assert!(st.success(), "controller-rt ends with the run: {st}");
    stop_bridge(&mut kids, b);
    let cb = processes::read(&blog);
    let s = json(&out.join("summary.json"));
    let ev = events(&s);
    let count = |kind: u32| ev.iter().filter(|e| e.0 == u64::from(kind)).count();
    let (dead, joined, silent) = (
        count(event_kind::PEER_DEAD),
        count(event_kind::PEER_JOINED),
        count(event_kind::PEER_SILENT),
    );
    let (plant_ups, controller_ups) = (proxy_ups(&log, "plant"), proxy_ups(&cb, "controller"));
    eprintln!(
        "mutual TLS lockstep: PEER_DEAD {dead}, PEER_JOINED {joined}, PEER_SILENT {silent}; proxy up {plant_ups:?} times on the plant's host, {controller_ups:?} on the controller's; misses {}; {:?}",
        s["misses"]["total"],
        t0.elapsed()
    );
    // The session held: the controller joined once (its first answer) and never died, and
    // neither bridge brought its proxy up a second time.
    assert_eq!(
        (dead, joined, silent),
        (0, 1, 0),
        "the TLS session dropped\n{log}\n{cb}"
    );
    assert_eq!(plant_ups, Some(1), "plant's bridge\n{log}");
    assert_eq!(controller_ups, Some(1), "controller's bridge\n{cb}");
    let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
    assert_eq!(got.iter().filter(|&&x| x == b'\n').count(), 3_001);
    assert!(got == expected, "lockstep with mutual TLS differs from simulate");
    assert_eq!(s["misses"]["total"], 0);
    assert_eq!(s["steps"], 3_000);
    assert_eq!(s["mode"], "lockstep");
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[path = "support/python.rs"]
mod python;

#[test]
fn a_python_controller_on_eclipse_zenoh_alone_runs_the_loop_across_hosts() {
    let Some(h) = hosts("py") else { return };
    let py = python::python_with("pyenv-zenoh", python::ZENOH_REQUIREMENTS);
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-python");
    let inst = processes::instance("x", "python");
    let cfg = cross_config(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 0.5")],
        "\n[realtime]\nmode = \"lockstep\"\nwait = \"event\"\n",
    );
    let out = dir.join("run");
    let mut kids = Kids::default();
    // The controller's host has no bridge and no iceoryx2: only the Python process.
    let c = kids.add(
        h.controller
            .command(&py)
            .arg(processes::repo("examples/python/zenoh_controller.py"))
            .args(["--instance", &inst, "--connect", &format!("tcp/{PLANT_ADDR}:{PORT}")])
            .stdout(Stdio::piped())
            .spawn()
            .expect("zenoh_controller.py"),
    );
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    finished(&mut kids, run, Duration::from_secs(60));
    let st = wait(&mut kids.0[c], "zenoh_controller.py", Duration::from_secs(10));
    let mut said = String::new();
    if let Some(mut o) = kids.0[c].stdout.take() {
        let _ = std::io::Read::read_to_string(&mut o, &mut said);
    }
    assert!(st.success(), "zenoh_controller.py: {st}\n{said}");
    assert!(said.contains("answered 500 samples, refused 0"), "{said}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["ended"], "completed");
    assert_eq!(s["steps"], 500);
    assert_eq!(s["misses"]["total"], 0);
    // A controller without attachments: every step timed, none with a turnaround (the
    // network round trip then holds the controller's host, which is the Python process).
    let figures = check_bridge_timing(&s, 500, 0);
    assert_eq!(s["timing"]["bridge"]["remote_bridge_cost"]["count"], 0);
    no_leftovers(&inst);
    eprintln!(
        "python zenoh controller across hosts: {said}bridge timing: {figures}; {:?}",
        t0.elapsed()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_foreign_controllers_turnaround_attachment_is_used_and_a_malformed_one_counted_and_ignored() {
    let Some(h) = hosts("at") else { return };
    let py = python::python_with("pyenv-zenoh", python::ZENOH_REQUIREMENTS);
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-attachment");
    let cfg = cross_config(
        "configs/scenario1_comp1.toml",
        &dir,
        &[("duration_s = 60.0", "duration_s = 0.2")],
        "\n[realtime]\nmode = \"lockstep\"\nwait = \"event\"\n",
    );
    let mut said = Vec::new();
    for (mode, with_turnaround, malformed) in [("turnaround", 200, 0), ("malformed", 0, 200)] {
        let inst = processes::instance("x", &format!("attach_{mode}"));
        let out = dir.join(mode);
        let mut kids = Kids::default();
        let c = kids.add(
            h.controller
                .command(&py)
                .arg(processes::repo("examples/python/zenoh_controller.py"))
                .args(["--instance", &inst, "--connect", &format!("tcp/{PLANT_ADDR}:{PORT}")])
                .args(["--attachment", mode])
                .stdout(Stdio::null())
                .spawn()
                .expect("zenoh_controller.py"),
        );
        // The first run with the monitor: the recording has the bridge's timing too.
        let recorded = mode == "turnaround";
        let extra: &[&str] = if recorded { &[] } else { &["--no-monitor"] };
        let run = kids.add(plant_run_with(&h, &cfg, &inst, &out, extra));
        let log = finished(&mut kids, run, Duration::from_secs(60));
        let st = wait(&mut kids.0[c], "zenoh_controller.py", Duration::from_secs(10));
        assert!(st.success(), "zenoh_controller.py --attachment {mode}: {st}");
        if recorded {
            let rb = monitor::readback::read(&out.join("recording.rrd")).expect("the run's recording");
            let one_way = rb.scalar_by_step("timing/bridge/one_way_us");
            let rtt = rb.scalar_by_step("timing/bridge/network_round_trip_us");
            let turn = rb.scalar_by_step("timing/bridge/remote_turnaround_us");
            let missing: Vec<u64> = (0..200).filter(|k| !one_way.contains_key(k)).collect();
            assert!(
                missing.is_empty(),
                "one row per step in the recording; none for steps {missing:?}; monitor log {:?}; run log:\n{log}",
                rb.monitor_log
            );
            for (k, v) in &one_way {
                assert!(
                    *v > 0.0 && (v - rtt[k] / 2.0).abs() <= 0.000_51,
                    "step {k}: {v} vs {}",
                    rtt[k]
                );
                assert!(turn[k] > 0.0, "step {k}: the turnaround is recorded");
            }
        }
        let s = json(&out.join("summary.json"));
        assert_eq!(
            s["misses"]["total"], 0,
            "{mode}: the attachment changes nothing of the loop"
        );
        assert_eq!(s["steps"], 200);
        said.push(format!("{mode}: {}", check_bridge_timing(&s, 200, with_turnaround)));
        assert!(
            log.contains(&format!(
                "bridge timing: published 200 (without turnaround {}), malformed attachments {malformed}",
                200 - with_turnaround
            )),
            "{mode}: {log}"
        );
        no_leftovers(&inst);
    }
    eprintln!(
        "foreign controller's attachments: {}; {:?}",
        said.join("; "),
        t0.elapsed()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_bridge_section_is_one_line_naming_file_and_field_and_the_help_teaches() {
    let dir = scratch("cross-config");
    let cfg = config_variant(
        "configs/scenario1_comp1.toml",
        &dir,
        &[],
        "\n[bridge]\nremote_controller = true\nconnect = [\"10.0.0.1:7447\"]\n",
    );
    let want = format!(
        "{}: bridge.connect[0]: expected an endpoint \"tcp/<address>:<port>\", got \"10.0.0.1:7447\"",
        cfg.display()
    );
    let run = std::process::Command::new(exe("testbench"))
        .arg("run")
        .arg(&cfg)
        .arg("--no-monitor")
        .output()
        .expect("testbench run");
    let bridge = std::process::Command::new(exe("testbench"))
        .args(["bridge", "--side", "plant", "--instance", "cfg_check", "--config"])
        .arg(&cfg)
        .output()
        .expect("testbench bridge");
    for (what, o) in [("run", run), ("bridge", bridge)] {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert!(err.contains(&want), "{what}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{what}: one line: {err}");
    }
    let help = std::process::Command::new(exe("testbench"))
        .args(["bridge", "--help"])
        .output()
        .expect("help");
    let help = String::from_utf8_lossy(&help.stdout);
    for needle in [
        "--side",
        "--connect",
        "remote_controller = true",
        "controller-rt --instance rig1",
        "--delay-s",
    ] {
        assert!(help.contains(needle), "bridge --help lacks {needle}:\n{help}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_controller_on_the_key_expressions_gets_no_session_and_changes_nothing() {
    let Some(h) = hosts("sc") else { return };
    let py = python::python_with("pyenv-zenoh", python::ZENOH_REQUIREMENTS);
    let _q = processes::serial();
    let t0 = Instant::now();
    let dir = scratch("cross-second");
    let inst = processes::instance("x", "second");
    let cfg = cross_config(
        "configs/scenario1_comp1.toml",
        &dir,
        // Long enough (4000 lockstep steps over the bridge) for the second controller, a
        // Python process, to start and try before the run ends.
        &[("duration_s = 60.0", "duration_s = 4.0")],
        "\n[realtime]\nmode = \"lockstep\"\nwait = \"event\"\n",
    );
    processes::simulate(&cfg, &dir.join("sim"));
    let expected = std::fs::read(dir.join("sim/timeseries.csv")).expect("csv");
    let out = dir.join("run");
    let mut kids = Kids::default();
    let log = dir.join("cbridge.log");
    let b = kids.add(controller_bridge(&h, &cfg, &inst, &log, &[]));
    kids.add(controller(&h, &cfg, &inst, &[]));
    let run = kids.add(plant_run(&h, &cfg, &inst, &out));
    // Once the configured controller's bridge has its session, a second controller that
    // speaks Zenoh (with a law of its own: it would change the run if it were heard) tries.
    let until = Instant::now() + Duration::from_secs(30);
    while !processes::read(&log).contains("remote plant alive") {
        assert!(Instant::now() < until, "the controller's bridge never got its session");
        std::thread::sleep(Duration::from_millis(20));
    }
    let rogue = kids.add(
        h.controller
            .command(&py)
            .arg(processes::repo("examples/python/zenoh_controller.py"))
            .args(["--instance", &inst, "--connect", &format!("tcp/{PLANT_ADDR}:{PORT}")])
            .args(["--kp", "100", "--kd", "0", "--startup-timeout-s", "5"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("zenoh_controller.py"),
    );
    let run_log = finished(&mut kids, run, Duration::from_secs(120));
    // It gets no sample: it ends on its own after its 5 s startup timeout, with exit code 4
    // (0 after answering, 1 on an error of its own).
    let st = wait(&mut kids.0[rogue], "the second controller", Duration::from_secs(30));
    stop_bridge(&mut kids, b);
    let (mut said, mut err) = (String::new(), String::new());
    if let Some(mut o) = kids.0[rogue].stdout.take() {
        let _ = std::io::Read::read_to_string(&mut o, &mut said);
    }
    if let Some(mut e) = kids.0[rogue].stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert_eq!(st.code(), Some(4), "the second controller: {said}{err}");
    assert!(err.contains("no sensor sample"), "{err}");
    assert!(!said.contains("answered"), "the second controller answered: {said}");
    let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
    assert!(got == expected, "the second controller changed the run\n{run_log}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["misses"]["total"], 0);
    // Refused and reported: the plant's bridge saw Zenoh deny the second session and said
    // so on `events` (in summary.json) and in its log.
    let refused = events(&s)
        .iter()
        .filter(|e| e.0 == u64::from(event_kind::PEER_REFUSED))
        .count();
    assert!(refused >= 1, "no PEER_REFUSED event\n{run_log}");
    assert!(
        run_log.contains("refused zenoh peer") && run_log.contains("the session is taken"),
        "{run_log}"
    );
    no_leftovers(&inst);
    eprintln!(
        "a second controller got no session ({refused} PEER_REFUSED); the run equals simulate; {:?}",
        t0.elapsed()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
