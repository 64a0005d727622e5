#!/usr/bin/env python3
"""List every Rust function longer than N lines outside tests, for the whole workspace.

Usage: scripts/fn-lengths.py [N] [paths...]   (default N = 100, paths = the workspace root)

Counts lines from the `fn` line to its closing brace, inclusive. Skips the `tests/` crate,
`benches/`, and any item under `#[cfg(test)]` (a test module or a test-only function) or
marked `#[test]`, and files marked `#![cfg(test)]`. Simple brace matching on rustfmt'd code: string and char literals and
comments are stripped before counting braces, which is enough for this workspace.
Prints `LINES path:line name`, longest first; exit status 1 when any function is over N.
"""

import os
import re
import sys

FN_RE = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?(?:const\s+)?(?:async\s+)?(?:unsafe\s+)?"
                   r"(?:extern\s+\"[^\"]*\"\s+)?fn\s+([A-Za-z_][A-Za-z0-9_]*)")
ITEM_RE = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?(?:mod|fn|impl|struct|enum|const|static|"
                     r"trait|type|use)\b")


def strip(line):
    """Drop string/char literals and line comments so braces inside them do not count."""
    line = re.sub(r'r#*"[^"]*"#*', '""', line)
    line = re.sub(r'"(?:\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(?:\\.|[^'\\])'", "''", line)
    return line.split("//", 1)[0]


def scan(path, limit, out):
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    # A whole file behind `#![cfg(test)]` (a test-only module file) is test code.
    if any(line.strip() == "#![cfg(test)]" for line in lines[:40]):
        return
    depth = 0
    skip_until = None  # depth at which a cfg(test)/#[test] item ends
    pending_test_attr = False
    open_fns = []  # (name, start line, depth before its body)
    in_block_comment = False
    for i, raw in enumerate(lines):
        line = raw
        if in_block_comment:
            if "*/" in line:
                line = line.split("*/", 1)[1]
                in_block_comment = False
            else:
                continue
        if "/*" in strip(line):
            before, _, after = line.partition("/*")
            if "*/" not in after:
                in_block_comment = True
            line = before
        code = strip(line)
        stripped = code.strip()
        if skip_until is None:
            if re.match(r"#\[(cfg\(test\)|test)\]", stripped):
                pending_test_attr = True
            elif pending_test_attr and ITEM_RE.match(code):
                skip_until = depth
                pending_test_attr = False
            elif pending_test_attr and stripped and not stripped.startswith("#"):
                pending_test_attr = False
            if skip_until is None:
                m = FN_RE.match(code)
                if m and not code.rstrip().endswith(";"):
                    open_fns.append((m.group(1), i + 1, depth))
        opens = code.count("{")
        closes = code.count("}")
        depth += opens - closes
        if skip_until is not None:
            # A one-line item (`#[cfg(test)] use ...;`) ends on the same line.
            if depth <= skip_until and (closes > 0 or stripped.endswith(";")):
                skip_until = None
            continue
        while open_fns and depth <= open_fns[-1][2] and (closes > 0 or
                                                           stripped.endswith(";")):
            name, start, _ = open_fns.pop()
            length = i + 1 - start + 1
            if length > limit:
                out.append((length, f"{os.path.relpath(path)}:{start}", name))


def main():
    args = sys.argv[1:]
    limit = 100
    if args and args[0].isdigit():
        limit = int(args.pop(0))
    roots = args or [os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")]
    out = []
    for root in roots:
        if os.path.isfile(root):
            scan(root, limit, out)
            continue
        for dirpath, dirnames, filenames in os.walk(root):
            rel = os.path.relpath(dirpath, root)
            parts = rel.split(os.sep)
            dirnames[:] = [d for d in dirnames
                           if d not in ("target", ".git", "benches")
                           and not (rel == "." and d == "tests")
                           and not d.startswith(".")]
            if "tests" in parts:
                continue
            for name in sorted(filenames):
                if name.endswith(".rs"):
                    scan(os.path.normpath(os.path.join(dirpath, name)), limit, out)
    out.sort(key=lambda r: (-r[0], r[1]))
    for length, where, name in out:
        print(f"{length:5d} {where} {name}")
    return 1 if out else 0


if __name__ == "__main__":
    sys.exit(main())
