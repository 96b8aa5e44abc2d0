//! Faults injected into real runs (`testbench run` with plant-rt, controller-rt and the
//! monitor as processes): each fault is announced, detected, handled by the miss policy and
//! recovered from, and summary.json and the recording (read back with the PyPI rerun-sdk)
//! agree on every one. Also: 20 kills of controller-rt in one run, the monitor killed and
//! restarted, the plant killed, and runs after a SIGKILL of everything.
//!
//! The machine is shared (other builds run): timing is asserted only with generous bounds,
//! and the measured values are printed (`cargo test --test faults_processes -- --nocapture`).

#[path = "support/processes.rs"]
mod processes;
#[path = "support/python.rs"]
mod python;
#[path = "support/recording.rs"]
mod recording;

use processes::{json, no_leftovers, repo, serial};
use recording::{Csv, Recording};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wire_contract::{answer, event_kind};

/// Kept under the target dir for a look after a failure.
fn scratch(test: &str) -> PathBuf {
    processes::fresh_dir(python::target_dir().join("test-output").join(format!("faults_{test}")))
}

fn instance(test: &str) -> String {
    processes::instance("f", test)
}

/// The 10 s real-time Comp1 config with another duration, lines replaced and text appended.
fn config(dir: &Path, duration_s: f64, replace: &[(&str, &str)], append: &str) -> PathBuf {
    let mut text = config_file::standalone_text(&repo("configs/realtime/scenario1_comp1_10s.toml")).expect("config");
    text = text.replace("duration_s = 10.0", &format!("duration_s = {duration_s:?}"));
    for (a, b) in replace {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text.push_str(append);
    let p = dir.join("config.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

struct Run {
    status: std::process::ExitStatus,
    stdout: String,
    stderr: String,
    dir: PathBuf,
}

fn testbench_run(config: &Path, out: &Path, inst: &str, extra: &[&str]) -> Run {
    let o = processes::testbench_run(config, inst, out)
        .args(extra)
        .stdout(Stdio::piped())
        .output()
        .expect("testbench run");
    Run {
        status: o.status,
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        dir: out.to_path_buf(),
    }
}

/// The fault entry `id` of summary.json.
fn fault<'a>(s: &'a Value, id: &str) -> &'a Value {
    s["faults"]["injected"]
        .as_array()
        .expect("faults")
        .iter()
        .find(|f| f["id"] == id)
        .unwrap_or_else(|| panic!("fault {id} not in summary.json: {}", s["faults"]["injected"]))
}

/// The summary's events of a kind.
fn events_of(s: &Value, kind: u32) -> impl Iterator<Item = &Value> {
    s["events"]["received"]
        .as_array()
        .expect("events")
        .iter()
        .filter(move |e| e["kind"] == kind)
}

/// Steps of the summary's events of a kind.
fn event_steps(s: &Value, kind: u32) -> Vec<i64> {
    let mut v: Vec<i64> = events_of(s, kind).map(|e| e["step"].as_i64().expect("step")).collect();
    v.sort();
    v
}

/// Lines of the recording's `/events` whose text contains `needle`, as (step, text).
fn recorded(rec: &Recording, needle: &str) -> Vec<(i64, String)> {
    let mut v: Vec<(i64, String)> = rec
        .logs
        .get("/events")
        .map(|l| {
            l.iter()
                .filter(|e| e.text.contains(needle))
                .map(|e| (e.step, e.text.clone()))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn u_commands(dir: &Path) -> Vec<f64> {
    Csv::read(&dir.join("timeseries.csv")).column("u_command_n")
}

#[test]
fn each_fault_is_announced_detected_handled_by_the_policy_and_recorded() {
    let _s = serial();
    let dir = scratch("each");
    let inst = instance("each");
    // Two faults from the config, the rest from the command line: one numbering.
    let cfg = config(
        &dir,
        3.0,
        &[("on_miss = \"hold_last\"", "on_miss = \"zero\"")],
        "\n[[faults]]\nkind = \"drop\"\nstep = 300\n\n[[faults]]\nkind = \"corrupt\"\nstep = 600\nvalue = nan\n",
    );
    let run = testbench_run(
        &cfg,
        &dir.join("run"),
        &inst,
        &[
            "--fault",
            "corrupt:step=900,value=inf",
            "--fault",
            "corrupt:step=1200,value=huge",
            "--fault",
            "delay:from=1500,to=1600,by_ms=2",
            "--fault",
            "freeze:step=2000,for_ms=150",
        ],
    );
    assert!(run.status.success(), "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("faults: 6 injected, 6 detected, 6 recovered"),
        "{}",
        run.stdout
    );
    let s = json(&run.dir.join("summary.json"));
    assert_eq!(s["faults"]["totals"]["injected"], 6);
    // The plant's verdict on each: the step the controller announced is a miss of the
    // expected kind. A corrupted answer that a loaded machine delays past the next tick is
    // `MISSING` for its step (it never counts as on time, and is never applied: see the
    // commands below); the miss at the faulty step is required either way.
    let mut detected_steps = Vec::new();
    for (id, kind, codes) in [
        ("0.0", "drop", &[answer::MISSING][..]),
        (
            "1.0",
            "corrupt",
            &[answer::NOT_FINITE, answer::LATE, answer::MISSING][..],
        ),
        (
            "2.0",
            "corrupt",
            &[answer::NOT_FINITE, answer::LATE, answer::MISSING][..],
        ),
        (
            "3.0",
            "corrupt",
            &[answer::OUT_OF_RANGE, answer::LATE, answer::MISSING][..],
        ),
    ] {
        let f = fault(&s, id);
        assert_eq!(f["kind"], kind);
        assert_eq!(f["detected"]["event"], "DEADLINE_MISS", "{id}: {f}");
        assert_eq!(f["detected"]["step"], f["step"], "{id}: the miss is the faulty step's");
        let got = f["detected"]["answer"].as_f64().expect("answer code");
        assert!(
            codes.iter().any(|&c| f64::from(c) == got),
            "{id}: answer code {got}, expected one of {codes:?}: {f}"
        );
        if f64::from(codes[0]) != got {
            eprintln!("note: {id} ({kind}) arrived too late to be judged: answer code {got}");
        }
        assert!(f["recovered"]["step"].as_u64() > f["step"].as_u64(), "{id}: {f}");
        detected_steps.push((id, f["step"].as_i64().expect("step")));
    }
    assert!(fault(&s, "0.0")["step"].as_u64() >= Some(300));
    let delay = fault(&s, "4.0");
    assert!(
        delay["misses"].as_u64() >= Some(90),
        "2 ms late answers miss 0.5 ms deadlines: {delay}"
    );
    assert!(delay["cleared"]["step"].as_u64() >= Some(1600), "{delay}");
    let freeze = fault(&s, "5.0");
    let lat = freeze["detected"]["after_injection_ms"].as_f64().expect("latency");
    eprintln!("freeze detected {lat:.3} ms after it started (period + deadline = 1.5 ms)");
    assert!(lat < 1.5 + 5.0, "a freeze is a miss at its step's deadline: {freeze}");
    assert_eq!(
        freeze["silent"]["event"], "PEER_SILENT",
        "150 ms > the 100 ms liveness interval"
    );
    assert_eq!(freeze["recovered"]["event"], "PEER_JOINED", "{freeze}");
    assert!(freeze["misses"].as_u64() >= Some(100), "{freeze}");
    // The samples published while the controller was frozen were replaced in its one-sample
    // queue and never answered: counted as skipped from the sequence gap (about 150; more on
    // a loaded machine, where a starved controller skips more).
    let controller = json(&run.dir.join("controller.json"));
    let skipped = controller["skipped_samples"].as_u64().expect("skipped_samples");
    assert!(
        skipped >= 100,
        "a 150 ms freeze at 1 kHz skips about 150 samples: {skipped}"
    );

    // Policy `zero`: every missed step held 0 N, nothing impossible was ever applied.
    let u = u_commands(&run.dir);
    let misses = event_steps(&s, event_kind::DEADLINE_MISS);
    assert_eq!(misses.len() as u64, s["misses"]["total"].as_u64().expect("total"));
    for &m in &misses {
        assert_eq!(u[m as usize], 0.0, "step {m}: a miss holds zero force");
    }
    assert!(u.iter().all(|v| v.is_finite() && v.abs() <= 1e4));

    // The recording agrees with the summary on every fault, miss and liveness event.
    let rec = Recording::read(&run.dir.join("recording.rrd"), false);
    for f in s["faults"]["injected"].as_array().expect("faults") {
        let id = f["id"].as_str().expect("id");
        let lines = recorded(&rec, &format!("#{id} "));
        let injected: Vec<&(i64, String)> = lines.iter().filter(|l| l.1.starts_with("fault injected")).collect();
        assert_eq!(injected.len(), 1, "{id}: {lines:?}");
        assert_eq!(injected[0].0, f["step"].as_i64().expect("step"), "{id}");
    }
    assert_eq!(
        rec.deadline_miss_events(),
        misses.len(),
        "recording and summary count the same misses"
    );
    // ... and records the miss of each faulty step.
    let rec_misses: Vec<i64> = recorded(&rec, "deadline miss").iter().map(|l| l.0).collect();
    for (id, step) in detected_steps {
        assert!(
            rec_misses.contains(&step),
            "{id}: no deadline miss recorded at step {step}"
        );
    }
    let rec_silent: Vec<i64> = recorded(&rec, "peer silent").iter().map(|l| l.0).collect();
    assert_eq!(rec_silent, event_steps(&s, event_kind::PEER_SILENT));
    no_leftovers(&inst);
}

#[test]
fn twenty_kills_of_controller_rt_are_each_detected_recorded_and_recovered() {
    let _s = serial();
    let dir = scratch("kills");
    let inst = instance("kills");
    // The LQR on the measured states, not the Comp1 of the other tests: a restarted
    // controller starts from a zero state, and a dynamic compensator (Comp1, LQG, Ly, PID)
    // reset every 0.6 s, with the 70-290 ms gaps of the restarts, is an unstable switched
    // loop (|y| reached 250-820 m in 14 s with Comp1, and crossed the divergence limit when a
    // loaded machine made the gaps longer). The static state feedback has no state to lose
    // (docs/faults.md, "Restarting a controller loses its state"). This test is about the
    // supervision; the physics must not decide it.
    let cfg = dir.join("config.toml");
    let text = format!(
        "extends = [{:?}, {:?}]\n\n[run]\nduration_s = 21.0\n\n\
         [realtime]\nmode = \"realtime\"\nwait = \"busy_poll\"\non_miss = \"hold_last\"\n",
        repo("configs/scenarios/scenario1.toml"),
        repo("configs/controllers/lqr.toml"),
    );
    std::fs::write(&cfg, text).expect("write config");
    let started = Instant::now();
    let run = testbench_run(
        &cfg,
        &dir.join("run"),
        &inst,
        &[
            "--fault",
            "kill:step=1000,every=1000,count=20",
            "--restart",
            "controller",
        ],
    );
    assert!(run.status.success(), "{}\n{}", run.stdout, run.stderr);
    eprintln!("20-kill run took {:.1} s", started.elapsed().as_secs_f64());
    let s = json(&run.dir.join("summary.json"));
    assert_eq!(s["ended"], "completed", "{}", s["metrics"]);
    // Measured on a quiet machine: |y| at most 0.86 m (the impulse response alone peaks near 0.8).
    let y_max = s["metrics"]["y_abs_max_m"].as_f64().expect("y_abs_max_m");
    assert!(
        y_max < 10.0,
        "the LQR loop stays bounded through 20 restarts: |y| max {y_max} m"
    );
    assert_eq!(
        s["supervision"]["restarts"].as_array().map(Vec::len),
        Some(20),
        "{}",
        s["supervision"]["restarts"]
    );
    let kills: Vec<&Value> = s["faults"]["injected"]
        .as_array()
        .expect("faults")
        .iter()
        .filter(|f| f["kind"] == "kill")
        .collect();
    assert_eq!(kills.len(), 20);
    let t = &s["faults"]["totals"];
    assert_eq!(
        (t["injected"].as_u64(), t["detected"].as_u64(), t["recovered"].as_u64()),
        (Some(20), Some(20), Some(20)),
        "{t}"
    );
    eprintln!(
        "kill detection: after SIGKILL {}, after the reap {}, since the last answer {} (ms)",
        t["kill_detection_after_kill_ms"], t["kill_detection_after_reap_ms"], t["kill_detection_since_last_answer_ms"]
    );
    let rec = Recording::read(&run.dir.join("recording.rrd"), false);
    let rec_dead = recorded(&rec, "peer dead");
    let rec_joined = recorded(&rec, "peer joined");
    // A restart slower than the 1 s between kills (seen once in CI: 1.15 s on a loaded
    // machine) is killed before it joined: the plant never knew that controller, and the
    // report says so instead of claiming the next kill's PEER_DEAD.
    let before_join = |f: &Value| {
        f["detected"]["event"]
            .as_str()
            .is_some_and(|e| e.starts_with("killed before it joined"))
    };
    // How slow a restart is, is the machine's; that each kill is classified by the events is
    // the product's: a kill is "before it joined" exactly when no PEER_JOINED came between
    // the previous kill and it. The first kill's controller joined before the run started.
    let joined_ns: Vec<u64> = events_of(&s, event_kind::PEER_JOINED)
        .map(|e| e["monotonic_ns"].as_u64().expect("monotonic_ns"))
        .collect();
    let mut since = 0;
    for f in kills.iter().copied() {
        let at = f["injected_monotonic_ns"].as_u64().expect("injected_monotonic_ns");
        let joined = joined_ns.iter().any(|&j| (since..at).contains(&j));
        assert_eq!(before_join(f), !joined, "{f}");
        since = at;
    }
    assert!(!before_join(kills[0]), "{}", kills[0]);
    let unjoined = kills.iter().filter(|f| before_join(f)).count();
    eprintln!("{unjoined} of 20 restarts were killed before they joined");
    assert_eq!(rec_dead.len(), 20 - unjoined, "{rec_dead:?}");
    let u = u_commands(&run.dir);
    for (k, f) in kills.iter().enumerate() {
        let id = format!("0.{k}");
        assert_eq!(f["id"], id.as_str());
        if before_join(f) {
            assert_eq!(f["recovered"]["event"], "PEER_JOINED", "{id}: {f}");
            continue;
        }
        let d = &f["detected"];
        assert_eq!(d["event"], "PEER_DEAD", "{id}: {f}");
        // Within one period plus the deadline of the process being gone, plus the node
        // check that confirms it (generous: a loaded machine).
        let after_reap = d["after_reap_ms"].as_f64().expect("reaped");
        assert!(
            after_reap < 1.5 + 100.0,
            "{id}: detected {after_reap} ms after the reap"
        );
        assert!(d["after_kill_ms"].as_f64() > Some(0.0));
        assert_eq!(f["recovered"]["event"], "PEER_JOINED", "{id}: {f}");
        let (kill_step, dead_step, joined_step) = (
            f["step"].as_i64().expect("step"),
            d["step"].as_i64().expect("step"),
            f["recovered"]["step"].as_i64().expect("step"),
        );
        assert!(kill_step <= dead_step && dead_step < joined_step, "{id}: {f}");
        let next_unjoined = kills.get(k + 1).is_some_and(|n| before_join(n));
        assert!(
            next_unjoined || joined_step < kill_step + 1000,
            "{id}: rejoined before the next kill"
        );
        // The recording has the injection, the death and the rejoin at the same steps.
        let inj = recorded(&rec, &format!("#{id} kill"));
        assert_eq!(inj.len(), 1, "{id}: {inj:?}");
        assert_eq!(inj[0].0, kill_step, "{id}");
        assert!(
            rec_dead.iter().any(|l| l.0 == dead_step),
            "{id}: peer dead at {dead_step}"
        );
        assert!(
            rec_joined.iter().any(|l| l.0 == joined_step),
            "{id}: peer joined at {joined_step}"
        );
        // Policy hold_last: the gap holds the last applied command.
        for step in dead_step..joined_step {
            assert_eq!(u[step as usize], u[step as usize - 1], "{id}: step {step} holds");
        }
    }
    // The first join at the start, one rejoin per kill, and one after each stall of a live
    // controller (PEER_SILENT) that a loaded machine causes: the same in both.
    assert!(rec_joined.len() >= 21 - unjoined, "{rec_joined:?}");
    let joined: Vec<i64> = rec_joined.iter().map(|l| l.0).collect();
    assert_eq!(joined, event_steps(&s, event_kind::PEER_JOINED));
    let dead: Vec<i64> = rec_dead.iter().map(|l| l.0).collect();
    assert_eq!(dead, event_steps(&s, event_kind::PEER_DEAD));
    assert_eq!(
        rec.deadline_miss_events() as u64,
        s["misses"]["total"].as_u64().expect("misses")
    );
    let restarted = recorded(&rec, "controller-rt restarted by the launcher");
    assert_eq!(restarted.len(), 20);
    no_leftovers(&inst);
}

#[test]
fn a_killed_monitor_is_restarted_into_a_new_recording_segment() {
    let _s = serial();
    let dir = scratch("monitor");
    let inst = instance("monitor");
    let cfg = config(&dir, 4.0, &[], "");
    let run = testbench_run(
        &cfg,
        &dir.join("run"),
        &inst,
        &["--fault", "kill:step=1500,target=monitor", "--restart", "monitor"],
    );
    assert!(run.status.success(), "{}\n{}", run.stdout, run.stderr);
    let s = json(&run.dir.join("summary.json"));
    assert_eq!(s["ended"], "completed");
    let f = fault(&s, "0.0");
    assert_eq!(f["target"], "monitor");
    let second = run.dir.join("recording.1.rrd");
    assert_eq!(
        f["recovered"]["recording"],
        second.display().to_string().as_str(),
        "{f}"
    );
    assert_eq!(s["recordings"].as_array().map(Vec::len), Some(2));
    assert_eq!(s["processes"]["monitor"]["ok"], true, "{}", s["processes"]);
    let kill_step = f["step"].as_i64().expect("step");
    let first = Recording::read(&run.dir.join("recording.rrd"), false);
    let later = Recording::read(&second, false);
    let steps = |r: &Recording| {
        let mut v = r.rows("/plant/y").step.clone();
        v.sort();
        v
    };
    let (a, b) = (steps(&first), steps(&later));
    eprintln!(
        "segment 1: steps {:?}..{:?}; killed at {kill_step}; segment 2: steps {:?}..{:?}",
        a.first(),
        a.last(),
        b.first(),
        b.last()
    );
    assert_eq!(a.first(), Some(&0));
    assert!(
        a.last().is_some_and(|l| *l < kill_step + 50),
        "the first segment ends at the kill"
    );
    assert!(b.first().is_some_and(|f| *f > kill_step), "the second starts after it");
    assert_eq!(
        b.last(),
        Some(&4000),
        "the second segment records to the end of the run"
    );
    assert!(!recorded(&later, "run ended").is_empty());
    assert!(!recorded(&later, "monitor restarted by the launcher").is_empty() || b.first() > Some(&kill_step));
    no_leftovers(&inst);
}

#[test]
fn a_killed_plant_ends_controller_rt_and_the_monitor_cleanly() {
    let _s = serial();
    let dir = scratch("plant");
    let inst = instance("plant");
    let cfg = config(&dir, 4.0, &[], "");
    let started = Instant::now();
    let run = testbench_run(
        &cfg,
        &dir.join("run"),
        &inst,
        &["--fault", "kill:step=1500,target=plant"],
    );
    let took = started.elapsed();
    assert_eq!(run.status.code(), Some(3), "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("plant-rt killed by an injected fault"),
        "{}",
        run.stdout
    );
    // "died" when controller-rt's check finds the plant's node dead; "vanished" when another
    // process (the launcher, the monitor) has already removed the dead node, which iceoryx2
    // does whenever a node is created or dropped: both say the run did not end.
    assert!(
        run.stderr.contains("controller-rt: the plant of instance")
            && (run.stderr.contains("died (its node is dead)")
                || run.stderr.contains("vanished without ending the run")),
        "a clear message from controller-rt: {}",
        run.stderr
    );
    let s = json(&run.dir.join("summary.json"));
    let p = &s["processes"];
    assert_eq!(p["controller-rt"]["exit_code"], 3, "{p}");
    assert_eq!(p["monitor"]["exit_code"], 3, "{p}");
    assert_eq!(p["plant-rt"]["ok"], true, "killed by the fault: expected");
    assert!(took < Duration::from_secs(15), "everything ended in {took:?}");
    let rec = Recording::read(&run.dir.join("recording.rrd"), false);
    assert!(
        rec.logs["/monitor/log"]
            .iter()
            .any(|l| l.text.contains("the plant's node disappeared")),
        "{:?}",
        rec.logs["/monitor/log"]
    );
    no_leftovers(&inst);
}

#[test]
fn two_runs_start_after_a_sigkill_of_everything() {
    use std::os::unix::process::CommandExt;
    let _s = serial();
    let dir = scratch("sigkill");
    let inst = instance("sigkill");
    let cfg = config(&dir, 5.0, &[], "");
    let mut child = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("run")
        .arg(&cfg)
        .args(["--instance", &inst, "--out"])
        .arg(dir.join("killed"))
        .stdout(Stdio::null())
        .process_group(0)
        .spawn()
        .expect("testbench run");
    // Kill the launcher and its children at once while the loop runs.
    let prefix = wire_contract::instance::shm_prefix(&inst);
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until && !dir.join("killed/plant-rt.log").exists() {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: kill(2) on the process group of our own child.
    assert_eq!(unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) }, 0);
    child.wait().expect("reap");
    std::thread::sleep(Duration::from_millis(300));
    let left = std::fs::read_dir("/dev/shm")
        .expect("/dev/shm")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .count();
    assert!(left > 0, "a SIGKILL of everything leaves shared memory behind");
    for k in 0..2 {
        let run = testbench_run(&cfg, &dir.join(format!("again{k}")), &inst, &["--mode", "lockstep"]);
        assert!(
            run.status.success(),
            "run {k} after the SIGKILL:\n{}\n{}",
            run.stdout,
            run.stderr
        );
        let s = json(&run.dir.join("summary.json"));
        assert_eq!(s["steps"], 5000);
        assert_eq!(s["misses"]["total"], 0);
        no_leftovers(&inst);
    }
}

#[test]
fn bad_faults_and_bad_configs_are_refused_before_anything_starts() {
    let dir = scratch("refused");
    let inst = instance("refused");
    let sub = |d: &Path, k: usize| {
        let p = d.join(format!("c{k}"));
        std::fs::create_dir_all(&p).expect("dir");
        p
    };
    let good = config(&sub(&dir, 1), 2.0, &[], "");
    let cases: Vec<(Vec<String>, PathBuf, &str)> = vec![
        (
            vec!["--fault".into(), "dorp:step=1".into()],
            good.clone(),
            "unknown fault kind \"dorp\"",
        ),
        (
            vec!["--fault".into(), "delay:step=5".into()],
            good.clone(),
            "delay needs by_ms",
        ),
        (
            vec!["--fault".into(), "drop:step=99999".into()],
            good.clone(),
            "below the run's 2000 steps",
        ),
        (
            vec![
                "--no-monitor".into(),
                "--fault".into(),
                "kill:step=5,target=monitor".into(),
            ],
            good.clone(),
            "cannot kill monitor",
        ),
        (
            vec![
                "--no-controller".into(),
                "--fault".into(),
                "freeze:step=5,for_ms=10".into(),
            ],
            good.clone(),
            "injected by controller-rt",
        ),
        (
            vec![],
            config(&sub(&dir, 2), 2.0, &[("m2_kg = 1.0", "m2_kg = -1.0")], ""),
            "plant.m2_kg",
        ),
        (
            vec![],
            config(
                &sub(&dir, 3),
                2.0,
                &[("[realtime]\n", "[realtime]\ndeadline_s = 0.002\n")],
                "",
            ),
            "realtime.deadline_s",
        ),
        (
            vec![],
            config(
                &dir,
                2.0,
                &[],
                "\n[[faults]]\nkind = \"freeze\"\nfrom = 1\nto = 5\nfor_ms = 1.0\n",
            ),
            "faults[0].from",
        ),
        (
            vec![],
            config(&sub(&dir, 4), 2.0, &[], "\n[supervision]\nrestart = [\"plant\"]\n"),
            "supervision.restart",
        ),
    ];
    for (k, (args, cfg, needle)) in cases.iter().enumerate() {
        let out = dir.join(format!("run{k}"));
        let o = Command::new(env!("CARGO_BIN_EXE_testbench"))
            .arg("run")
            .arg(cfg)
            .args(["--instance", &inst, "--out"])
            .arg(&out)
            .args(args)
            .output()
            .expect("testbench run");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} {needle}: accepted");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            err.lines().next().is_some_and(|l| l.contains(needle)),
            "the first line says it: {err}"
        );
        assert!(!out.exists(), "{needle}: nothing may start (the run folder exists)");
    }
    no_leftovers(&inst);
}
