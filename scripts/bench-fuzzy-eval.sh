#!/usr/bin/env bash
# `testbench fuzzy eval` beside pyfuzzylite on the same .fll files and the same grid points,
# in one run: the figures of docs/fuzzy-engine.md ("Speed of eval") and docs/BENCHMARKS.md.
#
#   scripts/bench-fuzzy-eval.sh [REPEATS]     (default 7 runs)
#   TESTBENCH=/path/to/testbench scripts/bench-fuzzy-eval.sh   (that binary, no release build)
#
# testbench: the whole command (start, load, evaluate every point of --grid N, write the CSV
# of outputs and firing strengths to /dev/null; about 90 000 points: --grid 301 for the two
# inputs of the spring model, --grid 17 for the four of behaviors B), timed REPEATS times. pyfuzzylite 8.0.6 (venv
# target/pyenv-fuzzy, tests/support/requirements-fuzzy.txt): the same points read from
# `testbench fuzzy eval --json`, one point at a time (2000 points) and vectorized (all points
# in one numpy call), REPEATS times. Prints ns per evaluation, min/median/max.
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-7}
target=${CARGO_TARGET_DIR:-target}
venv=$target/pyenv-fuzzy
out=$target/fuzzy-eval-bench
mkdir -p "$out"

# TESTBENCH=path/to/testbench measures that binary instead of building the release one
if [ -n "${TESTBENCH:-}" ]; then
  tb=$TESTBENCH
else
  cargo build --release --quiet --bin testbench
  tb=$target/release/testbench
fi
if ! "$venv/bin/python" -c "import fuzzylite, sys; sys.exit(fuzzylite.__version__ != '8.0.6')" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r tests/support/requirements-fuzzy.txt
fi

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%Y-%m-%dT%H:%MZ)"
for job in configs/qrc/spring_model.fll:301 configs/qrc/behaviors_b.fll:17; do
  file=${job%:*}
  n=${job##*:}
  stem=$(basename "$file" .fll)
  # (both files' inputs all have a universe; a crisp input would need --range NAME=LO:HI)
  "$tb" fuzzy eval "$file" --grid "$n" --json > "$out/$stem.json"
  points=$("$venv/bin/python" -c "import json,sys; print(len(json.load(open(sys.argv[1]))['points']))" "$out/$stem.json")
  times=()
  for _ in $(seq "$repeats"); do
    t0=$(date +%s%N)
    "$tb" fuzzy eval "$file" --grid "$n" > /dev/null
    t1=$(date +%s%N)
    times+=($(( (t1 - t0) / points )))
  done
  sorted=$(printf '%s\n' "${times[@]}" | sort -n)
  min=$(echo "$sorted" | head -1); max=$(echo "$sorted" | tail -1)
  median=$(echo "$sorted" | sed -n "$(( (repeats + 1) / 2 ))p")
  echo "$stem.fll, $points points:"
  echo "  testbench fuzzy eval --grid $n (whole command), ns/eval: min $min median $median max $max"
  "$venv/bin/python" tests/support/pyfuzzylite_check.py bench "$file" "$out/$stem.json" "$repeats" |
    "$venv/bin/python" -c '
import json, sys
r = json.load(sys.stdin)
f = lambda s: "min %.0f median %.0f max %.0f" % (s["min"], s["median"], s["max"])
print("  pyfuzzylite %s, one point at a time (%d points), ns/eval: %s" % (r["pyfuzzylite"], r["scalar_points"], f(r["scalar_ns"])))
print("  pyfuzzylite %s, vectorized (%d points, numpy %s), ns/eval: %s" % (r["pyfuzzylite"], r["points"], r["numpy"], f(r["vectorized_ns"])))
'
done
