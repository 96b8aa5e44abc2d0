//! What one run will do: the command line merged into the config (faults, supervision, loop
//! mode and wait), checked against what the run starts, and its instance name and folder.

use super::children::sibling;
use crate::faults::{FaultKind, FaultSpec, FaultTarget, SupervisionConfig};
use crate::run_config::RunConfig;
use crate::{LoopMode, RealtimeConfig, WaitStrategy};
use anyhow::{Context, anyhow};
use std::path::{Path, PathBuf};

/// What `testbench run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Run config.
    pub config: PathBuf,
    /// Override of `[realtime].mode`.
    pub mode: Option<LoopMode>,
    /// Override of `[realtime].wait`.
    pub wait: Option<WaitStrategy>,
    /// Run folder (default `runs/<instance>`).
    pub out: Option<PathBuf>,
    /// SCHED_FIFO and mlockall for the children.
    pub rt: bool,
    /// Instance name (default: a fresh one).
    pub instance: Option<String>,
    /// Start no controller: wait for an external one.
    pub no_controller: bool,
    /// Start no plant: an external plant (a rig adapter) runs the loop.
    pub no_plant: bool,
    /// Do not start the monitor even if it is there.
    pub no_monitor: bool,
    /// Faults of the command line (after those of the config's `[[faults]]`).
    pub faults: Vec<FaultSpec>,
    /// Roles to restart when they die (added to the config's `[supervision].restart`).
    pub restart: Vec<FaultTarget>,
    /// plant-rt keeps no time series (plant.json only): long and soak runs.
    pub no_timeseries: bool,
    /// No start line, progress lines or final report (a caller that reports itself, as
    /// `testbench latency`); warnings and errors are still printed.
    pub quiet: bool,
}

/// One run, resolved: the config with the command line applied, its instance and folder.
#[derive(Debug)]
pub(super) struct Plan {
    /// The run config as loaded.
    pub config: RunConfig,
    /// Controller steps of the scenario.
    pub total_steps: u64,
    /// The config's faults, then the command line's: one numbering (#0, #1, ...).
    pub faults: Vec<FaultSpec>,
    /// `[supervision]` with `--restart` added.
    pub supervision: SupervisionConfig,
    /// `[realtime]` with `--mode` and `--wait` applied.
    pub realtime: RealtimeConfig,
    /// Instance name.
    pub instance: String,
    /// Run folder (created, with the config copied into it).
    pub dir: PathBuf,
    /// Where the monitor's binary would be.
    pub monitor_exe: PathBuf,
    /// A monitor runs (not `--no-monitor`, and its binary is there).
    pub monitor_available: bool,
}

impl Plan {
    /// Loads the config, applies and checks the options, creates the run folder and copies
    /// the config into it.
    pub fn resolve(opts: &RunOptions) -> anyhow::Result<Self> {
        let config = RunConfig::load(&opts.config)?;
        let total_steps = total_steps(&config);
        let faults = merge_faults(&config.faults, &opts.faults, total_steps)?;
        let supervision = merge_supervision(&config.supervision, &opts.restart)?;
        let monitor_exe = sibling("monitor")?;
        let monitor_available = !opts.no_monitor && monitor_exe.exists();
        check_faults(&opts.config, &faults, &supervision, opts, monitor_available)?;
        let realtime = apply_loop_options(&config.realtime, opts.mode, opts.wait);
        let instance = match &opts.instance {
            Some(i) => i.clone(),
            None => fresh_instance(),
        };
        wire_contract::validate_instance(&instance)?;
        let dir = opts
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(&instance));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        write_run_config(&opts.config, &dir)?;
        Ok(Plan {
            config,
            total_steps,
            faults,
            supervision,
            realtime,
            instance,
            dir,
            monitor_exe,
            monitor_available,
        })
    }

    /// `[bridge] remote_controller = true`: the controller is on another host, behind the
    /// plant's end of the Zenoh bridge (which the launcher starts instead of controller-rt).
    pub fn remote_controller(&self) -> bool {
        self.config.bridge.as_ref().is_some_and(|b| b.remote_controller)
    }

    /// Real-time mode (not lockstep).
    pub fn realtime_mode(&self) -> bool {
        self.realtime.mode == LoopMode::Realtime
    }
}

