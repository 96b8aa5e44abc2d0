//! The child processes: their command lines, spawning (log files, death with the launcher),
//! polling, signalling and stopping.

use super::options::{Plan, RunOptions};
use crate::RealtimeConfig;
use crate::faults::{FaultSpec, FaultTarget};
use crate::run_summary::ProcessEnd;
use anyhow::{Context, anyhow};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use wire_contract::clock::monotonic_ns;

/// A child process of the run.
pub(super) struct Proc {
    /// `plant-rt`, `controller-rt`, `monitor` or `bridge` (also its log's name).
    pub name: &'static str,
    pub child: Child,
    pub status: Option<ExitStatus>,
    /// We asked it to stop (its exit by signal is then no failure).
    pub stopped_by_us: bool,
    /// An injected fault killed it (an expected end, no failure).
    pub killed_by_fault: bool,
    /// When the launcher saw it end, CLOCK_MONOTONIC ns.
    pub ended_ns: Option<u64>,
}

impl Proc {
    /// Whether it has ended (reaps it when it has).
    pub fn poll(&mut self) -> bool {
        if self.status.is_none()
            && let Ok(Some(s)) = self.child.try_wait()
        {
            self.status = Some(s);
            self.ended_ns = Some(monotonic_ns());
        }
        self.status.is_some()
    }

    /// Sends `sig` if it still runs, and notes that we stopped it.
    pub fn signal(&mut self, sig: libc::c_int) {
        if self.status.is_none() {
            // SAFETY: kill(2) on our own child's pid; no memory is touched.
            unsafe { libc::kill(self.child.id() as libc::pid_t, sig) };
            self.stopped_by_us = true;
        }
    }

    /// SIGKILL for an injected fault: an expected end.
    pub fn kill_by_fault(&mut self) {
        // SAFETY: kill(2) on our own running child's pid.
        unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGKILL) };
        self.killed_by_fault = true;
    }

    /// Ended well, or as expected.
    pub fn ok(&self) -> bool {
        self.status
            .is_some_and(|s| ended_ok(s.success(), s.code(), self.stopped_by_us, self.killed_by_fault))
    }

    /// Ended with a failure exit status (not 0, or by a signal).
    pub fn failed(&self) -> bool {
        self.status.is_some_and(|s| !s.success())
    }

    /// `exit status N`, `killed by signal N`, `still running`.
    pub fn describe(&self) -> String {
        match self.status {
            None => "still running".into(),
            Some(s) => match (s.code(), std::os::unix::process::ExitStatusExt::signal(&s)) {
                (Some(c), _) => format!("exit status {c}"),
                (None, Some(sig)) => format!("killed by signal {sig}"),
                _ => "ended".into(),
            },
        }
    }

    /// How it ended, for the summary.
    pub fn end(&self) -> ProcessEnd {
        ProcessEnd {
            status: self.describe(),
            exit_code: self.status.and_then(|s| s.code()),
            ok: self.ok(),
        }
    }
}

/// Whether a process that ended (successfully, with `code`) ended well: a success, a stop we
/// asked for (by signal, or SIGINT's 130), or a kill by an injected fault (by signal).
fn ended_ok(success: bool, code: Option<i32>, stopped_by_us: bool, killed_by_fault: bool) -> bool {
    success || (stopped_by_us && code.is_none_or(|c| c == 130)) || (killed_by_fault && code.is_none())
}

/// Stops a set of processes: `first` signal, then SIGKILL after `grace`.
pub(super) fn stop_all(procs: &mut [&mut Proc], first: libc::c_int, grace: Duration) {
    for p in procs.iter_mut() {
        p.signal(first);
    }
    let until = Instant::now() + grace;
    while Instant::now() < until && procs.iter_mut().any(|p| !p.poll()) {
        std::thread::sleep(Duration::from_millis(10));
    }
    for p in procs.iter_mut() {
        if !p.poll() {
            p.signal(libc::SIGKILL);
            if let Ok(s) = p.child.wait() {
                p.status = Some(s);
                p.ended_ns = Some(monotonic_ns());
            }
        }
    }
}

/// An executable next to this one.
pub(super) fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the testbench executable")?;
    let dir = exe
        .parent()
        .ok_or_else(|| anyhow!("the testbench executable has no folder"))?;
    Ok(dir.join(name))
}

