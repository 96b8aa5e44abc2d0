//! The cross-host bridge: every stream of the wire contract carried between the local
//! iceoryx2 instance and Zenoh key expressions named after the instance, so that plant and
//! controller run on two hosts (docs/cross-host.md, the framing in docs/wire-contract.md,
//! "Across hosts: the Zenoh bridge").
//!
//! One bridge runs on each host, on the [`Side`] of the peer that runs there. It
//!
//! - subscribes locally to every stream its side publishes and puts each sample's bytes,
//!   unchanged (the `#[repr(C)]` payload), on `acchil/<instance>/<stream>`
//!   ([`key_expr`]);
//! - subscribes in Zenoh to the streams of the other side and republishes them locally
//!   through a *proxy*: a node named after the remote role (`controller` on the plant's
//!   host, `plant` on the controller's) that exists only while the remote peer is alive, so
//!   the plant's dead-peer policy and the controller's plant watch apply unchanged;
//! - carries the event services (`sensor_ready`, `actuator_ready`) as the notification the
//!   receiving bridge sends right after it republished the sample they announce.
//!
//! - times each step it carries ([`timing`]): the controller's end attaches its turnaround
//!   to each answer, the plant's end publishes `bridge_timing` on its host (not carried).
//!
//! Which stream goes which way is one table ([`routes::ROUTES`]): a new stream of the
//! contract is one row there.
#![warn(missing_docs)]

mod bridge;
pub mod peer_refusals;
pub mod routes;
mod session;
pub mod timing;

pub use bridge::{BridgeReport, run};
pub use peer_refusals::init_log;
pub use session::zenoh_config;

use std::time::Duration;
use wire_contract::ports::{NODE_CONTROLLER, NODE_PLANT, PortError};

/// Node name of the bridge's own subscribers on the local instance (not a peer role: the
/// plant and the controller never watch it).
pub const NODE_BRIDGE: &str = "bridge";

/// First chunk of every key expression of the testbench.
pub const KEY_PREFIX: &str = "acchil";

/// The host a bridge runs on, named by the peer that runs there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The plant's host: plant-rt (or a rig adapter), the launcher, the monitor.
    Plant,
    /// The controller's host: controller-rt or a foreign controller.
    Controller,
}

impl Side {
    /// The node name of the peer of this side (`plant` or `controller`).
    pub fn role(self) -> &'static str {
        match self {
            Side::Plant => NODE_PLANT,
            Side::Controller => NODE_CONTROLLER,
        }
    }

    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Plant => Side::Controller,
            Side::Controller => Side::Plant,
        }
    }

    /// `plant` or `controller`, as on the command line.
    pub fn name(self) -> &'static str {
        self.role()
    }
}

/// The key expression of a stream of an instance: `acchil/<instance>/<stream>`.
pub fn key_expr(instance: &str, stream: wire_contract::Stream) -> String {
    format!("{KEY_PREFIX}/{instance}/{}", stream.name())
}

/// The liveliness token a bridge declares while the peer of `side` is alive on its host
/// (and, on the controller's side, while the remote plant is known): `acchil/<instance>/alive/<role>`.
pub fn alive_key(instance: &str, side: Side) -> String {
    format!("{KEY_PREFIX}/{instance}/alive/{}", side.role())
}

/// Mutual TLS: the files of this bridge's certificate and of the authority that signs the
/// other side's (PEM).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// The certificate authority both sides' certificates are signed by.
    pub root_ca_certificate: std::path::PathBuf,
    /// This bridge's certificate (server and client: one for both roles).
    pub certificate: std::path::PathBuf,
    /// Its private key.
    pub private_key: std::path::PathBuf,
}

/// Everything a bridge needs to run.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeSettings {
    /// The local instance (and the key expressions' second chunk).
    pub instance: String,
    /// The side this bridge runs on.
    pub side: Side,
    /// Zenoh endpoints to listen on (`tcp/10.0.0.1:7447`); none: listen nowhere.
    pub listen: Vec<String>,
    /// Zenoh endpoints of the other side's bridge to connect to (retried until it is there).
    pub connect: Vec<String>,
    /// Mutual TLS (endpoints must then be `tls/...`); none: plain TCP.
    pub tls: Option<TlsFiles>,
    /// Deadline property of the event services (`period + deadline`, as every peer states
    /// it); none: open them without stating it.
    pub event_deadline: Option<Duration>,
    /// An injected link delay: every sample this bridge republishes locally waits this long
    /// after its arrival (a fault; the kernel here has no `netem`).
    pub delay: Duration,
    /// How long the loop sleeps when nothing came (it polls both sides).
    pub poll_interval: Duration,
    /// Zenoh's link lease: a link silent this long is lost (keep-alives every quarter).
    pub lease: Duration,
}

impl BridgeSettings {
    /// Settings with the defaults: no TLS, no delay, 50 us polling, a 1 s lease.
    pub fn new(instance: &str, side: Side) -> Self {
        Self {
            instance: instance.to_string(),
            side,
            listen: Vec::new(),
            connect: Vec::new(),
            tls: None,
            event_deadline: None,
            delay: Duration::ZERO,
            poll_interval: Duration::from_micros(50),
            lease: Duration::from_secs(1),
        }
    }
}

/// A bridge could not start or went on no longer: one line.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The instance name is not usable.
    #[error(transparent)]
    Instance(#[from] wire_contract::InstanceNameError),
    /// A local iceoryx2 service or port.
    #[error(transparent)]
    Port(#[from] PortError),
    /// Zenoh refused the config, the session or a declaration.
    #[error("zenoh: {what}: {detail}")]
    Zenoh {
        /// What was attempted.
        what: String,
        /// Zenoh's error.
        detail: String,
    },
    /// The settings make no bridge.
    #[error("{0}")]
    Settings(String),
}

pub(crate) fn zerr(what: impl Into<String>, detail: impl std::fmt::Display) -> BridgeError {
    BridgeError::Zenoh {
        what: what.into(),
        detail: detail.to_string(),
    }
}
