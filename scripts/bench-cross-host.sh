#!/usr/bin/env bash
# Round trip plant -> controller -> plant on local shared memory, then over the Zenoh bridge
# between two network namespaces joined by a veth pair, back to back with the same config,
# then what the bridge itself added over the link (summary.json's timing.bridge: the bridge's
# own cost per step, the one-way estimate, the queueing and the latency of each hop): the
# figures of docs/BENCHMARKS.md ("Cross-host bridge"). Needs root (ip netns, unshare).
#
#   scripts/bench-cross-host.sh [DURATION_S]          (default 5 s, lockstep: every step waits
#                                                      for its answer, so the round trip is
#                                                      the loop's latency, never a miss)
#   BIN=/path/to/dir scripts/bench-cross-host.sh       (binaries of that folder; default
#                                                      target/debug, built by cargo build)
#
# The controller's host gets its own /dev/shm and /tmp/acc-hil (a mount namespace), so its
# iceoryx2 instance meets the plant's only over the link, as on two machines.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/debug}
BIN=$(cd "$BIN" && pwd)
DURATION=${1:-5}
WORK=$(mktemp -d /tmp/bench-cross-host.XXXXXX)
TAG=$$
P=bchp$TAG
C=bchc$TAG
cleanup() {
    kill "${BRIDGE:-}" 2>/dev/null || true
    umount "$WORK/mnt/c" 2>/dev/null || true
    umount "$WORK/mnt" 2>/dev/null || true
    ip netns del "$P" 2>/dev/null || true
    ip netns del "$C" 2>/dev/null || true
    rm -rf "$WORK"
}
trap cleanup EXIT

# The tests' real-time base (1 kHz), for DURATION seconds, both sides waiting by event.
cat > "$WORK/local.toml" <<CFG
extends = ["$PWD/configs/realtime/scenario1_comp1_10s.toml"]
[run]
duration_s = $(python3 -c "import sys; print(float(sys.argv[1]))" "$DURATION")
[realtime]
wait = "event"
CFG
cp "$WORK/local.toml" "$WORK/cross.toml"
printf '\n[bridge]\nremote_controller = true\nlisten = ["tcp/10.0.0.1:7447"]\n' >> "$WORK/cross.toml"

ip netns add "$P"
ip netns add "$C"
ip -n "$P" link add vp type veth peer name vc netns "$C"
ip -n "$P" addr add 10.0.0.1/24 dev vp
ip -n "$C" addr add 10.0.0.2/24 dev vc
for n in "$P:vp" "$C:vc"; do
    ip -n "${n%%:*}" link set "${n##*:}" up
    ip -n "${n%%:*}" link set lo up
done
mkdir -p "$WORK/mnt"
mount --bind "$WORK/mnt" "$WORK/mnt"
mount --make-private "$WORK/mnt"
touch "$WORK/mnt/c"
unshare --mount="$WORK/mnt/c" --propagation private sh -c \
    'mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/acc-hil && mount -t tmpfs tmpfs /tmp/acc-hil'

"$BIN/testbench" run "$WORK/local.toml" --mode lockstep --no-monitor --instance bch_local_$TAG --out "$WORK/local" > "$WORK/local.log" 2>&1
ON_C=(nsenter --net=/var/run/netns/$C --mount="$WORK/mnt/c" --)
"${ON_C[@]}" "$BIN/bridge" --side controller --instance bch_cross_$TAG --config "$WORK/cross.toml" \
    --connect tcp/10.0.0.1:7447 2> "$WORK/bridge.log" &
BRIDGE=$!
"${ON_C[@]}" "$BIN/controller-rt" --instance bch_cross_$TAG --config "$WORK/cross.toml" > "$WORK/controller.log" 2>&1 &
nsenter --net=/var/run/netns/$P -- "$BIN/testbench" run "$WORK/cross.toml" --mode lockstep --no-monitor \
    --instance bch_cross_$TAG --out "$WORK/cross" > "$WORK/cross.log" 2>&1

echo "$(date -u '+%Y-%m-%d %H:%M UTC'), load average $(cut -d' ' -f1-3 /proc/loadavg), $DURATION s lockstep at 1 kHz, event waits"
for r in local cross; do
    python3 - "$WORK/$r/summary.json" "$r" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
t = s["timing"]["round_trip"]
name = {"local": "local shared memory", "cross": "over the bridge   "}[sys.argv[2]]
print(f"{name}: round trip p50 {t['p50_ns']/1e3:9.1f} us  p99 {t['p99_ns']/1e3:9.1f} us  "
      f"p99.9 {t['p999_ns']/1e3:9.1f} us  max {t['max_ns']/1e3:9.1f} us  (n = {t['count']}, misses {s['misses']['total']})")
EOF
done
python3 - "$WORK/cross/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
t, b = s["timing"], s["timing"]["bridge"]
us = lambda v: v / 1e3
def line(name, q):
    print(f"  {name:<38} p50 {us(q['p50_ns']):9.1f} us  p99 {us(q['p99_ns']):9.1f} us  "
          f"mean {us(q['mean_ns']):9.1f} us  (n = {q['count']})")
print(f"bridge timing: {b['samples']} steps timed, {b['turnaround_known']} with the controller's bridge's turnaround")
line("plant's bridge cost per step", b["bridge_cost"])
line("  of it CPU (plant's bridge thread)", b["bridge_cpu"])
line("controller's bridge cost per step", b["remote_bridge_cost"])
line("  of it CPU (its thread)", b["remote_bridge_cpu"])
line("one-way estimate (network / 2)", b["one_way"])
line("network round trip", b["network_round_trip"])
line("outbound queueing (plant -> put)", b["outbound_queueing"])
line("inbound queueing (Zenoh -> republish)", b["inbound_queueing"])
line("controller host turnaround", b["remote_turnaround"])
# Per hop, from the means (in lockstep every step is answered: the same steps in each mean).
rt, ctl = t["round_trip"]["mean_ns"], t["controller_receive_to_publish"]["mean_ns"]
out, net, turn = b["outbound_queueing"]["mean_ns"], b["network_round_trip"]["mean_ns"], b["remote_turnaround"]["mean_ns"]
print("per hop (means):")
print(f"  plant-rt -> plant's bridge -> Zenoh put     {us(out):9.1f} us")
print(f"  network, one way (symmetric link assumed)   {us(net / 2):9.1f} us")
print(f"  controller host, each of its 2 local hops   {us((turn - ctl) / 2):9.1f} us  (turnaround {us(turn):.1f} less controller {us(ctl):.1f})")
print(f"  Zenoh -> plant's bridge -> plant-rt         {us(rt - out - net - turn):9.1f} us  (round trip {us(rt):.1f} less the rest)")
EOF
