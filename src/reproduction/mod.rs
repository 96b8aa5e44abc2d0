//! Robustness sweeps, stochastic robustness (Monte Carlo) and the one-command reproduction of
//! the paper's section V, with its report and figures.
//!
//! - [`runner`]: one point (a config with k, m1, m2, scenario, noise and seed overridden),
//!   run in lockstep exactly as `ClosedLoop` runs it, optionally longer for the stability
//!   criterion and with a decimated trace for plots.
//! - [`criterion`]: when a simulated loop counts as stable (bounded states) and as having
//!   its vibration suppressed (`|L| <= 0.05` after 15 s).
//! - [`grid`]: sweep axes (`lin:`, `log:`, lists) and Monte Carlo distributions.
//! - [`parallel`]: work on all cores (rayon) behind a progress bar (indicatif).
//! - [`sweep`]: `testbench sweep`, a cartesian grid with verdicts and bisected range edges.
//! - [`montecarlo`]: `testbench montecarlo`, probabilities with Wilson intervals.
//! - [`shard`]: `--shard I/N` of both and `testbench merge`: a job split over machines and
//!   merged into exactly the unsharded run's files (docs/sweeps.md).
//! - [`reproduce`], [`claims`], [`report`], [`plots`]: `testbench reproduce`, the section V
//!   experiments, the paper's claims decided, report.md and the figures.
//! - [`cli`]: the arguments and output of the subcommands.
//! - [`compare`]: measured against published (shared with `testbench paper-check`).

pub mod claims;
pub mod cli;
pub mod compare;
pub mod criterion;
pub mod grid;
pub mod montecarlo;
pub mod parallel;
pub mod plots;
pub mod report;
pub mod reproduce;
pub mod runner;
pub mod shard;
pub mod sweep;
