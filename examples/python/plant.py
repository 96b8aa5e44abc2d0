#!/usr/bin/env python3
"""A plant adapter in Python that replaces plant-rt, by the wire contract alone.

It stands in for a real rig: it integrates the benchmark's two-mass-spring plant itself
(exact zero-order hold at `run.plant_step_s`, optional actuator lag and saturation), and runs
the contract's step protocol: at step n it settles the answer to n-1, holds that command over
one controller period, publishes sensor sample n with its ground truth, notifies
`sensor_ready`, and waits for the answer (lockstep: until it arrives; real time: until the
tick's deadline). Each settled step is published on `timing`; misses, the miss policy and
`stop_after_consecutive_misses` follow the contract.

    python3 plant.py --instance demo --config configs/scenario1_comp1.toml --mode lockstep --out runs/demo

It reads `[run]`, `[plant]`, `[scenario]`, `[noise]` and `[realtime]`. With `[noise]` enabled
it adds its own sample-and-hold Gaussian noise (numpy's generator seeded with `run.seed`: not
plant-rt's noise stream). `--out DIR` writes DIR/timeseries.csv (the columns of `testbench
simulate`) and DIR/plant_py.json (steps, misses, round-trip and controller timing).
Exit status: 0 the scenario ended (130 after SIGINT/SIGTERM), 1 error, 3 safe stop.
"""

import argparse
import json
import os
import signal
import sys
import time

import iceoryx2 as iox2
import numpy as np

import acc_wire as w
from zoh import zoh

SETTLE_NS = 50_000_000  # time between the peers' arrival and tick 0
SLEEP_MARGIN_NS = 300_000  # real time: sleep to this long before a tick, spin the rest
CSV_HEADER = (
    "step,time_s,reference_m,y_measured_m,x1_m,x2_m,x1_dot_m_per_s,x2_dot_m_per_s,"
    "spring_length_m,u_command_n,u_applied_n"
)


