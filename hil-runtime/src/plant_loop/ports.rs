//! The plant's ports on the wire: the sensor, ground-truth, timing and event publishers,
//! the actuator subscriber, and the two event services. Publishing never allocates; a failed
//! loan or send is counted, never fatal.

use super::config::PlantProcessConfig;
use crate::WaitStrategy;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::{Notifier, NotifierNotifyError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use plant_rt::SensorReading;
use plant_rt::rig::TrueState;
use wire_contract::ports::{self, Ipc, PortError};
use wire_contract::{
    ActuatorSample, CONTRACT_VERSION, Event, GroundTruth, PlantInfo, PlantOutputs, SensorSample, StepTiming, Stream,
};

/// A loaned, not yet written sensor sample.
type SensorSlot = iceoryx2::sample_mut_uninit::SampleMutUninit<Ipc, std::mem::MaybeUninit<SensorSample>, ()>;

pub(super) struct Ports {
    pub sensor: Publisher<Ipc, SensorSample, ()>,
    /// The next sensor sample, loaned after the previous step's answer: off the tick's path.
    pub next_sensor: Option<SensorSlot>,
    pub truth: Publisher<Ipc, GroundTruth, ()>,
    pub timing: Publisher<Ipc, StepTiming, ()>,
    pub events: Publisher<Ipc, Event, ()>,
    pub actuator: Subscriber<Ipc, ActuatorSample, ()>,
    pub sensor_ready: Notifier<Ipc>,
    pub actuator_ready: Option<Listener<Ipc>>,
    /// `plant_info` and `plant_outputs`, for a plant with named outputs (an FMU).
    pub outputs: Option<OutputPorts>,
}

/// The publishers of a plant's named outputs.
pub(super) struct OutputPorts {
    pub info: Publisher<Ipc, PlantInfo, ()>,
    pub values: Publisher<Ipc, PlantOutputs, ()>,
}

impl Ports {
    /// Loans the next sensor sample ahead of its tick (a failed loan is retried at the tick).
    pub fn loan_next_sensor(&mut self) {
        if self.next_sensor.is_none() {
            self.next_sensor = self.sensor.loan_uninit().ok();
        }
    }

    /// Publishes sensor sample `r` stamped `published_ns` and notifies `sensor_ready`.
    /// Returns whether the publish failed, and whether iceoryx2 reported the event service's
    /// deadline missed.
    pub fn publish_sensor(&mut self, r: &SensorReading, flags: u32, published_ns: u64) -> (bool, bool) {
        let slot = match self.next_sensor.take() {
            Some(s) => Ok(s),
            None => self.sensor.loan_uninit(),
        };
        let sample = SensorSample {
            contract_version: CONTRACT_VERSION,
            flags,
            sequence: r.step,
            sim_time_s: r.time_s,
            published_monotonic_ns: published_ns,
            y_measured_m: r.y_m,
            state_measured: r.state_measured,
            reference_m: r.reference_m,
        };
        let failed = match slot {
            Ok(s) => s.write_payload(sample).send().is_err(),
            Err(_) => true,
        };
        let overrun = matches!(self.sensor_ready.notify(), Err(NotifierNotifyError::MissedDeadline));
        (failed, overrun)
    }

    /// Publishes the ground truth of a step; returns whether it failed.
    pub fn publish_truth(&mut self, t: &TrueState) -> bool {
        let truth = GroundTruth {
            contract_version: CONTRACT_VERSION,
            flags: 0,
            sequence: t.step,
            sim_time_s: t.time_s,
            state: t.state,
            spring_length_m: t.spring_length_m,
            u_held_n: t.u_held_n,
            u_applied_n: t.u_applied_n,
        };
        match self.truth.loan_uninit() {
            Ok(s) => s.write_payload(truth).send().is_err(),
            Err(_) => true,
        }
    }

    /// Publishes the plant's info (once, at start; kept for late subscribers); returns
    /// whether it failed. Nothing without named outputs.
    pub fn publish_plant_info(&mut self, info: &PlantInfo) -> bool {
        match &self.outputs {
            Some(o) => match o.info.loan_uninit() {
                Ok(s) => s.write_payload(*info).send().is_err(),
                Err(_) => true,
            },
            None => false,
        }
    }

    /// Hands the kept plant info to recorders that subscribed since; returns whether it failed.
    pub fn connect_plant_info(&mut self) -> bool {
        self.outputs
            .as_ref()
            .is_some_and(|o| o.info.update_connections().is_err())
    }

    /// Publishes the named outputs of step `step` beside its ground truth; returns whether it
    /// failed. Nothing without named outputs.
    pub fn publish_outputs(&mut self, step: u64, time_s: f64, values: &[f64]) -> bool {
        match &self.outputs {
            Some(o) => match o.values.loan_uninit() {
                Ok(s) => s.write_payload(PlantOutputs::new(step, time_s, values)).send().is_err(),
                Err(_) => true,
            },
            None => false,
        }
    }

    /// Publishes a step's timing; returns whether it failed.
    pub fn publish_timing(&mut self, t: &StepTiming) -> bool {
        match self.timing.loan_uninit() {
            Ok(s) => s.write_payload(*t).send().is_err(),
            Err(_) => true,
        }
    }

    /// Publishes an event; returns whether it failed.
    pub fn publish_event(&mut self, e: Event) -> bool {
        match self.events.loan_uninit() {
            Ok(s) => s.write_payload(e).send().is_err(),
            Err(_) => true,
        }
    }
}

/// The services the startup waits on: a controller publishing on `actuator`, a recorder
/// subscribed to `ground_truth`.
pub(super) struct Watched {
    pub actuator: ports::PubSub<ActuatorSample>,
    pub truth: ports::PubSub<GroundTruth>,
}

pub(super) fn open_ports(
    node: &iceoryx2::node::Node<Ipc>,
    instance: &str,
    cfg: &PlantProcessConfig,
    named_outputs: bool,
) -> Result<(Ports, Watched), PortError> {
    let period = cfg.run.controller_period_s;
    let ev_deadline = Some(cfg.realtime.event_service_deadline(period));
    let sensor = ports::open_stream::<SensorSample>(node, instance, Stream::Sensor)?;
    let actuator = ports::open_stream::<ActuatorSample>(node, instance, Stream::Actuator)?;
    let truth = ports::open_stream::<GroundTruth>(node, instance, Stream::GroundTruth)?;
    let timing = ports::open_stream::<StepTiming>(node, instance, Stream::Timing)?;
    let events = ports::open_stream::<Event>(node, instance, Stream::Events)?;
    let sensor_ready = ports::open_event(node, instance, Stream::SensorReady, ev_deadline)?;
    let actuator_ready = ports::open_event(node, instance, Stream::ActuatorReady, ev_deadline)?;
    let p = Ports {
        sensor: ports::publisher(&sensor, instance, Stream::Sensor)?,
        next_sensor: None,
        truth: ports::publisher(&truth, instance, Stream::GroundTruth)?,
        timing: ports::publisher(&timing, instance, Stream::Timing)?,
        events: ports::publisher(&events, instance, Stream::Events)?,
        actuator: ports::subscriber(&actuator, instance, Stream::Actuator, ports::LOOP_SUBSCRIBER_BUFFER)?,
        sensor_ready: ports::notifier(&sensor_ready, instance, Stream::SensorReady)?,
        actuator_ready: match cfg.realtime.wait {
            WaitStrategy::Event => Some(ports::listener(&actuator_ready, instance, Stream::ActuatorReady)?),
            WaitStrategy::BusyPoll => None,
        },
        outputs: if named_outputs {
            let info = ports::open_stream::<PlantInfo>(node, instance, Stream::PlantInfo)?;
            let values = ports::open_stream::<PlantOutputs>(node, instance, Stream::PlantOutputs)?;
            Some(OutputPorts {
                info: ports::publisher(&info, instance, Stream::PlantInfo)?,
                values: ports::publisher(&values, instance, Stream::PlantOutputs)?,
            })
        } else {
            None
        },
    };
    Ok((p, Watched { actuator, truth }))
}
