//! What the plant-rt and controller-rt executables share: the loop options of their command
//! lines (the launcher passes both the same ones), the order of their first steps, their JSON
//! report and how an error ends them. Included by each with `mod rt_process;` (a folder
//! without `main.rs`, so not an executable of its own).

use hil_runtime::{LoopMode, RealtimeConfig, WaitStrategy};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The options plant-rt and controller-rt both take (flattened into each one's arguments).
#[derive(clap::Args)]
pub struct LoopArgs {
    /// Instance name ([A-Za-z0-9_-], up to 64): selects the iceoryx2 services and shared memory.
    #[arg(long)]
    pub instance: String,
    /// Run config (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Override [realtime].mode.
    #[arg(long, value_enum)]
    pub mode: Option<LoopMode>,
    /// Override [realtime].wait (how this process waits for its peer's samples).
    #[arg(long, value_enum)]
    pub wait: Option<WaitStrategy>,
    /// Ask for SCHED_FIFO ([realtime].rt_priority) and mlockall; falls back with a warning.
    #[arg(long)]
    pub rt: bool,
}

impl LoopArgs {
    /// The first step of both processes, before the config is read: SIGINT/SIGTERM handling
    /// of our own installed before any iceoryx2 node exists, then the instance name checked.
    pub fn start(&self) -> anyhow::Result<Arc<AtomicBool>> {
        let stop = hil_runtime::os::stop_flag()?;
        wire_contract::validate_instance(&self.instance)?;
        Ok(stop)
    }

    /// Applies `--mode` and `--wait` to the config's `[realtime]`.
    pub fn override_realtime(&self, realtime: &mut RealtimeConfig) {
        if let Some(m) = self.mode {
            realtime.mode = m;
        }
        if let Some(w) = self.wait {
            realtime.wait = w;
        }
    }
}

/// Creates the `--out` folder (and its parents) if one was given.
pub fn create_out_dir(out: Option<&Path>) -> anyhow::Result<()> {
    if let Some(dir) = out {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    }
    Ok(())
}

/// Writes a report as pretty JSON to `dir/name`.
pub fn write_json(dir: &Path, name: &str, report: &impl Serialize) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(report)? + "\n";
    std::fs::write(dir.join(name), json).map_err(|e| anyhow::anyhow!("writing {name}: {e}"))
}

/// The exit of `main`: the run's own status, or status 1 after one line on stderr,
/// `<program>: error: <what>`.
pub fn exit(program: &str, result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{program}: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
