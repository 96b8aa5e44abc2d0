#!/usr/bin/env python3
"""The spring process model in pyfuzzylite, beside the project's Rust engine.

Builds a fuzzylite Engine from the SAME config file the Rust engine loads
(configs/qrc/spring_model.toml by default: same terms, rules, min AND, min implication,
max aggregation, centroid), then

  grid     writes the input grid (one "L,L_dot" row per point) to stdout;
  compare  reads the Rust outputs (from `cargo run --example fuzzy_eval`) for that grid,
           checks agreement point by point, times pyfuzzylite, reads the Rust timing from
           criterion's estimates.json and prints both and their ratio.

Agreement tolerance: pyfuzzylite's Centroid integrates with the midpoint rule on
`resolution` cells of the output range, the Rust engine integrates the piecewise-linear
aggregate exactly; they must agree to one cell width, (hi - lo) / resolution.

Run it through scripts/bench-fuzzy.sh, which makes the venv and the Rust side.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import fuzzylite as fl
import numpy as np

KEYWORDS = {"if", "and", "then", "is", "with"}


def term(cfg: dict) -> fl.Term:
    """A fuzzylite term from one TOML term table (the Rust schema)."""
    name = cfg["name"]
    if "triangle" in cfg:
        return fl.Triangle(name, *cfg["triangle"])
    if "trapezoid" in cfg:
        return fl.Trapezoid(name, *cfg["trapezoid"])
    if "left_shoulder" in cfg:
        c, d = cfg["left_shoulder"]
        return fl.Trapezoid(name, -math.inf, -math.inf, c, d)
    if "right_shoulder" in cfg:
        a, b = cfg["right_shoulder"]
        return fl.Trapezoid(name, a, b, math.inf, math.inf)
    if "gaussian" in cfg:
        return fl.Gaussian(name, cfg["gaussian"]["mean"], cfg["gaussian"]["sigma"])
    if "bell" in cfg:
        b = cfg["bell"]
        return fl.Bell(name, b["center"], b["half_width"], b["slope"])
    raise SystemExit(f"term {name}: no shape this script knows")


def rule_text(text: str) -> str:
    """The paper's `If (x is a) and (...) then (...)` in fuzzylite's syntax."""
    words = text.replace("(", " ").replace(")", " ").split()
    return " ".join(w.lower() if w.lower() in KEYWORDS else w for w in words)


def engine(config: dict, resolution: int) -> fl.Engine:
    if config["kind"] != "mamdani":
        raise SystemExit("only mamdani configs are compared")
    inputs = [
        fl.InputVariable(
            name=i["name"],
            minimum=i["universe"][0],
            maximum=i["universe"][1],
            lock_range=True,  # the Rust engine clamps inputs to the universe
            terms=[term(t) for t in i["terms"]],
        )
        for i in config["inputs"]
    ]
    out = config["output"]
    output = fl.OutputVariable(
        name=out["name"],
        minimum=out["universe"][0],
        maximum=out["universe"][1],
        lock_range=False,
        lock_previous=False,
        default_value=config["default_output"],
        aggregation=fl.Maximum(),
        defuzzifier=fl.Centroid(resolution),
        terms=[term(t) for t in out["terms"]],
    )
    conjunction = fl.Minimum() if config.get("and", "min") == "min" else fl.AlgebraicProduct()
    block = fl.RuleBlock(
        name="rules",
        conjunction=conjunction,
        disjunction=None,
        implication=fl.Minimum(),
        activation=fl.General(),
        rules=[fl.Rule.create(rule_text(r)) for r in config["rules"]],
    )
    return fl.Engine(name=config.get("name", ""), input_variables=inputs, output_variables=[output], rule_blocks=[block])


def grid(config: dict) -> list[tuple[float, float]]:
    """Dense where the surface varies, coarse elsewhere, and some points beyond the universes."""
    (l_lo, l_hi), (d_lo, d_hi) = (config["inputs"][0]["universe"], config["inputs"][1]["universe"])
    ls = list(np.linspace(-0.3, 0.3, 61)) + [l_lo - 0.2, l_lo, -0.7, 0.7, l_hi, l_hi + 0.2]
    ds = list(np.linspace(-1.0, 1.0, 41)) + [d_lo - 0.3, d_lo, -1.2, 1.2, d_hi, d_hi + 0.3]
    return [(float(a), float(b)) for a in ls for b in ds]


def time_scalar(eng: fl.Engine, points: list[tuple[float, float]], repeats: int) -> float:
    """ns per evaluation, one (L, L_dot) at a time as a controller would call it."""
    a, b = eng.input_variables
    out = eng.output_variables[0]
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for x, y in points:
            a.value = x
            b.value = y
            eng.process()
            _ = out.value
        best = min(best, (time.perf_counter_ns() - t0) / len(points))
    return best


def time_vectorized(eng: fl.Engine, points: list[tuple[float, float]], repeats: int) -> float:
    """ns per evaluation when pyfuzzylite processes all points in one numpy call."""
    a, b = eng.input_variables
    xs = np.array([p[0] for p in points])
    ys = np.array([p[1] for p in points])
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        a.value = xs
        b.value = ys
        eng.process()
        _ = eng.output_variables[0].value
        best = min(best, (time.perf_counter_ns() - t0) / len(points))
    return best


def criterion_ns(directory: Path, bench: str) -> float:
    path = directory / "fuzzy" / bench / "new" / "estimates.json"
    with path.open() as f:
        return float(json.load(f)["mean"]["point_estimate"])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mode", choices=["grid", "compare"])
    p.add_argument("--config", default="configs/qrc/spring_model.toml")
    p.add_argument("--resolution", type=int, default=fl.IntegralDefuzzifier.default_resolution)
    p.add_argument("--rust-outputs", help="compare: output of fuzzy_eval for the grid")
    p.add_argument("--criterion-dir", default="target/criterion")
    args = p.parse_args()
    with open(args.config, "rb") as f:
        config = tomllib.load(f)
    points = grid(config)
    if args.mode == "grid":
        for x, y in points:
            print(f"{x!r},{y!r}")
        return 0

    eng = engine(config, args.resolution)
    a, b = eng.input_variables
    out = eng.output_variables[0]
    rust = [float(line.split(",")[0]) for line in Path(args.rust_outputs).read_text().splitlines() if line]
    if len(rust) != len(points):
        print(f"expected {len(points)} Rust outputs, got {len(rust)}", file=sys.stderr)
        return 1
    lo, hi = config["output"]["universe"]
    tolerance = (hi - lo) / args.resolution
    worst = (0.0, None)
    failures = 0
    for (x, y), r in zip(points, rust):
        a.value = x
        b.value = y
        eng.process()
        v = float(np.ravel(out.value)[0])
        d = abs(v - r) if math.isfinite(v) else math.inf
        if d > worst[0]:
            worst = (d, (x, y, v, r))
        if d > tolerance:
            failures += 1
    print(f"agreement on {len(points)} (L, L_dot) points: max |pyfuzzylite - rust| = {worst[0]:.3e} "
          f"(tolerance one centroid cell = {tolerance:.1e})")
    if worst[1]:
        x, y, v, r = worst[1]
        print(f"  worst at L = {x:.4f}, L_dot = {y:.4f}: pyfuzzylite {v:.6f}, rust {r:.6f}")
    if failures:
        print(f"FAILED: {failures} points differ by more than the tolerance")
        return 1

    timing_points = points[: min(len(points), 1024)]
    py_ns = time_scalar(eng, timing_points, repeats=3)
    py_vec_ns = time_vectorized(eng, points, repeats=5)
    rust_exact = criterion_ns(Path(args.criterion_dir), "spring_model_exact")
    rust_grid = criterion_ns(Path(args.criterion_dir), "spring_model_grid1000")
    print(f"pyfuzzylite {fl.__version__} (numpy {np.__version__}), centroid resolution {args.resolution}:")
    print(f"  one evaluation at a time:        {py_ns:12.0f} ns/eval")
    print(f"  vectorized over {len(points)} points: {py_vec_ns:12.0f} ns/eval")
    print("rust controller-rt::fuzzy (criterion mean, firing strengths included):")
    print(f"  exact centroid:                  {rust_exact:12.1f} ns/eval")
    print(f"  1000-cell grid centroid:         {rust_grid:12.1f} ns/eval")
    print(f"ratio pyfuzzylite (one at a time) / rust exact: {py_ns / rust_exact:10.0f}x")
    print(f"ratio pyfuzzylite (vectorized)    / rust exact: {py_vec_ns / rust_exact:10.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