fn spawn(name: &'static str, exe: &Path, args: &[String], dir: &Path) -> anyhow::Result<Proc> {
    use std::os::unix::process::CommandExt;
    // A restarted process appends to the log of its predecessor.
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join(format!("{name}.log")))
        .with_context(|| format!("creating {name}.log"))?;
    let mut cmd = Command::new(exe);
    cmd.args(args).stdin(Stdio::null()).stdout(log).stderr(Stdio::inherit());
    // SAFETY: the closure runs in the child between fork and exec and only calls prctl,
    // which is async-signal-safe. A launcher killed with SIGKILL takes its children along
    // (they get SIGTERM and end cleanly) instead of leaving them running.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = cmd.spawn().with_context(|| format!("starting {}", exe.display()))?;
    Ok(Proc {
        name,
        child,
        status: None,
        stopped_by_us: false,
        killed_by_fault: false,
        ended_ns: None,
    })
}

/// How to start each child of a run (and restart it).
pub(super) struct Launch {
    instance: String,
    /// The original config file, not the copy: paths in it (rule bases) are relative to it.
    config: PathBuf,
    /// Run folder: the logs, the recordings.
    pub dir: PathBuf,
    monitor_exe: PathBuf,
    controller_exe: PathBuf,
    plant_exe: PathBuf,
    bridge_exe: PathBuf,
    /// What every child of the loop gets.
    common: Vec<String>,
    controller_args: Vec<String>,
    /// Pin plant-rt and controller-rt to CPUs 1 and 0.
    pin: bool,
    no_timeseries: bool,
    /// The CPUs of plant-rt and controller-rt, when pinned (automatically or by the config).
    pub loop_cpus: (Option<usize>, Option<usize>),
    /// CPUs of the machine.
    pub cpus: usize,
}

impl Launch {
    /// The command lines of `plan`'s children.
    pub fn new(plan: &Plan, opts: &RunOptions) -> anyhow::Result<Self> {
        let common = common_args(&plan.instance, &opts.config, &plan.dir, &plan.realtime, opts.rt);
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let pin = auto_pin(opts.rt, cpus, &plan.realtime);
        Ok(Launch {
            instance: plan.instance.clone(),
            config: opts.config.clone(),
            dir: plan.dir.clone(),
            monitor_exe: plan.monitor_exe.clone(),
            controller_exe: sibling("controller-rt")?,
            plant_exe: sibling("plant-rt")?,
            bridge_exe: sibling("bridge")?,
            controller_args: controller_args(&common, &plan.faults, pin),
            common,
            pin,
            no_timeseries: opts.no_timeseries,
            loop_cpus: if pin {
                (Some(1), Some(0))
            } else {
                (plan.realtime.plant_cpu, plan.realtime.controller_cpu)
            },
            cpus,
        })
    }

    /// The first recording's path.
    pub fn recording(&self) -> PathBuf {
        self.dir.join("recording.rrd")
    }

    /// The recording segment of the monitor's `n`th restart.
    pub fn recording_segment(&self, n: u32) -> PathBuf {
        self.dir.join(format!("recording.{n}.rrd"))
    }

    /// Starts a monitor recording into `file`.
    pub fn spawn_monitor(&self, file: &Path) -> anyhow::Result<Proc> {
        let args = monitor_args(&self.instance, &self.config, file);
        spawn("monitor", &self.monitor_exe, &args, &self.dir)
    }

    /// Starts controller-rt.
    pub fn spawn_controller(&self) -> anyhow::Result<Proc> {
        spawn("controller-rt", &self.controller_exe, &self.controller_args, &self.dir)
    }

    /// Starts the plant's end of the Zenoh bridge (`[bridge] remote_controller = true`).
    pub fn spawn_bridge(&self) -> anyhow::Result<Proc> {
        let args = bridge_args(&self.instance, &self.config);
        spawn("bridge", &self.bridge_exe, &args, &self.dir)
    }

    /// Starts plant-rt; with `await_recorder` it waits for the monitor before its first step.
    pub fn spawn_plant(&self, await_recorder: bool) -> anyhow::Result<Proc> {
        let args = plant_args(&self.common, await_recorder, self.pin, self.no_timeseries);
        spawn("plant-rt", &self.plant_exe, &args, &self.dir)
    }
}

