//! Whether a peer process still runs, cheap enough to ask at every miss: the iceoryx2 node
//! state of its role ([`wire_contract::ports::peer_status`]) learns the process id of the
//! live node; later checks only ask the kernel (`kill(pid, 0)` and `/proc/<pid>/stat`)
//! whether that process still runs, without allocating.

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use wire_contract::ports::{Ipc, PeerStatus, PortError};

/// Liveness of one peer role, cheap enough to ask at every miss: a full iceoryx2 node check
/// ([`wire_contract::ports::peer_status`], which lists the instance's nodes and allocates) learns the process id of
/// the live node; later checks only ask the kernel whether that process still runs (not
/// exited, not a zombie), without allocating, and a full check confirms a death.
#[derive(Debug, Clone)]
pub struct PeerWatch {
    config: Config,
    name: String,
    pid: Option<i32>,
    /// A process already found dead: its node may stay listed as alive while the kernel
    /// tears the process down, and must not be taken for a live peer again.
    dead_pid: Option<i32>,
}

impl PeerWatch {
    /// Watches the nodes named `name` of the instance whose iceoryx2 config is `config`.
    pub fn new(config: &Config, name: &str) -> Self {
        Self {
            config: config.clone(),
            name: name.to_string(),
            pid: None,
            dead_pid: None,
        }
    }

    /// The full iceoryx2 check; remembers the process of a live node (forgets it otherwise).
    pub fn refresh(&mut self) -> Result<PeerStatus, PortError> {
        let mut alive_pid = None;
        let mut dead = false;
        Node::<Ipc>::list(&self.config, |state| {
            match &state {
                NodeState::Alive(view) => {
                    if let Some(d) = view.details().as_ref()
                        && d.name().as_str() == self.name
                        && Some(d.process_id().value()) != self.dead_pid
                    {
                        alive_pid = Some(d.process_id().value());
                    }
                }
                NodeState::Dead(view) => {
                    if view.details().as_ref().is_some_and(|d| d.name().as_str() == self.name) {
                        dead = true;
                    }
                }
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
            }
            CallbackProgression::Continue
        })
        .map_err(|e| PortError::Iceoryx {
            what: "listing nodes for",
            service: self.name.clone(),
            detail: format!("{e:?}"),
        })?;
        self.pid = alive_pid;
        Ok(match (alive_pid, dead) {
            (Some(_), _) => PeerStatus::Alive,
            (None, true) => PeerStatus::Dead,
            (None, false) => PeerStatus::Absent,
        })
    }

    /// The process id of the live node the last [`Self::refresh`] found.
    pub fn pid(&self) -> Option<i32> {
        self.pid
    }

    /// The cheap check: `None` if no live process is known (call [`Self::refresh`]), else
    /// whether it still runs.
    pub fn process_running(&self) -> Option<bool> {
        self.pid.map(process_running)
    }

    /// Forgets the known process as dead: later [`Self::refresh`] calls skip its node (still
    /// listed as alive while the kernel tears the process down) and learn only a new one.
    pub fn mark_dead(&mut self) {
        if let Some(pid) = self.pid.take() {
            self.dead_pid = Some(pid);
        }
    }
}

/// `PF_EXITING` of the kernel's per-task flags (include/linux/sched.h): set as soon as the
/// task begins `do_exit`, milliseconds before a SIGKILLed process with large mappings is gone.
const PF_EXITING: u64 = 0x0000_0004;

/// Whether process `pid` runs: it exists, is not a zombie and has not begun to exit (a
/// SIGKILLed process counts as gone from the moment it starts exiting). No allocation.
pub fn process_running(pid: i32) -> bool {
    // SAFETY: kill with signal 0 only checks for existence and permission.
    if unsafe { libc::kill(pid, 0) } != 0 {
        return std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM);
    }
    // "/proc/<pid>/stat": the state letter follows the last ')'.
    let mut path = [0u8; 32];
    let mut len = 0;
    for &b in b"/proc/" {
        path[len] = b;
        len += 1;
    }
    let mut digits = [0u8; 12];
    let mut d = 0;
    let mut v = pid.unsigned_abs();
    loop {
        digits[d] = b'0' + (v % 10) as u8;
        d += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    while d > 0 {
        d -= 1;
        path[len] = digits[d];
        len += 1;
    }
    for &b in b"/stat" {
        path[len] = b;
        len += 1;
    }
    // SAFETY: `path` is NUL-terminated (zero-initialized, at most 6 + 10 + 5 bytes written).
    let fd = unsafe { libc::open(path.as_ptr().cast(), libc::O_RDONLY | libc::O_CLOEXEC) };
    if fd < 0 {
        return false;
    }
    let mut buf = [0u8; 512];
    // SAFETY: reading into a stack buffer of the given length from an fd we own.
    let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
    // SAFETY: closing the fd we opened.
    unsafe { libc::close(fd) };
    if n <= 0 {
        return false;
    }
    stat_says_running(&buf[..n as usize])
}

/// Reads a `/proc/<pid>/stat` line: after the command name in parentheses come the state
/// letter, then ppid, pgrp, session, tty_nr, tpgid and the task flags (field 9).
fn stat_says_running(text: &[u8]) -> bool {
    let Some(close) = text.iter().rposition(|&b| b == b')') else {
        return true;
    };
    let mut fields = text[close + 1..].split(|&b| b == b' ').filter(|f| !f.is_empty());
    match fields.next() {
        Some([b'Z' | b'X' | b'x', ..]) => return false,
        Some(_) => {}
        None => return true,
    }
    let flags = fields.nth(5).and_then(|f| {
        f.iter().try_fold(0u64, |acc, &b| {
            b.is_ascii_digit()
                .then(|| acc.checked_mul(10)?.checked_add(u64::from(b - b'0')))
                .flatten()
        })
    });
    flags.is_none_or(|f| f & PF_EXITING == 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_running_process_runs_and_a_reaped_or_zombie_one_does_not() {
        assert!(process_running(std::process::id() as i32));
        let mut child = std::process::Command::new("true").spawn().expect("spawn");
        let pid = child.id() as i32;
        // Exited but not yet reaped: a zombie. waitid with WNOWAIT returns once it has
        // exited and leaves it unreaped.
        // SAFETY: a zeroed siginfo_t is valid, and waitid writes only into it.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::waitid(libc::P_PID, pid as libc::id_t, &mut info, libc::WEXITED | libc::WNOWAIT) };
        assert_eq!(r, 0, "waitid: {}", std::io::Error::last_os_error());
        assert!(!process_running(pid));
        child.wait().expect("reap");
        assert!(!process_running(pid));
    }

    #[test]
    fn a_stat_line_with_the_exiting_flag_or_a_dead_state_is_not_running() {
        // A command name may hold spaces and parentheses: the state follows the last ')'.
        let line = |state: &str, flags: u64| format!("4242 (a (b) c) {state} 1 4242 4242 0 -1 {flags} 120 0 0 0 5 1");
        assert!(stat_says_running(line("S", 0x0040_0100).as_bytes()));
        assert!(stat_says_running(line("R", 0x0040_0040).as_bytes()));
        assert!(!stat_says_running(line("R", 0x0040_0104).as_bytes()), "PF_EXITING set");
        assert!(!stat_says_running(line("Z", 0x0040_010c).as_bytes()));
        assert!(!stat_says_running(line("X", 0).as_bytes()));
        // A line cut short says nothing against the process: it is taken as running.
        assert!(stat_says_running(b"4242 (x) S 1 2"));
        assert!(stat_says_running(b"garbage"));
    }
}
