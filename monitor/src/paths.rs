//! Entity paths, series names and colours of a recording: the one place they are spelled.
//!
//! The in-process run (`testbench simulate --rrd`) and the monitor process write through the
//! same [`crate::Recorder`], so both use these paths.

/// Timeline of simulated time (a duration, seconds in the viewer).
pub const TIMELINE_SIM_TIME: &str = "sim_time";
/// Timeline of the step sequence number.
pub const TIMELINE_STEP: &str = "step";
/// Timeline of wall-clock time (a timestamp).
pub const TIMELINE_WALL_TIME: &str = "wall_time";

/// Static: the run config text (TOML).
pub const RUN_CONFIG: &str = "run/config";
/// Static: seed, git revision, contract version, source (text document plus named values).
pub const RUN_INFO: &str = "run/info";
/// Static: the files the run config names (`run/files/<n>`: the text, and `path` as named).
pub const RUN_FILES: &str = "run/files";
/// Text log: deadline misses, faults, peer deaths and every other [`wire_contract::Event`].
pub const EVENTS: &str = "events";
/// Text log: what the monitor itself has to say (start, falling behind, drops, end).
pub const MONITOR_LOG: &str = "monitor/log";

/// Prefix of the rule-activity entities: one entity per rule base (`controller/rules/spring_model`,
/// `controller/rules/behavior`), each with one row per step holding the firing strength of every
/// rule of that base in telemetry order, the rule names as its legend (see [`rule_groups`]).
pub const RULES_PREFIX: &str = "controller/rules";

/// Prefix of a plant's named outputs (an FMU's output variables, the `plant_outputs` stream):
/// one entity per output, `plant/outputs/<name>`, its name as the legend.
pub const PLANT_OUTPUTS_PREFIX: &str = "plant/outputs";

/// The fallback name of plant output `index` (0-based) before or without its `plant_info`:
/// `output_01`, `output_02`, ...
pub fn fallback_output_name(index: usize) -> String {
    format!("output_{:02}", index + 1)
}

/// The entity path of plant output `index` called `name` (made safe as one path part; a
/// name that is empty once cleaned gets the fallback).
pub fn plant_output_path(name: &str, index: usize) -> String {
    let part = safe_path_part(name);
    if part.is_empty() {
        format!("{PLANT_OUTPUTS_PREFIX}/{}", fallback_output_name(index))
    } else {
        format!("{PLANT_OUTPUTS_PREFIX}/{part}")
    }
}

/// One entity-path part from a name: trimmed, every character other than `[A-Za-z0-9_-]`
/// replaced by `_` (possibly empty).
fn safe_path_part(name: &str) -> String {
    name.trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// One scalar series: entity path, legend name and colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Series {
    /// Entity path.
    pub path: &'static str,
    /// Name in the legend, with unit.
    pub name: &'static str,
    /// Line colour, RGB.
    pub rgb: [u8; 3],
}

/// Several scalar series of one entity (one row holds all of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Group {
    /// Entity path.
    pub path: &'static str,
    /// Legend names, in value order.
    pub names: [&'static str; 4],
    /// Line colours, in value order.
    pub rgb: [[u8; 3]; 4],
}

const fn s(path: &'static str, name: &'static str, rgb: [u8; 3]) -> Series {
    Series { path, name, rgb }
}

const BLUE: [u8; 3] = [31, 119, 180];
const ORANGE: [u8; 3] = [255, 127, 14];
const GREEN: [u8; 3] = [44, 160, 44];
const RED: [u8; 3] = [214, 39, 40];
const PURPLE: [u8; 3] = [148, 103, 189];
const BROWN: [u8; 3] = [140, 86, 75];
const PINK: [u8; 3] = [227, 119, 194];
const GREY: [u8; 3] = [127, 127, 127];
const OLIVE: [u8; 3] = [188, 189, 34];
const CYAN: [u8; 3] = [23, 190, 207];