/// Writes the run folder's `config.toml`: the resolved config ([`config_file::resolved_text`],
/// the text the monitor records), with the files it names (`*_file`, the QRC rule bases)
/// copied beside it at the same relative paths, so that the folder alone runs again
/// (`testbench simulate runs/<instance>/config.toml`, replay). An absolute path is left as
/// it is (it loads from anywhere); a relative one outside the config's folder (`..`) is not
/// copied, and a line says so.
fn write_run_config(config: &Path, dir: &Path) -> anyhow::Result<()> {
    let resolved = config_file::resolve(config)?;
    let copy = dir.join("config.toml");
    std::fs::write(&copy, resolved.text()?).with_context(|| format!("writing {}", copy.display()))?;
    let from = config.parent().unwrap_or(Path::new("."));
    for named in resolved.file_refs() {
        let rel = Path::new(&named);
        if rel.is_absolute() {
            // the copy names it by the same absolute path: it loads from anywhere
            continue;
        }
        if rel.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            eprintln!(
                "testbench: {} names {named}, outside its folder: not copied into {}",
                config.display(),
                dir.display()
            );
            continue;
        }
        let to = dir.join(rel);
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        std::fs::copy(from.join(rel), &to)
            .with_context(|| format!("copying {} to {}", from.join(rel).display(), to.display()))?;
    }
    Ok(())
}

/// Controller steps of the config's scenario.
fn total_steps(config: &RunConfig) -> u64 {
    (config.run.duration_s / config.run.controller_period_s).round() as u64
}

/// The config's faults, then those of the command line, each validated at its index.
fn merge_faults(config: &[FaultSpec], cli: &[FaultSpec], total_steps: u64) -> anyhow::Result<Vec<FaultSpec>> {
    let mut faults = config.to_vec();
    for f in cli {
        f.validate(faults.len(), total_steps)
            .map_err(|e| anyhow!("--fault {} (fault #{}): {}", f.to_arg(), faults.len(), e.message))?;
        faults.push(f.clone());
    }
    Ok(faults)
}

/// The config's supervision with the `--restart` roles added (each once).
fn merge_supervision(config: &SupervisionConfig, restart: &[FaultTarget]) -> anyhow::Result<SupervisionConfig> {
    let mut supervision = config.clone();
    for r in restart {
        if !supervision.restart.contains(r) {
            supervision.restart.push(*r);
        }
    }
    supervision.validate().map_err(|e| anyhow!("--restart: {e}"))?;
    Ok(supervision)
}

/// `[realtime]` with `--mode` and `--wait` applied.
fn apply_loop_options(config: &RealtimeConfig, mode: Option<LoopMode>, wait: Option<WaitStrategy>) -> RealtimeConfig {
    let mut rt = config.clone();
    if let Some(m) = mode {
        rt.mode = m;
    }
    if let Some(w) = wait {
        rt.wait = w;
    }
    rt
}

fn fresh_instance() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("run_{}_{secs}", std::process::id())
}

