#!/usr/bin/env python3
"""A controller in Python that replaces controller-rt, by the wire contract alone.

It runs a linear compensator u = sign * T(s) (y - r) (Ly's 2nd-order compensator unless the
config says otherwise), realized in controllable canonical form and discretized exactly
(zero-order hold) at the controller period, as controller-rt does. It answers every sensor
sample of `<instance>/sensor` on `<instance>/actuator`, notifies `actuator_ready`, publishes
telemetry, and ends on the plant's end-of-run sample.

    python3 controller.py --instance demo --config configs/scenario1_ly.toml --mode lockstep

It reads `[run].controller_period_s`, `[controller]` (kind "transfer_function" with
numerator/denominator coefficients, sign, discretization "zoh"; absent: Ly's compensator) and
`[realtime]`. `--mode` must be the plant's mode (the event services' deadline depends on it).
Exit status: 0 end of run or SIGINT/SIGTERM, 1 error, 3 the plant died or vanished, 4 no plant.
"""

import argparse
import ctypes
import math
import signal
import sys
import time

import iceoryx2 as iox2

import acc_wire as w
from zoh import realize, zoh

LY_NUMERATOR = [5.3697, -1.3702, -0.17375]  # paper eq. (5), u = +T(s) (y - r)
LY_DENOMINATOR = [1.0, 3.6767, 4.8840]
SLEEP_MARGIN_NS = 300_000  # Python's time.sleep oversleeps by tens of microseconds
LATE_POLL_S = 20e-6  # poll interval once a real-time sample is overdue


