//! The testbench monitor: every signal of a run recorded into a Rerun `.rrd` file.
//!
//! - [`recorder`]: wire-contract samples in, an `.rrd` file out (batched columnar sends,
//!   flushed at least every 0.8 s, static run info, default blueprint). Used by the
//!   monitor process and by `testbench simulate --rrd`, so both write the same entity paths.
//! - [`paths`]: the entity paths, timelines, series names and colours.
//! - [`blueprint`]: the default layout.
//! - [`overlay`]: a recording of two runs laid over each other (replay).
//! - [`readback`]: a recording read back into plain per-step data (replay).
//! - [`listener`]: the monitor process: a pure iceoryx2 listener on every stream of an
//!   instance.
//!
//! The files open in the Rerun viewer of the PyPI package `rerun-sdk==0.36.3`, the version of
//! the Rust SDK used here (see `docs/monitor.md`).
#![warn(missing_docs)]

pub mod blueprint;
pub mod clock;
pub mod listener;
pub mod overlay;
pub mod paths;
pub mod readback;
pub mod recorder;
pub mod sink;

pub use recorder::{NoteLevel, Recorder, RecorderError, RecorderOptions, RecorderStats, RunInfo, Source};
