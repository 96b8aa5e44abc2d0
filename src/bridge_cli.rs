//! `testbench bridge` and the `bridge` executable: one host's end of the Zenoh bridge
//! (the `wire-bridge` crate), its settings from the run config's `[bridge]`, `[run]` and
//! `[realtime]` and the command line.

use hil_runtime::RealtimeConfig;
use hil_runtime::bridge_config::BridgeConfig;
use plant_rt::config::RunSection;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;
use wire_bridge::{BridgeSettings, Side, TlsFiles};

/// The host this end of the bridge runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SideArg {
    /// The plant's host (plant-rt, the launcher, the monitor).
    Plant,
    /// The controller's host (controller-rt or a foreign controller).
    Controller,
}

/// Carry the wire contract between this host's iceoryx2 instance and the other host, over
/// Zenoh (docs/cross-host.md; key expressions and framing in docs/wire-contract.md).
///
/// One bridge runs on each host. On the plant's host, `testbench run` starts it when the
/// config's [bridge] says `remote_controller = true`; on the controller's host start it by
/// hand, next to controller-rt (or a foreign controller), with the same run config and
/// instance name:
///
///   # plant host (10.0.0.1): listens, runs the plant and its bridge
///   testbench run run.toml --instance rig1        # [bridge] remote_controller = true,
///                                                 #          listen = ["tcp/10.0.0.1:7447"]
///   # controller host: connects, then the unchanged controller
///   testbench bridge --side controller --instance rig1 --config run.toml \
///       --connect tcp/10.0.0.1:7447 &
///   controller-rt --instance rig1 --config run.toml
///
/// The bridge listens only on --listen (or [bridge].listen), connects only to --connect
/// (or [bridge].connect), scouts nothing, and with the three TLS files speaks mutual TLS
/// (endpoints tls/...). It runs until SIGINT or SIGTERM; a lost link is retried, and the
/// peers see the remote side dead (PEER_DEAD) and back (PEER_JOINED).
///
/// Exit status: 0 stopped by a signal, 1 error (one line on stderr).
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct BridgeArgs {
    /// Which host this is: plant or controller.
    #[arg(long, value_enum)]
    pub side: SideArg,
    /// Instance name, the same on both hosts ([A-Za-z0-9_-], up to 64).
    #[arg(long)]
    pub instance: String,
    /// Run config (TOML), the same on both hosts: [run] and [realtime] give the event
    /// services' deadline, [bridge] the endpoints and TLS files.
    #[arg(long)]
    pub config: PathBuf,
    /// Listen on this Zenoh endpoint (repeatable), e.g. tcp/10.0.0.1:7447. With --listen
    /// or --connect, [bridge]'s listen and connect lists (the plant host's) are not used.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Connect to the other host's bridge at this endpoint (repeatable), e.g.
    /// tcp/10.0.0.1:7447; retried until it is there.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Mutual TLS: the authority's certificate (PEM); replaces [bridge]'s three TLS files
    /// with these (then endpoints are tls/...).
    #[arg(long, value_name = "FILE", requires_all = ["tls_certificate_file", "tls_private_key_file"])]
    pub tls_ca_file: Option<PathBuf>,
    /// Mutual TLS: this bridge's certificate (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_ca_file")]
    pub tls_certificate_file: Option<PathBuf>,
    /// Mutual TLS: this bridge's private key (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_ca_file")]
    pub tls_private_key_file: Option<PathBuf>,
    /// Fault: hold every sample this bridge republishes on its host this long after it
    /// arrived, s (a link delay; the round trip grows by it).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    pub delay_s: f64,
}

/// The sections the bridge reads; the rest of the file is another process's.
#[derive(Debug, Deserialize)]
struct Sections {
    run: RunSection,
    #[serde(default)]
    realtime: RealtimeConfig,
    #[serde(default)]
    bridge: Option<BridgeConfig>,
}

/// The settings of a bridge from its arguments and config.
pub fn settings(args: &BridgeArgs) -> anyhow::Result<BridgeSettings> {
    wire_contract::validate_instance(&args.instance)?;
    let file = args.config.display().to_string();
    let s: Sections = hil_runtime::plant_loop::config::load_sections(&args.config)?;
    let period_s = s.run.controller_period_s;
    s.realtime
        .validate(period_s)
        .map_err(|e| anyhow::anyhow!("{file}: {e}"))?;
    let mut bridge = s.bridge.unwrap_or_default();
    bridge.resolve_paths(args.config.parent().unwrap_or(Path::new(".")));
    // The config's [bridge] is usually the plant host's: endpoints on the command line
    // replace both of its lists (the controller's end connects and listens nowhere).
    if !args.listen.is_empty() || !args.connect.is_empty() {
        bridge.listen = args.listen.clone();
        bridge.connect = args.connect.clone();
    }
    if let Some(ca) = &args.tls_ca_file {
        bridge.tls_ca_file = Some(ca.clone());
        bridge.tls_certificate_file = args.tls_certificate_file.clone();
        bridge.tls_private_key_file = args.tls_private_key_file.clone();
    }
    bridge.validate().map_err(|e| e.in_file(&file))?;
    if bridge.listen.is_empty() && bridge.connect.is_empty() {
        anyhow::bail!(
            "{file}: bridge.listen: expected an endpoint to listen on or connect to ([bridge] listen/connect, or --listen/--connect)"
        );
    }
    anyhow::ensure!(
        args.delay_s.is_finite() && (0.0..=60.0).contains(&args.delay_s),
        "--delay-s: expected a number of seconds in [0, 60], got {}",
        args.delay_s
    );
    let side = match args.side {
        SideArg::Plant => Side::Plant,
        SideArg::Controller => Side::Controller,
    };
    let mut out = BridgeSettings::new(&args.instance, side);
    out.listen = bridge.listen.clone();
    out.connect = bridge.connect.clone();
    out.tls = bridge.tls().map_err(|e| e.in_file(&file))?.map(|t| TlsFiles {
        root_ca_certificate: t.ca,
        certificate: t.certificate,
        private_key: t.private_key,
    });
    out.event_deadline = Some(s.realtime.event_service_deadline(period_s));
    out.delay = Duration::from_secs_f64(args.delay_s);
    out.poll_interval = Duration::from_secs_f64(bridge.poll_interval_s);
    out.lease = Duration::from_secs_f64(bridge.lease_s);
    Ok(out)
}

/// Runs one end of the bridge until SIGINT or SIGTERM.
pub fn run(args: &BridgeArgs) -> anyhow::Result<ExitCode> {
    let stop = hil_runtime::os::stop_flag()?;
    let settings = settings(args)?;
    wire_bridge::init_log();
    wire_bridge::run(&settings, &stop)?;
    Ok(ExitCode::SUCCESS)
}
