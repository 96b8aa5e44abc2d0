#!/usr/bin/env bash
# Renders a real recording in the Rerun viewer, headless, and writes docs/img/recording.png.
#
#   scripts/screenshot-recording.sh [CONFIG] [SECONDS]
#
# 1. runs `testbench run CONFIG --rt` in real time (release build; CONFIG shortened to SECONDS of
#    simulated time, default configs/scenario1_qrc_b_pfi.toml and 20 s), so the recording
#    has every stream: plant, actuator, controller telemetry with rule activity, timing;
# 2. installs what the viewer needs if missing: Debian's xvfb, mesa-vulkan-drivers (software
#    Vulkan, lavapipe) and libvulkan1, and the PyPI rerun-sdk of the same version as the Rust
#    SDK in a venv at target/pyenv-viewer;
# 3. opens the recording (compacted with `rerun rrd optimize`, see below) in that viewer under
#    Xvfb with `--screenshot-to`, bound to 127.0.0.1 (the viewer otherwise listens on all
#    addresses).
#
# Environment: OUT (default docs/img/recording.png), WINDOW (default 1600x1000),
# RECORDING=FILE.rrd to screenshot an existing recording instead of making one.
set -euo pipefail
cd "$(dirname "$0")/.."

CONFIG=${1:-configs/scenario1_qrc_b_pfi.toml}
SECONDS_SIM=${2:-20}
OUT=${OUT:-docs/img/recording.png}
WINDOW=${WINDOW:-1600x1000}
RERUN_VERSION=0.36.3 # the Rust crate's version (monitor/Cargo.toml)
VENV=target/pyenv-viewer
WORK=target/screenshot

mkdir -p "$WORK" "$(dirname "$OUT")"

if [[ -z "${RECORDING:-}" ]]; then
    cargo build --release -p testbench --bins
    # A copy of the config with the run shortened; rule-base file paths (relative to the
    # config's folder) made absolute, since the copy lives elsewhere.
    short="$WORK/$(basename "$CONFIG")"
    base="$(cd "$(dirname "$CONFIG")" && pwd)"
    sed -E -e "s/^duration_s = .*/duration_s = ${SECONDS_SIM}.0/" \
        -e "s#^([a-z_]+_file = \")([^/])#\1$base/\2#" "$CONFIG" > "$short"
    rm -rf "$WORK/run"
    # --rt: SCHED_FIFO and mlockall for plant and controller (a warning if refused), so
    # that other work on the machine does not turn the run into a run of misses.
    target/release/testbench run "$short" --mode realtime --rt --out "$WORK/run"
    RECORDING="$WORK/run/recording.rrd"
fi
[[ -f "$RECORDING" ]] || { echo "no recording at $RECORDING" >&2; exit 1; }

need=()
for p in xvfb mesa-vulkan-drivers libvulkan1 xauth; do
    dpkg -s "$p" > /dev/null 2>&1 || need+=("$p")
done
if ((${#need[@]})); then
    echo "installing ${need[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

if ! "$VENV/bin/python" -c "import rerun, sys; sys.exit(rerun.__version__ != '$RERUN_VERSION')" 2> /dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q --disable-pip-version-check "rerun-sdk==$RERUN_VERSION"
fi

# The viewer takes its screenshot a fixed while after start; with software rendering it has
# not ingested a monitor's 1300 small chunks (one per entity per half second) by then. The
# same data compacted by Rerun's own `rrd optimize` (about 100 chunks) loads in time.
"$VENV/bin/rerun" rrd optimize "$RECORDING" -o "$WORK/optimized.rrd" > "$WORK/optimize.log" 2>&1

# Software Vulkan (lavapipe) under a virtual X display.
export VK_ICD_FILENAMES=${VK_ICD_FILENAMES:-$(ls /usr/share/vulkan/icd.d/lvp_icd*.json 2> /dev/null | head -1)}
# The viewer 0.36.3 may panic while quitting after it saved the screenshot ("Failed to take
# store hub"): its exit status is not the verdict, the PNG is.
rm -f "$OUT"
xvfb-run -a -s "-screen 0 ${WINDOW}x24" \
    "$VENV/bin/rerun" "$WORK/optimized.rrd" --renderer vulkan --window-size "$WINDOW" \
    --screenshot-to "$OUT" --bind 127.0.0.1 --new --hide-welcome-screen > "$WORK/viewer.log" 2>&1 || true
grep -q "Screenshot saved" "$WORK/viewer.log" && [[ -s "$OUT" ]] || {
    echo "the viewer wrote no screenshot; its log: $WORK/viewer.log" >&2
    exit 1
}
echo "wrote $OUT from $RECORDING"
