#!/usr/bin/env python3
"""The Monte Carlo sweep of one linear compensator in python-control, beside the project's.

Takes the samples the Rust `testbench montecarlo` drew (its montecarlo.csv: k, m1, m2 and
its outcome per sample) and evaluates the first N of them with python-control the way a
control engineer would script it:

  plant   the two-mass-spring (u on m1, y = x2), discretized by ZOH at the controller period;
  Comp1   the transfer function of the config (factor form, sign), discretized by ZOH;
  loop    control.feedback; stable iff every closed-loop pole has |z| < 1 (no simulation
          otherwise, as in the Rust run);
  run     initial-state response to the unit impulse on m2 (x2_dot(0) = 1/m2) over the
          metric duration at the controller period (control.forced_response, which calls
          scipy.signal.dlsim), u from the compensator's response to y;
  metrics t_y: last exit of |y| from 0.1, interpolated; peak |u|; t_y > 15 s, |u| > 1.

Checks that every outcome agrees with the Rust one (same stability verdict, t_y within 1 ms,
peak |u| within 1e-6, same specification verdicts), then prints the time per sample of both
and their ratio. Noise is off on both sides (python-control has no noise model here).

Run it through scripts/bench-sweep.sh, which makes the venv and the Rust side.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
import tomllib
from pathlib import Path

import control as ct
import numpy as np


def compensator(config: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """Numerator, denominator and feedback sign of a transfer-function config."""
    c = config["controller"]
    if c["kind"] != "transfer_function":
        raise SystemExit(f"{c['kind']}: only transfer-function compensators are scripted here")
    tf = c["transfer_function"]
    if "numerator" in tf:
        num, den = np.array(tf["numerator"], float), np.array(tf["denominator"], float)
    else:
        num = np.array([tf.get("gain", 1.0)])
        for f in tf["numerator_factors"]:
            num = np.polymul(num, f)
        den = np.array([1.0])
        for f in tf["denominator_factors"]:
            den = np.polymul(den, f)
    sign = 1.0 if c["sign"] == "plus" else -1.0
    return num, den, sign


def evaluate(k: float, m1: float, m2: float, num, den, sign: float, period_s: float, duration_s: float):
    """Stability, t_y and peak |u| of one plant with python-control."""
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, 0, 0], [k / m2, -k / m2, 0, 0]], float)
    b = np.array([[0], [0], [1 / m1], [0]], float)
    c = np.array([[0, 1, 0, 0]], float)
    plant = ct.c2d(ct.ss(a, b, c, 0), period_s, "zoh")
    comp = ct.c2d(ct.tf2ss(ct.tf(num, den)), period_s, "zoh")
    loop = ct.feedback(plant, comp, sign=sign)
    stable = bool(np.all(np.abs(loop.poles()) < 1.0))
    if not stable:
        return False, None, None
    t = np.arange(0.0, duration_s + 0.5 * period_s, period_s)
    x0 = np.zeros(loop.nstates)
    x0[3] = 1.0 / m2
    y = ct.forced_response(loop, t, 0.0, x0).outputs
    u = sign * ct.forced_response(comp, t, y).outputs
    outside = np.nonzero(np.abs(y) > 0.1)[0]
    if len(outside) == 0:
        t_y = 0.0
    elif outside[-1] == len(y) - 1:
        t_y = float("inf")
    else:
        i = outside[-1]
        a0, a1 = abs(y[i]), abs(y[i + 1])
        t_y = t[i] + (a0 - 0.1) / (a0 - a1) * period_s
    return True, t_y, float(np.max(np.abs(u)))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", required=True, help="the run config the Rust side used")
    p.add_argument("--rust-dir", required=True, help="folder with the Rust montecarlo.csv and montecarlo.json")
    p.add_argument("--samples", type=int, default=200, help="samples evaluated in Python")
    p.add_argument("--duration-s", type=float, default=40.0, help="metric duration, s (the Rust default)")
    p.add_argument("--json", help="also write the timings and the verdict of the check to this file")
    args = p.parse_args()
    config = tomllib.loads(Path(args.config).read_text())
    period_s = config["run"].get("controller_period_s", 0.001)
    num, den, sign = compensator(config)
    rust_dir = Path(args.rust_dir)
    rows = list(csv.DictReader((rust_dir / "montecarlo.csv").open()))
    summary = json.loads((rust_dir / "montecarlo.json").read_text())
    rust = summary["controllers"][0]
    rust_per_sample_s = rust["wall_s"] / len(rows)
    sample = rows[: args.samples]

    started = time.perf_counter()
    results = [
        evaluate(float(r["k_n_per_m"]), float(r["m1_kg"]), float(r["m2_kg"]), num, den, sign, period_s, args.duration_s)
        for r in sample
    ]
    python_s = time.perf_counter() - started

    disagreements = []
    for r, (stable, t_y, u_max) in zip(sample, results):
        if stable != (r["unstable"] == "false"):
            disagreements.append(f"sample {r['index']}: stable {stable} vs Rust unstable {r['unstable']}")
            continue
        if not stable:
            continue
        rust_t_y = float(r["t_y_s"]) if r["t_y_s"] else float("inf")
        if not (abs(t_y - rust_t_y) <= 1e-3 or (np.isinf(t_y) and np.isinf(rust_t_y))):
            disagreements.append(f"sample {r['index']}: t_y {t_y} vs Rust {rust_t_y}")
        if abs(u_max - float(r["u_abs_max_n"])) > 1e-6 * max(1.0, u_max):
            disagreements.append(f"sample {r['index']}: peak |u| {u_max} vs Rust {r['u_abs_max_n']}")
        if (not t_y <= 15.0) != (r["t_y_exceeds"] == "true") or (u_max > 1.0) != (r["u_exceeds"] == "true"):
            disagreements.append(f"sample {r['index']}: specification verdicts differ")
    per_sample = python_s / len(sample)
    print(f"python-control {ct.__version__} (numpy {np.__version__}): {len(sample)} samples in {python_s:.2f} s, "
          f"{per_sample * 1e3:.2f} ms per sample, one process")
    print(f"Rust testbench montecarlo: {len(rows)} samples in {rust['wall_s']:.3f} s, "
          f"{rust_per_sample_s * 1e6:.1f} us per sample on all cores")
    print(f"ratio (time per sample, python-control / Rust): {per_sample / rust_per_sample_s:.0f}x")
    print(f"python-control for {len(rows)} samples, extrapolated: {per_sample * len(rows):.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "python_control": ct.__version__,
            "numpy": np.__version__,
            "python_samples": len(sample),
            "python_s": python_s,
            "python_per_sample_s": per_sample,
            "rust_samples": len(rows),
            "rust_wall_s": rust["wall_s"],
            "disagreements": len(disagreements),
        }) + "\n")
    if disagreements:
        print(f"{len(disagreements)} disagreements with the Rust outcomes:", file=sys.stderr)
        for d in disagreements[:20]:
            print("  " + d, file=sys.stderr)
        return 1
    print(f"all {len(sample)} outcomes agree with the Rust ones")
    return 0


if __name__ == "__main__":
    sys.exit(main())
