"""pyfuzzylite beside `testbench fuzzy eval`, for tests/fuzzy_tools.rs and the speed figures
of docs/fuzzy-engine.md. Runs in target/pyenv-fuzzy (tests/support/requirements-fuzzy.txt).

  eval  ENGINE.fll GRID.json OUT.json   evaluate the points of a `testbench fuzzy eval --json`
                                        document in pyfuzzylite (vectorized): output and every
                                        rule's activation degree per point
  write ENGINE.fll OUT.fll              import, then export with pyfuzzylite's own FllExporter
                                        (17 decimals, so that numbers read back exactly)
  bench ENGINE.fll GRID.json REPEATS    ns per evaluation, one point at a time and vectorized,
                                        min/median/max over REPEATS runs, as JSON
"""

import json
import statistics
import sys
import time

import fuzzylite as fl
import numpy as np


def load(path):
    return fl.FllImporter().from_file(path)


def set_inputs(engine, names, values):
    for name, column in zip(names, values):
        engine.input_variable(name).value = column


def evaluate(engine_path, grid_path):
    engine = load(engine_path)
    with open(grid_path) as f:
        grid = json.load(f)
    names = grid["inputs"]
    columns = [np.array([p["inputs"][i] for p in grid["points"]]) for i in range(len(names))]
    set_inputs(engine, names, columns)
    engine.process()
    n = len(grid["points"])
    output = np.broadcast_to(np.asarray(engine.output_variables[0].value, dtype=float), (n,))
    firing = [
        np.broadcast_to(np.asarray(rule.activation_degree, dtype=float), (n,)).tolist()
        for rule in engine.rule_blocks[0].rules
    ]
    # NaN (fuzzylite's `default: nan` where no rule fires) as null: JSON has no NaN
    nan_free = lambda xs: [None if x != x else x for x in xs]
    return {"outputs": nan_free(output.tolist()), "firing": [nan_free(f) for f in firing]}


def bench(engine_path, grid_path, repeats):
    engine = load(engine_path)
    with open(grid_path) as f:
        grid = json.load(f)
    names = grid["inputs"]
    points = [p["inputs"] for p in grid["points"]]
    variables = [engine.input_variable(n) for n in names]
    out = engine.output_variables[0]
    scalar_points = points[:2000]
    scalar, vector = [], []
    columns = [np.array([p[i] for p in points]) for i in range(len(names))]
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for p in scalar_points:
            for v, x in zip(variables, p):
                v.value = x
            engine.process()
            _ = out.value
        scalar.append((time.perf_counter_ns() - t0) / len(scalar_points))
        t0 = time.perf_counter_ns()
        for v, c in zip(variables, columns):
            v.value = c
        engine.process()
        _ = out.value
        vector.append((time.perf_counter_ns() - t0) / len(points))
    summary = lambda xs: {"min": min(xs), "median": statistics.median(xs), "max": max(xs)}
    return {
        "pyfuzzylite": fl.__version__,
        "numpy": np.__version__,
        "points": len(points),
        "scalar_points": len(scalar_points),
        "scalar_ns": summary(scalar),
        "vectorized_ns": summary(vector),
    }


def main():
    mode = sys.argv[1]
    if mode == "eval":
        with open(sys.argv[4], "w") as f:
            json.dump(evaluate(sys.argv[2], sys.argv[3]), f)
    elif mode == "write":
        fl.settings.decimals = 17
        engine = load(sys.argv[2])
        with open(sys.argv[3], "w") as f:
            f.write(fl.FllExporter().to_string(engine))
            f.write("\n")
    elif mode == "bench":
        print(json.dumps(bench(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
    else:
        raise SystemExit(f"unknown mode {mode}")


if __name__ == "__main__":
    main()
