#!/usr/bin/env bash
# TEMPORARY (h-c3): a stand-in for the campaign core's `cosim campaign` and
# `cosim campaign merge`, so that the Slurm scripts and scripts/slurm-campaign-check.sh are
# tried on a real cluster before the core is merged. Delete it then.
#
#   campaign-standin.sh campaign SPEC --out DIR [--shard K/N] [--jobs J]
#       flies the flights i = K-1, K-1+N, ... of SPEC (`flights = M`; K from 1): flight i is a lockstep
#       `cosim run` of the built-in scenario with kT = 0.80 + 0.01 i; DIR gets rows.csv
#       (i, kT, sha256 of the flight's trajectory.csv) and shard.json
#   campaign-standin.sh campaign merge DIR... --out OUT
#       OUT/campaign.csv: every shard's rows sorted by i (each flight exactly once);
#       OUT/campaign.json: the number of flights and the csv's sha256
#
# The real cosim: COSIM (default: target/release/cosim of this checkout).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
COSIM=${COSIM:-$here/../${CARGO_TARGET_DIR:-target}/release/cosim}
[ "${1:-}" = campaign ] || { echo "standin: expected 'campaign'" >&2; exit 2; }
shift

if [ "${1:-}" = merge ]; then
    shift
    dirs=() out=''
    while [ $# -gt 0 ]; do
        case "$1" in
        --out) out=$2; shift 2 ;;
        *) dirs+=("$1"); shift ;;
        esac
    done
    [ -n "$out" ] || { echo "standin: merge: --out is missing" >&2; exit 2; }
    mkdir -p "$out"
    rows=$(for d in "${dirs[@]}"; do
        [ -f "$d/shard.json" ] || { echo "standin: $d: no shard.json" >&2; exit 1; }
        tail -n +2 "$d/rows.csv"
    done | sort -t, -k1,1n)
    dupes=$(printf '%s\n' "$rows" | cut -d, -f1 | uniq -d)
    [ -z "$dupes" ] || { echo "standin: flights in two shards: $dupes" >&2; exit 1; }
    { echo "flight,kT,trajectory_sha256"; printf '%s\n' "$rows"; } >"$out/campaign.csv"
    n=$(printf '%s\n' "$rows" | grep -c .)
    sum=$(sha256sum "$out/campaign.csv" | cut -d' ' -f1)
    printf '{"flights": %s, "campaign_csv_sha256": "%s"}\n' "$n" "$sum" >"$out/campaign.json"
    echo "standin: merged $n flights from ${#dirs[@]} shard(s) into $out"
    exit 0
fi

spec=$1
shift
out='' k=1 n=1
while [ $# -gt 0 ]; do
    case "$1" in
    --out) out=$2; shift 2 ;;
    --shard) k=${2%/*}; n=${2#*/}; shift 2 ;;
    --jobs) shift 2 ;;
    *) echo "standin: unknown argument $1" >&2; exit 2 ;;
    esac
done
[ -n "$out" ] || { echo "standin: --out is missing" >&2; exit 2; }
flights=$(sed -n 's/^flights *= *\([0-9][0-9]*\).*/\1/p' "$spec" | head -n 1)
[ -n "$flights" ] || { echo "standin: $spec: no 'flights = N'" >&2; exit 2; }
mkdir -p "$out/flights"
echo "flight,kT,trajectory_sha256" >"$out/rows.csv"
for ((i = k - 1; i < flights; i += n)); do
    kt=$(printf '0.%02d' $((80 + i)))
    "$COSIM" run --clock lockstep --kT "$kt" --no-plots --quiet \
        --run-id "sb$$-$i" --out "$out/flights/$i" >"$out/flights/$i.log" 2>&1 || {
        echo "standin: flight $i failed:" >&2
        cat "$out/flights/$i.log" >&2
        exit 1
    }
    sum=$(sha256sum "$out/flights/$i/trajectory.csv" | cut -d' ' -f1)
    echo "$i,$kt,$sum" >>"$out/rows.csv"
done
printf '{"shard": %s, "of": %s}\n' "$k" "$n" >"$out/shard.json"
echo "standin: shard $k/$n: $(($(wc -l <"$out/rows.csv") - 1)) flights into $out"
