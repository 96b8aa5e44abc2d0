#!/usr/bin/env bash
# One evaluation of the QRC spring process model (configs/qrc/spring_model.toml, 17 rules):
# the project's Rust engine (criterion bench, release profile) beside pyfuzzylite from PyPI
# on the same rule base. Checks both agree on a grid of inputs, prints ns per evaluation
# and the ratio. Usage: scripts/bench-fuzzy.sh   (takes a few minutes: release build)
set -euo pipefail
cd "$(dirname "$0")/.."
config=configs/qrc/spring_model.toml  # also what benches/fuzzy.rs loads
venv=target/bench-venv
out=target/fuzzy-bench
pyfuzzylite_version=8.0.6
mkdir -p "$out"

if ! "$venv/bin/python" -c "import fuzzylite, sys; sys.exit(fuzzylite.__version__ != '$pyfuzzylite_version')" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check "pyfuzzylite==$pyfuzzylite_version"
fi

echo "== agreement grid (Rust exact centroid vs pyfuzzylite midpoint centroid)"
"$venv/bin/python" scripts/bench_pyfuzzylite.py grid --config "$config" > "$out/inputs.csv"
cargo run --release --quiet -p controller-rt --example fuzzy_eval -- "$config" < "$out/inputs.csv" > "$out/rust.csv"

echo "== criterion: cargo bench -p controller-rt --bench fuzzy"
cargo bench --quiet -p controller-rt --bench fuzzy -- --noplot 2>&1 | grep -E "^fuzzy/|time:|thrpt:" || true

echo "== comparison"
"$venv/bin/python" scripts/bench_pyfuzzylite.py compare --config "$config" --rust-outputs "$out/rust.csv" \
  --criterion-dir target/criterion
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%dT%H:%MZ)"
