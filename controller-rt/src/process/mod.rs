//! The controller-rt process as library code: any [`crate::Controller`] on the controller
//! side of the real-time loop. The `controller-rt` binary of the testbench package is a thin
//! CLI over [`run::run`]. Clock, scheduling and statistics are plant-rt's
//! (`plant_rt::process`), so both sides measure the same way.
//!
//! - [`config`]: the sections controller-rt owns (`[run]`, `[controller]`, `[realtime]`);
//! - [`run`]: wait for a sensor sample, step the controller, answer, report;
//! - [`faults`]: drop, delay, corrupt and freeze injected between the controller and the wire.

pub mod config;
pub mod faults;
pub mod run;
