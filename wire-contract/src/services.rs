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
    /// [`crate::PlantInfo`], plant to anyone, kept for late subscribers (optional).
    PlantInfo,
    /// [`crate::PlantOutputs`], plant to monitor (optional: plants with named outputs).
    PlantOutputs,
    /// [`crate::BridgeTiming`], the plant's bridge to monitor, on the plant's host (optional:
    /// runs with a remote controller).
    BridgeTiming,
    /// Event service: the plant notifies after publishing a sensor sample.
    SensorReady,
    /// Event service: the controller notifies after publishing an actuator sample.
    ActuatorReady,
}

impl Stream {
    /// Every stream.
    pub const ALL: [Stream; 12] = [
        Stream::Sensor,
        Stream::Actuator,
        Stream::Telemetry,
        Stream::GroundTruth,
        Stream::Timing,
        Stream::Events,
        Stream::ControllerInfo,
        Stream::PlantInfo,
        Stream::PlantOutputs,
        Stream::BridgeTiming,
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
            Stream::PlantInfo => "plant_info",
            Stream::PlantOutputs => "plant_outputs",
            Stream::BridgeTiming => "bridge_timing",
            Stream::SensorReady => "sensor_ready",
            Stream::ActuatorReady => "actuator_ready",
        }
    }
}

/// Longest instance name, characters (bytes: the name is ASCII).
pub const MAX_INSTANCE_LEN: usize = 64;

/// An instance name was not usable: one line naming it, what is wrong and the rule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("instance name {0:?}: {problem}; expected 1 to {MAX_INSTANCE_LEN} characters of [A-Za-z0-9_-]", problem = name_problem(.0))]
pub struct InstanceNameError(pub String);

/// What is wrong with a refused name.
fn name_problem(instance: &str) -> String {
    if instance.is_empty() {
        "empty".to_string()
    } else if let Some(c) = instance
        .chars()
        .find(|&c| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    {
        format!("contains {c:?}")
    } else {
        format!("{} characters", instance.len())
    }
}

/// Checks an instance name: it becomes part of service names (and, hashed, of the
/// shared-memory prefix and root path: [`crate::instance::instance_key`]), so it is
/// restricted to `[A-Za-z0-9_-]{1,64}`. Every name that passes works in both wait modes.
pub fn validate_instance(instance: &str) -> Result<(), InstanceNameError> {
    let ok = !instance.is_empty()
        && instance.len() <= MAX_INSTANCE_LEN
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_name_is_named_with_its_problem_and_the_rule_in_one_line() {
        assert!(validate_instance(&"a".repeat(MAX_INSTANCE_LEN)).is_ok());
        let long = "a".repeat(MAX_INSTANCE_LEN + 1);
        let e = validate_instance(&long).expect_err("65 characters").to_string();
        assert_eq!(
            e,
            format!("instance name \"{long}\": 65 characters; expected 1 to 64 characters of [A-Za-z0-9_-]")
        );
        let e = validate_instance("bad/name").expect_err("slash").to_string();
        assert!(e.contains("contains '/'"), "{e}");
        assert!(
            validate_instance("")
                .expect_err("empty")
                .to_string()
                .contains(": empty;")
        );
        assert!(!e.contains('\n'));
    }
}
