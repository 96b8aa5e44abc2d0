//! Which stream goes which way, and the generic ports that carry one payload type: a stream
//! of the contract is one row of [`ROUTES`].
//!
//! A payload is carried as its bytes, unchanged: the `#[repr(C)]` struct read from the local
//! sample on one host and written into a local sample on the other. That is sound for the
//! contract's payloads because they are plain old data without padding (integers, floats
//! and arrays of them: every bit pattern is a value; `wire-contract/tests/doc_layout.rs`
//! checks that their fields cover their size); a new payload must be of the same kind.

use crate::Side;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use wire_contract::ports::{self, Ipc, PortError};
use wire_contract::{
    ActuatorSample, ControllerInfo, ControllerTelemetry, Event, GroundTruth, PlantInfo, PlantOutputs, SensorSample,
    StepTiming, Stream, WirePayload,
};

/// Who publishes a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Published on the plant's host, carried to the controller's.
    PlantToController,
    /// Published on the controller's host, carried to the plant's.
    ControllerToPlant,
    /// Published on both (events): each bridge carries what its host's peers published,
    /// never what it republished itself.
    Both,
}

impl Direction {
    /// Whether the peers of `side` publish the stream (its bridge carries it out).
    pub fn sent_by(self, side: Side) -> bool {
        matches!(
            (self, side),
            (Direction::Both, _)
                | (Direction::PlantToController, Side::Plant)
                | (Direction::ControllerToPlant, Side::Controller)
        )
    }
}

/// How a stream travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carried {
    /// Each sample's bytes on the stream's key expression.
    Samples,
    /// An event service: not on the network; the receiving bridge notifies it right after it
    /// republished each sample of the given stream (the one the notification announces).
    NotifiedAfter(Stream),
    /// Not carried: published on one host by that host's bridge itself (`bridge_timing`, by
    /// the plant's bridge; carrying it would add a put per step to the link it measures).
    NotCarried,
}

type OpenOutward = fn(&Node<Ipc>, &str, Stream) -> Result<Box<dyn Outward>, PortError>;
type OpenInward = fn(&Node<Ipc>, &str, Stream) -> Result<Box<dyn Inward>, PortError>;

/// One row of the table: a stream, who publishes it and how it travels.
#[derive(Clone, Copy)]
pub struct Route {
    /// The stream.
    pub stream: Stream,
    /// Who publishes it.
    pub direction: Direction,
    /// How it travels.
    pub carried: Carried,
    /// Its payload type's ports (none for an event service).
    pub(crate) ports: Option<(OpenOutward, OpenInward)>,
}

impl std::fmt::Debug for Route {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Route")
            .field("stream", &self.stream)
            .field("direction", &self.direction)
            .field("carried", &self.carried)
            .finish()
    }
}

/// A publish-subscribe stream of payload `T`.
const fn samples<T: WirePayload>(stream: Stream, direction: Direction) -> Route {
    Route {
        stream,
        direction,
        carried: Carried::Samples,
        ports: Some((open_outward::<T>, open_inward::<T>)),
    }
}

/// An event service notified after each sample of `after`.
const fn notified(stream: Stream, direction: Direction, after: Stream) -> Route {
    Route {
        stream,
        direction,
        carried: Carried::NotifiedAfter(after),
        ports: None,
    }
}

/// A stream the bridge publishes itself on its host and does not carry.
const fn not_carried(stream: Stream, direction: Direction) -> Route {
    Route {
        stream,
        direction,
        carried: Carried::NotCarried,
        ports: None,
    }
}

/// Every stream of the contract, once (a test checks [`Stream::ALL`] against it).
pub const ROUTES: &[Route] = &[
    samples::<SensorSample>(Stream::Sensor, Direction::PlantToController),
    samples::<ActuatorSample>(Stream::Actuator, Direction::ControllerToPlant),
    samples::<ControllerTelemetry>(Stream::Telemetry, Direction::ControllerToPlant),
    samples::<GroundTruth>(Stream::GroundTruth, Direction::PlantToController),
    samples::<StepTiming>(Stream::Timing, Direction::PlantToController),
    samples::<Event>(Stream::Events, Direction::Both),
    samples::<ControllerInfo>(Stream::ControllerInfo, Direction::ControllerToPlant),
    samples::<PlantInfo>(Stream::PlantInfo, Direction::PlantToController),
    samples::<PlantOutputs>(Stream::PlantOutputs, Direction::PlantToController),
    not_carried(Stream::BridgeTiming, Direction::PlantToController),
    notified(Stream::SensorReady, Direction::PlantToController, Stream::Sensor),
    notified(Stream::ActuatorReady, Direction::ControllerToPlant, Stream::Actuator),
];

/// The row of a stream.
pub fn route(stream: Stream) -> Option<&'static Route> {
    ROUTES.iter().find(|r| r.stream == stream)
}

/// Queue of the bridge's local subscribers, the contract's maximum: the bridge drains them
/// at every poll, so this only absorbs a stall of the bridge, here up to 4 s at 1 kHz. With
/// 1024 (1 s), a 1 kHz run on a 2-core machine at load average 6 lost a quarter of its
/// events at the plant's bridge, `END_OF_RUN` among them, and the remote controller saw its
/// plant vanish instead of ending the run.
pub const OUTWARD_BUFFER: usize = ports::STREAM_QOS.subscriber_max_buffer_size;

