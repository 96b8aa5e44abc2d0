//! What `testbench run` prints: the start line, and at the end the faults, the paper's
//! metrics, the timing report, the misses and the processes that failed.

use super::children::Children;
use super::options::{Plan, RunOptions};
use crate::run_summary::{FaultsReport, Misses, RunSummary, Timing};
use crate::stats::LatencySummary;
use std::path::Path;

/// The line that starts a run.
pub(super) fn print_start(plan: &Plan, opts: &RunOptions) {
    println!(
        "testbench run {} ({}): instance {}, {} mode, {}{}, folder {}",
        plan.config.display_name(),
        opts.config.display(),
        plan.instance,
        plan.realtime.mode.name(),
        plan.realtime.wait.name(),
        if opts.rt { ", --rt" } else { "" },
        plan.dir.display()
    );
}

/// The report at the end of a run, from its summary (written to `summary_path`).
pub(super) fn print_report(summary: &RunSummary, children: &Children, dir: &Path, summary_path: &Path) {
    let Some(run) = summary.launcher() else {
        return;
    };
    if let Some(f) = &run.faults {
        print_faults(f);
    }
    if let Some(m) = &summary.metrics {
        println!(
            "  t_y = {} s   t_L = {} s   y_max = {:.3} m   effort |u| = {:.3} N s   ended: {}",
            m.t_y,
            m.t_l,
            m.y_max_m,
            m.effort_abs_n_s,
            summary.ended.name()
        );
    }
    print_timing(&run.timing);
    println!("{}", misses_line(&run.misses));
    for p in children.all() {
        if !p.ok() {
            println!(
                "  {} failed: {} (log: {})",
                p.name,
                p.describe(),
                dir.join(format!("{}.log", p.name)).display()
            );
        }
    }
    println!("  wrote {}", summary_path.display());
}

fn print_faults(f: &FaultsReport) {
    if f.injected.is_empty() {
        return;
    }
    let t = &f.totals;
    println!(
        "faults: {} injected, {} detected, {} recovered{}",
        t.injected,
        t.detected,
        t.recovered,
        t.kill_detection_after_kill_ms
            .map(|s| format!("; controller kills detected within {:.2} ms of the SIGKILL", s.max))
            .unwrap_or_default()
    );
}

fn print_timing(t: &Timing) {
    println!(
        "timing ({}; plant {}, controller {}):",
        t.clock_source.as_deref().unwrap_or("CLOCK_MONOTONIC"),
        t.plant_scheduling.as_ref().map_or("-", |s| s.policy.as_str()),
        t.controller_scheduling.as_ref().map_or("-", |s| s.policy.as_str())
    );
    for (label, s) in [
        ("wake-up error", t.wakeup_error.as_ref()),
        ("round trip", Some(&t.round_trip)),
        ("controller step", t.controller_execution.as_ref()),
        ("controller rx->tx", Some(&t.controller_receive_to_publish)),
    ] {
        if let Some(line) = latency_line(label, s) {
            println!("{line}");
        }
    }
    if let Some(b) = &t.bridge {
        println!(
            "bridge ({} steps timed, {} with the controller's bridge's turnaround):",
            b.samples, b.turnaround_known
        );
        for ((_, label), s) in wire_contract::BRIDGE_MEASURES.iter().zip(&b.measures) {
            if let Some(line) = latency_line(label, Some(s)) {
                println!("{line}");
            }
        }
    }
}

/// One latency's line; none when it has no values.
fn latency_line(label: &str, s: Option<&LatencySummary>) -> Option<String> {
    let s = s.filter(|s| s.count > 0)?;
    Some(format!("  {label:<22} {}", s.line_us()))
}

fn misses_line(m: &Misses) -> String {
    format!(
        "  misses {} (late {}, missing {}, wrong sequence {}, not finite {}, out of range {}, bad version {}; longest streak {})",
        m.total, m.late, m.missing, m.wrong_sequence, m.not_finite, m.out_of_range, m.bad_version, m.max_consecutive
    )
}

/// The launcher's exit status: 130 after Ctrl-C, 3 when an injected fault killed plant-rt,
/// 0 when every process ended well, otherwise the first failing process's exit status (1
/// if it has none that fits). `ends`: `(ok, exit code)` of plant, controller, monitor.
pub(super) fn exit_status(interrupted: bool, plant_killed_by_fault: bool, ends: &[(bool, Option<i32>)]) -> u8 {
    if interrupted {
        return 130;
    }
    if plant_killed_by_fault {
        // The run could not complete: the plant is lost (exit status 3, like controller-rt's).
        return 3;
    }
    if ends.iter().all(|(ok, _)| *ok) {
        return 0;
    }
    ends.iter()
        .filter(|(ok, _)| !ok)
        .find_map(|(_, code)| *code)
        .filter(|&c| c > 0 && c < 256)
        .unwrap_or(1) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::LatencyRecorder;

    #[test]
    fn a_latency_line_shows_the_summary_in_us_and_nothing_when_empty() {
        let mut r = LatencyRecorder::new();
        r.record(50_000);
        let line = latency_line("round trip", Some(&r.summary())).expect("a line");
        assert!(
            line.starts_with("  round trip             min 50.0  mean 50.0"),
            "{line}"
        );
        assert!(line.ends_with("us  (n = 1)"), "{line}");
        assert_eq!(latency_line("x", Some(&LatencyRecorder::new().summary())), None);
        assert_eq!(latency_line("x", None), None);
    }

    #[test]
    fn the_exit_status_says_interrupted_plant_lost_or_the_first_failure() {
        let all_ok = [(true, Some(0)), (true, None)];
        assert_eq!(exit_status(true, false, &all_ok), 130);
        assert_eq!(exit_status(false, true, &all_ok), 3);
        assert_eq!(exit_status(false, false, &all_ok), 0);
        let failed = [(true, Some(0)), (false, Some(4)), (false, Some(1))];
        assert_eq!(
            exit_status(false, false, &failed),
            4,
            "the first failing process's status"
        );
        assert_eq!(exit_status(false, false, &[(false, None)]), 1, "killed by a signal");
        assert_eq!(exit_status(false, false, &[(false, Some(300))]), 1);
    }

    #[test]
    fn the_misses_line_names_every_kind() {
        let m = Misses {
            total: 4,
            missing: 1,
            not_finite: 3,
            max_consecutive: 3,
            ..Misses::default()
        };
        assert_eq!(
            misses_line(&m),
            "  misses 4 (late 0, missing 1, wrong sequence 0, not finite 3, out of range 0, bad version 0; longest streak 3)"
        );
    }
}
