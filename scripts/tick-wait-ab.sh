#!/usr/bin/env bash
# A/B of the plant's real-time tick wait (`plant --tick-wait sleep|timerfd`): flies the
# kT-0.90 scenario in real time with monitor, guidance (linear, event wake) and plant started
# by hand, alternating the two waits, and prints the plant's wake-up lateness percentiles
# from ticks.csv. Usage: scripts/tick-wait-ab.sh [rounds]   (each flight ~53 s)
set -euo pipefail
cd "$(dirname "$0")/.."
B=target/release
SC=scenarios/kT-0.90.toml
ROUNDS=${1:-2}
for b in monitor guidance plant; do
    [ -x "$B/$b" ] || { echo "tick-wait-ab: $B/$b is not built: cargo build --release" >&2; exit 2; }
done
WORK=$(mktemp -d /tmp/tick-wait-ab.XXXXXX)
fly() { # $1 = sleep|timerfd, $2 = tag
    local run="ab$$-$2" out="$WORK/$2"
    mkdir -p "$out"
    "$B/monitor" --run-id "$run" --clock realtime --scenario "$SC" --out "$out" --quiet >"$out/monitor.log" 2>&1 &
    local m=$!
    sleep 0.15
    "$B/guidance" --run-id "$run" --clock realtime --scenario "$SC" --out "$out" --mode linear --wake event >"$out/guidance.log" 2>&1 &
    local g=$!
    for _ in $(seq 1 1500); do [ -f "$out/reference.json" ] && break; sleep 0.02; done
    "$B/plant" --run-id "$run" --clock realtime --scenario "$SC" --out "$out" --wake event --tick-wait "$1" >"$out/plant.log" 2>&1
    wait "$g" "$m"
    python3 - "$out" "$1" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/ticks.csv")))
v = sorted(max(0, int(r["wake_lateness_ns"])) for r in rows)
q = lambda p: v[min(len(v) - 1, int(p * len(v)))] / 1e3
misses = sum(1 for r in rows if r["deadline"] == "2")
print(f"{sys.argv[2]:8} n {len(v)}  lateness p50 {q(.5):.1f} us  p90 {q(.9):.1f} us  p99 {q(.99):.1f} us  max {v[-1]/1e3:.1f} us  misses {misses}")
PY
}
for r in $(seq 1 "$ROUNDS"); do
    fly sleep "s$r"
    fly timerfd "t$r"
done
rm -rf "$WORK"
