#!/usr/bin/env python3
"""Writes tests/fuzz/regressions/TARGET/: hand-made edge cases that `meson
test` replays through each fuzz target (tests/fuzz/replay.c), beside the
seed corpus. Each file is named for what it drives. No fuzz run has found a
crash yet; an input that does goes here too, under its target's name.

usage: python3 tests/fuzz/make_regressions.py   (standard library only)
"""
import os
import struct
import zlib

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "regressions")


def png(width, height, depth, colour, rows=b"", idat=True):
    """A PNG of the given IHDR, with rows (filter bytes included) as IDAT."""
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
    if idat:
        out += chunk(b"IDAT", zlib.compress(rows))
    return out + chunk(b"IEND", b"")


FILES = {
    "png": {
        # a header of 2^31-1 x 2^31-1: refused by its size, nothing allocated
        "huge_dimensions.png": png(0x7FFFFFFF, 0x7FFFFFFF, 16, 0),
        # 16-bit grey 4x2 with only one row of data: a truncated image
        "truncated_rows.png": png(4, 2, 16, 0, rows=b"\x00" + b"\x01\x00" * 4),
        # 8-bit RGB 2x2 (the NYU packing's shape) with no IDAT at all
        "rgb_without_idat.png": png(2, 2, 8, 2, idat=False),
    },
    "json": {
        # numbers out of double's range and a NaN spelt out
        "camera_overflow.json": b'{"width": 320, "height": 240, "fx": 1e999, "fy": -1e999, '
                                b'"cx": 160, "cy": 120}',
        "camera_nan.json": b'{"width": 320, "height": 240, "fx": NaN, "fy": 285, '
                           b'"cx": 160, "cy": 120}',
        # nesting deeper than cJSON's limit (1000)
        "deep_nesting.json": b"[" * 1100 + b"]" * 1100,
        # a hand shape whose arrays are one short
        "shape_short_arrays.json": b'{"scale": 1.0, "palm": [40, 45], "lengths": [[1, 2, 3]]}',
    },
    "csv": {
        # a header and one row of 27 values (one too many), then one of 25
        "row_widths.csv": (b"palm_tx" + b",x" * 25 + b"\n" + b",".join([b"1"] * 27) + b"\n" +
                           b",".join([b"1"] * 25) + b"\n"),
        # no newline at the end, a value of 400 digits, inf and nan
        "long_and_infinite.csv": (b"a" + b",b" * 25 + b"\n" + b"9" * 400 + b",inf,nan" +
                                  b",0" * 23),
        # carriage returns only
        "cr_only.csv": b"a,b\rc,d\r",
    },
    "track": {
        # mode 0: every pixel 65535 (saturated, beyond any depth range)
        "all_saturated.bin": b"\x00" + b"\xff\xff",
        # mode 2: one pixel at 1 mm and one at 65535
        "two_far_apart.bin": b"\x02" + struct.pack("<6H", 3, 4, 1, 300, 200, 65535),
        # mode 3: a 1-column patch of 450 mm, 40 values high (a thin stick)
        "thin_stick.bin": b"\x03\x01" + struct.pack("<40H", *([450] * 40)),
    },
}

if __name__ == "__main__":
    for target, files in FILES.items():
        os.makedirs(os.path.join(HERE, target), exist_ok=True)
        for name, data in files.items():
            with open(os.path.join(HERE, target, name), "wb") as f:
                f.write(data)
            print("%s/%s: %d bytes" % (target, name, len(data)))
