"""Reads an .rrd recording with the PyPI rerun-sdk (independent of the Rust writer) and prints
its content as JSON on stdout, for the integration tests:

    python read_rrd.py FILE.rrd [--blueprint]

{
  "recordings": <number of recording stores>, "blueprints": <number of blueprint stores>,
  "application_id": "...",
  "scalars": {"/plant/y": {"step": [...], "sim_time_ns": [...], "wall_time_ns": [...],
                            "bits": [[b, ...], ...]}, ...},     # rows in file order
  "logs": {"/events": [{"step": n, "sim_time_ns": t, "level": "WARN", "text": "..."}, ...]},
  "static": {"/run/info": {"seed": "1", ...}, "/plant/y": {"SeriesLines:names": [...]}, ...},
  "views": ["y and reference", ...]                              # with --blueprint
}

Scalar values are written as the 64-bit patterns of their IEEE doubles (unsigned integers),
so the comparison with the run's time series is exact without relying on any float parser.
"""

import json
import sys

import numpy as np
import pyarrow as pa
import rerun.experimental as rx


def bits(row):
    return np.asarray(row, dtype=np.float64).view(np.uint64).tolist()


def ints(col):
    return col.cast(pa.int64()).to_pylist()


def short(name):
    # Static components are "Archetype:field" or a bare field name (AnyValues).
    return name


def main():
    path = sys.argv[1]
    want_blueprint = "--blueprint" in sys.argv[2:]
    reader = rx.RrdReader(path)
    recordings = reader.recordings()
    out = {
        "recordings": len(recordings),
        "blueprints": len(reader.blueprints()),
        "application_id": recordings[0].application_id if recordings else None,
        "scalars": {},
        "logs": {},
        "static": {},
    }
    for chunk in reader.stream():
        entity = str(chunk.entity_path)
        rb = chunk.to_record_batch()
        names = rb.schema.names
        if chunk.is_static:
            d = out["static"].setdefault(entity, {})
            for name in names:
                if name.startswith("rerun.controls"):
                    continue
                rows = rb.column(name).to_pylist()
                v = rows[-1] if rows else None
                if isinstance(v, list) and len(v) == 1:
                    v = v[0]
                d[short(name)] = v
            continue
        if "step" not in names:
            continue
        steps = ints(rb.column("step"))
        sims = ints(rb.column("sim_time")) if "sim_time" in names else [None] * len(steps)
        walls = ints(rb.column("wall_time")) if "wall_time" in names else [None] * len(steps)
        if "Scalars:scalars" in names:
            s = out["scalars"].setdefault(
                entity, {"step": [], "sim_time_ns": [], "wall_time_ns": [], "bits": []}
            )
            s["step"] += steps
            s["sim_time_ns"] += sims
            s["wall_time_ns"] += walls
            s["bits"] += [bits(row) for row in rb.column("Scalars:scalars").to_pylist()]
        if "TextLog:text" in names:
            texts = rb.column("TextLog:text").to_pylist()
            levels = (
                rb.column("TextLog:level").to_pylist() if "TextLog:level" in names else [None] * len(texts)
            )
            log = out["logs"].setdefault(entity, [])
            for step, sim, text, level in zip(steps, sims, texts, levels):
                log.append(
                    {
                        "step": step,
                        "sim_time_ns": sim,
                        "text": text[0] if isinstance(text, list) else text,
                        "level": level[0] if isinstance(level, list) else level,
                    }
                )
    if want_blueprint:
        views = []
        for entry in reader.blueprints():
            for chunk in reader.stream(store=entry):
                rb = chunk.to_record_batch()
                if "/view/" not in str(chunk.entity_path) and not str(chunk.entity_path).startswith("/view"):
                    continue
                for name in rb.schema.names:
                    if name.endswith(":display_name") or name.endswith(":name"):
                        for v in rb.column(name).to_pylist():
                            v = v[0] if isinstance(v, list) and v else v
                            if isinstance(v, str):
                                views.append(v)
        out["views"] = views
    json.dump(out, sys.stdout, allow_nan=False)


if __name__ == "__main__":
    main()