/// What draining a local subscriber gave.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Drained {
    /// Samples handed on.
    pub sent: u64,
    /// Samples this bridge had published itself (not sent back).
    pub own: u64,
    /// Failed receives.
    pub errors: u64,
}

/// A local subscriber whose samples go out as bytes.
pub(crate) trait Outward {
    /// Hands every queued sample not published by one of `own` to `send`, as bytes.
    fn drain(&mut self, own: &[UniquePublisherId], send: &mut dyn FnMut(&[u8])) -> Drained;
}

/// Why a sample from the network was not republished.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Refusal {
    /// It has not the payload's size: another contract version or layout.
    WrongSize {
        /// Bytes received.
        got: usize,
        /// The payload's size.
        expected: usize,
    },
    /// iceoryx2 did not send it.
    Send(String),
}

/// A local publisher that republishes samples from their bytes.
pub(crate) trait Inward {
    /// The publisher's id (its samples are not carried back out).
    fn id(&self) -> UniquePublisherId;
    /// Republishes one sample.
    fn publish(&mut self, bytes: &[u8]) -> Result<(), Refusal>;
}

/// The payload of a sample's bytes, if they have its size (every bit pattern is a value of
/// the contract's payloads: module header).
pub(crate) fn decode<T: WirePayload>(bytes: &[u8]) -> Option<T> {
    if bytes.len() != std::mem::size_of::<T>() {
        return None;
    }
    // SAFETY: exactly `size_of::<T>()` bytes, read unaligned; every bit pattern is a value.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

struct Out<T: WirePayload> {
    sub: Subscriber<Ipc, T, ()>,
}

/// The bytes of a payload.
fn bytes_of<T: WirePayload>(value: &T) -> &[u8] {
    // SAFETY: the contract's payloads are `#[repr(C)]` without padding (module header), so
    // all `size_of::<T>()` bytes are initialized; the slice borrows `value`.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

impl<T: WirePayload> Outward for Out<T> {
    fn drain(&mut self, own: &[UniquePublisherId], send: &mut dyn FnMut(&[u8])) -> Drained {
        let mut d = Drained::default();
        loop {
            match self.sub.receive() {
                Ok(Some(sample)) => {
                    if own.contains(&sample.origin()) {
                        d.own += 1;
                    } else {
                        send(bytes_of(sample.payload()));
                        d.sent += 1;
                    }
                }
                Ok(None) => return d,
                Err(_) => {
                    d.errors += 1;
                    return d;
                }
            }
        }
    }
}

fn open_outward<T: WirePayload>(
    node: &Node<Ipc>,
    instance: &str,
    stream: Stream,
) -> Result<Box<dyn Outward>, PortError> {
    let service = ports::open_stream::<T>(node, instance, stream)?;
    let sub = ports::subscriber(&service, instance, stream, OUTWARD_BUFFER)?;
    Ok(Box::new(Out { sub }))
}

struct In<T: WirePayload> {
    publisher: Publisher<Ipc, T, ()>,
}

impl<T: WirePayload> Inward for In<T> {
    fn id(&self) -> UniquePublisherId {
        self.publisher.id()
    }

    fn publish(&mut self, bytes: &[u8]) -> Result<(), Refusal> {
        let value: T = decode(bytes).ok_or(Refusal::WrongSize {
            got: bytes.len(),
            expected: std::mem::size_of::<T>(),
        })?;
        self.publisher
            .send_copy(value)
            .map(|_| ())
            .map_err(|e| Refusal::Send(format!("{e:?}")))
    }
}

fn open_inward<T: WirePayload>(node: &Node<Ipc>, instance: &str, stream: Stream) -> Result<Box<dyn Inward>, PortError> {
    let service = ports::open_stream::<T>(node, instance, stream)?;
    let publisher = ports::publisher(&service, instance, stream)?;
    Ok(Box::new(In { publisher }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stream_of_the_contract_has_exactly_one_row() {
        for s in Stream::ALL {
            let rows = ROUTES.iter().filter(|r| r.stream == s).count();
            assert_eq!(
                rows, 1,
                "{s:?}: {rows} rows in ROUTES; add one (a new stream is one row)"
            );
        }
        assert_eq!(ROUTES.len(), Stream::ALL.len());
    }

    #[test]
    fn a_notification_travels_with_a_sample_stream_of_the_same_direction() {
        for r in ROUTES {
            match r.carried {
                Carried::Samples => assert!(r.ports.is_some(), "{r:?}"),
                Carried::NotCarried => assert!(r.ports.is_none(), "{r:?}"),
                Carried::NotifiedAfter(after) => {
                    let a = route(after).expect("announced stream routed");
                    assert_eq!(a.carried, Carried::Samples, "{r:?}");
                    assert_eq!(a.direction, r.direction, "{r:?}");
                }
            }
        }
        assert!(route(Stream::Sensor).is_some_and(|r| r.direction.sent_by(Side::Plant)));
        assert!(route(Stream::Actuator).is_some_and(|r| !r.direction.sent_by(Side::Plant)));
        assert!(route(Stream::Events).is_some_and(|r| r.direction.sent_by(Side::Controller)));
        assert!(route(Stream::BridgeTiming).is_some_and(|r| r.carried == Carried::NotCarried));
    }
}
