"""The testbench's wire contract (docs/wire-contract.md, version 1) for Python peers.

Only the `iceoryx2` PyPI package (the 0.10 line of the Rust crate) and the standard library:
payload layouts as ctypes structures, service and node names, the per-instance iceoryx2
config, the quality of service every peer must state, and the `[realtime]` settings of a run
config. `check_layouts.py` checks these structures against the document's tables.
"""

import ctypes
import math
import re
import sys
import time
import tomllib

import iceoryx2 as iox2

CONTRACT_VERSION = 1

if sys.byteorder != "little":
    raise SystemExit("acc_wire: the wire contract is little-endian; this machine is not")

# --- payloads -------------------------------------------------------------------------------

U32, U64, I64, F64, U8 = ctypes.c_uint32, ctypes.c_uint64, ctypes.c_int64, ctypes.c_double, ctypes.c_uint8

MAX_RULES = 32
EVENT_TEXT_BYTES = 112
SENSOR_FLAG_END_OF_RUN = 1


class _Payload(ctypes.Structure):
    """A payload of the contract; `TYPE_NAME` is what iceoryx2 compares when ports connect."""

    TYPE_NAME = ""

    @classmethod
    def type_name(cls) -> str:
        """The iceoryx2 type name (read by `iceoryx2.get_type_name`)."""
        return cls.TYPE_NAME


class SensorSample(_Payload):
    """Plant to controller, once per period (80 bytes)."""

    TYPE_NAME = "acc_hil_v1_SensorSample"
    _fields_ = [
        ("contract_version", U32),
        ("flags", U32),
        ("sequence", U64),
        ("sim_time_s", F64),
        ("published_monotonic_ns", U64),
        ("y_measured_m", F64),
        ("state_measured", F64 * 4),
        ("reference_m", F64),
    ]


class ActuatorSample(_Payload):
    """Controller to plant, the answer to one sensor sample (48 bytes)."""

    TYPE_NAME = "acc_hil_v1_ActuatorSample"
    _fields_ = [
        ("contract_version", U32),
        ("flags", U32),
        ("answers_sequence", U64),
        ("u_command_n", F64),
        ("sensor_published_monotonic_ns", U64),
        ("received_monotonic_ns", U64),
        ("published_monotonic_ns", U64),
    ]


class ControllerTelemetry(_Payload):
    """Controller to recorder, once per answer (320 bytes)."""

    TYPE_NAME = "acc_hil_v1_ControllerTelemetry"
    _fields_ = [
        ("contract_version", U32),
        ("rule_count", U32),
        ("sequence", U64),
        ("estimate", F64 * 4),
        ("q_l", F64),
        ("execution_ns", U64),
        ("rule_firing", F64 * MAX_RULES),
    ]


class GroundTruth(_Payload):
    """Plant to recorder, with every sensor sample (80 bytes)."""

    TYPE_NAME = "acc_hil_v1_GroundTruth"
    _fields_ = [
        ("contract_version", U32),
        ("flags", U32),
        ("sequence", U64),
        ("sim_time_s", F64),
        ("state", F64 * 4),
        ("spring_length_m", F64),
        ("u_held_n", F64),
        ("u_applied_n", F64),
    ]


class StepTiming(_Payload):
    """Plant to recorder, once per settled step (56 bytes)."""

    TYPE_NAME = "acc_hil_v1_StepTiming"
    _fields_ = [
        ("contract_version", U32),
        ("answer", U32),
        ("sequence", U64),
        ("tick_monotonic_ns", U64),
        ("wakeup_error_ns", I64),
        ("round_trip_ns", U64),
        ("controller_execution_ns", U64),
        ("misses_total", U64),
    ]


class Event(_Payload):
    """Anyone to recorder, when something happens (144 bytes)."""

    TYPE_NAME = "acc_hil_v1_Event"
    _fields_ = [
        ("contract_version", U32),
        ("kind", U32),
        ("sequence", U64),
        ("monotonic_ns", U64),
        ("value", F64),
        ("text", U8 * EVENT_TEXT_BYTES),
    ]


NAME_BYTES = 96


class ControllerInfo(_Payload):
    """Controller to recorder, once at start: its name and rule names (3184 bytes)."""

    TYPE_NAME = "acc_hil_v1_ControllerInfo"
    _fields_ = [
        ("contract_version", U32),
        ("rule_count", U32),
        ("published_monotonic_ns", U64),
        ("controller_name", U8 * NAME_BYTES),
        ("rule_names", (U8 * NAME_BYTES) * MAX_RULES),
    ]


MAX_PLANT_OUTPUTS = 32


