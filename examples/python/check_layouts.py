#!/usr/bin/env python3
"""Checks acc_wire.py against docs/wire-contract.md: every payload's type name, size, field
names, offsets and sizes, the streams and their payload types, the QoS, the instance prefix and
root path, the answer codes and event kinds. Exits non-zero naming the first disagreement.

    python3 examples/python/check_layouts.py [docs/wire-contract.md]
"""

import ctypes
import os
import re
import sys

import acc_wire as w


def doc_tables(text: str) -> dict:
    """type name -> (declared size, [(field, offset, size)]) from the '### `name` (N bytes)' tables."""
    tables, current = {}, None
    for line in text.splitlines():
        head = re.match(r"### `([^`]+)` \((\d+) bytes\)", line)
        if head:
            current = head.group(1)
            tables[current] = (int(head.group(2)), [])
        elif line.startswith("## "):
            current = None
        elif current and line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if cells[0].isdigit() and cells[1].isdigit():
                tables[current][1].append((cells[3], int(cells[0]), int(cells[1])))
    return tables


def main() -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "docs", "wire-contract.md")
    text = open(path, encoding="utf-8").read()
    problems = []
    tables = doc_tables(text)
    if sorted(tables) != sorted(p.TYPE_NAME for p in w.PAYLOADS):
        problems.append(f"payload tables {sorted(tables)} vs acc_wire {sorted(p.TYPE_NAME for p in w.PAYLOADS)}")
    for p in w.PAYLOADS:
        if p.TYPE_NAME not in tables:
            continue
        size, fields = tables[p.TYPE_NAME]
        ours = [(name, getattr(p, name).offset, getattr(p, name).size) for name, _ in p._fields_]
        if ctypes.sizeof(p) != size:
            problems.append(f"{p.TYPE_NAME}: ctypes size {ctypes.sizeof(p)}, document {size}")
        if ctypes.alignment(p) != 8:
            problems.append(f"{p.TYPE_NAME}: ctypes alignment {ctypes.alignment(p)}, contract 8")
        if ours != fields:
            problems.append(f"{p.TYPE_NAME}: ctypes fields {ours}\n  document {fields}")
        if p.type_name() != p.TYPE_NAME or not p.TYPE_NAME.startswith(f"acc_hil_v{w.CONTRACT_VERSION}_"):
            problems.append(f"{p.TYPE_NAME}: type_name() {p.type_name()!r}")
    for stream, payload in w.STREAMS.items():
        row = next((line for line in text.splitlines() if line.startswith(f"| `{stream}` |")), None)
        if row is None:
            problems.append(f"stream {stream} has no row in the service table")
        elif payload is not None and f"`{payload.TYPE_NAME}`" not in row:
            problems.append(f"stream {stream}: the document's row does not name {payload.TYPE_NAME}: {row}")
        elif payload is None and "| event |" not in row:
            problems.append(f"stream {stream}: the document's row is not an event service: {row}")
    for setting, value in w.QOS.items():
        shown = str(value).lower() if isinstance(value, bool) else str(value)
        if not re.search(rf"^\| `{setting}` \| {shown}\b", text, re.M):
            problems.append(f"QoS {setting} = {shown} not in the document's table")
    for what, value in (("prefix", w.shm_prefix("<instance>")), ("root path", w.root_path("<instance>"))):
        if f"`{value}`" not in text:
            problems.append(f"{what} {value} not in the document")
    if f"# Wire contract (version {w.CONTRACT_VERSION})" not in text:
        problems.append(f"the document is not version {w.CONTRACT_VERSION}")
    codes = {
        "ON_TIME": w.ON_TIME, "LATE": w.LATE, "MISSING": w.MISSING, "WRONG_SEQUENCE": w.WRONG_SEQUENCE,
        "NOT_FINITE": w.NOT_FINITE, "OUT_OF_RANGE": w.OUT_OF_RANGE, "BAD_VERSION": w.BAD_VERSION,
        "DEADLINE_MISS": w.DEADLINE_MISS, "FAULT_INJECTED": w.FAULT_INJECTED, "PEER_DEAD": w.PEER_DEAD,
        "PEER_JOINED": w.PEER_JOINED, "SAFE_STOP": w.SAFE_STOP, "SAMPLE_REFUSED": w.SAMPLE_REFUSED,
        "RUN_STARTED": w.RUN_STARTED, "RUN_ENDED": w.RUN_ENDED, "PEER_SILENT": w.PEER_SILENT,
        "FAULT_CLEARED": w.FAULT_CLEARED, "PROCESS_RESTARTED": w.PROCESS_RESTARTED,
        "PEER_REFUSED": w.PEER_REFUSED,
    }
    documented = {name: int(v) for v, name in re.findall(r"(\d+),?\s+`([A-Z_]+)`", text)}
    for name, value in codes.items():
        if documented.get(name) != value:
            problems.append(f"code {name} = {value} in acc_wire, {documented.get(name)} in the document")
    for name, value in documented.items():
        if name not in codes:
            problems.append(f"code {name} = {value} in the document, not in acc_wire")
    for p in problems:
        print("MISMATCH:", p, file=sys.stderr)
    if not problems:
        print(f"acc_wire.py agrees with {os.path.normpath(path)}: {len(w.PAYLOADS)} payloads, "
              f"{len(w.STREAMS)} streams, {len(w.QOS)} QoS settings, {len(codes)} codes")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
