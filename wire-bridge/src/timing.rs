//! The bridge's own timing (docs/cross-host.md, "Timing of the bridge"): what the two ends
//! measure of each step, the attachment that carries the controller's end's part back, and
//! the [`BridgeTiming`] sample the plant's end makes of both.
//!
//! Each end measures on its own host's CLOCK_MONOTONIC and only sends durations: the clocks
//! of the two hosts are never compared.
//!
//! - The plant's end, when it puts sensor sample n into Zenoh, keeps the put time, the
//!   sample's outbound queueing (its `published_monotonic_ns` to the put) and its own work.
//! - The controller's end, when it republishes sensor sample n on its host, keeps its arrival
//!   time and its work; when it puts the answer to n, it attaches its turnaround (arrival of
//!   n to the put of the answer) and its own work: a Zenoh *attachment* of
//!   [`ATTACHMENT_BYTES`] bytes ([`Turnaround`]), so that the payload stays the contract's bytes.
//! - The plant's end, when the answer arrives, subtracts the turnaround from its own round
//!   trip (put of n to arrival of the answer): the network round trip, halved the one-way
//!   latency estimate (a symmetric link assumed).

use wire_contract::{BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN, BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN, BridgeTiming};

/// First four bytes of the attachment: its format (`ACT1`, actuator timing, version 1).
pub const ATTACHMENT_MAGIC: [u8; 4] = *b"ACT1";

/// Size of the attachment: magic, 4 reserved bytes (0), then four little-endian `u64`:
/// `answers_sequence`, `turnaround_ns`, `bridge_cost_ns`, `bridge_cpu_ns`.
pub const ATTACHMENT_BYTES: usize = 40;

/// The controller's end's part of a step, sent as the attachment of the answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Turnaround {
    /// The step (the actuator sample's `answers_sequence`).
    pub answers_sequence: u64,
    /// Its receipt of the sensor sample from Zenoh to its put of the answer, ns.
    pub turnaround_ns: u64,
    /// Its own work on the step (the sensor sample republished and notified, the answer up to
    /// its put), ns.
    pub bridge_cost_ns: u64,
    /// Its thread's CPU time in that work, ns.
    pub bridge_cpu_ns: u64,
}

/// Why an attachment was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttachmentError {
    /// Not [`ATTACHMENT_BYTES`] bytes.
    Size(usize),
    /// Not [`ATTACHMENT_MAGIC`] (another format) or reserved bytes not 0.
    Format,
    /// For another step than the sample it came with.
    Sequence,
    /// A turnaround longer than the whole round trip the plant's end measured.
    Implausible,
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(w)
}

impl Turnaround {
    /// The attachment's bytes.
    pub fn to_bytes(&self) -> [u8; ATTACHMENT_BYTES] {
        let mut b = [0u8; ATTACHMENT_BYTES];
        b[..4].copy_from_slice(&ATTACHMENT_MAGIC);
        b[8..16].copy_from_slice(&self.answers_sequence.to_le_bytes());
        b[16..24].copy_from_slice(&self.turnaround_ns.to_le_bytes());
        b[24..32].copy_from_slice(&self.bridge_cost_ns.to_le_bytes());
        b[32..40].copy_from_slice(&self.bridge_cpu_ns.to_le_bytes());
        b
    }

    /// Reads an attachment; anything else than [`Turnaround::to_bytes`] wrote is refused.
    pub fn from_bytes(b: &[u8]) -> Result<Self, AttachmentError> {
        if b.len() != ATTACHMENT_BYTES {
            return Err(AttachmentError::Size(b.len()));
        }
        if b[..4] != ATTACHMENT_MAGIC || b[4..8] != [0; 4] {
            return Err(AttachmentError::Format);
        }
        Ok(Self {
            answers_sequence: u64_at(b, 8),
            turnaround_ns: u64_at(b, 16),
            bridge_cost_ns: u64_at(b, 24),
            bridge_cpu_ns: u64_at(b, 32),
        })
    }
}

/// What the plant's end kept of a sensor sample it put into Zenoh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outbound {
    /// When the put began, ns (plant's host).
    pub put_ns: u64,
    /// The sample's publish time to the put, ns; `None` if the sample had no usable publish
    /// time of this host (0, or after the put).
    pub queueing_ns: Option<u64>,
    /// The end's work on it: from the put's start to the sample's timing kept, ns.
    pub cost_ns: u64,
    /// Its thread's CPU time in that work, ns.
    pub cpu_ns: u64,
}

