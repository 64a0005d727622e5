#!/usr/bin/env python3
"""Measures `cosim campaign merge` over many shards (BENCHMARKS.md "Merging shards").

From a flown, unsharded campaign folder (`cosim campaign SPEC --out DIR`, no `--shard`), it
writes K shard folders as `cosim campaign SPEC --shard k/K` writes them, merges them with
`cosim campaign merge`, prints the merge's wall time and peak resident memory
(`/usr/bin/time`), and checks with `cmp` that the merged rows.csv, campaign.json,
campaign.csv and hist.hlog equal the unsharded campaign's.

A shard folder holds three files. Its rows.csv is the campaign's header and the rows of
its flights (i mod K = k - 1), which are the lines of the unsharded rows.csv, since every
row is written the same way. Its shard.json is the unsharded one with `shard`, `rows` and
`failed` of the shard. Its hist.hlog is the one thing that cannot be rebuilt: the campaign's
latency histograms cannot be split by flight. So shard 1 carries the whole campaign's
histograms and every other shard an interval log with no interval (the same header). The
merged hist.hlog then equals the campaign's.

`--replicate R` repeats the rows R times, under the indices i + r * flights, as a campaign
of R x flights flights (shard.json's `flights` multiplied). That campaign was not flown as
such, so there is nothing to compare it with. With `--reference-cosim BIN`, another build
(for example one that merges in memory) merges the same shards and its outputs are
compared with this one's.

`--check SPEC` checks the claim above for a small campaign: it flies SPEC unsharded and as
K real shards, writes the K shards from the unsharded folder, and compares each shard's
rows.csv with `cmp`, and its shard.json except the timing fields.

Usage:
  scripts/merge-bench.py --from DIR --shards K --work DIR [--replicate R]
                         [--cosim BIN] [--reference-cosim BIN]
  scripts/merge-bench.py --check SPEC --shards K --work DIR [--cosim BIN]
"""

import argparse
import filecmp
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

# shard.json fields that say how long the shard took, not what it flew.
TIMING = ("wall_s", "flights_per_s", "jobs")


def read_rows(folder):
    """The header line and the row lines of FOLDER/rows.csv."""
    with open(folder / "rows.csv", encoding="utf-8") as f:
        lines = f.readlines()
    return lines[0], lines[1:]


def empty_log(folder):
    """FOLDER/hist.hlog's header lines: an interval log with no interval."""
    with open(folder / "hist.hlog", encoding="utf-8") as f:
        return "".join(line for line in f if line.startswith(("#", '"')))


def write_shards(src, k_total, work, replicate):
    """Writes the shard folders work/shards/NNNN from the unsharded campaign SRC."""
    header, lines = read_rows(src)
    record = json.loads((src / "shard.json").read_text(encoding="utf-8"))
    flights = record["flights"]
    root = work / "shards"
    if root.exists():
        shutil.rmtree(root)
    buckets = [[] for _ in range(k_total)]
    failed = [0] * k_total
    for r in range(replicate):
        for line in lines:
            index_text, rest = line.split(",", 1)
            index = int(index_text) + r * flights
            k = index % k_total
            buckets[k].append(f"{index}{',' + rest}")
            failed[k] += rest.split(",")[-13] == "failed"
    log = empty_log(src)
    dirs = []
    for k in range(k_total):
        d = root / f"{k + 1:04d}"
        d.mkdir(parents=True)
        # A shard's rows are sorted by index, then mode: the replicas interleave.
        if replicate > 1:
            buckets[k].sort(key=lambda l: int(l.split(",", 1)[0]))
        with open(d / "rows.csv", "w", encoding="utf-8") as f:
            f.write(header)
            f.writelines(buckets[k])
        if k == 0:
            shutil.copyfile(src / "hist.hlog", d / "hist.hlog")
        else:
            (d / "hist.hlog").write_text(log, encoding="utf-8")
        rec = dict(record)
        rec["flights"] = flights * replicate
        rec["shard"] = {"k": k + 1, "n": k_total}
        rec["rows"] = len(buckets[k])
        rec["failed"] = failed[k]
        text = json.dumps(rec, indent=2, ensure_ascii=False)
        (d / "shard.json").write_text(text + "\n", encoding="utf-8")
        dirs.append(d)
    return dirs