class PlantInfo(_Payload):
    """Plant to recorder, once at start: its name and the names of its outputs (3184 bytes)."""

    TYPE_NAME = "acc_hil_v1_PlantInfo"
    _fields_ = [
        ("contract_version", U32),
        ("output_count", U32),
        ("published_monotonic_ns", U64),
        ("plant_name", U8 * NAME_BYTES),
        ("output_names", (U8 * NAME_BYTES) * MAX_PLANT_OUTPUTS),
    ]


class PlantOutputs(_Payload):
    """Plant to recorder, with every ground-truth sample: the named outputs' values (280 bytes)."""

    TYPE_NAME = "acc_hil_v1_PlantOutputs"
    _fields_ = [
        ("contract_version", U32),
        ("output_count", U32),
        ("sequence", U64),
        ("sim_time_s", F64),
        ("values", F64 * MAX_PLANT_OUTPUTS),
    ]


class BridgeTiming(_Payload):
    """The plant's bridge to recorder, once per step answered over the bridge (104 bytes)."""

    TYPE_NAME = "acc_hil_v1_BridgeTiming"
    _fields_ = [
        ("contract_version", U32),
        ("flags", U32),
        ("sequence", U64),
        ("sensor_put_monotonic_ns", U64),
        ("actuator_received_monotonic_ns", U64),
        ("outbound_queueing_ns", U64),
        ("remote_turnaround_ns", U64),
        ("network_round_trip_ns", U64),
        ("one_way_latency_ns", U64),
        ("inbound_queueing_ns", U64),
        ("bridge_cost_ns", U64),
        ("remote_bridge_cost_ns", U64),
        ("bridge_cpu_ns", U64),
        ("remote_bridge_cpu_ns", U64),
    ]


# BridgeTiming.flags
BRIDGE_TIMING_FLAG_TURNAROUND_KNOWN = 1
BRIDGE_TIMING_FLAG_OUTBOUND_KNOWN = 2


def _padded(text: str, size: int) -> bytes:
    """`text` UTF-8 encoded and cut to `size` bytes on a character boundary."""
    return text.encode()[:size].decode(errors="ignore").encode()


def _fill_names(name_slot, slots, name: str, names) -> None:
    """`name` into `name_slot` and each of `names` into a slot of `slots`, NUL-padded."""
    raw = _padded(name, NAME_BYTES)
    ctypes.memmove(name_slot, raw, len(raw))
    for slot, item in zip(slots, names):
        raw = _padded(item, NAME_BYTES)
        ctypes.memmove(slot, raw, len(raw))


def controller_info(name: str, rule_names, monotonic_ns: int) -> ControllerInfo:
    """The ControllerInfo of a controller called `name` with these rules (at most 32 kept)."""
    rules = list(rule_names)[:MAX_RULES]
    info = ControllerInfo(CONTRACT_VERSION, len(rules), monotonic_ns)
    _fill_names(info.controller_name, info.rule_names, name, rules)
    return info


def plant_info(name: str, output_names, monotonic_ns: int) -> PlantInfo:
    """The PlantInfo of a plant called `name` with these outputs (at most 32 kept)."""
    outputs = list(output_names)[:MAX_PLANT_OUTPUTS]
    info = PlantInfo(CONTRACT_VERSION, len(outputs), monotonic_ns)
    _fill_names(info.plant_name, info.output_names, name, outputs)
    return info


PAYLOADS = [
    SensorSample,
    ActuatorSample,
    ControllerTelemetry,
    GroundTruth,
    StepTiming,
    Event,
    ControllerInfo,
    PlantInfo,
    PlantOutputs,
    BridgeTiming,
]

# StepTiming.answer codes; every code but ON_TIME is a miss.
ON_TIME, LATE, MISSING, WRONG_SEQUENCE, NOT_FINITE, OUT_OF_RANGE, BAD_VERSION = range(7)
# Event.kind codes.
DEADLINE_MISS, FAULT_INJECTED, PEER_DEAD, PEER_JOINED, SAFE_STOP = 1, 2, 3, 4, 5
SAMPLE_REFUSED, RUN_STARTED, RUN_ENDED, PEER_SILENT = 6, 7, 8, 9
FAULT_CLEARED, PROCESS_RESTARTED, PEER_REFUSED = 10, 11, 12


def event(kind: int, sequence: int, monotonic_ns: int, value: float, text: str) -> Event:
    """An Event with `text` UTF-8 encoded, truncated to 112 bytes on a character boundary."""
    raw = text.encode()[:EVENT_TEXT_BYTES].decode(errors="ignore").encode()
    e = Event(CONTRACT_VERSION, kind, sequence, monotonic_ns, value)
    ctypes.memmove(e.text, raw, len(raw))
    return e


# --- instance, nodes, services --------------------------------------------------------------

