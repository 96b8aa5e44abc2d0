//! Opening an instance's services the way every peer must: node names, payload types and
//! quality of service in one place, so that plant-rt, controller-rt, the monitor and tests
//! create or open identical services in any start order.

use crate::instance::{InstanceError, iceoryx_config};
use crate::samples::WirePayload;
use crate::services::{Stream, service_name};
use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt::Debug;
use std::time::Duration;

/// The iceoryx2 service flavour of every testbench service (inter-process, shared memory).
pub type Ipc = ipc::Service;
/// A publish-subscribe service of the contract.
pub type PubSub<T> = publish_subscribe::PortFactory<Ipc, T, ()>;
/// An event service of the contract.
pub type EventService = event::PortFactory<Ipc>;

/// Node name of the plant side (plant-rt or a rig adapter).
pub const NODE_PLANT: &str = "plant";
/// Node name of the controller side (controller-rt or a foreign controller).
pub const NODE_CONTROLLER: &str = "controller";
/// Node name of a recorder (the monitor).
pub const NODE_MONITOR: &str = "monitor";
/// Node name of the launcher's progress reader.
pub const NODE_LAUNCHER: &str = "launcher";

/// Quality of service of a publish-subscribe stream (the same for every stream).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamQos {
    /// Publishers the service admits (a restarted peer needs a second slot until its dead
    /// predecessor is cleaned up).
    pub max_publishers: usize,
    /// Subscribers the service admits.
    pub max_subscribers: usize,
    /// Nodes that may open the service.
    pub max_nodes: usize,
    /// Samples a late subscriber receives on connect (0: none).
    pub history_size: usize,
    /// Largest queue a subscriber may ask for (a recorder asks for all of it: 4 s at 1 kHz).
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// When a subscriber's queue is full, the oldest sample is overwritten (the publisher
    /// never blocks).
    pub safe_overflow: bool,
}

/// The QoS of every publish-subscribe stream of the contract.
pub const STREAM_QOS: StreamQos = StreamQos {
    max_publishers: 4,
    max_subscribers: 4,
    max_nodes: 8,
    history_size: 0,
    subscriber_max_buffer_size: 4096,
    subscriber_max_borrowed_samples: 2,
    safe_overflow: true,
};

/// Samples a late subscriber of [`Stream::ControllerInfo`] (and of [`Stream::PlantInfo`])
/// receives on connect: the one the peer published at start (every other stream has no
/// history).
pub const CONTROLLER_INFO_HISTORY: usize = 1;

/// The history of a stream's service: [`CONTROLLER_INFO_HISTORY`] for the controller and
/// plant info, [`StreamQos::history_size`] for every other stream.
pub fn history_size(stream: Stream) -> usize {
    match stream {
        Stream::ControllerInfo | Stream::PlantInfo => CONTROLLER_INFO_HISTORY,
        _ => STREAM_QOS.history_size,
    }
}

/// Queue length the plant asks for on the actuator stream (it takes the answer to its step
/// and drops stale ones).
pub const LOOP_SUBSCRIBER_BUFFER: usize = 16;

/// Queue length of a subscriber that only ever wants the newest sample (controller-rt on the
/// sensor stream): with safe overflow a newer sample replaces the queued one, so one
/// `receive()` gets the newest, with no second call to drain the queue on the
/// sensor-to-actuator path. Overwritten samples show as gaps in the sequence numbers.
pub const NEWEST_SAMPLE_BUFFER: usize = 1;

/// Limits of the event services (`sensor_ready`, `actuator_ready`).
pub const EVENT_MAX_NOTIFIERS: usize = 4;
/// Listeners an event service admits.
pub const EVENT_MAX_LISTENERS: usize = 4;

