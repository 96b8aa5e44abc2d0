//! The host's floor: how late a thread that sleeps to an absolute time wakes, with nothing
//! of the testbench running. `cyclictest` (Debian `rt-tests`) where it is installed, else the
//! same measurement of the project's own: one thread, `clock_nanosleep(TIMER_ABSTIME)` to
//! `t0 + n T` on CLOCK_MONOTONIC, the wake-up minus the due time recorded at every period, at
//! the scheduling the loop's plant gets (SCHED_FIFO at its priority and on its CPU with
//! `--rt`, with locked memory), as `cyclictest -m -p PRIO -a CPU -i T -t 1` does.
//!
//! cyclictest and a fixed-step loop meet a stall differently. After a wake-up `L` late,
//! cyclictest moves its next due time past the present, so a stall of many periods gives it
//! one late sample. A fixed-step loop (the plant, and the own thread here) runs every period,
//! each late: the periods the stall covered give the samples `L - P, L - 2P, ...`. At 1 kHz a
//! stall rarely covers a period; at 10 kHz a 1 ms stall is one cyclictest sample and ten late
//! ticks. The floor is the host as a fixed-step loop meets it, so cyclictest's histogram is
//! read with those samples added (`catch_up_samples`), and its wake-up quantiles and its
//! count beyond the deadline are those of a thread that runs every period.
//!
//! A loop whose plant and controller are pinned to two CPUs is on time only if both CPUs
//! are: the floor is then measured on both at once (`cyclictest -t 2 -a A,B`, or two own
//! threads). The plant's CPU gives the floor of the plant's wake-up error; the wake-ups
//! beyond the deadline are counted on each CPU and summed.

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
    /// The CPU the controller runs on, if pinned to another CPU than the plant: measured
    /// at the same time.
    pub controller_cpu: Option<usize>,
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
    /// Wake-up latency on the plant's CPU, ns.
    pub latency: LatencySummary,
    /// Wake-ups on the plant's CPU later than the loop's deadline after their due time.
    pub beyond_deadline: u64,
    /// Of `latency`'s samples, those added for the periods cyclictest skipped after a late
    /// wake-up (0 for the own thread, which runs every period).
    pub catch_up_samples: u64,
    /// The controller's CPU, measured at the same time, when it is not the plant's.
    pub controller_cpu: Option<CpuFloor>,
}

impl Floor {
    /// Wake-ups later than the deadline on every CPU the loop runs on: a loop on two CPUs is
    /// late when either is.
    pub fn beyond_deadline_on_every_cpu(&self) -> u64 {
        self.beyond_deadline + self.controller_cpu.as_ref().map_or(0, |c| c.beyond_deadline)
    }

    /// The samples added for the periods cyclictest skipped, on every CPU measured.
    pub fn catch_up_samples_on_every_cpu(&self) -> u64 {
        self.catch_up_samples + self.controller_cpu.as_ref().map_or(0, |c| c.catch_up_samples)
    }
}

/// The floor of one more CPU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CpuFloor {
    /// The CPU.
    pub cpu: usize,
    /// Wake-up latency, ns.
    pub latency: LatencySummary,
    /// Wake-ups later than the loop's deadline.
    pub beyond_deadline: u64,
    /// Samples added for the periods cyclictest skipped ([`Floor::catch_up_samples`]).
    pub catch_up_samples: u64,
}

impl FloorSpec {
    /// The CPUs measured, in the order of cyclictest's threads (ascending, as `-a` assigns
    /// them), when the controller has a CPU of its own.
    fn two_cpus(&self) -> Option<[usize; 2]> {
        match (self.cpu, self.controller_cpu) {
            (Some(p), Some(c)) if p != c => Some([p.min(c), p.max(c)]),
            _ => None,
        }
    }
}

/// One CPU's histogram.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Wake-up latency of every period, ns.
    pub latency: LatencySummary,
    /// Periods whose wake-up was later than the deadline.
    pub beyond_deadline: u64,
    /// Samples added for the periods cyclictest skipped.
    pub catch_up_samples: u64,
}