impl Outbound {
    /// The outbound part of sensor sample with publish time `published_ns`, put from
    /// `put_ns` (where the end's work on it begins) to `done_ns` (wall), using `cpu_ns` of
    /// the thread's CPU time.
    pub fn new(published_ns: u64, put_ns: u64, done_ns: u64, cpu_ns: u64) -> Self {
        Self {
            put_ns,
            queueing_ns: (published_ns != 0 && published_ns <= put_ns).then(|| put_ns - published_ns),
            cost_ns: done_ns.saturating_sub(put_ns),
            cpu_ns,
        }
    }
}

/// What the plant's end measured of an answer it carried in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Inbound {
    /// Its arrival from Zenoh (with an injected delay: when the delay ended), ns.
    pub received_ns: u64,
    /// When its republication began, ns.
    pub republish_ns: u64,
    /// When the republication and notification were done, ns.
    pub done_ns: u64,
    /// The thread's CPU time in the republication and notification, ns.
    pub cpu_ns: u64,
}

/// The [`BridgeTiming`] of step `sequence`: the plant's end's outbound and inbound parts and
/// the controller's end's attachment, if it came. An attachment for another step, or one that
/// claims more time than the round trip, is refused (the step is then without turnaround, and
/// the error says why).
pub fn bridge_timing(
    sequence: u64,
    out: Outbound,
    inbound: Inbound,
    remote: Option<Result<Turnaround, AttachmentError>>,
) -> (BridgeTiming, Option<AttachmentError>) {
    let whole = inbound.received_ns.saturating_sub(out.put_ns);
    let checked = match remote {
        None => Ok(None),
        Some(Err(e)) => Err(e),
        Some(Ok(t)) if t.answers_sequence != sequence => Err(AttachmentError::Sequence),
        Some(Ok(t)) if t.turnaround_ns > whole => Err(AttachmentError::Implausible),
        Some(Ok(t)) => Ok(Some(t)),
    };
    let (turnaround, error) = match checked {
        Ok(t) => (t, None),
        Err(e) => (None, Some(e)),
    };
    let mut flags = 0;
    if turnaround.is_some() {
        flags |= BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN;
    }
    if out.queueing_ns.is_some() {
        flags |= BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN;
    }
    let remote_turnaround_ns = turnaround.map_or(0, |t| t.turnaround_ns);
    let network_round_trip_ns = whole - remote_turnaround_ns;
    let timing = BridgeTiming {
        contract_version: wire_contract::CONTRACT_VERSION,
        flags,
        sequence,
        sensor_put_monotonic_ns: out.put_ns,
        actuator_received_monotonic_ns: inbound.received_ns,
        outbound_queueing_ns: out.queueing_ns.unwrap_or(0),
        remote_turnaround_ns,
        network_round_trip_ns,
        one_way_latency_ns: network_round_trip_ns / 2,
        inbound_queueing_ns: inbound.republish_ns.saturating_sub(inbound.received_ns),
        bridge_cost_ns: out
            .cost_ns
            .saturating_add(inbound.done_ns.saturating_sub(inbound.republish_ns)),
        remote_bridge_cost_ns: turnaround.map_or(0, |t| t.bridge_cost_ns),
        bridge_cpu_ns: out.cpu_ns.saturating_add(inbound.cpu_ns),
        remote_bridge_cpu_ns: turnaround.map_or(0, |t| t.bridge_cpu_ns),
    };
    (timing, error)
}

/// Steps kept by sequence (a ring): enough for answers up to this many steps late.
pub const RING: usize = 1024;

/// Values of recent steps by sequence number: each kept until taken once, or until a step
/// [`RING`] later takes its place.
pub struct SeqRing<V: Copy> {
    slots: Box<[Option<(u64, V)>]>,
}

impl<V: Copy> Default for SeqRing<V> {
    fn default() -> Self {
        Self {
            slots: vec![None; RING].into_boxed_slice(),
        }
    }
}

impl<V: Copy> SeqRing<V> {
    /// Keeps `v` for step `sequence`.
    pub fn put(&mut self, sequence: u64, v: V) {
        self.slots[(sequence % RING as u64) as usize] = Some((sequence, v));
    }