/// Opening a port or service failed: one line saying which and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PortError {
    /// The instance's iceoryx2 config could not be built.
    #[error(transparent)]
    Instance(#[from] InstanceError),
    /// The service exists with another payload type: the peer that created it speaks another
    /// contract version or layout.
    #[error(
        "service {service} exists with a payload type other than {type_name} ({size} bytes, alignment {align}): the peer that created it speaks another contract version or layout; refused"
    )]
    WrongContract {
        /// Service name.
        service: String,
        /// The payload type name this side expects.
        type_name: &'static str,
        /// Payload size this side expects, bytes.
        size: usize,
        /// Payload alignment this side expects, bytes.
        align: usize,
    },
    /// Any other iceoryx2 failure.
    #[error("{what} {service}: {detail}")]
    Iceoryx {
        /// What was attempted.
        what: &'static str,
        /// Service or node name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
}

fn ice(what: &'static str, service: &str, detail: impl Debug) -> PortError {
    PortError::Iceoryx {
        what,
        service: service.to_string(),
        detail: format!("{detail:?}"),
    }
}

/// Creates a node of an instance with the given name (one of the `NODE_*` names). iceoryx2's
/// own SIGINT/SIGTERM handling is disabled: the processes install their own handlers at
/// start (iceoryx2 would install its handler only once a node or WaitSet wait is entered).
/// Creating a node removes the stale resources of dead nodes of the instance.
pub fn create_node(instance: &str, name: &str) -> Result<Node<Ipc>, PortError> {
    let config = iceoryx_config(instance)?;
    let node_name = NodeName::new(name).map_err(|e| ice("naming node", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| ice("creating node", name, e))
}

fn service(instance: &str, stream: Stream) -> Result<(String, ServiceName), PortError> {
    let name = service_name(instance, stream);
    let sn = ServiceName::new(&name).map_err(|e| ice("naming service", &name, e))?;
    Ok((name, sn))
}

/// Opens (or creates) the publish-subscribe service of `stream` with payload `T` and the
/// contract's [`STREAM_QOS`] (and the stream's [`history_size`]).
pub fn open_stream<T: WirePayload>(node: &Node<Ipc>, instance: &str, stream: Stream) -> Result<PubSub<T>, PortError> {
    let (name, sn) = service(instance, stream)?;
    let q = STREAM_QOS;
    node.service_builder(&sn)
        .publish_subscribe::<T>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .history_size(history_size(stream))
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .enable_safe_overflow(q.safe_overflow)
        .open_or_create()
        .map_err(|e| {
            use iceoryx2::service::builder::publish_subscribe::{
                PublishSubscribeOpenError as O, PublishSubscribeOpenOrCreateError as E,
            };
            match e {
                E::PublishSubscribeOpenError(O::IncompatibleTypes) => PortError::WrongContract {
                    service: name.clone(),
                    type_name: T::TYPE_NAME,
                    size: core::mem::size_of::<T>(),
                    align: core::mem::align_of::<T>(),
                },
                other => ice("opening service", &name, other),
            }
        })
}

/// A publisher on a stream.
pub fn publisher<T: Debug + ZeroCopySend + 'static>(
    service: &PubSub<T>,
    instance: &str,
    stream: Stream,
) -> Result<Publisher<Ipc, T, ()>, PortError> {
    service
        .publisher_builder()
        .create()
        .map_err(|e| ice("creating a publisher on", &service_name(instance, stream), e))
}

/// A subscriber on a stream with a queue of `buffer` samples (at most
/// [`StreamQos::subscriber_max_buffer_size`]).
pub fn subscriber<T: Debug + ZeroCopySend + 'static>(
    service: &PubSub<T>,
    instance: &str,
    stream: Stream,
    buffer: usize,
) -> Result<Subscriber<Ipc, T, ()>, PortError> {
    service
        .subscriber_builder()
        .buffer_size(buffer.clamp(1, STREAM_QOS.subscriber_max_buffer_size))
        .create()
        .map_err(|e| ice("creating a subscriber on", &service_name(instance, stream), e))
}

