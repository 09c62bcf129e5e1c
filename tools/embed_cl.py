#!/usr/bin/env python3
"""Turn an OpenCL C file into a C header holding it as a char array.

usage: embed_cl.py INPUT.cl OUTPUT.h SHOWN_NAME SYMBOL

A byte array rather than a string literal, because ISO C only promises
string literals of 4095 characters (-Woverlength-strings under -pedantic).
The text starts with a #line directive naming the real file.
"""
import sys


def main() -> int:
    src, dst, shown, symbol = sys.argv[1:5]
    with open(src, encoding="utf-8") as f:
        text = f'#line 1 "{shown}"\n' + f.read()
    data = text.encode("utf-8") + b"\0"
    rows = []
    for i in range(0, len(data), 16):
        rows.append("    " + ", ".join(f"0x{b:02x}" for b in data[i:i + 16]) + ",")
    with open(dst, "w", encoding="utf-8") as f:
        f.write(f"/* Generated from {shown} by tools/embed_cl.py: do not edit. */\n")
        f.write(f"static const char {symbol}[] = {{\n")
        f.write("\n".join(rows) + "\n};\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
