//! Two "hosts" on one machine for cross-host tests: two network namespaces joined by a veth
//! pair (`10.0.0.1` the plant's, `10.0.0.2` the controller's), made by the test and removed
//! by [`Drop`], also when the test fails.
//!
//! A network namespace does not separate shared memory: `/dev/shm` and `/tmp` stay the
//! machine's, and iceoryx2 peers of one instance would meet there directly. The controller's
//! host therefore also gets a mount namespace of its own (kept in a file, entered with
//! `nsenter`) with private tmpfs mounts on `/dev/shm` and `/tmp/acc-hil`: its processes
//! reach the plant's only over the veth link. The plant's host keeps the machine's mounts,
//! so the test reads its shared memory (leftover checks) as usual.
//!
//! Include it with `#[path = "support/netns.rs"] mod netns;`. Needs root (`ip netns`,
//! `unshare`, `nsenter`); [`TwoHosts::new`] says why it cannot, and the test skips.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The plant host's address on the link.
pub const PLANT_ADDR: &str = "10.0.0.1";
/// The controller host's address on the link.
pub const CONTROLLER_ADDR: &str = "10.0.0.2";

/// One of the two hosts.
#[derive(Debug)]
pub struct Host {
    /// Network namespace name (`ip netns`).
    pub netns: String,
    /// File holding its own mount namespace, if it has one.
    pub mount_ns: Option<PathBuf>,
    /// Its address on the link.
    pub addr: &'static str,
}

impl Host {
    /// `program` to run on this host (inside its namespaces).
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("nsenter");
        c.arg(format!("--net=/var/run/netns/{}", self.netns));
        if let Some(m) = &self.mount_ns {
            c.arg(format!("--mount={}", m.display()));
        }
        c.arg("--").arg(program);
        c
    }
}

/// Two hosts joined by a veth pair; removed on drop.
#[derive(Debug)]
pub struct TwoHosts {
    /// plant-rt, the launcher and the plant's bridge run here.
    pub plant: Host,
    /// controller-rt and the controller's bridge run here.
    pub controller: Host,
    mount_dir: PathBuf,
}

fn run(args: &[&str]) -> Result<(), String> {
    let out = Command::new(args[0])
        .args(&args[1..])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("{}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{}: {}: {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl TwoHosts {
    /// Two hosts named after `tag` and this process (unique per test and test binary).
    /// `Err`: why namespaces cannot be made here (the test then skips).
    pub fn new(tag: &str) -> Result<Self, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("not root: network namespaces need CAP_SYS_ADMIN".into());
        }
        let id = format!("{}{}", tag, std::process::id());
        let hosts = TwoHosts {
            plant: Host {
                netns: format!("acchil_p_{id}"),
                mount_ns: None,
                addr: PLANT_ADDR,
            },
            controller: Host {
                netns: format!("acchil_c_{id}"),
                mount_ns: None,
                addr: CONTROLLER_ADDR,
            },
            mount_dir: std::env::temp_dir().join(format!("acchil-mntns-{id}")),
        };
        // From here on, Drop removes whatever was made.
        let mut hosts = hosts;
        hosts.make()?;
        Ok(hosts)
    }

    fn make(&mut self) -> Result<(), String> {
        let (p, c) = (self.plant.netns.clone(), self.controller.netns.clone());
        run(&["ip", "netns", "add", &p])?;
        run(&["ip", "netns", "add", &c])?;
        // veth names: at most 15 bytes; made inside the plant's namespace, so no name of
        // the machine's can clash.
        run(&[
            "ip", "-n", &p, "link", "add", "vp", "type", "veth", "peer", "name", "vc", "netns", &c,
        ])?;
        run(&["ip", "-n", &p, "addr", "add", &format!("{PLANT_ADDR}/24"), "dev", "vp"])?;
        run(&[
            "ip",
            "-n",
            &c,
            "addr",
            "add",
            &format!("{CONTROLLER_ADDR}/24"),
            "dev",
            "vc",
        ])?;
        for (ns, dev) in [(&p, "vp"), (&c, "vc")] {
            run(&["ip", "-n", ns, "link", "set", dev, "up"])?;
            run(&["ip", "-n", ns, "link", "set", "lo", "up"])?;
        }
        // The controller host's own mount namespace, kept in a file on a private mount.
        std::fs::create_dir_all(&self.mount_dir).map_err(|e| format!("{}: {e}", self.mount_dir.display()))?;
        let dir = self.mount_dir.to_string_lossy().into_owned();
        run(&["mount", "--bind", &dir, &dir])?;
        run(&["mount", "--make-private", &dir])?;
        let file = self.mount_dir.join("controller");
        std::fs::write(&file, b"").map_err(|e| format!("{}: {e}", file.display()))?;
        let f = file.to_string_lossy().into_owned();
        run(&[
            "unshare",
            &format!("--mount={f}"),
            "--propagation",
            "private",
            "sh",
            "-c",
            "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/acc-hil && mount -t tmpfs tmpfs /tmp/acc-hil",
        ])?;
        self.controller.mount_ns = Some(file);
        Ok(())
    }

    /// Whether the controller's host sees `path` (in its own mounts).
    pub fn controller_has(&self, path: &Path) -> bool {
        self.controller
            .command("test")
            .arg("-e")
            .arg(path)
            .status()
            .is_ok_and(|s| s.success())
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        if let Some(f) = &self.controller.mount_ns {
            let _ = run(&["umount", &f.to_string_lossy()]);
        }
        let dir = self.mount_dir.to_string_lossy().into_owned();
        let _ = run(&["umount", &dir]);
        let _ = std::fs::remove_dir_all(&self.mount_dir);
        // Deleting a namespace deletes the veth pair with it.
        let _ = run(&["ip", "netns", "del", &self.plant.netns]);
        let _ = run(&["ip", "netns", "del", &self.controller.netns]);
    }
}