/// Opens (or creates) an event service (`SensorReady` or `ActuatorReady`). `deadline` is the
/// service's deadline property (see `RealtimeConfig::event_service_deadline`); `None` opens
/// without checking it and creates without one.
pub fn open_event(
    node: &Node<Ipc>,
    instance: &str,
    stream: Stream,
    deadline: Option<Duration>,
) -> Result<EventService, PortError> {
    let (name, sn) = service(instance, stream)?;
    let builder = node
        .service_builder(&sn)
        .event()
        .max_notifiers(EVENT_MAX_NOTIFIERS)
        .max_listeners(EVENT_MAX_LISTENERS)
        .max_nodes(STREAM_QOS.max_nodes);
    let builder = match deadline {
        Some(d) => builder.deadline(d),
        None => builder,
    };
    builder
        .open_or_create()
        .map_err(|e| ice("opening event service", &name, e))
}

/// A notifier on an event service.
pub fn notifier(service: &EventService, instance: &str, stream: Stream) -> Result<Notifier<Ipc>, PortError> {
    service
        .notifier_builder()
        .create()
        .map_err(|e| ice("creating a notifier on", &service_name(instance, stream), e))
}

/// A listener on an event service.
pub fn listener(service: &EventService, instance: &str, stream: Stream) -> Result<Listener<Ipc>, PortError> {
    service
        .listener_builder()
        .create()
        .map_err(|e| ice("creating a listener on", &service_name(instance, stream), e))
}

/// Waits until `listener` is notified or `timeout` has passed, to the microsecond, and takes
/// its notifications. `Ok(true)`: notified; `Ok(false)`: the timeout passed (or a signal
/// came: the caller looks at the time and waits again).
///
/// Use this, not `Listener::timed_wait`, for a wait shorter than a few milliseconds: the
/// Unix-datagram listener behind `timed_wait` blocks with `SO_RCVTIMEO`, which the kernel
/// counts in scheduler ticks (jiffies). On a 250 Hz kernel a 50 us timeout blocked for
/// 4.6-8 ms (docs/wire-contract.md, "Waiting on an event"), so a plant whose answer did not
/// come would sleep through the next 46-80 ticks of a 10 kHz loop. `ppoll(2)` times its wait
/// with a high-resolution timer (and no timer slack under SCHED_FIFO).
pub fn wait_notified(listener: &Listener<Ipc>, timeout: Duration) -> Result<bool, PortError> {
    // SAFETY: the descriptor belongs to `listener`, which outlives this call and does not
    // close it; ppoll only reads it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut poll = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
        // Below 1e9: fits every c_long.
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let ready = unsafe { libc::ppoll(&mut poll, 1, &ts, std::ptr::null()) };
    if ready < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() == std::io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(ice("waiting (ppoll) on", "an event listener", e));
    }
    if ready == 0 {
        return Ok(false);
    }
    listener
        .try_wait(|_| {})
        .map(|_| true)
        .map_err(|e| ice("taking the notifications of", "an event listener", e))
}

/// What node liveness says about a peer role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerStatus {
    /// At least one node of that name is alive.
    Alive,
    /// Only dead nodes of that name exist (the process died without cleaning up).
    Dead,
    /// No node of that name exists.
    Absent,
}

