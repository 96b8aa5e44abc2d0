#!/usr/bin/env python3
"""A controller that speaks Zenoh directly: no iceoryx2 and no bridge on its host.

It takes part in a run whose plant host runs the plant's end of the bridge (`[bridge]
remote_controller = true`, docs/cross-host.md) with `eclipse-zenoh` alone, by the framing of
docs/wire-contract.md, "Across hosts: the Zenoh bridge":

- it subscribes to `acchil/<instance>/sensor` (80-byte sensor samples, little-endian);
- it answers each one on `acchil/<instance>/actuator` (48-byte actuator samples);
- it declares the liveliness token `acchil/<instance>/alive/controller` while it runs, which
  is what makes the plant's bridge bring up the `controller` node the plant waits for (after
  the subscriber, so that sample 0 finds it);
- it ends on the sample flagged END_OF_RUN;
- with `--attachment turnaround` it attaches to each answer its turnaround (receipt of the
  sensor sample to the put of the answer, 40 bytes `ACT1`..., docs/wire-contract.md, "Timing
  of the bridge"), so that the plant's bridge can tell the network from this host; without
  it the plant's bridge counts this host's time in the network round trip.

The control law is a discrete PD on the measured position, u = -kp (y - r) - kd (y - y_prev) / T
(T from the samples' sim_time_s), enough to show the loop; a real controller puts its own
law in `step`.

    pip install eclipse-zenoh==1.10.2
    python3 zenoh_controller.py --instance rig1 --connect tcp/10.0.0.1:7447

Exit status: 0 end of run or SIGINT/SIGTERM, 1 error, 4 no sensor sample within --startup-timeout-s.
"""

import argparse
import json
import signal
import struct
import sys
import time

import zenoh

CONTRACT_VERSION = 1
SENSOR_FLAG_END_OF_RUN = 1
# docs/wire-contract.md: acc_hil_v1_SensorSample (80 bytes) and acc_hil_v1_ActuatorSample (48).
SENSOR = struct.Struct("<IIQdQd4dd")
ACTUATOR = struct.Struct("<IIQdQQQ")
# The attachment of an answer: its turnaround (docs/wire-contract.md, "Timing of the bridge").
TURNAROUND = struct.Struct("<4sIQQQQ")
assert SENSOR.size == 80 and ACTUATOR.size == 48


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC, the clock of every timestamp of the contract."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def session_config(connect, listen) -> zenoh.Config:
    """A peer that connects (or listens) only where told and scouts nothing."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("transport/link/tx/queue/batching/enabled", "false")
    return conf


class Pd:
    """u = -kp (y - r) - kd dy/dt, dy/dt from consecutive samples."""

    def __init__(self, kp: float, kd: float):
        self.kp, self.kd = kp, kd
        self.last = None  # (sim_time_s, y)

    def step(self, sim_time_s: float, y: float, r: float) -> float:
        rate = 0.0
        if self.last is not None and sim_time_s > self.last[0]:
            rate = (y - self.last[1]) / (sim_time_s - self.last[0])
        self.last = (sim_time_s, y)
        return -self.kp * (y - r) - self.kd * rate


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instance", required=True, help="instance name of the run (the plant host's)")
    ap.add_argument("--connect", action="append", default=[], help="Zenoh endpoint of the plant's bridge (repeatable)")
    ap.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    ap.add_argument("--kp", type=float, default=1.0, help="proportional gain, N/m")
    ap.add_argument("--kd", type=float, default=1.0, help="derivative gain, N s/m")
    ap.add_argument("--startup-timeout-s", type=float, default=20.0, help="how long to wait for sample 0, s")
    ap.add_argument(
        "--attachment",
        choices=["none", "turnaround", "malformed"],
        default="none",
        help="attach to each answer nothing, its turnaround (ACT1, 40 bytes), or 7 bytes that are no "
        "attachment the bridge knows (a test: the plant's bridge counts and ignores them)",
    )
    args = ap.parse_args()
    if not args.connect and not args.listen:
        print("zenoh_controller: error: expected --connect or --listen", file=sys.stderr)
        return 1

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))

    prefix = f"acchil/{args.instance}"
    law = Pd(args.kp, args.kd)
    answered = refused = 0
    with zenoh.open(session_config(args.connect, args.listen)) as session:
        sensor = session.declare_subscriber(f"{prefix}/sensor")
        actuator = session.declare_publisher(
            f"{prefix}/actuator", congestion_control=zenoh.CongestionControl.BLOCK, express=True
        )
        # Declared last: the plant starts once it sees it, and its samples must find us.
        token = session.liveliness().declare_token(f"{prefix}/alive/controller")
        started = time.monotonic()
        while not stop:
            sample = sensor.try_recv()
            if sample is None:
                if answered == 0 and time.monotonic() - started > args.startup_timeout_s:
                    print(f"zenoh_controller: no sensor sample on {prefix}/sensor within {args.startup_timeout_s} s", file=sys.stderr)
                    token.undeclare()
                    return 4
                time.sleep(20e-6)
                continue
            received_ns = monotonic_ns()
            data = sample.payload.to_bytes()
            if len(data) != SENSOR.size:
                refused += 1
                continue
            version, flags, seq, sim_time_s, published_ns, y, _x1, _x2, _v1, _v2, r = SENSOR.unpack(data)
            if version != CONTRACT_VERSION:
                refused += 1
                continue
            if flags & SENSOR_FLAG_END_OF_RUN:
                break
            u = law.step(sim_time_s, y, r)
            published = monotonic_ns()
            answer = ACTUATOR.pack(CONTRACT_VERSION, 0, seq, u, published_ns, received_ns, published)
            if args.attachment == "turnaround":
                # No bridge here: its cost and CPU time are 0.
                turnaround = TURNAROUND.pack(b"ACT1", 0, seq, published - received_ns, 0, 0)
                actuator.put(answer, attachment=turnaround)
            elif args.attachment == "malformed":
                actuator.put(answer, attachment=b"garbage")
            else:
                actuator.put(answer)
            answered += 1
        token.undeclare()
    print(f"zenoh_controller {args.instance}: answered {answered} samples, refused {refused}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
