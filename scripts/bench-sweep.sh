#!/usr/bin/env bash
# Speed of the robustness tooling (issue 6), release build, in one run:
#  1. the whole `testbench reproduce` (every section V experiment, the Monte Carlo section,
#     report and figures);
#  2. a 10,000-sample Monte Carlo of Comp1 (k log-uniform on [0.5, 2)) with the config's noise
#     (the figure the issue's target is about), and the same without noise (for 3);
#  3. the same sweep of Comp1 in python-control (venv from PyPI under target/bench-venv) on
#     the first samples of the noise-off run, outcomes checked against the Rust ones, and the
#     ratio of the time per sample (Rust on all cores against python-control in one process).
# 1 and 2 are repeated REPS times; min / median / max are printed for the wall time, for the
# CPU time (user + sys: on a shared machine the wall time depends on what else runs, the CPU
# time much less) and for the ratio (python-control timed once, against each repetition).
# Usage: scripts/bench-sweep.sh [REPS] [PYTHON_SAMPLES]   (defaults 3 and 200)
set -euo pipefail
cd "$(dirname "$0")/.."
reps=${1:-3}
python_samples=${2:-200}
venv=target/bench-venv
out=target/sweep-bench
config=configs/scenario1_comp1.toml
mkdir -p "$out"

if ! "$venv/bin/python" -c "import control, numpy, scipy" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check control numpy scipy
fi

cargo build --release --quiet -p testbench
bin=target/release/testbench
echo "== load before: $(uptime)"
times="$out/times.tsv"
: >"$times"

# One timed command: appends "label wall user sys" to $times.
timed() {
  local label=$1
  shift
  /usr/bin/time -f "%e %U %S" -o "$out/time.txt" "$@" >/dev/null
  echo "$label $(cat "$out/time.txt")" >>"$times"
  echo "   $label: $(cat "$out/time.txt") (wall, user, sys s)"
}

for rep in $(seq 1 "$reps"); do
  echo "== repetition $rep of $reps ($(uptime | sed 's/.*load/load/'))"
  timed reproduce "$bin" reproduce --out "$out/reproduction" --quiet
  timed montecarlo_noise_on "$bin" montecarlo "$config" --k loguniform:0.5:2 --samples 10000 --seed 1 --noise on \
    --out "$out/montecarlo-on" --quiet
  timed montecarlo_noise_off "$bin" montecarlo "$config" --k loguniform:0.5:2 --samples 10000 --seed 1 --noise off \
    --out "$out/montecarlo-off" --quiet
  # The Rust side's own wall time of its samples (what the ratio compares), per repetition.
  python3 -c "import json,sys; print('rust_samples_off', json.load(open(sys.argv[1]))['controllers'][0]['wall_s'])" \
    "$out/montecarlo-off/montecarlo.json" >>"$times"
done

echo "== python-control on the first $python_samples samples (noise off)"
"$venv/bin/python" scripts/bench_python_control.py --config "$config" --rust-dir "$out/montecarlo-off" \
  --samples "$python_samples" --json "$out/python-control.json"

python3 - "$times" "$out/python-control.json" <<'PY'
import json, statistics, sys
rows = [line.split() for line in open(sys.argv[1]) if line.strip()]
py = json.load(open(sys.argv[2]))
def mmm(v):
    return f"min {min(v):.2f} / median {statistics.median(v):.2f} / max {max(v):.2f}"
print(f"== summary over {sum(1 for r in rows if r[0] == 'reproduce')} repetitions (s)")
for label in ["reproduce", "montecarlo_noise_on", "montecarlo_noise_off"]:
    sel = [r for r in rows if r[0] == label]
    wall = [float(r[1]) for r in sel]
    cpu = [float(r[2]) + float(r[3]) for r in sel]
    print(f"  {label:22s} wall {mmm(wall)};  user+sys {mmm(cpu)}")
rust = [float(r[1]) for r in rows if r[0] == "rust_samples_off"]
ratios = [py["python_per_sample_s"] / (w / py["rust_samples"]) for w in rust]
print(f"  python-control {py['python_control']}: {py['python_per_sample_s'] * 1e3:.2f} ms per sample "
      f"({py['python_samples']} samples, one process, {py['disagreements']} disagreements)")
print(f"  ratio python-control / Rust per sample: min {min(ratios):.0f}x / median {statistics.median(ratios):.0f}x "
      f"/ max {max(ratios):.0f}x")
PY
echo "== load after: $(uptime)"
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%dT%H:%MZ)"