/// Checks the faults and the supervision against what this run starts: one line each.
fn check_faults(
    file: &Path,
    faults: &[FaultSpec],
    supervision: &SupervisionConfig,
    opts: &RunOptions,
    monitor_available: bool,
) -> anyhow::Result<()> {
    let f = file.display();
    for (i, spec) in faults.iter().enumerate() {
        let what = format!("fault #{i} ({})", spec.to_arg());
        if spec.kind.in_controller() && opts.no_controller {
            anyhow::bail!(
                "{f}: {what}: {} is injected by controller-rt, which --no-controller does not start",
                spec.kind.name()
            );
        }
        if spec.kind == FaultKind::Kill {
            let missing = match spec.kill_target() {
                FaultTarget::Controller if opts.no_controller => Some("--no-controller starts no controller-rt"),
                FaultTarget::Plant if opts.no_plant => Some("--no-plant starts no plant-rt"),
                FaultTarget::Monitor if !monitor_available => {
                    Some("no monitor runs (--no-monitor or no monitor binary)")
                }
                _ => None,
            };
            if let Some(why) = missing {
                anyhow::bail!("{f}: {what}: cannot kill {}: {why}", spec.kill_target().name());
            }
        }
    }
    if supervision.restarts(FaultTarget::Monitor) && !monitor_available {
        anyhow::bail!("{f}: supervision.restart: monitor: no monitor runs (--no-monitor or no monitor binary)");
    }
    if supervision.restarts(FaultTarget::Controller) && opts.no_controller {
        anyhow::bail!("{f}: supervision.restart: controller: --no-controller starts no controller-rt");
    }
    Ok(())
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Options of a plain run of `configs/scenario1_comp1.toml`.
    pub(in crate::launcher) fn options() -> RunOptions {
        RunOptions {
            config: PathBuf::from("configs/scenario1_comp1.toml"),
            mode: None,
            wait: None,
            out: None,
            rt: false,
            instance: None,
            no_controller: false,
            no_plant: false,
            no_monitor: false,
            faults: Vec::new(),
            restart: Vec::new(),
            no_timeseries: false,
            quiet: false,
        }
    }

    #[test]
    fn the_run_folder_holds_the_resolved_config_and_the_rule_bases_it_names() {
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let experiment = configs.join("scenario4_qrc_b_pfi.toml");
        let dir = tempfile::tempdir().expect("temp dir");
        write_run_config(&experiment, dir.path()).expect("written");
        let copy = dir.path().join("config.toml");
        let text = std::fs::read_to_string(&copy).expect("config.toml");
        assert_eq!(text, config_file::resolved_text(&experiment).expect("resolves"));
        assert!(!text.contains("extends"), "resolved: {text}");
        // the folder alone loads to the same run config, rule bases included
        assert_eq!(
            RunConfig::load(&copy).expect("the copy loads"),
            RunConfig::load(&experiment).expect("the original loads")
        );
        assert!(dir.path().join("qrc/behaviors_b.toml").is_file());
    }

    fn fault(text: &str) -> FaultSpec {
        FaultSpec::parse(text).expect("fault")
    }

    #[test]
    fn command_line_faults_follow_the_configs_and_are_checked_at_their_index() {
        let merged = merge_faults(&[fault("drop:step=5")], &[fault("kill:step=9")], 100).expect("valid");
        assert_eq!(merged, [fault("drop:step=5"), fault("kill:step=9")]);
        let err = merge_faults(&[fault("drop:step=5")], &[fault("drop:step=500")], 100).expect_err("past the end");
        assert!(
            err.to_string().starts_with("--fault drop:step=500 (fault #1): "),
            "{err}"
        );
    }

    #[test]
    fn restarts_are_added_once_and_the_plant_is_refused() {
        let config = SupervisionConfig {
            restart: vec![FaultTarget::Monitor],
            max_restarts: 7,
        };
        let s = merge_supervision(&config, &[FaultTarget::Controller, FaultTarget::Monitor]).expect("valid");
        assert_eq!(s.restart, [FaultTarget::Monitor, FaultTarget::Controller]);
        assert_eq!(s.max_restarts, 7);
        let err = merge_supervision(&config, &[FaultTarget::Plant]).expect_err("plant");
        assert!(err.to_string().starts_with("--restart: supervision.restart: "), "{err}");
    }

    #[test]
    fn mode_and_wait_override_the_config() {
        let config = RealtimeConfig::default();
        let rt = apply_loop_options(&config, Some(LoopMode::Lockstep), None);
        assert_eq!((rt.mode, rt.wait), (LoopMode::Lockstep, config.wait));
        let rt = apply_loop_options(&config, None, Some(WaitStrategy::Event));
        assert_eq!((rt.mode, rt.wait), (config.mode, WaitStrategy::Event));
    }

    #[test]
    fn faults_needing_a_process_the_run_does_not_start_are_refused() {
        let file = Path::new("c.toml");
        let none = SupervisionConfig::default();
        let mut opts = options();
        opts.no_controller = true;
        let err = check_faults(file, &[fault("drop:step=5")], &none, &opts, true).expect_err("no controller");
        assert_eq!(
            err.to_string(),
            "c.toml: fault #0 (drop:step=5): drop is injected by controller-rt, which --no-controller does not start"
        );
        let err = check_faults(file, &[fault("kill:step=5")], &none, &opts, true).expect_err("no controller");
        assert!(
            err.to_string()
                .ends_with("cannot kill controller: --no-controller starts no controller-rt")
        );
        let opts = options();
        let err =
            check_faults(file, &[fault("kill:step=5,target=monitor")], &none, &opts, false).expect_err("no monitor");
        assert!(
            err.to_string().contains("cannot kill monitor: no monitor runs"),
            "{err}"
        );
        let restart_monitor = SupervisionConfig {
            restart: vec![FaultTarget::Monitor],
            ..SupervisionConfig::default()
        };
        assert!(check_faults(file, &[], &restart_monitor, &opts, false).is_err());
        assert!(
            check_faults(
                file,
                &[fault("kill:step=5,target=monitor")],
                &restart_monitor,
                &opts,
                true
            )
            .is_ok()
        );
    }

    #[test]
    fn a_fresh_instance_name_is_valid() {
        let name = fresh_instance();
        assert!(name.starts_with(&format!("run_{}_", std::process::id())));
        wire_contract::validate_instance(&name).expect("valid");
    }
}
