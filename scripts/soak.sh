#!/usr/bin/env bash
# Soak run of the real-time loop (not part of CI): `testbench run` of the 1 kHz Comp1 config
# for a bounded time (default 600 s), release build, no time series kept (plant.json only),
# the monitor recording. Every 10 s it samples the resident memory (VmRSS) of the launcher,
# plant-rt, controller-rt and the monitor, and the misses so far; at the end it prints the
# memory at the start and the end of the run and the misses of each half.
#
#   scripts/soak.sh [SECONDS] [OUT_DIR]        # e.g. scripts/soak.sh 600 target/soak
#
# Output: OUT_DIR/soak.csv (t_s, step, misses, rss_*_kib) and the run folder OUT_DIR/run.
set -euo pipefail
cd "$(dirname "$0")/.."

# scripts/soak.sh --feeder [SECONDS] [CONFIG] [OUT_CSV]: the monitor alone, fed at 1 kHz on
# every stream by monitor/examples/feed_1khz.rs (default the QRC B config, 27 rules, 150 s),
# its VmRSS sampled every 10 s (docs/monitor.md, "Memory: the footer"). Set
# MONITOR_FOOTER_MAX_CHUNKS to try another footer bound.
if [ "${1:-}" = "--feeder" ]; then
  seconds="${2:-150}"
  config="${3:-configs/scenario1_qrc_b_pfi.toml}"
  csv="${4:-target/soak-monitor.csv}"
  cargo build --release -p testbench --bin monitor -p monitor --example feed_1khz >/dev/null
  target/release/examples/feed_1khz "$config" "$seconds" >"$csv.log" 2>&1 &
  feeder=$!
  mon=""
  for _ in $(seq 100); do
    mon=$(pgrep -P "$feeder" | head -1 || true)
    [ -n "$mon" ] && break
    sleep 0.1
  done
  [ -n "$mon" ] || { echo "the feeder started no monitor" >&2; exit 1; }
  echo "t_s,rss_monitor_kib" >"$csv"
  t=0
  while kill -0 "$mon" 2>/dev/null; do
    echo "$t,$(awk '/^VmRSS:/ {print $2}' "/proc/$mon/status" 2>/dev/null || echo 0)" >>"$csv"
    sleep 10
    t=$((t + 10))
  done
  wait "$feeder" || { echo "feeder exited with status $?" >&2; cat "$csv.log" >&2; exit 1; }
  cat "$csv.log"
  cat "$csv"
  exit 0
fi
seconds="${1:-600}"
out="${2:-target/soak}"
rm -rf "$out"
mkdir -p "$out"
cargo build --release --bins >/dev/null
cfg="$out/soak.toml"
sed "s/^duration_s = 10.0/duration_s = ${seconds}.0/" configs/realtime/scenario1_comp1_10s.toml >"$cfg"
grep -q "duration_s = ${seconds}.0" "$cfg"

target/release/testbench run "$cfg" --no-timeseries --out "$out/run" >"$out/testbench.log" 2>&1 &
launcher=$!
rss() { # kib of a pid, 0 if gone
  awk '/^VmRSS:/ {print $2; found=1} END {if (!found) print 0}' "/proc/$1/status" 2>/dev/null || echo 0
}
child() { # pid of the launcher's child running binary $1
  for p in $(pgrep -P "$launcher" 2>/dev/null); do
    # A rebuild during the soak replaces the executable: the link then ends in " (deleted)".
    exe=$(readlink "/proc/$p/exe" 2>/dev/null || true)
    if [ "$(basename "${exe% (deleted)}")" = "$1" ]; then echo "$p"; return; fi
  done
  echo 0
}
echo "t_s,step,misses,rss_launcher_kib,rss_plant_kib,rss_controller_kib,rss_monitor_kib" >"$out/soak.csv"
start=$(date +%s)
sleep 5
while kill -0 "$launcher" 2>/dev/null; do
  line=$(grep "step " "$out/testbench.log" | tail -1 || true)
  step=$(echo "$line" | sed -n 's/.*step *\([0-9]*\) .*/\1/p')
  misses=$(echo "$line" | sed -n 's/.*misses \([0-9]*\).*/\1/p')
  now=$(($(date +%s) - start))
  echo "$now,${step:-0},${misses:-0},$(rss "$launcher"),$(rss "$(child plant-rt)"),$(rss "$(child controller-rt)"),$(rss "$(child monitor)")" >>"$out/soak.csv"
  sleep 10
done
wait "$launcher" || echo "testbench run exited with status $?"
tail -12 "$out/testbench.log"
python3 - "$out/soak.csv" <<'EOF'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if int(r["rss_plant_kib"]) > 0]
if len(rows) < 4:
    sys.exit("too few samples")
first, last = rows[1], rows[-1]  # the first sample is taken while the processes start
print(f"samples: {len(rows)} over {last['t_s']} s")
for k in ["rss_launcher_kib", "rss_plant_kib", "rss_controller_kib", "rss_monitor_kib"]:
    vals = [int(r[k]) for r in rows[1:]]
    print(f"{k:20} at {first['t_s']:>4} s: {int(first[k]):>7}  at {last['t_s']:>4} s: {int(last[k]):>7}  max {max(vals):>7}  (KiB)")
mid = rows[len(rows) // 2]
m0, m1, m2 = int(rows[1]["misses"]), int(mid["misses"]), int(last["misses"])
print(f"misses: {m1 - m0} from {rows[1]['t_s']} s to {mid['t_s']} s, {m2 - m1} from {mid['t_s']} s to {last['t_s']} s")
EOF