NODE_PLANT, NODE_CONTROLLER = "plant", "controller"
STREAMS = {  # stream -> payload type (None: an event service)
    "sensor": SensorSample,
    "actuator": ActuatorSample,
    "telemetry": ControllerTelemetry,
    "ground_truth": GroundTruth,
    "timing": StepTiming,
    "events": Event,
    "controller_info": ControllerInfo,
    "plant_info": PlantInfo,
    "plant_outputs": PlantOutputs,
    "bridge_timing": BridgeTiming,
    "sensor_ready": None,
    "actuator_ready": None,
}
# Quality of service of every publish-subscribe stream (identical for all peers).
QOS = {
    "max_publishers": 4,
    "max_subscribers": 4,
    "max_nodes": 8,
    "history_size": 0,
    "subscriber_max_buffer_size": 4096,
    "subscriber_max_borrowed_samples": 2,
    "enable_safe_overflow": True,
}
CONTROLLER_INFO_HISTORY = 1  # controller_info and plant_info keep their sample for late subscribers
LOOP_SUBSCRIBER_BUFFER = 16  # the controller on `sensor`, the plant on `actuator`
EVENT_MAX_NOTIFIERS = EVENT_MAX_LISTENERS = 4


def instance_key(instance: str) -> str:
    """The instance's key in file names: FNV-1a 64 of the name's bytes, 16 lowercase hex digits.

    Fixed-length, so that an event listener's socket path stays within 108 bytes for every
    name of up to 64 characters (docs/wire-contract.md, "Instance")."""
    h = 0xCBF29CE484222325
    for b in instance.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def shm_prefix(instance: str) -> str:
    """iceoryx2 `global.prefix` of an instance: `acchil_<key>.`."""
    return f"acchil_{instance_key(instance)}."


def root_path(instance: str) -> str:
    """iceoryx2 `global.root_path` of an instance: `/tmp/acc-hil/<key>/`."""
    return f"/tmp/acc-hil/{instance_key(instance)}/"


def check_instance(instance: str) -> None:
    """Refuses an instance name that is not 1 to 64 characters of [A-Za-z0-9_-]."""
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", instance):
        raise SystemExit(f"instance name {instance!r}: expected 1 to 64 characters of [A-Za-z0-9_-]")


def iceoryx_config(instance: str):
    """The built-in iceoryx2 defaults with the instance's prefix and root path."""
    check_instance(instance)
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(shm_prefix(instance))
    config.global_cfg.root_path = iox2.Path.new(root_path(instance))
    return config


def create_node(instance: str, name: str):
    """A node of the instance named `plant` or `controller`, iceoryx2's signal handling off."""
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(iceoryx_config(instance))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


def open_stream(node, instance: str, stream: str):
    """Opens or creates the publish-subscribe service `<instance>/<stream>` with the contract's QoS."""
    payload = STREAMS[stream]
    name = iox2.ServiceName.new(f"{instance}/{stream}")
    try:
        return (
            node.service_builder(name)
            .publish_subscribe(payload)
            .max_publishers(QOS["max_publishers"])
            .max_subscribers(QOS["max_subscribers"])
            .max_nodes(QOS["max_nodes"])
            .history_size(CONTROLLER_INFO_HISTORY if stream in ("controller_info", "plant_info") else QOS["history_size"])
            .subscriber_max_buffer_size(QOS["subscriber_max_buffer_size"])
            .subscriber_max_borrowed_samples(QOS["subscriber_max_borrowed_samples"])
            .enable_safe_overflow(QOS["enable_safe_overflow"])
            .open_or_create()
        )
    except iox2.PublishSubscribeOpenOrCreateError as e:
        raise SystemExit(
            f"opening service {instance}/{stream} as {payload.TYPE_NAME} "
            f"({ctypes.sizeof(payload)} bytes): {e!r} (another contract version or QoS?)"
        ) from None


def open_event(node, instance: str, stream: str, deadline_s):
    """Opens or creates the event service `<instance>/<stream>`; `deadline_s` None: no deadline."""
    builder = (
        node.service_builder(iox2.ServiceName.new(f"{instance}/{stream}"))
        .event()
        .max_notifiers(EVENT_MAX_NOTIFIERS)
        .max_listeners(EVENT_MAX_LISTENERS)
        .max_nodes(QOS["max_nodes"])
    )
    if deadline_s is not None:
        builder = builder.deadline(iox2.Duration.from_secs_f64(deadline_s))
    try:
        return builder.open_or_create()
    except iox2.EventOpenOrCreateError as e:
        raise SystemExit(
            f"opening event service {instance}/{stream}: {e!r} (does the other side run in the same mode?)"
        ) from None


