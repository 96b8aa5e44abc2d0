//! The testbench's real-time runtime: everything that turns the plain-library plant and
//! controllers into processes that exchange samples on a clock over the wire contract.
//!
//! - [`clock`]: CLOCK_MONOTONIC, absolute sleeps and the spun tail of each tick;
//! - [`os`]: SCHED_FIFO, mlockall, CPU pinning and the stop flag (SIGINT/SIGTERM);
//! - [`stats`]: latency histograms (hdrhistogram) and their summaries;
//! - [`liveness`]: whether a peer process still runs (iceoryx2 node state, then the kernel);
//! - [`realtime_config`]: the `[realtime]` config section;
//! - [`faults`]: fault injection specs (`[[faults]]`, `--fault`) and `[supervision]`;
//! - [`plant_loop`]: the plant side of the loop: ticks, answers, misses, policy, report;
//! - [`controller_loop`]: the controller side: wait for a sensor sample, step, answer.
//!
//! The domain crates (`plant-rt`, `controller-rt`) hold no IPC, clock or OS code; this
//! crate is the only layer between them and iceoryx2 (docs/architecture.md).
#![warn(missing_docs)]

pub mod clock;
pub mod controller_loop;
pub mod faults;
pub mod liveness;
pub mod os;
pub mod plant_loop;
pub mod realtime_config;
pub mod stats;

pub use realtime_config::{LoopMode, MissPolicy, RealtimeConfig, WaitStrategy};
