#!/usr/bin/env python3
"""Compares the symbols that libhandtrack.so exports with tests/handtrack.sym
(after libdrm's symbols-check): nothing private may leak out, and nothing
public may go missing."""
import subprocess
import sys


def main() -> int:
    lib, listing = sys.argv[1], sys.argv[2]
    out = subprocess.run(["nm", "-D", "--defined-only", lib], check=True,
                         capture_output=True, text=True).stdout
    exported = set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[1] in "TDRBVW":
            exported.add(parts[2])
    with open(listing, encoding="utf-8") as f:
        wanted = {l.strip() for l in f if l.strip() and not l.startswith("#")}
    extra = sorted(exported - wanted)
    missing = sorted(wanted - exported)
    for s in extra:
        print(f"exported but not in {listing}: {s}")
    for s in missing:
        print(f"listed but not exported: {s}")
    print(f"{len(exported)} symbols exported, {len(wanted)} listed")
    return 1 if extra or missing else 0


if __name__ == "__main__":
    sys.exit(main())
