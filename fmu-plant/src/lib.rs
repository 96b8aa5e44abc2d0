//! Any FMU (FMI 2.0 or 3.0, co-simulation) as the testbench's plant: `[plant] kind = "fmu"`.
//!
//! - [`config`]: the `[plant]` fields of an FMU plant: the file, the input, the outputs by
//!   role, start values, the scenario's impulse parameter, the Python interpreter of a
//!   pythonfmu FMU.
//! - [`fmu`]: the FMU unpacked into a folder of the caller's, its modelDescription, and a
//!   co-simulation instance (FMI 2.0 or 3.0) behind one small interface.
//! - [`rig`]: [`FmuRig`], the FMU behind `plant_rt::Rig` with the benchmark's noise, scenario
//!   and metrics, so it runs in `simulate`, lockstep and real time like the native plant.
//! - [`python`]: what an FMU written in Python (pythonfmu) needs from the process;
//! - [`inspect`]: an FMU's interfaces, binary and variables, and a `[plant]` skeleton for it
//!   (`testbench fmu-info`).
//!
//! Built on the `fmi` crate (rust-fmi): modelDescription parsing and the C API bindings.
//! docs/fmu.md says how to bring a plant, and what the crate lacks.
#![warn(missing_docs)]

pub mod config;
pub mod fmu;
pub mod inspect;
pub mod python;
pub mod rig;

pub use config::{FmuOutputs, FmuPlantConfig};
pub use rig::{FmuRig, check};

/// An FMU plant that cannot be built: the config field and what was expected.
pub type FmuError = config_file::FieldError;