/// Node liveness of the peer role `name` in an instance (iceoryx2 checks each node's
/// monitoring token, which the kernel releases when the process dies). Allocates; call it
/// off the hot path (at a miss), not every step.
pub fn peer_status(config: &Config, name: &str) -> Result<PeerStatus, PortError> {
    let mut alive = false;
    let mut dead = false;
    Node::<Ipc>::list(config, |state| {
        match &state {
            NodeState::Alive(view) => {
                if view.details().as_ref().is_some_and(|d| d.name().as_str() == name) {
                    alive = true;
                }
            }
            NodeState::Dead(view) => {
                if view.details().as_ref().is_some_and(|d| d.name().as_str() == name) {
                    dead = true;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ice("listing nodes for", name, e))?;
    Ok(if alive {
        PeerStatus::Alive
    } else if dead {
        PeerStatus::Dead
    } else {
        PeerStatus::Absent
    })
}

/// Whether a live node of the role `name` has a subscriber on `service`: the plant's wait
/// for its recorder, which another subscriber of the same stream (the plant's end of a bridge
/// subscribes to `ground_truth` too) must not satisfy. Allocates; for startup, not the loop.
pub fn role_subscribes<T: Debug + ZeroCopySend>(
    config: &Config,
    service: &PubSub<T>,
    name: &str,
) -> Result<bool, PortError> {
    let mut nodes = Vec::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(view) = &state
            && view.details().as_ref().is_some_and(|d| d.name().as_str() == name)
        {
            nodes.push(*view.id());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ice("listing nodes for", name, e))?;
    let mut found = false;
    if !nodes.is_empty() {
        service.dynamic_config().list_subscribers(|s| {
            found = nodes.contains(&s.node_id);
            if found {
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// A listener's wait ends at its timeout, however short, and takes the notifications that
    /// came. `Listener::timed_wait` does neither for short timeouts: under 1 us it turns into
    /// a zero `SO_RCVTIMEO`, which blocks until a notification comes (a plant-rt in event
    /// mode hung there when its controller dropped answers), and a 50 us one is counted in
    /// scheduler ticks (4.6-8 ms on a 250 Hz kernel).
    #[test]
    fn a_wait_on_an_event_ends_at_its_timeout_and_takes_the_notifications() {
        let instance = format!("wait_notified_{}", std::process::id());
        let node = create_node(&instance, "wait_notified_test").expect("node");
        let service = open_event(&node, &instance, Stream::ActuatorReady, None).expect("event service");
        let listener = listener(&service, &instance, Stream::ActuatorReady).expect("listener");
        let notifier = notifier(&service, &instance, Stream::ActuatorReady).expect("notifier");
        // No notification: each wait ends by its timeout, a zero one at once.
        for timeout in [Duration::ZERO, Duration::from_nanos(1), Duration::from_nanos(999)] {
            assert!(!wait_notified(&listener, timeout).expect("waits"), "{timeout:?}");
        }
        // 50 us timeouts: the median wait stays far below one scheduler tick of 4 ms (a
        // median, so that a preemption of this test's thread cannot decide it).
        let mut waited: Vec<Duration> = (0..21)
            .map(|_| {
                let t = Instant::now();
                assert!(!wait_notified(&listener, Duration::from_micros(50)).expect("waits"));
                t.elapsed()
            })
            .collect();
        waited.sort();
        assert!(waited[10] < Duration::from_millis(2), "median wait {:?}", waited[10]);
        // A notification ends the wait and is taken: the next wait times out again.
        notifier.notify().expect("notify");
        assert!(wait_notified(&listener, Duration::from_secs(5)).expect("waits"));
        assert!(!wait_notified(&listener, Duration::ZERO).expect("waits"));
    }

    /// A bridge's subscriber is not the recorder: only a subscriber of a live node of the role
    /// asked for counts, and it stops counting when that subscriber goes.
    #[test]
    fn only_a_subscriber_of_the_role_counts_as_the_role_subscribing() {
        use crate::GroundTruth;
        let instance = format!("role_subscribes_{}", std::process::id());
        let config = iceoryx_config(&instance).expect("config");
        let bridge = create_node(&instance, "bridge").expect("bridge node");
        let service = open_stream::<GroundTruth>(&bridge, &instance, Stream::GroundTruth).expect("service");
        let _bridge_sub = subscriber(&service, &instance, Stream::GroundTruth, 16).expect("bridge's subscriber");
        assert_eq!(service.dynamic_config().number_of_subscribers(), 1);
        assert!(!role_subscribes(&config, &service, NODE_MONITOR).expect("listed"));
        let monitor = create_node(&instance, NODE_MONITOR).expect("monitor node");
        assert!(
            !role_subscribes(&config, &service, NODE_MONITOR).expect("listed"),
            "a monitor node without a subscriber"
        );
        let own = open_stream::<GroundTruth>(&monitor, &instance, Stream::GroundTruth).expect("service");
        let sub = subscriber(&own, &instance, Stream::GroundTruth, 16).expect("monitor's subscriber");
        assert!(role_subscribes(&config, &service, NODE_MONITOR).expect("listed"));
        drop(sub);
        assert!(!role_subscribes(&config, &service, NODE_MONITOR).expect("listed"));
    }
}
