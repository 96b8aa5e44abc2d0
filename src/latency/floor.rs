//! The host's floor: how late a thread that sleeps to an absolute time wakes, with nothing
//! of the testbench running. `cyclictest` (Debian `rt-tests`) where it is installed, else the
//! same measurement of the project's own: one thread, `clock_nanosleep(TIMER_ABSTIME)` to
//! `t0 + n T` on CLOCK_MONOTONIC, the wake-up minus the due time recorded at every period, at
//! the scheduling the loop's plant gets (SCHED_FIFO at its priority and on its CPU with
//! `--rt`, with locked memory), as `cyclictest -m -p PRIO -a CPU -i T -t 1` does.

use hil_runtime::clock::{monotonic_ns, sleep_until_ns};
use hil_runtime::stats::{LatencyRecorder, LatencySummary};
use serde::Serialize;
use std::process::{Command, Stdio};

/// How the floor is measured: the loop's plant's scheduling, rate and length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorSpec {
    /// Period, ns.
    pub period_ns: u64,
    /// Length, s.
    pub seconds: f64,
    /// SCHED_FIFO at this priority (and mlockall); `None`: SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// The CPU the plant runs on, if pinned.
    pub cpu: Option<usize>,
    /// Wake-ups later than this count as "beyond the deadline", ns.
    pub deadline_ns: u64,
}

/// Which measurement gave the floor.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum FloorMethod {
    /// cyclictest, with its command line.
    Cyclictest {
        /// The arguments it was run with.
        command: String,
    },
    /// The project's own sleeping thread (cyclictest missing or refused: why).
    OwnThread {
        /// Why cyclictest was not used.
        why: String,
    },
}

/// The floor of one segment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Floor {
    /// How it was measured.
    #[serde(flatten)]
    pub method: FloorMethod,
    /// Wake-up latency, ns.
    pub latency: LatencySummary,
    /// Wake-ups later than the loop's deadline after their due time.
    pub beyond_deadline: u64,
}

/// Measures the floor: cyclictest if it runs, else the own thread.
pub fn measure(spec: &FloorSpec) -> anyhow::Result<Floor> {
    match cyclictest(spec) {
        Ok(f) => Ok(f),
        Err(why) => own_thread(spec, why),
    }
}

/// cyclictest's arguments for `spec` (histogram in 1 us buckets up to 10 ms, quiet).
pub fn cyclictest_args(spec: &FloorSpec) -> Vec<String> {
    let mut args: Vec<String> = vec!["-q".into(), "-t".into(), "1".into()];
    args.extend(["-i".into(), (spec.period_ns / 1000).max(1).to_string()]);
    match spec.fifo_priority {
        Some(p) => args.extend(["-m".into(), "-p".into(), p.to_string()]),
        None => args.extend(["-p".into(), "0".into()]),
    }
    if let Some(c) = spec.cpu {
        args.extend(["-a".into(), c.to_string()]);
    }
    let loops = (spec.seconds * 1e9 / spec.period_ns as f64).round().max(1.0) as u64;
    args.extend(["-l".into(), loops.to_string(), "-h".into(), "10000".into()]);
    args
}

fn cyclictest(spec: &FloorSpec) -> Result<Floor, String> {
    let args = cyclictest_args(spec);
    let out = Command::new("cyclictest")
        .args(&args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cyclictest not run ({e}; Debian package rt-tests)"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let first = err.lines().find(|l| !l.trim().is_empty()).unwrap_or("no message");
        return Err(format!("cyclictest failed ({}: {first})", out.status));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let parsed = parse_histogram(&text, spec.deadline_ns)?;
    Ok(Floor {
        method: FloorMethod::Cyclictest {
            command: format!("cyclictest {}", args.join(" ")),
        },
        latency: parsed.0,
        beyond_deadline: parsed.1,
    })
}

/// cyclictest's `-h` output: lines `USEC COUNT` (1 us buckets, `USEC <= v < USEC + 1`), then
/// `# Max Latencies: N` and `# Histogram Overflows: N` (values beyond the histogram, recorded
/// at the maximum). Values are recorded at the middle of their bucket. Returns the summary and
/// the count later than `deadline_ns`.
pub fn parse_histogram(text: &str, deadline_ns: u64) -> Result<(LatencySummary, u64), String> {
    let mut rec = LatencyRecorder::new();
    let mut beyond = 0u64;
    let mut max_us: Option<u64> = None;
    let mut overflows = 0u64;
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("# Max Latencies:") {
            max_us = v.split_whitespace().next().and_then(|v| v.parse().ok());
        } else if let Some(v) = line.strip_prefix("# Histogram Overflows:") {
            overflows = v.split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or(0);
        } else if !line.starts_with('#') {
            let mut f = line.split_whitespace();
            if let (Some(Ok(us)), Some(Ok(n))) = (f.next().map(str::parse::<u64>), f.next().map(str::parse::<u64>)) {
                let ns = us * 1000 + 500;
                for _ in 0..n {
                    rec.record(ns);
                }
                if ns > deadline_ns {
                    beyond += n;
                }
            }
        }
    }
    if overflows > 0 {
        let ns = max_us.unwrap_or(10_000) * 1000;
        for _ in 0..overflows {
            rec.record(ns);
        }
        if ns > deadline_ns {
            beyond += overflows;
        }
    }
    if rec.count() == 0 {
        return Err("cyclictest printed no histogram".into());
    }
    Ok((rec.summary(), beyond))
}