/// Sensor stream: measured y.
pub const Y_MEASURED: Series = s("plant/y_measured", "y measured [m]", GREY);
/// Sensor stream: reference for y.
pub const REFERENCE: Series = s("plant/reference", "reference r [m]", RED);
/// Sensor stream: the measured full state, one entity with four lines (`[x1, x2, x1_dot,
/// x2_dot]` plus noise), so the four share one set of time columns in the file.
pub const MEASURED_STATE: Group = Group {
    path: "plant/measured_state",
    names: [
        "x1 measured [m]",
        "x2 measured [m]",
        "x1_dot measured [m/s]",
        "x2_dot measured [m/s]",
    ],
    rgb: [BROWN, PINK, OLIVE, CYAN],
};
/// Ground truth: true y (`x2`).
pub const Y: Series = s("plant/y", "y = x2 true [m]", BLUE);
/// Ground truth: true spring length `L = x2 - x1`.
pub const SPRING_LENGTH: Series = s("plant/spring_length", "spring length L [m]", PURPLE);
/// Ground truth: the rest of the true state, `x1`, `x1_dot`, `x2_dot` (`x2` is [`Y`]: the
/// benchmark's output is `y = x2`, and a second copy would cost 4 % of the file).
pub const STATE: [Series; 3] = [
    s("plant/x1", "x1 [m]", BROWN),
    s("plant/x1_dot", "x1_dot [m/s]", OLIVE),
    s("plant/x2_dot", "x2_dot [m/s]", CYAN),
];
/// Ground truth: force acting on m1 (actuator output).
pub const U_APPLIED: Series = s("actuator/u_applied", "u applied [N]", ORANGE);
/// Ground truth: command the plant held over the previous period.
pub const U_HELD: Series = s("actuator/u_held", "u held by plant [N]", GREEN);
/// Actuator stream: the controller's command.
pub const U_CMD: Series = s("actuator/u_cmd", "u commanded [N]", BLUE);
/// Telemetry: qualitative spring state.
pub const Q_L: Series = s("controller/q_l", "Q_L", RED);
/// Telemetry: state estimate, in `[x1, x2, x1_dot, x2_dot]` order.
pub const ESTIMATE: [Series; 4] = [
    s("controller/estimate/x1", "x1 estimate [m]", BROWN),
    s("controller/estimate/x2", "x2 estimate [m]", PINK),
    s("controller/estimate/x1_dot", "x1_dot estimate [m/s]", OLIVE),
    s("controller/estimate/x2_dot", "x2_dot estimate [m/s]", CYAN),
];
/// Timing: sensor publish to actuator receipt.
pub const ROUND_TRIP_US: Series = s("timing/round_trip_us", "round trip [us]", BLUE);
/// Timing: plant wake-up minus tick.
pub const WAKEUP_ERROR_US: Series = s("timing/wakeup_error_us", "wake-up error [us]", ORANGE);
/// Timing: controller execution time.
pub const CONTROLLER_EXEC_US: Series = s("timing/controller_exec_us", "controller execution [us]", GREEN);
/// Timing: misses counted since the start of the run (one row per step, like every series).
pub const MISSES_TOTAL: Series = s("timing/misses_total", "misses since start", RED);

/// Prefix of the Zenoh bridge's timing (the `bridge_timing` stream; runs with a remote
/// controller only), one row per step answered over the bridge.
pub const BRIDGE_TIMING_PREFIX: &str = "timing/bridge";
/// Bridge: the one-way latency estimate (half the network round trip).
pub const BRIDGE_ONE_WAY_US: Series = s("timing/bridge/one_way_us", "bridge one-way estimate [us]", PURPLE);
/// Bridge: the network round trip (the plant's bridge's less the controller's bridge's turnaround).
pub const BRIDGE_NETWORK_RTT_US: Series = s("timing/bridge/network_round_trip_us", "network round trip [us]", BROWN);
/// Bridge: sensor published to the plant's bridge's put into Zenoh.
pub const BRIDGE_OUTBOUND_US: Series = s(
    "timing/bridge/outbound_queueing_us",
    "bridge outbound queueing [us]",
    PINK,
);
/// Bridge: the answer's arrival from Zenoh to its republication on the plant's host.
pub const BRIDGE_INBOUND_US: Series = s(
    "timing/bridge/inbound_queueing_us",
    "bridge inbound queueing [us]",
    GREY,
);
/// Bridge: the plant's bridge's own work per step.
pub const BRIDGE_COST_US: Series = s("timing/bridge/cost_us", "plant bridge cost [us]", OLIVE);
/// Bridge: the controller's bridge's turnaround (0 when unknown).
pub const BRIDGE_REMOTE_TURNAROUND_US: Series = s(
    "timing/bridge/remote_turnaround_us",
    "controller host turnaround [us]",
    CYAN,
);
/// Bridge: the controller's bridge's own work per step (0 when unknown).
pub const BRIDGE_REMOTE_COST_US: Series = s("timing/bridge/remote_cost_us", "controller bridge cost [us]", RED);
/// Bridge: the CPU time of the plant's bridge's thread in its work per step.
pub const BRIDGE_CPU_US: Series = s("timing/bridge/cpu_us", "plant bridge CPU [us]", GREEN);
/// Bridge: the same for the controller's bridge (0 when unknown).
pub const BRIDGE_REMOTE_CPU_US: Series = s("timing/bridge/remote_cpu_us", "controller bridge CPU [us]", ORANGE);
/// Every bridge series, in the order of `wire_contract::BRIDGE_MEASURES` (the recorder zips
/// its columns with `BridgeTiming::measures`).
pub const BRIDGE_SERIES: [Series; 9] = [
    BRIDGE_ONE_WAY_US,
    BRIDGE_NETWORK_RTT_US,
    BRIDGE_OUTBOUND_US,
    BRIDGE_INBOUND_US,
    BRIDGE_COST_US,
    BRIDGE_REMOTE_TURNAROUND_US,
    BRIDGE_REMOTE_COST_US,
    BRIDGE_CPU_US,
    BRIDGE_REMOTE_CPU_US,
];