def du(path):
    """Bytes of the files under PATH."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def timed(cmd):
    """Runs CMD under /usr/bin/time; returns (exit status, wall s, peak RSS in KiB).

    The figures are those `time` reads from its own child. The rusage of a child of this
    script would count the script's own memory, which the child holds from the fork until
    it executes CMD.
    """
    report = Path(os.environ.get("TMPDIR", "/tmp")) / f"merge-bench-time.{os.getpid()}"
    full = ["/usr/bin/time", "-f", "%e %M", "-o", str(report), *cmd]
    code = subprocess.run(full, stdout=subprocess.DEVNULL, check=False).returncode
    wall, rss = report.read_text().split()[-2:]
    report.unlink()
    return code, float(wall), int(rss)


def merge(cosim, dirs, out):
    """`cosim campaign merge DIRS --out OUT`, timed."""
    if out.exists():
        shutil.rmtree(out)
    cmd = [str(cosim), "campaign", "merge", *map(str, dirs), "--out", str(out)]
    code, wall, rss = timed(cmd)
    if code != 0:
        sys.exit(f"merge-bench: {cosim} campaign merge exited {code}")
    return wall, rss


def compare(a, b, files):
    """Prints whether each of FILES is the same in folders A and B; True when all are."""
    same = True
    for name in files:
        eq = filecmp.cmp(a / name, b / name, shallow=False)
        print(f"  {name}: {'equal' if eq else 'DIFFERENT'} ({a} vs {b})")
        same &= eq
    return same


def plots_equal(a, b):
    """Whether the two folders' plots/ hold the same files with the same bytes."""
    pa, pb = sorted(p.name for p in (a / "plots").iterdir()), sorted(
        p.name for p in (b / "plots").iterdir()
    )
    return pa == pb and all(
        filecmp.cmp(a / "plots" / n, b / "plots" / n, shallow=False) for n in pa
    )


def bench(args):
    src, work = Path(args.src), Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    dirs = write_shards(src, args.shards, work, args.replicate)
    flights = json.loads((dirs[0] / "shard.json").read_text())["flights"]
    shard_bytes = du(work / "shards")
    print(f"shards: {args.shards} folders, {flights} flights, {shard_bytes} bytes "
          f"({shard_bytes / flights * 1e5 / 2**20:.1f} MiB per 100000 flights)")
    out = work / "merged"
    wall, rss = merge(args.cosim, dirs, out)
    print(f"merge: {wall:.2f} s wall, peak RSS {rss / 1024:.1f} MiB ({args.cosim})")
    results = ["rows.csv", "campaign.json", "campaign.csv", "hist.hlog"]
    ok = True
    if args.replicate == 1:
        print("merged against the unsharded campaign:")
        ok &= compare(out, src, results)
    if args.reference_cosim:
        ref = work / "merged-reference"
        rwall, rrss = merge(args.reference_cosim, dirs, ref)
        print(f"reference merge: {rwall:.2f} s wall, peak RSS {rrss / 1024:.1f} MiB "
              f"({args.reference_cosim})")
        ok &= compare(out, ref, results)
        print(f"  plots/: {'equal' if plots_equal(out, ref) else 'different'}")
    return 0 if ok else 1


def check(args):
    """Real shards against the ones written from the unsharded folder."""
    work = Path(args.work)
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    fly = [str(args.cosim), "campaign", args.check, "--jobs", "2"]
    subprocess.run([*fly, "--out", str(work / "unsharded")], check=True,
                   stdout=subprocess.DEVNULL)
    real = []
    for k in range(1, args.shards + 1):
        d = work / f"real-{k:04d}"
        subprocess.run([*fly, "--shard", f"{k}/{args.shards}", "--out", str(d)], check=True,
                       stdout=subprocess.DEVNULL)
        real.append(d)
    made = write_shards(work / "unsharded", args.shards, work, 1)
    ok = True
    for r, m in zip(real, made):
        eq = filecmp.cmp(r / "rows.csv", m / "rows.csv", shallow=False)
        a = json.loads((r / "shard.json").read_text())
        b = json.loads((m / "shard.json").read_text())
        for t in TIMING:
            a.pop(t)
            b.pop(t)
        print(f"{m.name}: rows.csv {'equal' if eq else 'DIFFERENT'}, "
              f"shard.json (without {', '.join(TIMING)}) {'equal' if a == b else 'DIFFERENT'}")
        ok &= eq and a == b
    return 0 if ok else 1


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--from", dest="src", help="flown unsharded campaign folder")
    p.add_argument("--check", metavar="SPEC", help="fly SPEC sharded and unsharded, compare")
    p.add_argument("--shards", type=int, required=True)
    p.add_argument("--work", required=True, help="folder for the shards and the merge")
    p.add_argument("--replicate", type=int, default=1)
    p.add_argument("--cosim", default="target/release/cosim")
    p.add_argument("--reference-cosim")
    args = p.parse_args()
    if (args.src is None) == (args.check is None):
        p.error("give --from DIR or --check SPEC")
    sys.exit(check(args) if args.check else bench(args))


if __name__ == "__main__":
    main()