class Rig:
    """The plant, its sensors and the scenario: the state at t_n, and one period's advance."""

    def __init__(self, cfg: dict, path: str):
        num = lambda dotted, default=None, positive=True: w.number(cfg, path, dotted, default, positive)
        self.h_s = num("run.plant_step_s", 0.001)
        self.period_s = num("run.controller_period_s", 0.001)
        ratio = self.period_s / self.h_s
        self.steps_per_period = round(ratio)
        if self.steps_per_period < 1 or abs(ratio - self.steps_per_period) > 1e-9 * ratio:
            raise w.ConfigError(path, "run.controller_period_s", f"a whole multiple of run.plant_step_s = {self.h_s} s")
        self.total = round(num("run.duration_s") / self.period_s)
        m1, m2, k = num("plant.m1_kg"), num("plant.m2_kg"), num("plant.k_n_per_m")
        act = cfg.get("plant", {}).get("actuator", {})
        lag = num("plant.actuator.lag_bandwidth_rad_s") if "lag_bandwidth_rad_s" in act else None
        self.saturation_n = num("plant.actuator.saturation_n") if "saturation_n" in act else None
        self.lagged = lag is not None
        # x' = A x + B u, x = [x1, x2, x1_dot, x2_dot] (+ the lag's force on m1).
        a = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, 0, 0], [k / m2, -k / m2, 0, 0]], dtype=float)
        b = np.array([[0], [0], [1 / m1], [0]], dtype=float)
        if self.lagged:
            a = np.block([[a, np.array([[0], [0], [1 / m1], [0]])], [np.zeros((1, 4)), np.array([[-lag]])]])
            b = np.array([[0], [0], [0], [0], [lag]], dtype=float)
        ad, bd = zoh(a, b, self.h_s)
        self.ad, self.bd = ad.tolist(), bd[:, 0].tolist()
        self.x = [0.0] * len(self.bd)
        sc = cfg.get("scenario", {})
        kind = sc.get("kind")
        if kind == "impulse_on_m2":
            self.x[3] += num("scenario.impulse_n_s", 1.0, positive=False) / m2
            self.reference_m = 0.0
        elif kind == "reference_step":
            self.reference_m = num("scenario.reference_m", 1.0, positive=False)
        else:
            raise w.ConfigError(path, "scenario.kind", '"impulse_on_m2" or "reference_step"')
        noise = cfg.get("noise", {})
        self.noise_std = num("noise.std", 0.02, positive=False) if noise.get("enabled", False) else 0.0
        self.noise_hold = max(1, round(num("noise.period_s", 0.01) / self.h_s))
        self.rng = np.random.default_rng(int(cfg.get("run", {}).get("seed", 0)))
        self.noise = self.rng.normal(0.0, self.noise_std, 4).tolist() if self.noise_std else [0.0] * 4
        self.into_hold = 0
        self.limit = num("metrics.divergence_limit", 1e3)
        self.n = 0
        self.u_held_n = 0.0
        self.diverged = False

    def applied_force_n(self) -> float:
        """Force on m1 now: the lag's output, or the saturated command being held."""
        return self.x[4] if self.lagged else self.u_held_n

    def sensor(self, sample: w.SensorSample) -> None:
        """Fills sensor sample n: the state at t_n plus noise."""
        x, e = self.x, self.noise
        sample.sequence = self.n
        sample.sim_time_s = self.n * self.period_s
        sample.y_measured_m = x[1] + e[1]
        sample.state_measured[:] = [x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3]]
        sample.reference_m = self.reference_m

    def truth(self, t: w.GroundTruth) -> None:
        """Fills the ground truth at t_n."""
        t.sequence = self.n
        t.sim_time_s = self.n * self.period_s
        t.state[:] = self.x[:4]
        t.spring_length_m = self.x[1] - self.x[0]
        t.u_held_n = self.u_held_n
        t.u_applied_n = self.applied_force_n()

    def advance(self, command_n: float) -> None:
        """Holds `command_n` (after saturation) over one controller period."""
        u = command_n if self.saturation_n is None else min(max(command_n, -self.saturation_n), self.saturation_n)
        self.u_held_n = u
        for _ in range(self.steps_per_period):
            x = self.x
            self.x = [sum(a * xi for a, xi in zip(row, x)) + bi * u for row, bi in zip(self.ad, self.bd)]
            self.into_hold += 1
            if self.into_hold == self.noise_hold:
                self.into_hold = 0
                if self.noise_std:
                    self.noise = self.rng.normal(0.0, self.noise_std, 4).tolist()
            if any(not abs(v) <= self.limit for v in self.x):
                self.diverged = True
                break
        self.n += 1

    def finished(self) -> bool:
        return self.diverged or self.n >= self.total


