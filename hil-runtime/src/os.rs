//! What a process asks of the operating system: real-time scheduling, locked memory, CPU
//! pinning, and a stop flag raised by SIGINT or SIGTERM.

use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// How the process ended up being scheduled, for the timing report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SchedulingReport {
    /// `SCHED_FIFO` or `SCHED_OTHER` (what the kernel reports after the request).
    pub policy: String,
    /// The SCHED_FIFO priority, if granted.
    pub priority: Option<i32>,
    /// Whether mlockall(MCL_CURRENT | MCL_FUTURE) succeeded.
    pub memory_locked: bool,
    /// The CPU the process is pinned to, if any.
    pub cpu: Option<usize>,
    /// One line per refused request.
    pub warnings: Vec<String>,
}

fn last_os_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// The scheduling policy of the calling thread, by name.
pub fn current_policy() -> String {
    // SAFETY: sched_getscheduler(0) reads the calling thread's policy; no pointers.
    match unsafe { libc::sched_getscheduler(0) } {
        libc::SCHED_FIFO => "SCHED_FIFO".into(),
        libc::SCHED_RR => "SCHED_RR".into(),
        libc::SCHED_OTHER => "SCHED_OTHER".into(),
        libc::SCHED_BATCH => "SCHED_BATCH".into(),
        libc::SCHED_IDLE => "SCHED_IDLE".into(),
        other => format!("policy {other}"),
    }
}

/// Applies the requested scheduling: with `rt`, SCHED_FIFO at `priority` and mlockall;
/// with `cpu`, pinning. Every refusal becomes one warning line (also printed to stderr,
/// prefixed with `who`); the process goes on without it.
pub fn prepare(who: &str, rt: bool, priority: i32, cpu: Option<usize>) -> SchedulingReport {
    let mut warnings = Vec::new();
    let mut pinned = None;
    if let Some(c) = cpu {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET writes inside it.
        let ok = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(c, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        };
        if ok {
            pinned = Some(c);
        } else {
            warnings.push(format!(
                "pinning to CPU {c} refused ({}); running unpinned",
                last_os_error()
            ));
        }
    }
    let mut granted = None;
    let mut locked = false;
    if rt {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: `param` is a valid sched_param for the calling thread (pid 0).
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            granted = Some(priority);
        } else {
            warnings.push(format!(
                "SCHED_FIFO priority {priority} refused ({}); running SCHED_OTHER",
                last_os_error()
            ));
        }
        // SAFETY: mlockall has no pointer arguments.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            locked = true;
        } else {
            warnings.push(format!("mlockall refused ({}); memory may page", last_os_error()));
        }
    }
    for w in &warnings {
        eprintln!("{who}: warning: {w}");
    }
    SchedulingReport {
        policy: current_policy(),
        priority: granted,
        memory_locked: locked,
        cpu: pinned,
        warnings,
    }
}

/// A warning when a real-time run starts without `--rt` on a loaded machine: the load
/// average over the last minute against the CPUs (`/proc/loadavg`); `None` when not loaded
/// or unreadable.
pub fn load_warning(rt: bool, cpus: usize) -> Option<String> {
    if rt {
        return None;
    }
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let load: f64 = text.split_whitespace().next()?.parse().ok()?;
    loaded_warning(load, cpus)
}

fn loaded_warning(load: f64, cpus: usize) -> Option<String> {
    (load >= 0.75 * cpus as f64).then(|| {
        format!(
            "warning: the machine is loaded (load average {load:.2} on {cpus} CPUs) and --rt is off: \
             plant-rt and controller-rt compete as SCHED_OTHER and will miss deadlines; --rt gives them SCHED_FIFO"
        )
    })
}

/// A flag raised by SIGINT or SIGTERM, installed before any iceoryx2 node exists (iceoryx2
/// would install its own handlers only once a node or WaitSet wait is entered, and the
/// processes create their nodes with its signal handling disabled).
pub fn stop_flag() -> std::io::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&flag))?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&flag))?;
    Ok(flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loaded_machine_without_rt_is_warned_about() {
        assert!(loaded_warning(1.6, 2).is_some_and(|w| w.contains("load average 1.60 on 2 CPUs")));
        assert_eq!(loaded_warning(0.4, 2), None);
        assert_eq!(load_warning(true, 1), None, "never with --rt");
    }
}
