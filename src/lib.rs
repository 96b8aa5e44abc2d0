//! The testbench library: the run configuration, the in-process closed loop, the paper's
//! metrics, stability analysis and the paper self-check. The `testbench` binary is a thin
//! CLI over it.
//!
//! - [`config`]: the whole run config (`[run]`, `[plant]`, `[scenario]`, `[noise]`,
//!   `[metrics]`, `[controller]`), loaded with one-line errors naming file and field.
//! - [`closed_loop`]: plant, noise and controller stepped in lockstep, deterministic.
//! - [`stability`]: closed-loop eigenvalues and stable parameter ranges by bisection.
//! - [`paper_check`]: the printed compensators checked against the paper's own claims.
//! - [`reproduction`]: robustness sweeps, Monte Carlo and the paper's section V in one command.
//! - [`run_summary`]: `summary.json`, one typed layout for every command that runs the loop.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod config;
pub mod paper_check;
pub mod reproduction;
pub mod run_summary;
pub mod stability;
pub mod timeseries;