    /// The value of step `sequence`, once (`None` if never kept, already taken or replaced).
    pub fn take(&mut self, sequence: u64) -> Option<V> {
        let slot = &mut self.slots[(sequence % RING as u64) as usize];
        match *slot {
            Some((s, v)) if s == sequence => {
                *slot = None;
                Some(v)
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_attachment_round_trips_and_anything_else_is_refused() {
        let t = Turnaround {
            answers_sequence: 42,
            turnaround_ns: 123_456,
            bridge_cost_ns: 7_890,
            bridge_cpu_ns: 5_000,
        };
        let b = t.to_bytes();
        assert_eq!(&b[..4], b"ACT1");
        assert_eq!(Turnaround::from_bytes(&b), Ok(t));
        assert_eq!(Turnaround::from_bytes(&b[..39]), Err(AttachmentError::Size(39)));
        assert_eq!(Turnaround::from_bytes(&[0; 32]), Err(AttachmentError::Size(32)));
        assert_eq!(Turnaround::from_bytes(&[]), Err(AttachmentError::Size(0)));
        let mut other = b;
        other[0] = b'X';
        assert_eq!(Turnaround::from_bytes(&other), Err(AttachmentError::Format));
        let mut reserved = b;
        reserved[5] = 1;
        assert_eq!(Turnaround::from_bytes(&reserved), Err(AttachmentError::Format));
    }

    fn out() -> Outbound {
        // Published at 1000, put from 1600, done at 2700; 800 ns of CPU.
        Outbound::new(1_000, 1_600, 2_700, 800)
    }

    fn inbound() -> Inbound {
        // The answer arrived at 101_600, republished from 101_700 to 102_000.
        Inbound {
            received_ns: 101_600,
            republish_ns: 101_700,
            done_ns: 102_000,
            cpu_ns: 250,
        }
    }

    #[test]
    fn the_network_round_trip_is_the_plant_ends_round_trip_less_the_remote_turnaround() {
        let remote = Turnaround {
            answers_sequence: 5,
            turnaround_ns: 60_000,
            bridge_cost_ns: 900,
            bridge_cpu_ns: 700,
        };
        let (t, err) = bridge_timing(5, out(), inbound(), Some(Ok(remote)));
        assert_eq!(err, None);
        assert!(t.turnaround_known());
        assert_eq!(
            t.flags,
            BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN | BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN
        );
        assert_eq!(t.sequence, 5);
        assert_eq!(t.outbound_queueing_ns, 600);
        assert_eq!(t.remote_turnaround_ns, 60_000);
        assert_eq!(t.network_round_trip_ns, 100_000 - 60_000);
        assert_eq!(t.one_way_latency_ns, 20_000);
        assert_eq!(t.inbound_queueing_ns, 100);
        assert_eq!(t.bridge_cost_ns, 1_100 + 300);
        assert_eq!(t.remote_bridge_cost_ns, 900);
        assert_eq!((t.bridge_cpu_ns, t.remote_bridge_cpu_ns), (800 + 250, 700));
    }

    #[test]
    fn without_a_usable_attachment_the_turnaround_is_unknown_and_counted_in_the_network() {
        let (t, err) = bridge_timing(5, out(), inbound(), None);
        assert_eq!(err, None, "no attachment (a foreign controller) is no error");
        assert!(!t.turnaround_known());
        assert_eq!((t.remote_turnaround_ns, t.remote_bridge_cost_ns), (0, 0));
        assert_eq!(t.network_round_trip_ns, 100_000);
        for (remote, why) in [
            (Err(AttachmentError::Size(3)), AttachmentError::Size(3)),
            (
                Ok(Turnaround {
                    answers_sequence: 4,
                    turnaround_ns: 1,
                    bridge_cost_ns: 1,
                    bridge_cpu_ns: 1,
                }),
                AttachmentError::Sequence,
            ),
            (
                Ok(Turnaround {
                    answers_sequence: 5,
                    turnaround_ns: 100_001,
                    bridge_cost_ns: 1,
                    bridge_cpu_ns: 1,
                }),
                AttachmentError::Implausible,
            ),
        ] {
            let (t, err) = bridge_timing(5, out(), inbound(), Some(remote));
            assert_eq!(err, Some(why));
            assert!(!t.turnaround_known());
            assert_eq!(t.network_round_trip_ns, 100_000);
        }
        // No publish time of this host: no outbound queueing.
        let (t, _) = bridge_timing(5, Outbound::new(0, 1_600, 2_700, 800), inbound(), None);
        assert_eq!(
            (t.outbound_queueing_ns, t.flags & BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN),
            (0, 0)
        );
        let (t, _) = bridge_timing(5, Outbound::new(5_000, 1_600, 2_700, 800), inbound(), None);
        assert_eq!(t.outbound_queueing_ns, 0);
    }

    #[test]
    fn a_ring_gives_each_step_once_and_forgets_replaced_ones() {
        let mut r = SeqRing::<u64>::default();
        r.put(3, 30);
        assert_eq!(r.take(3), Some(30));
        assert_eq!(r.take(3), None, "once");
        r.put(7, 70);
        r.put(7 + RING as u64, 71);
        assert_eq!(r.take(7), None, "replaced by a step RING later");
        assert_eq!(r.take(7 + RING as u64), Some(71));
        assert_eq!(r.take(u64::MAX), None);
    }
}