/// Colours cycled over the rule series.
pub const RULE_COLORS: [[u8; 3]; 10] = [BLUE, ORANGE, GREEN, RED, PURPLE, BROWN, PINK, GREY, OLIVE, CYAN];

/// The fallback name of rule `index` (0-based): `rule_01`, `rule_02`, ...
pub fn fallback_rule_name(index: usize) -> String {
    format!("rule_{:02}", index + 1)
}

/// The entity name of a rule base: the controller names its rules `<base>/<rule>`
/// ([`controller_rt::Controller::rule_names`]: `spring/...` for the spring process model,
/// `behavior/...` for the behaviors). `spring` is spelled out as `spring_model`; other bases
/// are made safe as a path part; a name without a base is `ungrouped`.
pub fn rule_base_part(rule_name: &str) -> String {
    match rule_name.split_once('/') {
        Some(("spring", _)) => "spring_model".to_string(),
        Some((base, _)) if !base.trim().is_empty() => rule_path_part(base, 0),
        _ => "ungrouped".to_string(),
    }
}

/// Rule-base entity of the rules the config does not name (`rule_NN`).
pub const UNNAMED_RULES: &str = "unnamed";

/// The rules of one rule base: one entity, one value per rule in each row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuleGroup {
    /// Entity path, `controller/rules/<base>`.
    pub path: String,
    /// Legend names: the rule names as the controller gives them, in value order.
    pub names: Vec<String>,
    /// Telemetry index of each value of a row.
    pub rules: Vec<usize>,
}

/// The first `count` telemetry rules grouped by rule base, groups in order of their first
/// rule, rules in telemetry order within a group. A rule without a (non-empty) name is
/// `rule_NN` in the `unnamed` group.
pub fn rule_groups(names: &[String], count: usize) -> Vec<RuleGroup> {
    let mut groups: Vec<RuleGroup> = Vec::new();
    for r in 0..count {
        let (base, name) = match names.get(r).filter(|n| !n.trim().is_empty()) {
            Some(n) => (rule_base_part(n), n.clone()),
            None => (UNNAMED_RULES.to_string(), fallback_rule_name(r)),
        };
        let path = format!("{RULES_PREFIX}/{base}");
        match groups.iter_mut().find(|g| g.path == path) {
            Some(g) => {
                g.names.push(name);
                g.rules.push(r);
            }
            None => groups.push(RuleGroup {
                path,
                names: vec![name],
                rules: vec![r],
            }),
        }
    }
    groups
}

/// A rule name made safe as entity-path parts: `/` separates parts (`spring/r01_...`), other
/// characters than `[A-Za-z0-9_-]` become `_`, empty parts are dropped; an empty name becomes
/// the fallback.
pub fn rule_path_part(name: &str, index: usize) -> String {
    let cleaned: Vec<String> = name.split('/').map(safe_path_part).filter(|p| !p.is_empty()).collect();
    let cleaned = cleaned.join("/");
    if cleaned.is_empty() {
        fallback_rule_name(index)
    } else {
        cleaned
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_names_become_single_path_parts() {
        assert_eq!(rule_path_part("stable & neutral", 0), "stable___neutral");
        assert_eq!(rule_path_part("spring/r01_negative", 0), "spring/r01_negative");
        assert_eq!(rule_path_part("/a b//c/", 0), "a_b/c");
        assert_eq!(rule_path_part("  ", 4), "rule_05");
        assert_eq!(fallback_rule_name(11), "rule_12");
    }

    #[test]
    fn plant_outputs_are_one_entity_each_named_for_the_output() {
        assert_eq!(plant_output_path("omega", 0), "plant/outputs/omega");
        assert_eq!(
            plant_output_path("motor.speed [rad/s]", 1),
            "plant/outputs/motor_speed__rad_s_"
        );
        assert_eq!(plant_output_path("a/b", 2), "plant/outputs/a_b");
        assert_eq!(plant_output_path(" ", 3), "plant/outputs/output_04");
    }

    #[test]
    fn rules_group_by_their_base_in_telemetry_order() {
        let names: Vec<String> = ["spring/a", "spring/b", "behavior/c", "x", "", "behavior/d"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let g = rule_groups(&names, 8);
        let paths: Vec<&str> = g.iter().map(|g| g.path.as_str()).collect();
        assert_eq!(
            paths,
            [
                "controller/rules/spring_model",
                "controller/rules/behavior",
                "controller/rules/ungrouped",
                "controller/rules/unnamed"
            ]
        );
        assert_eq!(g[0].names, ["spring/a", "spring/b"]);
        assert_eq!(g[1].rules, [2, 5]);
        assert_eq!(g[2].names, ["x"]);
        assert_eq!(g[3].names, ["rule_05", "rule_07", "rule_08"]);
        assert_eq!(g[3].rules, [4, 6, 7]);
        assert!(rule_groups(&names, 0).is_empty());
    }
}