fn own_thread(spec: &FloorSpec, why: String) -> anyhow::Result<Floor> {
    let spec = *spec;
    let handle = std::thread::Builder::new().name("floor".into()).spawn(move || {
        let rt = spec.fifo_priority.is_some();
        let _sched = hil_runtime::os::prepare("floor", rt, spec.fifo_priority.unwrap_or(1), spec.cpu);
        let n = (spec.seconds * 1e9 / spec.period_ns as f64).round().max(1.0) as u64;
        let mut rec = LatencyRecorder::new();
        let mut beyond = 0u64;
        let t0 = monotonic_ns() + spec.period_ns;
        for i in 0..n {
            let due = t0 + i * spec.period_ns;
            sleep_until_ns(due);
            let late = monotonic_ns().saturating_sub(due);
            rec.record(late);
            if late > spec.deadline_ns {
                beyond += 1;
            }
        }
        (rec.summary(), beyond)
    })?;
    let (latency, beyond_deadline) = handle
        .join()
        .map_err(|_| anyhow::anyhow!("the floor thread panicked"))?;
    Ok(Floor {
        method: FloorMethod::OwnThread { why },
        latency,
        beyond_deadline,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclictest_histograms_are_read_with_their_overflows() {
        let text = "# /dev/cpu_dma_latency set to 0us\n000000 000000\n000003 000010\n000004 000005\n\
                    000600 000001\n# Total: 000000017\n# Min Latencies: 00003\n# Avg Latencies: 00004\n\
                    # Max Latencies: 12000\n# Histogram Overflows: 00001\n";
        let (s, beyond) = parse_histogram(text, 500_000).expect("parsed");
        assert_eq!(s.count, 17);
        // 3.5 us is recorded for the bucket `3` (hdrhistogram keeps 3 digits).
        assert!((3_490..=3_510).contains(&s.min_ns), "{}", s.min_ns);
        assert!(
            s.max_ns >= 11_990_000,
            "the overflow is recorded at the maximum: {}",
            s.max_ns
        );
        assert_eq!(beyond, 2, "600 us and the overflow are beyond a 500 us deadline");
        assert!(parse_histogram("# nothing\n", 1).is_err());
    }

    #[test]
    fn cyclictest_runs_at_the_loops_rate_scheduling_and_cpu() {
        let spec = FloorSpec {
            period_ns: 100_000,
            seconds: 2.0,
            fifo_priority: Some(80),
            cpu: Some(1),
            deadline_ns: 50_000,
        };
        assert_eq!(
            cyclictest_args(&spec).join(" "),
            "-q -t 1 -i 100 -m -p 80 -a 1 -l 20000 -h 10000"
        );
        let other = FloorSpec {
            fifo_priority: None,
            cpu: None,
            period_ns: 1_000_000,
            ..spec
        };
        assert_eq!(
            cyclictest_args(&other).join(" "),
            "-q -t 1 -i 1000 -p 0 -l 2000 -h 10000"
        );
    }

    #[test]
    fn the_own_thread_measures_every_period() {
        let spec = FloorSpec {
            period_ns: 1_000_000,
            seconds: 0.05,
            fifo_priority: None,
            cpu: None,
            deadline_ns: 500_000,
        };
        let f = own_thread(&spec, "test".into()).expect("measured");
        assert_eq!(f.latency.count, 50);
        assert!(f.beyond_deadline <= 50);
    }
}
