//! The testbench's real-time runtime: everything that turns the plain-library plant and
//! controllers into processes that exchange samples on a clock over the wire contract.
//!
//! - [`clock`]: CLOCK_MONOTONIC, absolute sleeps and the spun tail of each tick;
//! - [`os`]: SCHED_FIFO, mlockall, CPU pinning and the stop flag (SIGINT/SIGTERM);
//! - [`stats`]: latency histograms (hdrhistogram) and their summaries;
//! - [`liveness`]: whether a peer process still runs (iceoryx2 node state, then the kernel);
//! - [`realtime_config`]: the `[realtime]` config section; [`bridge_config`]: `[bridge]`, the
//!   controller on another host (docs/cross-host.md);
//! - [`faults`]: fault injection specs (`[[faults]]`, `--fault`) and `[supervision]`;
//! - [`plant_loop`]: the plant side of the loop: ticks, answers, misses, policy, report;
//! - [`controller_loop`]: the controller side: wait for a sensor sample, step, answer;
//! - [`run_config`]: the whole run config (`[run]`, `[plant]`, `[scenario]`, `[noise]`,
//!   `[metrics]`, `[controller]`, `[realtime]`, `[[faults]]`, `[supervision]`), loaded with
//!   one-line errors naming file and field;
//! - [`closed_loop`]: the in-process loop: rig and controller stepped in lockstep, deterministic;
//! - [`timeseries`]: the CSV time series of a run, bit for bit;
//! - [`run_summary`]: `summary.json`, one typed layout for every command that runs the loop;
//! - [`replay`]: a recorded run re-run in process through its own or another controller;
//! - [`launcher`]: `testbench run`: plant-rt, controller-rt and the monitor as supervised
//!   children, their reports gathered into the run folder.
//!
//! The domain crates (`plant-rt`, `controller-rt`) hold no IPC, clock or OS code; this
//! crate is the only layer between them and iceoryx2 (docs/architecture.md).
#![warn(missing_docs)]

pub mod bridge_config;
pub mod clock;
pub mod closed_loop;
pub mod controller_loop;
pub mod faults;
pub mod launcher;
pub mod liveness;
pub mod os;
pub mod plant_loop;
pub mod plant_model;
pub mod realtime_config;
pub mod replay;
pub mod run_config;
pub mod run_summary;
pub mod stats;
pub mod timeseries;

pub use realtime_config::{LoopMode, MissPolicy, RealtimeConfig, WaitStrategy};

/// Steps (plant-rt) or answers (controller-rt) between two hand-overs of the kept info sample
/// (`plant_info`, `controller_info`) to recorders that subscribed since
/// (`update_connections`).
pub(crate) const INFO_CONNECT_EVERY: u64 = 64;
