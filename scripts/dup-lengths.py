#!/usr/bin/env python3
"""How long each pair that `duplicates` reports is, in the lines the tool itself counts.

Usage: scripts/dup-lengths.py [N] [-- duplicates' options...]
       (default N = 10; the options default to `--repo . --most 200 --seconds 120`)

`duplicates` passes over blank lines, comments, lone punctuation and import lines, so a pair of
six "shared lines" can span fifteen lines of a file with doc comments. For each pair this counts,
on each side, the lines of the reported span the tool would read (not blank, not a `//`
comment, not only brackets and separators, not a `use` line); the shared run cannot be longer
than the smaller of the two counts, which is what is printed:

    LINES  D<k> a.rs:10-24 ~ b.rs:40-54  [test]

one row per pair, longest first, `[test]` where both sides are test code (a file under a
`tests/` folder or `benches/`, or lines after the file's `#[cfg(test)] mod`). Prints nothing and
exits 0 when no pair outside test code is longer than N; exit status 1 otherwise.
"""

import os
import re
import signal
import subprocess
import sys

ROW_RE = re.compile(r"^(D\d+) (\S+):(\d+)-(\d+) ~ (\S+):(\d+)-(\d+)")
PUNCT_RE = re.compile(r"^[\[\](){};,.]*$")


def counted(line):
    """Whether `duplicates` reads this line (see the module doc)."""
    s = line.strip()
    if not s or s.startswith("//") or PUNCT_RE.match(s):
        return False
    return not (s.startswith("use ") or s.startswith("pub use "))


def first_test_line(lines):
    """The 1-based line of the file's inline `#[cfg(test)] mod x {`, or None (a
    `#[cfg(test)]` on a single item or on an out-of-line `mod x;` does not make the rest of
    the file test code)."""
    for i, line in enumerate(lines, 1):
        if line.strip() == "#[cfg(test)]" and i < len(lines) and re.match(
                r"\s*(pub(\([^)]*\))?\s+)?mod\s+\w+\s*\{", lines[i]):
            return i
    return None


def side(root, path, lo, hi, cache):
    """(counted lines of the span, whether the span is test code)."""
    if path not in cache:
        with open(os.path.join(root, path), encoding="utf-8", errors="replace") as f:
            lines = f.read().split("\n")
        cache[path] = (lines, first_test_line(lines))
    lines, test_from = cache[path]
    n = sum(counted(l) for l in lines[lo - 1:hi])
    parts = path.split("/")
    is_test = "tests" in parts[:-1] or "benches" in parts[:-1] or (
        test_from is not None and lo > test_from)
    return n, is_test


def main(argv):
    # Piped into `head`: stop quietly, as other command-line tools do.
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    limit = 10
    if argv and argv[0] != "--":
        limit = int(argv.pop(0))
    opts = argv[1:] if argv and argv[0] == "--" else ["--repo", ".", "--most", "200",
                                                        "--seconds", "120"]
    root = opts[opts.index("--repo") + 1] if "--repo" in opts else "."
    out = subprocess.run(["duplicates", *opts], capture_output=True, text=True, check=True).stdout
    rows, cache = [], {}
    for line in out.splitlines():
        m = ROW_RE.match(line)
        if not m:
            continue
        d, pa, la, ha, pb, lb, hb = m.groups()
        na, ta = side(root, pa, int(la), int(ha), cache)
        nb, tb = side(root, pb, int(lb), int(hb), cache)
        rows.append((min(na, nb), d, f"{pa}:{la}-{ha} ~ {pb}:{lb}-{hb}", ta and tb))
    rows.sort(key=lambda r: -r[0])
    over = [r for r in rows if r[0] > limit and not r[3]]
    if over or "-v" in os.environ.get("DUP_LENGTHS", ""):
        for n, d, where, test in rows:
            print(f"{n:5d}  {d} {where}{'  [test]' if test else ''}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