/// Arguments every child of the loop gets.
fn common_args(instance: &str, config: &Path, dir: &Path, rt_cfg: &RealtimeConfig, rt: bool) -> Vec<String> {
    let mut common = vec![
        "--instance".to_string(),
        instance.to_string(),
        "--config".into(),
        config.display().to_string(),
        "--out".into(),
        dir.display().to_string(),
        "--mode".into(),
        rt_cfg.mode.name().into(),
        "--wait".into(),
        rt_cfg.wait.name().replace('_', "-"),
    ];
    if rt {
        common.push("--rt".into());
    }
    common
}

/// Two SCHED_FIFO processes that spin must not share a CPU (the one spinning would starve
/// the other): with --rt and no pinning in the config, plant-rt goes to CPU 1 and
/// controller-rt to CPU 0.
fn auto_pin(rt: bool, cpus: usize, rt_cfg: &RealtimeConfig) -> bool {
    rt && cpus >= 2 && rt_cfg.plant_cpu.is_none() && rt_cfg.controller_cpu.is_none()
}

/// controller-rt's arguments: every fault, kills included (controller-rt ignores them), so
/// that both number them alike.
fn controller_args(common: &[String], faults: &[FaultSpec], pin: bool) -> Vec<String> {
    let mut args = common.to_vec();
    for f in faults {
        args.extend(["--fault".to_string(), f.to_arg()]);
    }
    if pin {
        args.extend(["--cpu".to_string(), "0".to_string()]);
    }
    args
}

fn plant_args(common: &[String], await_recorder: bool, pin: bool, no_timeseries: bool) -> Vec<String> {
    let mut args = common.to_vec();
    if await_recorder {
        args.push("--await-recorder".into());
    }
    if pin {
        args.extend(["--cpu".to_string(), "1".to_string()]);
    }
    if no_timeseries {
        args.push("--no-timeseries".into());
    }
    args
}

fn bridge_args(instance: &str, config: &Path) -> Vec<String> {
    vec![
        "--side".to_string(),
        "plant".into(),
        "--instance".into(),
        instance.to_string(),
        "--config".into(),
        config.display().to_string(),
    ]
}

fn monitor_args(instance: &str, config: &Path, file: &Path) -> Vec<String> {
    vec![
        "--instance".to_string(),
        instance.to_string(),
        "--config".into(),
        config.display().to_string(),
        "--out".into(),
        file.display().to_string(),
    ]
}

/// The children of a run, by role (`None`: not started, external).
#[derive(Default)]
pub(super) struct Children {
    pub plant: Option<Proc>,
    pub controller: Option<Proc>,
    pub monitor: Option<Proc>,
    /// The plant's end of the Zenoh bridge, when the controller is on another host.
    pub bridge: Option<Proc>,
}

impl Children {
    /// Starts the monitor (if it is there), controller-rt, then plant-rt, saying what it does
    /// not start.
    pub fn start(launch: &Launch, plan: &Plan, opts: &RunOptions) -> anyhow::Result<Self> {
        let mut children = Children::default();
        let instance = &plan.instance;
        if !opts.no_monitor {
            if plan.monitor_available {
                children.monitor = Some(launch.spawn_monitor(&launch.recording())?);
            } else {
                println!(
                    "monitor: not found at {}; running without a recording",
                    plan.monitor_exe.display()
                );
            }
        }
        if plan.remote_controller() {
            println!(
                "controller on another host: starting the plant's end of the Zenoh bridge (listen {:?}, connect {:?}; docs/cross-host.md)",
                plan.config
                    .bridge
                    .as_ref()
                    .map(|b| b.listen.clone())
                    .unwrap_or_default(),
                plan.config
                    .bridge
                    .as_ref()
                    .map(|b| b.connect.clone())
                    .unwrap_or_default(),
            );
            children.bridge = Some(launch.spawn_bridge()?);
        }
        if opts.no_controller {
            println!(
                "waiting up to {} s for an external controller: a node named `controller` publishing on {instance}/actuator (docs/wire-contract.md)",
                plan.realtime.startup_timeout_s
            );
        } else {
            children.controller = Some(launch.spawn_controller()?);
        }
        if opts.no_plant {
            println!("no plant started: waiting for an external plant (a node named `plant`) on {instance}/sensor");
        } else {
            children.plant = Some(launch.spawn_plant(children.monitor.is_some())?);
        }
        Ok(children)
    }

    /// The slot of a role.
    pub fn slot(&mut self, role: FaultTarget) -> &mut Option<Proc> {
        match role {
            FaultTarget::Controller => &mut self.controller,
            FaultTarget::Plant => &mut self.plant,
            FaultTarget::Monitor => &mut self.monitor,
        }
    }

