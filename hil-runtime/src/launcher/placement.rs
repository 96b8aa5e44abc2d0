//! Where the processes of a run go, said once at the start: plant-rt and controller-rt at the
//! scheduling asked for, and the launcher and the monitor off the loop's CPUs where the
//! machine has CPUs to spare (docs/realtime.md, "Scheduling").
//!
//! With `--rt` and both loop processes pinned (by the config, or automatically on two CPUs or
//! more), the launcher moves itself (and so the monitor it starts, which inherits its CPU set)
//! to the other CPUs, when there are any. On a two-CPU machine there are none: the launcher
//! and the monitor stay SCHED_OTHER, below every SCHED_FIFO priority, so the loop preempts
//! them; a higher nice value would not help the loop (it is SCHED_FIFO) and would only cost
//! the monitor CPU against other SCHED_OTHER work (a compile), until its queues overflow.

/// The CPU placement of one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Placement {
    /// SCHED_FIFO asked for.
    pub rt: bool,
    /// The CPUs of plant-rt and controller-rt, when pinned.
    pub loop_cpus: (Option<usize>, Option<usize>),
    /// The CPUs the launcher and the monitor are moved to; `None`: left where they are.
    pub background_cpus: Option<Vec<usize>>,
}

impl Placement {
    /// The placement for `cpus` CPUs and the loop's pinning.
    pub fn plan(rt: bool, cpus: usize, loop_cpus: (Option<usize>, Option<usize>)) -> Self {
        let background_cpus = match loop_cpus {
            (Some(p), Some(c)) if rt => {
                let rest: Vec<usize> = (0..cpus).filter(|&i| i != p && i != c).collect();
                (!rest.is_empty()).then_some(rest)
            }
            _ => None,
        };
        Self {
            rt,
            loop_cpus,
            background_cpus,
        }
    }

    /// The start line's account of the scheduling, and why.
    pub fn describe(&self, cpus: usize) -> String {
        let cpu = |c: Option<usize>| c.map_or_else(|| "unpinned".to_string(), |c| format!("CPU {c}"));
        if !self.rt {
            return "scheduling: plant-rt and controller-rt SCHED_OTHER (no --rt: SCHED_FIFO is asked for only with --rt, docs/realtime.md)".into();
        }
        let background = match &self.background_cpus {
            Some(b) => format!(
                "launcher and monitor on CPU {}, off the loop's",
                b.iter().map(ToString::to_string).collect::<Vec<_>>().join(",")
            ),
            None if cpus <= 2 && self.loop_cpus.0.is_some() && self.loop_cpus.1.is_some() => {
                "launcher and monitor SCHED_OTHER beside them (2 CPUs: none to spare; the loop preempts them)".into()
            }
            None => "launcher and monitor SCHED_OTHER, unpinned".into(),
        };
        format!(
            "scheduling: SCHED_FIFO asked for plant-rt ({}) and controller-rt ({}); {background}",
            cpu(self.loop_cpus.0),
            cpu(self.loop_cpus.1)
        )
    }
}

/// The calling thread's CPU set, to restore it after the run.
pub(super) struct SavedAffinity(Option<libc::cpu_set_t>);

/// Moves the calling thread (the launcher; the children it starts inherit the set) to `cpus`;
/// returns the set it had, or a warning line if the kernel refused.
pub(super) fn move_to(cpus: &[usize]) -> Result<SavedAffinity, String> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity fills it, CPU_SET
    // writes inside it, sched_setaffinity reads it; pid 0 is the calling thread.
    unsafe {
        let mut old: libc::cpu_set_t = std::mem::zeroed();
        let had = libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut old) == 0;
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(format!(
                "moving the launcher and the monitor to CPUs {cpus:?} refused ({})",
                std::io::Error::last_os_error()
            ));
        }
        Ok(SavedAffinity(had.then_some(old)))
    }
}

impl Drop for SavedAffinity {
    fn drop(&mut self) {
        if let Some(old) = &self.0 {
            // SAFETY: `old` is the set sched_getaffinity returned for this thread.
            unsafe {
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), old);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_background_leaves_the_loops_cpus_where_there_are_others() {
        let four = Placement::plan(true, 4, (Some(1), Some(0)));
        assert_eq!(four.background_cpus, Some(vec![2, 3]));
        assert!(
            four.describe(4).contains("launcher and monitor on CPU 2,3"),
            "{}",
            four.describe(4)
        );
        let two = Placement::plan(true, 2, (Some(1), Some(0)));
        assert_eq!(two.background_cpus, None);
        assert!(two.describe(2).contains("none to spare"), "{}", two.describe(2));
        // Without --rt, or with a loop process unpinned, nothing moves.
        assert_eq!(Placement::plan(false, 4, (Some(1), Some(0))).background_cpus, None);
        assert_eq!(Placement::plan(true, 4, (Some(1), None)).background_cpus, None);
        assert!(
            Placement::plan(false, 4, (None, None))
                .describe(4)
                .contains("SCHED_OTHER (no --rt")
        );
    }
}