/// The floor from the plant's CPU's column and, when measured, the controller's.
fn assemble(spec: &FloorSpec, method: FloorMethod, columns: Vec<Column>) -> Result<Floor, String> {
    let (plant, controller) = match spec.two_cpus() {
        Some(cpus) => {
            let n = columns.len();
            let Ok([first, second]) = <[Column; 2]>::try_from(columns) else {
                return Err(format!("cyclictest printed {n} histogram(s) for two threads"));
            };
            // cyclictest's threads take the CPUs in ascending order.
            let (plant, other) = if spec.cpu == Some(cpus[0]) {
                (first, second)
            } else {
                (second, first)
            };
            let controller = spec.controller_cpu.map(|cpu| CpuFloor {
                cpu,
                latency: other.latency,
                beyond_deadline: other.beyond_deadline,
                catch_up_samples: other.catch_up_samples,
            });
            (plant, controller)
        }
        None => match columns.into_iter().next() {
            Some(c) => (c, None),
            None => return Err("cyclictest printed no histogram".into()),
        },
    };
    Ok(Floor {
        method,
        latency: plant.latency,
        beyond_deadline: plant.beyond_deadline,
        catch_up_samples: plant.catch_up_samples,
        controller_cpu: controller,
    })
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
    let two = spec.two_cpus();
    let threads = if two.is_some() { "2" } else { "1" };
    let mut args: Vec<String> = vec!["-q".into(), "-t".into(), threads.into()];
    args.extend(["-i".into(), (spec.period_ns / 1000).max(1).to_string()]);
    match spec.fifo_priority {
        Some(p) => args.extend(["-m".into(), "-p".into(), p.to_string()]),
        None => args.extend(["-p".into(), "0".into()]),
    }
    match (two, spec.cpu) {
        (Some([a, b]), _) => args.extend(["-a".into(), format!("{a},{b}")]),
        (None, Some(c)) => args.extend(["-a".into(), c.to_string()]),
        (None, None) => {}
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
    let columns = parse_histograms(&text, spec.deadline_ns, spec.period_ns)?;
    let method = FloorMethod::Cyclictest {
        command: format!("cyclictest {}", args.join(" ")),
    };
    assemble(spec, method, columns)
}

/// cyclictest's `-h` output: lines `USEC COUNT...` (1 us buckets, `USEC <= v < USEC + 1`, a
/// column per thread), then `# Max Latencies: N...` and `# Histogram Overflows: N...`
/// (values beyond the histogram, recorded at the maximum). Values are recorded at the middle
/// of their bucket. A sample `L` of at least one period `period_ns` stands for the periods
/// cyclictest skipped after it as well: `L - P, L - 2P, ...` down to the last that is not
/// negative are added (see the module's documentation). Returns each thread's column, the
/// count later than `deadline_ns` included.
pub fn parse_histograms(text: &str, deadline_ns: u64, period_ns: u64) -> Result<Vec<Column>, String> {
    // A line with a token that is not a number is not one of these lines (all or nothing,
    // so that the columns never shift).
    let numbers = |v: &str| -> Option<Vec<u64>> { v.split_whitespace().map(|v| v.parse().ok()).collect() };
    let period_ns = period_ns.max(1);
    #[derive(Default)]
    struct Acc {
        rec: LatencyRecorder,
        beyond: u64,
        catch_up: u64,
    }
    impl Acc {
        /// `n` samples of `ns`, each with the periods it overran.
        fn record(&mut self, ns: u64, n: u64, deadline_ns: u64, period_ns: u64) {
            for j in 0..=ns / period_ns {
                let late = ns - j * period_ns;
                self.rec.record_n(late, n);
                if late > deadline_ns {
                    self.beyond = self.beyond.saturating_add(n);
                }
            }
            self.catch_up = self.catch_up.saturating_add(n.saturating_mul(ns / period_ns));
        }
    }
    let mut accs: Vec<Acc> = Vec::new();
    let mut max_us: Vec<u64> = Vec::new();
    let mut overflows: Vec<u64> = Vec::new();
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("# Max Latencies:") {
            max_us = numbers(v).unwrap_or_default();
        } else if let Some(v) = line.strip_prefix("# Histogram Overflows:") {
            overflows = numbers(v).unwrap_or_default();
        } else if !line.starts_with('#') {
            let Some(f) = numbers(line) else { continue };
            let Some((us, counts)) = f.split_first() else { continue };
            for (i, &n) in counts.iter().enumerate() {
                if accs.len() <= i {
                    accs.resize_with(i + 1, Acc::default);
                }
                accs[i].record(us.saturating_mul(1000).saturating_add(500), n, deadline_ns, period_ns);
            }
        }
    }
    for (i, acc) in accs.iter_mut().enumerate() {
        let n = overflows.get(i).copied().unwrap_or(0);
        let ns = max_us.get(i).copied().unwrap_or(10_000).saturating_mul(1000);
        acc.record(ns, n, deadline_ns, period_ns);
    }
    if accs.iter().all(|a| a.rec.count() == 0) {
        return Err("cyclictest printed no histogram".into());
    }
    Ok(accs
        .iter()
        .map(|a| Column {
            latency: a.rec.summary(),
            beyond_deadline: a.beyond,
            catch_up_samples: a.catch_up,
        })
        .collect())
}

