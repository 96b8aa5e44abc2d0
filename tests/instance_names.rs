//! Instance names at the documented limit: a 64-character name runs a whole lockstep loop
//! with the event listeners (`wait = "event"`, where a Unix socket path holds the instance's
//! root path and prefix) and busy-polling, and a 65-character name is refused at start in one
//! line before anything is created. Each test has its own 64-character instance.

#[path = "support/processes.rs"]
mod processes;

use processes::{config_variant, json, no_leftovers, repo};
use std::process::{Command, Stdio};
use std::time::Duration;
use wire_contract::MAX_INSTANCE_LEN;

/// A name of exactly `len` characters of its own for a test: `n_<test>_<pid>_` padded with
/// `x` (the test and pid part keeps parallel tests and test binaries apart).
fn instance_of_len(test: &str, len: usize) -> String {
    let base = format!("{}_", processes::instance("n", test));
    assert!(base.len() < len, "{base} is already {} characters", base.len());
    format!("{base:x<len$}")
}

/// Removes an instance's shared memory when dropped, so that a failing test leaves none behind
/// (a passing one has none left: it checks that with [`no_leftovers`] first).
struct RemoveOnDrop<'a>(&'a str);

impl Drop for RemoveOnDrop<'_> {
    fn drop(&mut self) {
        let _ = wire_contract::instance::remove_leftovers(self.0);
    }
}

/// Scenario 1 with Comp1, 2 s instead of 60 (2000 lockstep steps).
fn short_config(dir: &std::path::Path) -> std::path::PathBuf {
    config_variant(
        "configs/scenario1_comp1.toml",
        dir,
        &[("duration_s = 60.0", "duration_s = 2.0")],
        "",
    )
}

/// `testbench run --mode lockstep --wait WAIT` on a 64-character instance completes, equals
/// the in-process run bit for bit and leaves no shared memory behind.
fn lockstep_run_at_the_limit(test: &str, wait: &str, monitor: bool) {
    let dir = processes::scratch(&format!("names-{test}"));
    let inst = instance_of_len(test, MAX_INSTANCE_LEN);
    assert_eq!(inst.len(), 64);
    let _cleanup = RemoveOnDrop(&inst);
    let cfg = short_config(&dir);
    processes::simulate(&cfg, &dir.join("sim"));
    let expected = std::fs::read(dir.join("sim/timeseries.csv")).expect("in-process csv");
    let out = dir.join("run");
    let mut run = processes::testbench_run(&cfg, &inst, &out);
    run.args(["--mode", "lockstep", "--wait", wait]);
    if !monitor {
        run.arg("--no-monitor");
    }
    let mut child = run.stderr(Stdio::piped()).spawn().expect("testbench run");
    let st = processes::wait(&mut child, "testbench run", Duration::from_secs(120));
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    let logs = ["plant-rt.log", "controller-rt.log"]
        .map(|l| format!("--- {l}\n{}", processes::read(&out.join(l))))
        .join("\n");
    assert!(st.success(), "{wait}, {inst}: {st}\n{stderr}\n{logs}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["steps"], 2_000, "{wait}");
    assert_eq!(s["mode"], "lockstep");
    assert_eq!(s["misses"]["total"], 0, "{wait}");
    let got = std::fs::read(out.join("timeseries.csv")).expect("csv");
    assert!(got == expected, "{wait}: lockstep over IPC differs from in-process");
    if monitor {
        assert!(
            out.join("recording.rrd").is_file(),
            "{wait}: the monitor wrote no recording"
        );
    }
    no_leftovers(&inst);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_64_character_instance_runs_lockstep_with_event_listeners() {
    lockstep_run_at_the_limit("event", "event", true);
}

#[test]
fn a_64_character_instance_runs_lockstep_busy_polling() {
    lockstep_run_at_the_limit("busy", "busy-poll", false);
}

#[test]
fn a_65_character_instance_is_refused_at_start_in_one_line() {
    let dir = processes::scratch("names-refused");
    let inst = instance_of_len("refused", MAX_INSTANCE_LEN + 1);
    assert_eq!(inst.len(), 65);
    let cfg = repo("configs/scenario1_comp1.toml");
    let out = dir.join("run");
    let runs: [(&str, Command); 3] = [
        ("plant-rt", processes::plant_rt(&inst, &cfg)),
        ("controller-rt", processes::controller_rt(&inst, &cfg)),
        ("testbench run", {
            let mut c = processes::testbench_run(&cfg, &inst, &out);
            c.args(["--mode", "lockstep", "--wait", "event"]);
            c
        }),
    ];
    for (what, mut cmd) in runs {
        let o = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).output().expect(what);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {}\n{err}", o.status);
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
        assert!(err.contains(&format!("\"{inst}\"")), "{what} names the instance: {err}");
        assert!(err.contains("65 characters"), "{what} says what is wrong: {err}");
        assert!(err.contains("1 to 64 characters"), "{what} names the limit: {err}");
        assert!(
            o.stdout.is_empty(),
            "{what} printed: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        // Refused before any resource: no shared memory, no root path, no run folder.
        no_leftovers(&inst);
        assert!(!out.exists(), "{what} created {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
