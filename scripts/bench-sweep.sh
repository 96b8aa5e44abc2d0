#!/usr/bin/env bash
# Speed of the robustness tooling (issue 6), release build:
#  1. the whole `testbench reproduce` (every section V experiment, report and figures);
#  2. a 10,000-sample Monte Carlo of Comp1 (k log-uniform on [0.5, 2)), noise on and off;
#  3. the same sweep of Comp1 in python-control (venv from PyPI under target/bench-venv) on
#     the first samples of run 2 (noise off), outcomes checked against the Rust ones, and
#     the ratio of the time per sample.
# Usage: scripts/bench-sweep.sh [PYTHON_SAMPLES]   (default 200; the release build takes minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
python_samples=${1:-200}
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

# GNU time's user+sys over wall says how much of the 2 cores the run got (other work on a
# shared machine takes the rest): report it with the wall time.
timed() { /usr/bin/time -f "   %e s wall, %U s user, %S s sys" "$@"; }

echo "== 1. testbench reproduce --out $out/reproduction"
timed "$bin" reproduce --out "$out/reproduction" --quiet

for noise in on off; do
  echo "== 2. testbench montecarlo $config --samples 10000 --noise $noise"
  timed "$bin" montecarlo "$config" --k loguniform:0.5:2 --samples 10000 --seed 1 --noise "$noise" \
    --out "$out/montecarlo-$noise" --quiet
done

echo "== 3. python-control on the first $python_samples samples (noise off)"
"$venv/bin/python" scripts/bench_python_control.py --config "$config" --rust-dir "$out/montecarlo-off" \
  --samples "$python_samples"
echo "== load after: $(uptime)"
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%dT%H:%MZ)"