def peer_status(config, name: str) -> str:
    """'alive', 'dead' or 'absent': iceoryx2's liveness of the nodes named `name`."""
    alive = dead = False
    for state in iox2.Node.list(iox2.ServiceType.Ipc, config):
        view = state._0
        details = view.details if isinstance(state, (iox2.NodeState.Alive, iox2.NodeState.Dead)) else None
        if details is None or details.name.as_str() != name:
            continue
        if isinstance(state, iox2.NodeState.Alive):
            alive = True
        else:
            dead = True
    return "alive" if alive else ("dead" if dead else "absent")


def receive_into(subscriber, out) -> bool:
    """Copies the next queued sample into the ctypes structure `out`; False if none was queued."""
    sample = subscriber.receive()
    if sample is None:
        return False
    ctypes.memmove(ctypes.addressof(out), sample.payload_ptr, ctypes.sizeof(out))
    sample.delete()  # release the shared-memory sample at once (2 may be borrowed)
    return True


monotonic_ns = time.monotonic_ns  # CLOCK_MONOTONIC on Linux, as every peer uses


def finite(*values: float) -> bool:
    """True if every value is finite."""
    return all(math.isfinite(v) for v in values)


# --- run config -----------------------------------------------------------------------------


class ConfigError(SystemExit):
    """A run config field is missing or out of range: one line naming file, field, expectation."""

    def __init__(self, path: str, field: str, expected: str):
        super().__init__(f"{path}: {field}: expected {expected}")


def load_config(path: str) -> dict:
    """The run config TOML as a dict."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SystemExit(f"{path}: {e}") from None


def number(cfg: dict, path: str, dotted: str, default=None, positive=True) -> float:
    """A number at `dotted` (e.g. 'run.duration_s'), checked finite (and > 0)."""
    node = cfg
    for key in dotted.split("."):
        node = node.get(key) if isinstance(node, dict) else None
        if node is None:
            break
    if node is None:
        if default is None:
            raise ConfigError(path, dotted, "a number")
        return default
    if isinstance(node, bool) or not isinstance(node, (int, float)) or not math.isfinite(node):
        raise ConfigError(path, dotted, f"a finite number, got {node!r}")
    if positive and node <= 0:
        raise ConfigError(path, dotted, f"a number > 0, got {node!r}")
    return float(node)


class Realtime:
    """The `[realtime]` settings a peer needs, with the contract's defaults."""

    def __init__(self, cfg: dict, path: str, mode=None, wait=None):
        rt = cfg.get("realtime", {})
        self.period_s = number(cfg, path, "run.controller_period_s", 0.001)
        self.mode = mode or rt.get("mode", "realtime")
        self.wait = wait or rt.get("wait", "busy_poll")
        if self.mode not in ("realtime", "lockstep"):
            raise ConfigError(path, "realtime.mode", f'"realtime" or "lockstep", got {self.mode!r}')
        if self.wait not in ("busy_poll", "event"):
            raise ConfigError(path, "realtime.wait", f'"busy_poll" or "event", got {self.wait!r}')
        self.deadline_s = number(cfg, path, "realtime.deadline_s", 0.5 * self.period_s)
        if self.deadline_s > self.period_s:
            raise ConfigError(path, "realtime.deadline_s", f"a number in (0, {self.period_s}] s")
        self.on_miss = rt.get("on_miss", "hold_last")
        if self.on_miss not in ("hold_last", "zero"):
            raise ConfigError(path, "realtime.on_miss", f'"hold_last" or "zero", got {self.on_miss!r}')
        stop = rt.get("stop_after_consecutive_misses")
        if stop is not None and (not isinstance(stop, int) or stop < 1):
            raise ConfigError(path, "realtime.stop_after_consecutive_misses", "a whole number >= 1")
        self.stop_after_consecutive_misses = stop
        self.command_limit_n = number(cfg, path, "realtime.command_limit_n", 1e4)
        # The contract's default (hil_runtime's RealtimeConfig::spin_margin_s): 150 us or a
        # share of the period, whichever is shorter; the share is 0.7 waiting on events, 0.5
        # busy-polling.
        share = 0.7 if self.wait == "event" else 0.5
        self.spin_margin_s = number(
            cfg, path, "realtime.spin_margin_s", min(150e-6, share * self.period_s), positive=False
        )
        if not 0.0 <= self.spin_margin_s < self.period_s:
            raise ConfigError(path, "realtime.spin_margin_s", f"a number in [0, {self.period_s}) s")
        self.startup_timeout_s = number(cfg, path, "realtime.startup_timeout_s", 10.0)
        self.lockstep_timeout_s = number(cfg, path, "realtime.lockstep_timeout_s", 5.0)
        self.liveness_check_interval_s = number(cfg, path, "realtime.liveness_check_interval_s", 0.1)

    def event_deadline_s(self):
        """The deadline property of sensor_ready/actuator_ready: period + deadline, in both modes
        (a peer opening them needs the period and the deadline, not the plant's mode)."""
        return self.period_s + self.deadline_s
