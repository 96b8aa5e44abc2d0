//! `testbench latency` as a user runs it: real processes (plant-rt, controller-rt, the
//! ping-pong's pong) over real iceoryx2 services, the floor from cyclictest or the own
//! thread, latency.json and latency.svg read back, and `--check` deciding the exit status.
//! Timing itself is not asserted (the machine is shared): the structure, the counts and the
//! verdicts' arithmetic are.

#[path = "support/processes.rs"]
mod processes;

use processes::{json, repo, scratch, serial};
use std::path::Path;
use std::process::{Command, Output};

fn latency(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("latency")
        .args(args)
        .current_dir(repo(""))
        .output()
        .expect("testbench latency")
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn write(dir: &Path, name: &str, body: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, body).expect("write");
    p.display().to_string()
}

/// A floor of `periods` wake-ups: one sample per period, and for a cyclictest wake-up late by
/// a period or more the periods it skipped (`catch_up_samples`), as the loop would run them.
fn assert_floor_periods(floor: &serde_json::Value, periods: u64) {
    let catch_up = floor["catch_up_samples"].as_u64().expect("catch_up_samples");
    assert_eq!(floor["latency"]["count"].as_u64(), Some(periods + catch_up), "{floor}");
}

#[test]
fn one_run_measures_floor_ping_pong_and_loop_and_a_check_decides_the_exit_status() {
    let _s = serial();
    let dir = scratch("latency-run");
    let out = dir.join("run");
    // Limits nobody can miss, and one nobody can meet: exit 0, then 3.
    let loose = write(
        &dir,
        "loose.toml",
        "[misses]\nmax = 100000\n[wakeup_p999]\nmax_us = 1e9\n[round_trip_p99]\nmax_us = 1e9\nmax_ratio_to_floor = 1e6\n",
    );
    let o = latency(&[
        "configs/realtime/scenario1_comp1_10s.toml",
        "--duration",
        "1.0",
        "--rounds",
        "2",
        "--monitor",
        "both",
        "--check",
        &loose,
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "floor",
        "bare ping-pong round trip",
        "loop round trip / bare ping-pong",
        "loop+monitor plant wake-up / floor",
        "PASS loop: misses (absolute)",
        "PASS loop+monitor: round_trip_p99 (ratio to floor",
    ] {
        assert!(t.contains(needle), "`{needle}` in\n{t}");
    }
    let rep = json(&out.join("latency.json"));
    let rounds = rep["rounds"].as_array().expect("rounds");
    assert_eq!(rounds.len(), 2);
    for r in rounds {
        // 0.5 s per segment at 1 kHz: 500 wake-ups of the floor and 500 pings.
        assert_floor_periods(&r["floor"], 500);
        assert!(
            r["floor"]["method"] == "cyclictest" || r["floor"]["method"] == "own_thread",
            "{r}"
        );
        // Every ping is answered (on time or late: its round trip counts) or missing.
        let answered = r["ping_pong"]["round_trip"]["count"].as_u64().expect("count");
        assert_eq!(
            answered + r["ping_pong"]["missing"].as_u64().expect("missing"),
            500,
            "{r}"
        );
        let loops = r["loops"].as_array().expect("loops");
        assert_eq!(loops.len(), 2, "without and with the monitor");
        assert_eq!(
            (loops[0]["monitor"].as_bool(), loops[1]["monitor"].as_bool()),
            (Some(false), Some(true))
        );
        for l in loops {
            assert_eq!(l["ended"], "completed", "{l}");
            assert_eq!(l["timing"]["wakeup_error"]["count"], 501, "ticks 0..=500: {l}");
            let dir = Path::new(l["dir"].as_str().expect("dir"));
            assert!(dir.join("summary.json").exists());
        }
        assert!(
            loops[1]["dir"]
                .as_str()
                .is_some_and(|d| Path::new(d).join("recording.rrd").exists())
        );
    }
    for seg in rep["segments"].as_array().expect("segments") {
        for q in ["p50", "p99", "p999", "max"] {
            let r = seg["round_trip_to_ping_pong"]["median"][q].as_f64().expect("ratio");
            assert!(r.is_finite() && r > 0.0, "{seg}");
            assert_eq!(
                seg["round_trip_to_ping_pong"]["per_round"][q].as_array().map(Vec::len),
                Some(2)
            );
        }
    }
    assert!(
        rep["checks"].as_array().is_some_and(|c| c.len() == 8),
        "4 verdicts per segment kind"
    );
    let svg = std::fs::read_to_string(out.join("latency.svg")).expect("latency.svg");
    assert!(svg.starts_with("<svg") && svg.contains("bare ping-pong") && svg.contains("loop+monitor round trip"));

    let tight = write(&dir, "tight.toml", "[round_trip_p50]\nmax_us = 0.0\n");
    let o = latency(&[
        "configs/realtime/scenario1_comp1_10s.toml",
        "--duration",
        "0.5",
        "--rounds",
        "1",
        "--check",
        &tight,
        "--out",
        dir.join("tight").to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(
        text(&o).contains("FAIL loop: round_trip_p50 (absolute, us, worst round)"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_rates_deadlines_and_check_files_get_one_line_naming_the_field() {
    let dir = scratch("latency-bad");
    let base = config_file::standalone_text(&repo("configs/realtime/scenario1_comp1_10s.toml")).expect("config");
    // A plant step of 100 us cannot divide the 333.3 us period of 3 kHz.
    let fine = write(
        &dir,
        "fine.toml",
        &base.replace("plant_step_s = 0.001", "plant_step_s = 0.0001"),
    );
    let o = latency(&[&fine, "--rate", "3000", "--duration", "0.1"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("fine.toml: run.plant_step_s") && t.contains("not a whole number"),
        "{t}"
    );
    // A deadline of 800 us is longer than the 500 us period of 2 kHz.
    let late = write(
        &dir,
        "late.toml",
        &base.replace("[realtime]\n", "[realtime]\ndeadline_s = 0.0008\n"),
    );
    let o = latency(&[&late, "--rate", "2000", "--duration", "0.1"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("late.toml: realtime.deadline_s"), "{t}");
    for bad in ["--rate=-5", "--rate=nan", "--duration=0", "--rounds=0"] {
        let o = latency(&["configs/realtime/scenario1_comp1_10s.toml", bad]);
        let t = text(&o);
        assert_ne!(o.status.code(), Some(0), "{bad}: {t}");
        assert_eq!(t.trim().lines().count(), 1, "{bad}: one line: {t}");
    }
    let check = write(&dir, "check.toml", "[wakeup_p999]\nmax_ratio = 1.5\n");
    let o = latency(&["configs/realtime/scenario1_comp1_10s.toml", "--check", &check]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("check.toml") && t.contains("max_ratio"), "{t}");
    let o = latency(&["configs/realtime/scenario1_comp1_10s.toml", "--controller", "external"]);
    assert!(text(&o).contains("--instance"), "{}", text(&o));
    let o = latency(&["no/such/config.toml"]);
    assert!(text(&o).contains("no/such/config.toml"), "{}", text(&o));
}

#[test]
fn a_round_that_fails_ends_the_measurement_but_the_rounds_before_it_are_written() {
    let _s = serial();
    let dir = scratch("latency-partial");
    let out = dir.join("run");
    let child = Command::new(env!("CARGO_BIN_EXE_testbench"))
        .arg("latency")
        .args([
            "configs/realtime/scenario1_comp1_10s.toml",
            "--duration",
            "1.5",
            "--rounds",
            "3",
            "--out",
            out.to_str().expect("utf-8"),
        ])
        .current_dir(repo(""))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("testbench latency");
    // Once round 1's loop has written its summary, break the loop config every later loop
    // segment reads: round 2 measures its floor and ping-pong (0.5 s each), then its loop
    // fails to start.
    let done = out.join("round1").join("loop").join("summary.json");
    let until = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !done.exists() {
        assert!(std::time::Instant::now() < until, "round 1 never ended");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::fs::write(out.join("loop.toml"), "[run]\nduration_s = \"ten\"\n").expect("break loop.toml");
    let o = child.wait_with_output().expect("latency ends");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    // Round 2's loop fails, or round 3's if this thread was too slow to break the file
    // before round 2's loop read it: the rounds before the failing one are written.
    let rep = json(&out.join("latency.json"));
    let rounds = rep["rounds"].as_array().expect("rounds");
    let complete = rounds.len();
    assert!((1..=2).contains(&complete), "{t}");
    assert!(t.contains(&format!("round {} of 3", complete + 1)), "{t}");
    assert!(t.contains(&format!("holds the {complete} complete round(s)")), "{t}");
    assert!(t.contains("run.duration_s"), "the cause is named: {t}");
    for r in rounds {
        assert_eq!(r["loops"][0]["ended"], "completed");
    }
    // 0.5 s at 1 kHz.
    assert_floor_periods(&rounds[0]["floor"], 500);
    let svg = std::fs::read_to_string(out.join("latency.svg")).expect("latency.svg");
    assert!(svg.starts_with("<svg"));
    let failed = format!("round{}", complete + 1);
    assert!(!out.join(failed).join("loop").join("summary.json").exists());
}