def compensator(cfg: dict, path: str, period_s: float):
    """(Ad, Bd, C, D) as Python floats for the step: sign * T(s) discretized by ZOH."""
    c = cfg.get("controller")
    if c is None:
        num, den, sign = LY_NUMERATOR, LY_DENOMINATOR, 1.0
    else:
        if c.get("kind") != "transfer_function":
            raise w.ConfigError(path, "controller.kind", '"transfer_function" (this example runs nothing else)')
        if c.get("discretization", "zoh") != "zoh":
            raise w.ConfigError(path, "controller.discretization", '"zoh"')
        tf = c.get("transfer_function", {})
        num, den = tf.get("numerator"), tf.get("denominator")
        if not (isinstance(num, list) and isinstance(den, list)):
            raise w.ConfigError(path, "controller.transfer_function", "numerator and denominator coefficient lists")
        sign = {"plus": 1.0, "minus": -1.0}.get(c.get("sign"))
        if sign is None:
            raise w.ConfigError(path, "controller.sign", '"plus" or "minus"')
    try:
        a, b, cm, d = realize(num, den)
    except ValueError as e:
        raise w.ConfigError(path, "controller.transfer_function", str(e)) from None
    ad, bd = zoh(a, b, period_s)
    cm, d = sign * cm, sign * d
    return ad.tolist(), bd[:, 0].tolist(), cm[0].tolist(), float(d[0, 0])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--instance", required=True)
    p.add_argument("--config", required=True)
    p.add_argument("--mode", choices=["realtime", "lockstep"])
    p.add_argument("--wait", choices=["busy-poll", "event"])
    args = p.parse_args()
    cfg = w.load_config(args.config)
    rt = w.Realtime(cfg, args.config, args.mode, args.wait and args.wait.replace("-", "_"))
    ad, bd, cm, dm = compensator(cfg, args.config, rt.period_s)
    order = len(bd)

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))

    inst = args.instance
    node = w.create_node(inst, w.NODE_CONTROLLER)
    config = w.iceoryx_config(inst)
    ev_deadline = rt.event_deadline_s()
    # The sensor subscriber first: the actuator publisher's appearance starts the plant.
    sensor = w.open_stream(node, inst, "sensor").subscriber_builder().buffer_size(w.LOOP_SUBSCRIBER_BUFFER).create()
    sensor_ready = w.open_event(node, inst, "sensor_ready", ev_deadline)
    listener = sensor_ready.listener_builder().create() if rt.wait == "event" else None
    telemetry = w.open_stream(node, inst, "telemetry").publisher_builder().create()
    actuator_ready = w.open_event(node, inst, "actuator_ready", ev_deadline).notifier_builder().create()
    actuator = w.open_stream(node, inst, "actuator").publisher_builder().create()

    silence_ns = int((ev_deadline if ev_deadline is not None else rt.liveness_check_interval_s) * 1e9)
    liveness_ns = int(rt.liveness_check_interval_s * 1e9)
    no_plant_after_ns = w.monotonic_ns() + int(2 * rt.startup_timeout_s * 1e9)
    wait_timeout = iox2.Duration.from_nanos(silence_ns)

    s = w.SensorSample()
    answer = w.ActuatorSample(w.CONTRACT_VERSION, 0)
    tele = w.ControllerTelemetry(w.CONTRACT_VERSION, 0)
    tele.estimate[:] = [math.nan] * 4
    tele.q_l = math.nan
    x = [0.0] * order
    last_seq = None
    last_rx_ns = w.monotonic_ns()
    next_liveness_ns = 0
    seen_plant = False
    answered = refused = skipped = resets = overruns = 0
    predictive_sleep = rt.mode == "realtime" and listener is None
    period_ns = int(rt.period_s * 1e9)
    margin_ns = max(int(rt.spin_margin_s * 1e9), SLEEP_MARGIN_NS)
    deadline_ns = int(rt.deadline_s * 1e9)
    spin_until_ns = math.inf
    ended = "interrupted"
    while not stop:
        # The newest valid sensor sample (older queued ones are skipped).
        got = False
        while w.receive_into(sensor, s):
            if s.contract_version != w.CONTRACT_VERSION or not w.finite(
                s.sim_time_s, s.y_measured_m, s.reference_m, *s.state_measured
            ):
                refused += 1
                continue
            skipped += got
            got = True
            newest = w.SensorSample.from_buffer_copy(s)
        now = w.monotonic_ns()
        if not got:
            if now - last_rx_ns > silence_ns and now >= next_liveness_ns:
                next_liveness_ns = now + liveness_ns
                status = w.peer_status(config, w.NODE_PLANT)
                if status == "dead":
                    ended = "plant_dead"
                    break
                if status == "absent" and (seen_plant or now > no_plant_after_ns):
                    ended = "plant_gone" if seen_plant else "no_plant"
                    break
                seen_plant = seen_plant or status == "alive"
            if listener is not None:
                listener.timed_wait(wait_timeout)
            elif predictive_sleep and now > spin_until_ns:
                time.sleep(LATE_POLL_S)  # the sample is overdue: poll gently, leave the CPU to the plant
            continue
        seen_plant = True
        last_rx_ns = now
        if newest.flags & w.SENSOR_FLAG_END_OF_RUN:
            ended = "end_of_run"
            break
        if last_seq is not None and newest.sequence <= last_seq:
            x = [0.0] * order  # the plant started a new run
            resets += 1
        last_seq = newest.sequence

        t_step = w.monotonic_ns()
        e = newest.y_measured_m - newest.reference_m
        u = sum(c * xi for c, xi in zip(cm, x)) + dm * e
        x = [sum(a * xi for a, xi in zip(row, x)) + bi * e for row, bi in zip(ad, bd)]
        t_done = w.monotonic_ns()

        answer.answers_sequence = newest.sequence
        answer.u_command_n = u
        answer.sensor_published_monotonic_ns = newest.published_monotonic_ns
        answer.received_monotonic_ns = now
        answer.published_monotonic_ns = w.monotonic_ns()
        actuator.send_copy(answer)
        try:
            actuator_ready.notify()
        except iox2.NotifierNotifyError:
            # MissedDeadline (the first one counts from creation; in lockstep none is one)
            overruns += answered > 0 and rt.mode == "realtime"
        answered += 1
        tele.sequence = newest.sequence
        tele.execution_ns = t_done - t_step
        telemetry.send_copy(tele)
        if predictive_sleep:  # real time: sleep until shortly before the next sample is due
            spin_until_ns = newest.published_monotonic_ns + period_ns + deadline_ns
            wake_ns = newest.published_monotonic_ns + period_ns - margin_ns
            if wake_ns > w.monotonic_ns():
                time.sleep((wake_ns - w.monotonic_ns()) * 1e-9)

    # Release the ports and the node at once: the launcher removes the instance's shared
    # memory soon after the plant's last sample.
    for port in (actuator, actuator_ready, telemetry, sensor, listener):
        if port is not None:
            port.delete()
    del actuator, actuator_ready, telemetry, sensor, listener, sensor_ready, node
    print(
        f"controller.py {inst}: {ended}, {answered} answered, {skipped} skipped, {refused} refused, {resets} resets, "
        f"{overruns} actuator_ready deadline overruns",
        flush=True,
    )
    return {"end_of_run": 0, "interrupted": 0, "plant_dead": 3, "plant_gone": 3, "no_plant": 4}[ended]


if __name__ == "__main__":
    try:
        sys.exit(main())
    except iox2.NodeCreationFailure as e:
        sys.exit(f"controller.py: creating the node: {e!r}")
    except (iox2.LoanError, iox2.SendError, iox2.ReceiveError, iox2.NotifierNotifyError) as e:
        sys.exit(f"controller.py: {type(e).__name__}: {e!r}")
    except ctypes.ArgumentError as e:
        sys.exit(f"controller.py: {e}")
