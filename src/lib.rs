//! The testbench library: the analyses and the reproduction over the runtime's run config and
//! in-process loop (`hil_runtime::{run_config, closed_loop}`). The `testbench` binary is a
//! thin CLI over it and the runtime.
//!
//! - [`stability`]: closed-loop eigenvalues and stable parameter ranges by bisection.
//! - [`bridge_cli`]: `testbench bridge`: one host's end of the Zenoh bridge (docs/cross-host.md).
//! - [`latency`]: `testbench latency`: the host's floor, the bare ping-pong and the loop, as ratios.
//! - [`paper_check`]: the printed compensators checked against the paper's own claims.
//! - [`replay`]: `testbench replay`: a recorded run replayed through its own or another controller.
//! - [`reproduction`]: robustness sweeps, Monte Carlo and the paper's section V in one command.
#![warn(missing_docs)]

pub mod bridge_cli;
pub mod latency;
pub mod paper_check;
pub mod replay;
pub mod reproduction;
pub mod stability;
