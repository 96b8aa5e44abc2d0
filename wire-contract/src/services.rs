//! Service names of an instance: `<instance>/<stream>`.

/// Streams of one testbench instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// [`crate::SensorSample`], plant to controller (publish-subscribe).
    Sensor,
    /// [`crate::ActuatorSample`], controller to plant (publish-subscribe).
    Actuator,
    /// [`crate::ControllerTelemetry`], controller to monitor.
    Telemetry,
    /// [`crate::GroundTruth`], plant to monitor.
    GroundTruth,
    /// [`crate::StepTiming`], plant to monitor.
    Timing,
    /// [`crate::Event`], anyone to monitor.
    Events,
    /// [`crate::ControllerInfo`], controller to anyone, kept for late subscribers.
    ControllerInfo,
    /// Event service: the plant notifies after publishing a sensor sample.
    SensorReady,
    /// Event service: the controller notifies after publishing an actuator sample.
    ActuatorReady,
}

impl Stream {
    /// Every stream.
    pub const ALL: [Stream; 9] = [
        Stream::Sensor,
        Stream::Actuator,
        Stream::Telemetry,
        Stream::GroundTruth,
        Stream::Timing,
        Stream::Events,
        Stream::ControllerInfo,
        Stream::SensorReady,
        Stream::ActuatorReady,
    ];

    /// The stream part of the service name.
    pub fn name(self) -> &'static str {
        match self {
            Stream::Sensor => "sensor",
            Stream::Actuator => "actuator",
            Stream::Telemetry => "telemetry",
            Stream::GroundTruth => "ground_truth",
            Stream::Timing => "timing",
            Stream::Events => "events",
            Stream::ControllerInfo => "controller_info",
            Stream::SensorReady => "sensor_ready",
            Stream::ActuatorReady => "actuator_ready",
        }
    }
}

/// An instance name was not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("instance name {0:?}: expected 1 to 64 characters of [A-Za-z0-9_-]")]
pub struct InstanceNameError(pub String);

/// Checks an instance name: it becomes part of service names and of the shared-memory
/// prefix, so it is restricted to `[A-Za-z0-9_-]{1,64}`.
pub fn validate_instance(instance: &str) -> Result<(), InstanceNameError> {
    let ok = !instance.is_empty()
        && instance.len() <= 64
        && instance
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(InstanceNameError(instance.to_string()))
    }
}

/// `<instance>/<stream>`.
pub fn service_name(instance: &str, stream: Stream) -> String {
    format!("{instance}/{}", stream.name())
}
