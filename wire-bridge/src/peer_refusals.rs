//! The peers Zenoh refused a session, seen in Zenoh's own log.
//!
//! Zenoh refuses a second remote session (`transport.unicast.max_sessions = 1`) and a TLS
//! peer without a certificate of the configured authority before any sample flows, and
//! tells nobody but its log: the first at TRACE in `zenoh_transport::unicast::manager`
//! ("Max transports reached (1). Denying new transport with peer: <zid>"), the second at
//! DEBUG in `zenoh_link_tls::unicast` ("Refused a TLS handshake from <address>: <why>", a line
//! of the vendored, patched link: vendor/README.md). The bridge
//! therefore installs the process's `tracing` subscriber itself ([`init_log`]): a layer that
//! listens to just those two targets and queues what they say, which the bridge's loop
//! reports on `events` as `PEER_REFUSED` ([`take`]), beside Zenoh's log on stdout when
//! `RUST_LOG` asks for it. The texts are Zenoh 1.10.2's (zenoh-transport from crates.io,
//! zenoh-link-tls vendored); `tests/cross_host.rs` fails if a Zenoh upgrade changes them.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use tracing::field::{Field, Visit};
use tracing_subscriber::Layer;
use tracing_subscriber::filter::{EnvFilter, Targets};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// Where Zenoh logs a refused second session, and at which level.
const MAX_SESSIONS_TARGET: (&str, tracing::Level) = ("zenoh_transport::unicast::manager", tracing::Level::TRACE);
/// Where the TLS link logs a refused handshake.
const TLS_TARGET: (&str, tracing::Level) = ("zenoh_link_tls::unicast", tracing::Level::DEBUG);
const MAX_SESSIONS_TEXT: &str = "Denying new transport with peer: ";
const TLS_TEXT: &str = "Refused a TLS handshake from ";

/// Refusals kept until the bridge's loop takes them; beyond, only counted.
const QUEUE: usize = 64;

/// A peer Zenoh refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PeerRefusal {
    /// A second remote session while one is open: the peer's Zenoh id.
    SessionTaken(String),
    /// A TLS handshake that failed (no certificate, one of another authority, a timeout):
    /// the peer's address and why.
    Handshake(String),
}

impl PeerRefusal {
    /// The refusal a log line of Zenoh's tells, if it tells one.
    fn from_log(target: &str, message: &str) -> Option<Self> {
        if target == MAX_SESSIONS_TARGET.0 {
            let zid = message.split(MAX_SESSIONS_TEXT).nth(1)?;
            return Some(Self::SessionTaken(zid.trim().to_string()));
        }
        if target == TLS_TARGET.0 {
            let why = message.strip_prefix(TLS_TEXT)?;
            return Some(Self::Handshake(why.trim().to_string()));
        }
        None
    }

    /// One line for the log and the event's text.
    pub fn text(&self) -> String {
        match self {
            Self::SessionTaken(zid) => {
                format!("refused zenoh peer {zid}: the session is taken (one remote peer)")
            }
            Self::Handshake(from) => format!("refused a TLS peer at {from}"),
        }
    }
}

#[derive(Default)]
struct Queue {
    refusals: VecDeque<PeerRefusal>,
    overflowed: u64,
}

static QUEUED: Mutex<Queue> = Mutex::new(Queue {
    refusals: VecDeque::new(),
    overflowed: 0,
});

/// Whether a refusal was queued since the last [`take`]: the bridge looks at every pass, and
/// a refusal is rare, so the pass reads this flag and takes the lock only when it is set.
static PENDING: AtomicBool = AtomicBool::new(false);

/// The refusals seen since the last call, and how many more were seen but not kept.
pub(crate) fn take() -> (Vec<PeerRefusal>, u64) {
    if !PENDING.swap(false, Ordering::Acquire) {
        return (Vec::new(), 0);
    }
    match QUEUED.lock() {
        Ok(mut q) => {
            let overflowed = std::mem::take(&mut q.overflowed);
            (q.refusals.drain(..).collect(), overflowed)
        }
        Err(_) => (Vec::new(), 0),
    }
}

fn push(r: PeerRefusal) {
    if let Ok(mut q) = QUEUED.lock() {
        if q.refusals.len() < QUEUE {
            q.refusals.push_back(r);
        } else {
            q.overflowed += 1;
        }
    }
    PENDING.store(true, Ordering::Release);
}

/// The `message` field of a log event.
#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

struct Watch;

impl<S: tracing::Subscriber> Layer<S> for Watch {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let mut m = Message::default();
        event.record(&mut m);
        if let Some(r) = PeerRefusal::from_log(event.metadata().target(), &m.0) {
            push(r);
        }
    }
}

/// Installs the process's log: the refusal watch always, Zenoh's own log on stdout as
/// `RUST_LOG` asks (e.g. `RUST_LOG=zenoh_transport=debug` says why a link closed: `TX task
/// failed`, `RX task failed`, a lease that expired; nothing without `RUST_LOG`). Call once,
/// before [`crate::run`]; a second call (or another subscriber installed first) changes
/// nothing, and refused peers then go unreported.
pub fn init_log() {
    let watch = Watch.with_filter(
        Targets::new()
            .with_target(MAX_SESSIONS_TARGET.0, MAX_SESSIONS_TARGET.1)
            .with_target(TLS_TARGET.0, TLS_TARGET.1),
    );
    let zenoh_log = EnvFilter::try_from_default_env().ok().map(|filter| {
        tracing_subscriber::fmt::layer()
            .with_thread_ids(true)
            .with_thread_names(true)
            .with_filter(filter)
    });
    let _ = tracing_subscriber::registry().with(watch).with(zenoh_log).try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenohs_refusal_lines_are_read_and_other_lines_are_not() {
        assert_eq!(
            PeerRefusal::from_log(
                MAX_SESSIONS_TARGET.0,
                "Max transports reached (1). Denying new transport with peer: 3f2a9c"
            ),
            Some(PeerRefusal::SessionTaken("3f2a9c".into()))
        );
        assert_eq!(
            PeerRefusal::from_log(
                TLS_TARGET.0,
                "Refused a TLS handshake from 10.0.0.2:41000: invalid peer certificate: UnknownIssuer"
            ),
            Some(PeerRefusal::Handshake(
                "10.0.0.2:41000: invalid peer certificate: UnknownIssuer".into()
            ))
        );
        assert_eq!(
            PeerRefusal::from_log(MAX_SESSIONS_TARGET.0, "New transport opened"),
            None
        );
        assert_eq!(
            PeerRefusal::from_log(TLS_TARGET.0, "Accepted TLS connection on ..."),
            None
        );
        assert_eq!(
            PeerRefusal::from_log("somewhere_else", "Denying new transport with peer: 1"),
            None
        );
    }
}
