#!/usr/bin/env bash
# Wall and CPU time of the whole `testbench reproduce` (issue 14's target: under 30 s on two
# cores), REPS times, and the check that every run wrote the committed results.json (the
# `command` line aside).
#
# With more than one binary (say the build before a change and the one after), the binaries
# take turns in every round, so that each pair of runs sees the same state of the machine: on
# a shared VM the speed of the same build moves by 1.3-1.5x within minutes
# (docs/BENCHMARKS.md), and only interleaved series compare builds.
#
# Usage: scripts/bench-reproduce.sh [REPS] [BINARY...]
#   REPS     rounds (default 5)
#   BINARY   testbench binaries to time (default: target/release/testbench, built first)
# Prints one line per run (label, wall s, user s, UTC time), then min / median / max of wall
# and user time per binary, and exits non-zero if a run's results differ from
# docs/reproduction/results.json. Each binary's stderr of its last run is in
# target/reproduce-bench/stderr-N.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
reps=${1:-5}
shift || true
if [ $# -eq 0 ]; then
  cargo build --release --quiet -p testbench
  set -- target/release/testbench
fi
out=target/reproduce-bench
mkdir -p "$out"
times="$out/times.tsv"
: >"$times"
echo "== $(nproc) cores, load before: $(uptime | sed 's/.*load/load/')"

# The committed results without their `command` line.
grep -v '"command"' docs/reproduction/results.json >"$out/committed.json"

status=0
for round in $(seq 1 "$reps"); do
  for i in $(seq 1 $#); do
    bin=${!i}
    label="$i:$(basename "$bin")"
    rm -rf "$out/run"
    /usr/bin/time -f "%e %U" -o "$out/time.txt" "$bin" reproduce --out "$out/run" --quiet >/dev/null 2>"$out/stderr-$i.txt"
    line="$label $(cat "$out/time.txt") $(date -u +%H:%M:%S)"
    echo "$line" | tee -a "$times"
    if ! grep -v '"command"' "$out/run/results.json" | cmp -s - "$out/committed.json"; then
      echo "   round $round, $label: results.json differs from docs/reproduction/results.json"
      status=1
    fi
  done
done

python3 - "$times" <<'PY'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    label, wall, user, _ = line.split()
    runs.setdefault(label, []).append((float(wall), float(user)))
print("binary                      runs  wall s min / median / max   user s min / median / max")
for label, r in runs.items():
    w = [x[0] for x in r]
    u = [x[1] for x in r]
    print(f"{label:26} {len(r):5}  {min(w):6.2f} / {statistics.median(w):6.2f} / {max(w):6.2f}"
          f"     {min(u):6.2f} / {statistics.median(u):6.2f} / {max(u):6.2f}")
PY
exit $status