fn own_thread(spec: &FloorSpec, why: String) -> anyhow::Result<Floor> {
    let cpus: Vec<Option<usize>> = match spec.two_cpus() {
        Some([a, b]) => vec![Some(a), Some(b)],
        None => vec![spec.cpu],
    };
    let handles = cpus
        .into_iter()
        .map(|cpu| {
            let spec = *spec;
            std::thread::Builder::new().name("floor".into()).spawn(move || {
                let rt = spec.fifo_priority.is_some();
                let _sched = hil_runtime::os::prepare("floor", rt, spec.fifo_priority.unwrap_or(1), cpu);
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
                Column {
                    latency: rec.summary(),
                    beyond_deadline: beyond,
                    catch_up_samples: 0,
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut columns = Vec::new();
    for h in handles {
        columns.push(h.join().map_err(|_| anyhow::anyhow!("the floor thread panicked"))?);
    }
    assemble(spec, FloorMethod::OwnThread { why }, columns).map_err(anyhow::Error::msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclictest_histograms_are_read_with_their_overflows() {
        let text = "# /dev/cpu_dma_latency set to 0us\n000000 000000\n000003 000010\n000004 000005\n\
                    000600 000001\n# Total: 000000017\n# Min Latencies: 00003\n# Avg Latencies: 00004\n\
                    # Max Latencies: 12000\n# Histogram Overflows: 00001\n";
        // At a 20 ms period no sample overran a period: nothing is added.
        let columns = parse_histograms(text, 500_000, 20_000_000).expect("parsed");
        assert_eq!(columns.len(), 1);
        let Column {
            latency: s,
            beyond_deadline: beyond,
            catch_up_samples,
        } = columns[0].clone();
        assert_eq!((s.count, catch_up_samples), (17, 0));
        // 3.5 us is recorded for the bucket `3` (hdrhistogram keeps 3 digits).
        assert!((3_490..=3_510).contains(&s.min_ns), "{}", s.min_ns);
        assert!(
            s.max_ns >= 11_990_000,
            "the overflow is recorded at the maximum: {}",
            s.max_ns
        );
        assert_eq!(beyond, 2, "600 us and the overflow are beyond a 500 us deadline");
        assert!(parse_histograms("# nothing\n", 1, 1).is_err());
    }

    /// cyclictest skips the periods a late wake-up overran; the loop runs each of them late.
    /// One sample 1 000.5 us late at a 100 us period stands for ten more, 900.5 .. 0.5 us
    /// late; with a 50 us deadline all but the last are beyond it.
    #[test]
    fn a_late_cyclictest_sample_stands_for_the_periods_it_skipped() {
        let text = "000010 000100\n001000 000001\n# Max Latencies: 01000\n# Histogram Overflows: 00000\n";
        let columns = parse_histograms(text, 50_000, 100_000).expect("parsed");
        let c = &columns[0];
        assert_eq!(c.catch_up_samples, 10);
        assert_eq!(c.latency.count, 100 + 1 + 10);
        assert_eq!(c.beyond_deadline, 10, "1000.5, 900.5, ..., 100.5 us; not 0.5 us");
        // The own thread and a loop see the same stall as these eleven samples.
        let own: Vec<u64> = (0..=10).map(|j| 1_000_500 - j * 100_000).collect();
        assert_eq!(own.iter().filter(|&&l| l > 50_000).count() as u64, c.beyond_deadline);
        // At 1 kHz the same sample overran one period, by 0.5 us: one late tick, as before.
        let slow = parse_histograms(text, 500_000, 1_000_000).expect("parsed");
        assert_eq!((slow[0].catch_up_samples, slow[0].beyond_deadline), (1, 1));
    }

    #[test]
    fn cyclictest_runs_at_the_loops_rate_scheduling_and_cpu() {
        let spec = FloorSpec {
            period_ns: 100_000,
            seconds: 2.0,
            fifo_priority: Some(80),
            cpu: Some(1),
            controller_cpu: None,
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
    fn a_loop_on_two_cpus_gets_the_floor_of_both_and_their_late_wake_ups_summed() {
        let spec = FloorSpec {
            period_ns: 100_000,
            seconds: 1.0,
            fifo_priority: Some(80),
            cpu: Some(1),
            controller_cpu: Some(0),
            deadline_ns: 50_000,
        };
        assert_eq!(
            cyclictest_args(&spec).join(" "),
            "-q -t 2 -i 100 -m -p 80 -a 0,1 -l 10000 -h 10000",
            "threads take the CPUs in ascending order"
        );
        // Thread 0 (CPU 0, the controller's): 3 wake-ups at 5 us, one at 70 us, one overflow.
        // Thread 1 (CPU 1, the plant's): 4 at 6 us, 2 at 60 us.
        let text = "000005 000003 000000\n000006 000000 000004\n000060 000000 000002\n000070 000001 000000\n\
                    # Max Latencies: 12000 00060\n# Histogram Overflows: 00001 00000\n";
        let columns = parse_histograms(text, spec.deadline_ns, spec.period_ns).expect("parsed");
        assert_eq!(columns.len(), 2);
        let f = assemble(&spec, FloorMethod::OwnThread { why: "test".into() }, columns).expect("floor");
        assert_eq!(f.latency.count, 6, "the plant's CPU is the second column");
        let c = f.controller_cpu.as_ref().expect("the controller's CPU");
        // The overflow, 12 ms late, overran 120 periods of 100 us: 12.0, 11.9, ..., 0.1 ms
        // are beyond the deadline, and the 0.0 ms sample is not.
        assert_eq!(c.catch_up_samples, 120);
        assert_eq!((c.cpu, c.latency.count, c.beyond_deadline), (0, 5 + 120, 1 + 120));
        assert_eq!(f.beyond_deadline, 2, "the plant's CPU: 60 us twice");
        assert_eq!(f.catch_up_samples, 0);
        assert_eq!(f.beyond_deadline_on_every_cpu(), 2 + 121, "both CPUs' late wake-ups");
        // The same CPU for both, or an unpinned controller: one thread, as before.
        for controller_cpu in [Some(1), None] {
            let one = FloorSpec { controller_cpu, ..spec };
            assert!(cyclictest_args(&one).join(" ").starts_with("-q -t 1 "));
        }
        let short = assemble(
            &spec,
            FloorMethod::OwnThread { why: "t".into() },
            vec![Column {
                latency: f.latency.clone(),
                beyond_deadline: 0,
                catch_up_samples: 0,
            }],
        );
        assert!(short.is_err(), "one histogram for two threads is an error, not a guess");
    }

    #[test]
    fn cyclictest_measures_both_cpus_where_it_is_installed() {
        if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
            eprintln!("skipped: one CPU");
            return;
        }
        let spec = FloorSpec {
            period_ns: 1_000_000,
            seconds: 0.05,
            fifo_priority: None,
            cpu: Some(1),
            controller_cpu: Some(0),
            deadline_ns: 500_000,
        };
        match cyclictest(&spec) {
            // 50 periods on each CPU, and for a wake-up late by a period or more the periods
            // cyclictest skipped after it (at SCHED_OTHER beside the other tests, that happens).
            Ok(f) => {
                assert_eq!(f.latency.count, 50 + f.catch_up_samples);
                let c = f.controller_cpu.as_ref().expect("the controller's CPU");
                assert_eq!((c.cpu, c.latency.count), (0, 50 + c.catch_up_samples));
            }
            // Only a missing cyclictest skips (CI installs it): a two-thread run it cannot
            // read is a failure.
            Err(why) if why.starts_with("cyclictest not run") => eprintln!("skipped: {why}"),
            Err(why) => panic!("{why}"),
        }
    }

    #[test]
    fn the_own_thread_measures_every_period() {
        let spec = FloorSpec {
            period_ns: 1_000_000,
            seconds: 0.05,
            fifo_priority: None,
            cpu: None,
            controller_cpu: None,
            deadline_ns: 500_000,
        };
        let f = own_thread(&spec, "test".into()).expect("measured");
        assert_eq!(f.latency.count, 50);
        assert!(f.beyond_deadline <= 50);
        assert!(f.controller_cpu.is_none());
        if std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2 {
            let two = FloorSpec {
                cpu: Some(1),
                controller_cpu: Some(0),
                ..spec
            };
            let f = own_thread(&two, "test".into()).expect("measured");
            assert_eq!(f.latency.count, 50);
            let c = f.controller_cpu.as_ref().expect("the controller's CPU measured too");
            assert_eq!((c.cpu, c.latency.count), (0, 50));
            assert!(f.beyond_deadline <= 100);
        }
    }
}