def summary(values_ns: list) -> dict:
    """min, mean, p50, p99, p99.9, max of a list of nanoseconds."""
    if not values_ns:
        return {"count": 0}
    a = np.asarray(values_ns, dtype=float)
    q = np.percentile(a, [50, 99, 99.9])
    return {
        "count": len(values_ns),
        "min_ns": int(a.min()),
        "mean_ns": float(a.mean()),
        "p50_ns": int(q[0]),
        "p99_ns": int(q[1]),
        "p999_ns": int(q[2]),
        "max_ns": int(a.max()),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--instance", required=True)
    p.add_argument("--config", required=True)
    p.add_argument("--mode", choices=["realtime", "lockstep"])
    p.add_argument("--wait", choices=["busy-poll", "event"])
    p.add_argument("--out", help="write DIR/timeseries.csv and DIR/plant_py.json")
    p.add_argument("--await-recorder", action="store_true", help="start once ground_truth has a subscriber")
    args = p.parse_args()
    cfg = w.load_config(args.config)
    rt = w.Realtime(cfg, args.config, args.mode, args.wait and args.wait.replace("-", "_"))
    rig = Rig(cfg, args.config)

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))

    inst = args.instance
    node = w.create_node(inst, w.NODE_PLANT)
    config = w.iceoryx_config(inst)
    ev_deadline = rt.event_deadline_s()
    sensor = w.open_stream(node, inst, "sensor").publisher_builder().create()
    actuator_service = w.open_stream(node, inst, "actuator")
    truth_service = w.open_stream(node, inst, "ground_truth")
    truth_pub = truth_service.publisher_builder().create()
    timing = w.open_stream(node, inst, "timing").publisher_builder().create()
    events = w.open_stream(node, inst, "events").publisher_builder().create()
    sensor_ready = w.open_event(node, inst, "sensor_ready", ev_deadline).notifier_builder().create()
    actuator_ready = w.open_event(node, inst, "actuator_ready", ev_deadline)
    listener = actuator_ready.listener_builder().create() if rt.wait == "event" else None
    actuator = actuator_service.subscriber_builder().buffer_size(w.LOOP_SUBSCRIBER_BUFFER).create()

    # Start: a controller (an actuator publisher) and, if asked, a recorder.
    startup_deadline = w.monotonic_ns() + int(rt.startup_timeout_s * 1e9)
    print(f"plant.py {inst}: waiting for a controller publishing on {inst}/actuator", flush=True)
    while not (
        actuator_service.dynamic_config.number_of_publishers >= 1
        and (not args.await_recorder or truth_service.dynamic_config.number_of_subscribers >= 1)
    ):
        if stop:
            return 130
        if w.monotonic_ns() > startup_deadline:
            print(f"plant.py: no peer within realtime.startup_timeout_s = {rt.startup_timeout_s} s", file=sys.stderr)
            return 1
        time.sleep(0.001)
    reply = w.ActuatorSample()
    while w.receive_into(actuator, reply):  # connect to the controller's publisher now
        pass

    def emit(kind: int, step: int, at_ns: int, value: float, text: str) -> None:
        events.send_copy(w.event(kind, step, at_ns, value, text))
        records.append({"kind": kind, "step": step, "monotonic_ns": at_ns, "value": value, "text": text})

    def check(a: w.ActuatorSample, n: int):
        """The answer code of an actuator sample for step n (None: stale, an earlier step)."""
        if a.contract_version != w.CONTRACT_VERSION:
            return w.BAD_VERSION
        if a.answers_sequence < n:
            return None
        if a.answers_sequence > n:
            return w.WRONG_SEQUENCE
        if not w.finite(a.u_command_n):
            return w.NOT_FINITE
        return w.OUT_OF_RANGE if abs(a.u_command_n) > rt.command_limit_n else w.ON_TIME

    def await_answer(n: int, published_ns: int, until_ns: int):
        """(code, u, round_trip_ns, execution_ns) of the answer to step n, waiting until until_ns."""
        nonlocal refused, stale
        last_bad = w.MISSING
        while True:
            while w.receive_into(actuator, reply):
                now = w.monotonic_ns()
                code = check(reply, n)
                if code is None:
                    stale += 1
                elif code in (w.BAD_VERSION, w.WRONG_SEQUENCE):
                    refused += 1
                    last_bad = code
                    emit(w.SAMPLE_REFUSED, n, now, float(code), "actuator sample refused")
                else:
                    execution = max(0, reply.published_monotonic_ns - reply.received_monotonic_ns)
                    return code, reply.u_command_n, now - published_ns, execution
            now = w.monotonic_ns()
            if now >= until_ns or stop:
                return last_bad, 0.0, 0, 0
            if listener is not None and until_ns - now >= 1000:
                # Never under 1 us: iceoryx2 truncates the timeout to whole microseconds, and
                # a zero one never times out. It is also counted in scheduler ticks, so the
                # wait may end a few ms late (docs/wire-contract.md, "Waiting on an event").
                listener.timed_wait(iox2.Duration.from_nanos(until_ns - now))

    s = w.SensorSample(w.CONTRACT_VERSION, 0)
    t = w.GroundTruth(w.CONTRACT_VERSION, 0)
    st = w.StepTiming(w.CONTRACT_VERSION)
    records, rows, round_trips, executions = [], [], [], []
    misses = dict(total=0, late=0, missing=0, wrong_sequence=0, not_finite=0, out_of_range=0, bad_version=0)
    miss_names = {1: "late", 2: "missing", 3: "wrong_sequence", 4: "not_finite", 5: "out_of_range", 6: "bad_version"}
    refused = stale = consecutive = max_consecutive = 0
    peer = "unknown"
    next_liveness_ns = 0
    realtime = rt.mode == "realtime"
    period_ns, deadline_ns = int(rt.period_s * 1e9), int(rt.deadline_s * 1e9)
    t0 = w.monotonic_ns() + max(2 * period_ns, SETTLE_NS)
    emit(w.RUN_STARTED, 0, t0, 0.0, "plant.py started the run")
    if not realtime:
        time.sleep((t0 - w.monotonic_ns()) * 1e-9)

    ended, last_cmd, n = "completed", 0.0, 0
    pending = (w.MISSING, 0.0, 0, 0)
    prev_tick = prev_published = t0
    prev_wake_err = 0
    prev_row = None
    while True:
        if realtime:  # tick n at t0 + n T: sleep to just before it, spin the rest
            tick = t0 + n * period_ns
            if tick - SLEEP_MARGIN_NS > w.monotonic_ns():
                time.sleep((tick - SLEEP_MARGIN_NS - w.monotonic_ns()) * 1e-9)
            while w.monotonic_ns() < tick:
                pass
            wake_err = w.monotonic_ns() - tick
        else:
            tick, wake_err = w.monotonic_ns(), 0
        if n > 0:  # settle step n-1
            step = n - 1
            code, u, rtt, execution = pending
            if realtime and code != w.ON_TIME:  # an answer after the deadline, before this tick
                while w.receive_into(actuator, reply):
                    late = check(reply, step)
                    if late is None:
                        stale += 1
                    elif late in (w.ON_TIME, w.NOT_FINITE, w.OUT_OF_RANGE) and code in (w.MISSING, w.WRONG_SEQUENCE):
                        code, rtt = w.LATE, w.monotonic_ns() - prev_published
                        execution = max(0, reply.published_monotonic_ns - reply.received_monotonic_ns)
            if rtt > 0:
                round_trips.append(rtt)
                executions.append(execution)
            if code == w.ON_TIME:
                consecutive = 0
                applied = u
            else:
                misses["total"] += 1
                misses[miss_names[code]] += 1
                consecutive += 1
                max_consecutive = max(max_consecutive, consecutive)
                emit(w.DEADLINE_MISS, step, prev_tick + deadline_ns if realtime else tick, float(code), "miss")
                applied = last_cmd if rt.on_miss == "hold_last" else 0.0
            prev_row[9] = applied
            rows.append(prev_row)
            st.answer, st.sequence, st.tick_monotonic_ns = code, step, prev_tick
            st.wakeup_error_ns, st.round_trip_ns, st.controller_execution_ns = prev_wake_err, rtt, execution
            st.misses_total = misses["total"]
            timing.send_copy(st)
            if rt.stop_after_consecutive_misses and consecutive >= rt.stop_after_consecutive_misses:
                ended = "safe_stop"
                emit(w.SAFE_STOP, step, w.monotonic_ns(), float(consecutive), "safe stop: zero force")
                break
            last_cmd = applied
            rig.advance(applied)
            if rig.finished():
                ended = "diverged" if rig.diverged else "completed"
                break
        if stop:
            ended = "interrupted"
            break
        # Publish sensor sample n and its ground truth, then wait for the answer.
        rig.sensor(s)
        rig.truth(t)
        prev_row = [n, s.sim_time_s, s.reference_m, s.y_measured_m, *t.state, t.spring_length_m, 0.0, t.u_applied_n]
        s.flags = 0
        s.published_monotonic_ns = published = w.monotonic_ns()
        sensor.send_copy(s)
        truth_pub.send_copy(t)
        try:
            sensor_ready.notify()
        except iox2.NotifierNotifyError:
            pass  # MissedDeadline: the notification went out, later than the service's deadline
        pending = await_answer(n, published, tick + deadline_ns if realtime else published + int(rt.lockstep_timeout_s * 1e9))
        now = w.monotonic_ns()
        if pending[0] == w.ON_TIME:
            next_liveness_ns = 0
            if peer != "connected":
                emit(w.PEER_JOINED, n, now, 0.0, "controller answering" if peer == "unknown" else "controller rejoined")
                peer = "connected"
        elif now >= next_liveness_ns:  # a miss: is the controller still there?
            next_liveness_ns = now + int(rt.liveness_check_interval_s * 1e9)
            status = w.peer_status(config, w.NODE_CONTROLLER)
            if status == "dead" or (status == "absent" and peer not in ("unknown", "dead")):
                emit(w.PEER_DEAD, n, now, 0.0, "controller process died or is gone")
                peer = "dead"
            elif status == "alive" and peer == "connected":
                emit(w.PEER_SILENT, n, now, 0.0, "controller alive but not answering")
                peer = "silent"
        prev_tick, prev_wake_err, prev_published = tick, wake_err, published
        n += 1

    # The last sample: no answer expected; the controller ends on it.
    rig.sensor(s)
    rig.truth(t)
    s.sequence = t.sequence = n
    s.flags = w.SENSOR_FLAG_END_OF_RUN
    s.published_monotonic_ns = w.monotonic_ns()
    sensor.send_copy(s)
    truth_pub.send_copy(t)
    emit(w.RUN_ENDED, n, w.monotonic_ns(), 0.0, "plant.py ended the run")
    # Release the ports and the node at once: a launcher removes the instance's shared memory
    # soon after the controller ended on the last sample.
    for port in (sensor, truth_pub, timing, events, sensor_ready, listener, actuator):
        if port is not None:
            port.delete()
    del sensor, truth_pub, timing, sensor_ready, actuator_service, truth_service, actuator_ready, node
    misses["max_consecutive"] = max_consecutive
    report = {
        "instance": inst,
        "mode": rt.mode,
        "wait": rt.wait,
        "ended": ended,
        "steps": len(rows),
        "total_steps": rig.total,
        "misses": misses,
        "refused_samples": refused,
        "stale_answers": stale,
        "timing": {
            "clock_source": "CLOCK_MONOTONIC",
            "round_trip": summary(round_trips),
            "controller_execution": summary(executions),
        },
        "events": records[:4096],
    }
    print(
        f"plant.py {inst}: {ended} after {len(rows)} of {rig.total} steps ({rt.mode}, {rt.wait}), "
        f"{misses['total']} misses, round trip p50 {report['timing']['round_trip'].get('p50_ns', 0) / 1e3:.1f} us",
        flush=True,
    )
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "timeseries.csv"), "w") as f:
            f.write(CSV_HEADER + "\n")
            for r in rows:
                f.write(",".join([str(r[0])] + [repr(float(v)) for v in r[1:]]) + "\n")
        with open(os.path.join(args.out, "plant_py.json"), "w") as f:
            json.dump(report, f, indent=2)
            f.write("\n")
    return {"completed": 0, "diverged": 0, "safe_stop": 3, "interrupted": 130}[ended]


if __name__ == "__main__":
    try:
        sys.exit(main())
    except iox2.NodeCreationFailure as e:
        sys.exit(f"plant.py: creating the node: {e!r}")
    except (iox2.LoanError, iox2.SendError, iox2.ReceiveError) as e:
        sys.exit(f"plant.py: {type(e).__name__}: {e!r}")
