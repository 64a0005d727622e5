#!/usr/bin/env bash
# Campaign throughput against serial `cosim run` (BENCHMARKS.md, "Campaign throughput"):
# ROUNDS rounds of (1) `cosim campaign SPEC --jobs JOBS` (lockstep, linear, workers) and
# (2) SERIAL lone `cosim run --clock lockstep --kT 0.90 --no-plots --quiet` one after the
# other; prints each round's flights/s of both and the medians.
#
#   scripts/campaign-throughput.sh [OUT_ROOT]   (default: a folder under /tmp, removed after)
#
# Settings (environment): SPEC (default scenarios/campaigns/throughput-200.toml), JOBS (2),
# ROUNDS (3), SERIAL (10), COSIM (default target/release/cosim; build it first).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
COSIM=${COSIM:-${CARGO_TARGET_DIR:-$root/target}/release/cosim}
SPEC=${SPEC:-$root/scenarios/campaigns/throughput-200.toml}
JOBS=${JOBS:-2}
ROUNDS=${ROUNDS:-3}
SERIAL=${SERIAL:-10}
[ -x "$COSIM" ] || { echo "campaign-throughput: $COSIM is missing (cargo build --release)" >&2; exit 1; }
own=0
if [ $# -ge 1 ]; then out=$1; mkdir -p "$out"; else out=$(mktemp -d /tmp/campaign-throughput.XXXXXX); own=1; fi
cleanup() { [ "$own" = 1 ] && rm -rf "$out"; }
trap cleanup EXIT
camp=()
serial=()
for r in $(seq 1 "$ROUNDS"); do
    "$COSIM" campaign "$SPEC" --jobs "$JOBS" --out "$out/campaign-$r" --overwrite > "$out/campaign-$r.log"
    c=$(python3 -c 'import json,sys; print("%.2f" % json.load(open(sys.argv[1]))["flights_per_s"])' "$out/campaign-$r/shard.json")
    start=$(date +%s.%N)
    for i in $(seq 1 "$SERIAL"); do
        "$COSIM" run --clock lockstep --kT 0.90 --no-plots --quiet --out "$out/serial-$r-$i" > /dev/null
    done
    end=$(date +%s.%N)
    s=$(python3 -c 'import sys; print("%.2f" % (int(sys.argv[1]) / (float(sys.argv[3]) - float(sys.argv[2]))))' "$SERIAL" "$start" "$end")
    rm -rf "$out"/serial-"$r"-*
    echo "round $r: campaign $c flights/s (--jobs $JOBS), serial cosim run $s flights/s"
    camp+=("$c")
    serial+=("$s")
done
python3 - "${camp[*]}" "${serial[*]}" <<'PY'
import statistics, sys
c = [float(x) for x in sys.argv[1].split()]
s = [float(x) for x in sys.argv[2].split()]
mc, ms = statistics.median(c), statistics.median(s)
print(f"median: campaign {mc:.2f} flights/s, serial cosim run {ms:.2f} flights/s ({mc / ms:.1f}x)")
PY
