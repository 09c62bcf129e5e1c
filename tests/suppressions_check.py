#!/usr/bin/env python3
"""Checks what docs/design.md's Hardening section says of the sanitizer
suppressions (tests/sanitizers/*.supp): every entry has its reason (a comment
right above it or above its block), none matches handtrack's own code (a
function of libhandtrack.so, static ones included, the library itself, or a
file of src/, kernels/, tests/ or tools/), and the TSan file uses only
`called_from_lib`, so that every access handtrack's code makes is checked.

  suppressions_check.py LIBHANDTRACK_SO SOURCE_ROOT LSAN_SUPP TSAN_SUPP
"""
import os
import re
import subprocess
import sys

# The kinds each file may use: LSan knows only `leak`; of TSan's, only
# `called_from_lib` keeps handtrack's own accesses checked.
ALLOWED = {"lsan": {"leak"}, "tsan": {"called_from_lib"}}


def pattern_regex(pat):
    """The sanitizers' TemplateMatch: '*' any run, '^'/'$' anchors, else a
    substring."""
    start = pat.startswith("^")
    end = pat.endswith("$")
    core = pat[1 if start else 0:len(pat) - (1 if end else 0)]
    rx = ".*".join(re.escape(p) for p in core.split("*"))
    return re.compile(("^" if start else "") + rx + ("$" if end else ""))


def handtrack_names(lib, root):
    out = subprocess.run(["nm", "--defined-only", lib], capture_output=True, text=True,
                         check=True).stdout
    names = {p[2] for p in (l.split() for l in out.splitlines())
             if len(p) >= 3 and p[1] in "TtWw"}
    if not any(n.startswith("ht_track_frame") for n in names):
        raise SystemExit(f"{lib}: no ht_track_frame among its symbols; wrong file?")
    names.add(os.path.basename(lib))
    for sub in ("src", "kernels", "tests", "tools"):
        for _dir, _subdirs, files in os.walk(os.path.join(root, sub)):
            names.update(files)
    return names


def check(path, kind, names):
    problems = []
    reasoned = False
    entries = 0
    with open(path, encoding="utf-8") as f:
        for no, line in enumerate(f, 1):
            line = line.strip()
            if line.startswith("#"):
                reasoned = reasoned or len(line) > 2
                continue
            if not line:
                reasoned = False
                continue
            entries += 1
            what, _, pat = line.partition(":")
            if what not in ALLOWED[kind]:
                problems.append(f"{path}:{no}: '{what}' is not one of {sorted(ALLOWED[kind])}")
            if not reasoned:
                problems.append(f"{path}:{no}: '{line}' has no comment giving its reason")
            rx = pattern_regex(pat)
            hits = sorted(n for n in names if rx.search(n))
            if hits:
                problems.append(f"{path}:{no}: '{pat}' matches handtrack's own "
                                f"{', '.join(hits[:5])}")
    if entries == 0:
        problems.append(f"{path}: no entries (wrong file?)")
    return problems, entries


def main():
    lib, root, lsan, tsan = sys.argv[1:5]
    names = handtrack_names(lib, root)
    problems = []
    for path, kind in ((lsan, "lsan"), (tsan, "tsan")):
        p, n = check(path, kind, names)
        problems += p
        print(f"{path}: {n} entries checked against {len(names)} handtrack names")
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
