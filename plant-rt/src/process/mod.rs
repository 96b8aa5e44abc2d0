//! The plant-rt process as library code: the plant side of the real-time loop over the wire
//! contract. The `plant-rt` binary of the testbench package is a thin CLI over [`run::run`].
//!
//! - [`config`]: the config sections plant-rt owns, read from a whole run config file;
//! - [`clock`]: CLOCK_MONOTONIC, absolute sleeps and the spun tail of each tick;
//! - [`os`]: SCHED_FIFO, mlockall, CPU pinning and the stop flag (SIGINT/SIGTERM);
//! - [`stats`]: latency histograms (hdrhistogram) and their summaries;
//! - [`run`]: the loop itself: ticks, answers, misses, policy, liveness, report.

pub mod clock;
pub mod config;
pub mod os;
pub mod run;
pub mod stats;