    /// Whether the role's process was started and still runs.
    pub fn running(&mut self, role: FaultTarget) -> bool {
        self.slot(role).as_mut().is_some_and(|p| !p.poll())
    }

    /// Whether the role's process ended (or was never started).
    pub fn ended(&mut self, role: FaultTarget) -> bool {
        self.slot(role).as_mut().is_none_or(|p| p.poll())
    }

    /// Every started process: plant, controller, monitor, bridge.
    pub fn all(&self) -> Vec<&Proc> {
        [&self.plant, &self.controller, &self.monitor, &self.bridge]
            .into_iter()
            .flatten()
            .collect()
    }

    /// Every started process, to stop them.
    pub fn all_mut(&mut self) -> Vec<&mut Proc> {
        [
            &mut self.plant,
            &mut self.controller,
            &mut self.monitor,
            &mut self.bridge,
        ]
        .into_iter()
        .filter_map(|p| p.as_mut())
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LoopMode, WaitStrategy};

    fn rt_cfg() -> RealtimeConfig {
        RealtimeConfig {
            mode: LoopMode::Lockstep,
            wait: WaitStrategy::BusyPoll,
            ..RealtimeConfig::default()
        }
    }

    #[test]
    fn every_child_gets_instance_config_folder_mode_and_wait() {
        let c = common_args("i1", Path::new("c.toml"), Path::new("runs/x"), &rt_cfg(), true);
        assert_eq!(
            c,
            [
                "--instance",
                "i1",
                "--config",
                "c.toml",
                "--out",
                "runs/x",
                "--mode",
                "lockstep",
                "--wait",
                "busy-poll",
                "--rt"
            ]
        );
    }

    #[test]
    fn the_controller_gets_every_fault_and_pinning_goes_to_cpu_0_and_1() {
        let common = vec!["--instance".to_string(), "i".to_string()];
        let faults = [
            FaultSpec::parse("drop:step=3").expect("fault"),
            FaultSpec::parse("kill:step=9").expect("fault"),
        ];
        assert_eq!(
            controller_args(&common, &faults, true),
            [
                "--instance",
                "i",
                "--fault",
                "drop:step=3",
                "--fault",
                "kill:step=9",
                "--cpu",
                "0"
            ]
        );
        assert_eq!(
            plant_args(&common, true, true, true),
            ["--instance", "i", "--await-recorder", "--cpu", "1", "--no-timeseries"]
        );
        assert_eq!(plant_args(&common, false, false, false), ["--instance", "i"]);
    }

    #[test]
    fn pinning_is_automatic_only_with_rt_two_cpus_and_no_pinning_in_the_config() {
        let cfg = rt_cfg();
        assert!(auto_pin(true, 2, &cfg));
        assert!(!auto_pin(false, 2, &cfg));
        assert!(!auto_pin(true, 1, &cfg));
        let pinned = RealtimeConfig {
            plant_cpu: Some(0),
            ..cfg
        };
        assert!(!auto_pin(true, 4, &pinned));
    }

    #[test]
    fn a_stop_we_asked_for_and_a_fault_kill_are_good_ends() {
        assert!(ended_ok(true, Some(0), false, false));
        assert!(!ended_ok(false, Some(1), false, false));
        assert!(!ended_ok(false, None, false, false), "killed by someone else");
        assert!(ended_ok(false, None, true, false), "stopped by our signal");
        assert!(ended_ok(false, Some(130), true, false), "SIGINT handled");
        assert!(!ended_ok(false, Some(1), true, false), "failed while stopping");
        assert!(ended_ok(false, None, false, true), "killed by an injected fault");
        assert!(!ended_ok(false, Some(3), false, true));
    }

    #[test]
    fn the_bridge_is_the_plant_side_of_the_instance_with_the_run_config() {
        assert_eq!(
            bridge_args("i", Path::new("c.toml")),
            ["--side", "plant", "--instance", "i", "--config", "c.toml"]
        );
    }

    #[test]
    fn the_monitor_records_into_the_file_it_is_given() {
        assert_eq!(
            monitor_args("i", Path::new("c.toml"), Path::new("d/recording.1.rrd")),
            ["--instance", "i", "--config", "c.toml", "--out", "d/recording.1.rrd"]
        );
    }
}
