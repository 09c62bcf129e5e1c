#!/usr/bin/env python3
"""Writes the fuzz seed corpora under tests/fuzz/corpus/<target>/.

    python3 tests/fuzz/make_corpus.py [HAND_PNG]

HAND_PNG: a 16-bit depth PNG of the hand in the default pose (httrack render
-o hand.png); when given (and Pillow is there), the track corpus gets the
hand as a 2x-downsampled patch. Only the standard library is needed
otherwise. The seeds are small on purpose: libFuzzer mutates from them.
"""
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "corpus")


def put(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def png(width, height, bit_depth, color_type, rows, interlace=0, extra=b""):
    def chunk(tag, body):
        return (struct.pack(">I", len(body)) + tag + body +
                struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF))
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, interlace)
    raw = b"".join(b"\0" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + extra +
            chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def gray16_rows(width, height, f):
    return [b"".join(struct.pack(">H", f(x, y)) for x in range(width)) for y in range(height)]


def png_corpus():
    put("png", "gray16_4x3.png", png(4, 3, 16, 0, gray16_rows(4, 3, lambda x, y: 400 + 10 * x + y)))
    put("png", "gray16_1x1_zero.png", png(1, 1, 16, 0, gray16_rows(1, 1, lambda x, y: 0)))
    put("png", "gray16_16x2_max.png", png(16, 2, 16, 0, gray16_rows(16, 2, lambda x, y: 65535)))
    put("png", "gray16_8x8_adam7.png",
        png(8, 8, 16, 0, gray16_rows(8, 8, lambda x, y: x * y), interlace=1))
    put("png", "gray8_4x4.png", png(4, 4, 8, 0, [bytes(range(4))] * 4))
    put("png", "rgb16_2x2.png", png(2, 2, 16, 2, [b"\0\1" * 6] * 2))
    put("png", "palette_2x2.png",
        png(2, 2, 8, 3, [b"\0\0"] * 2,
            extra=(struct.pack(">I", 3) + b"PLTE" + b"\0\0\0" +
                   struct.pack(">I", zlib.crc32(b"PLTE\0\0\0") & 0xFFFFFFFF))))
    put("png", "truncated.png", png(4, 3, 16, 0, gray16_rows(4, 3, lambda x, y: 1))[:40])


def json_corpus():
    put("json", "camera.json",
        '{"width":320,"height":240,"fx":285,"fy":285,"cx":160,"cy":120}\n')
    put("json", "camera_bad_type.json", '{"width":"320","height":240,"fx":285}\n')
    put("json", "camera_huge.json",
        '{"width":99999,"height":-1,"fx":1e999,"fy":0,"cx":-0,"cy":1e-320}\n')
    put("json", "broken.json", '{"width":320,\n"height":\n')
    put("json", "nested.json", "[" * 64 + "]" * 64)
    for name in ("default", "large"):
        with open(os.path.join(HERE, "..", "..", "shapes", name + ".json"), "rb") as f:
            put("json", "shape_" + name + ".json", f.read())
    put("json", "shape_partial.json",
        '{"scale":1.1,"palm":{"width_mm":80},"fingers":{"index":{"lengths_mm":[40,25,20]}}}\n')
    put("json", "shape_unknown_key.json", '{"scale":1,"colour":"red"}\n')


def csv_corpus():
    names = ["palm_tx", "palm_ty", "palm_tz", "palm_rx", "palm_ry", "palm_rz"]
    for f in ("thumb_cmc", "thumb_mcp", "thumb_ip"):
        pass
    fingers = ["thumb", "index", "middle", "ring", "little"]
    joints = {"thumb": ["cmc_flex", "cmc_abd", "mcp_flex", "ip_flex"]}
    for f in fingers[1:]:
        joints[f] = ["mcp_flex", "mcp_abd", "pip_flex", "dip_flex"]
    for f in fingers:
        names += [f + "_" + j for j in joints[f]]
    row0 = ["0", "0", "0", "450"] + ["0"] * 23
    row1 = ["1", "1.5", "-2", "451", "0.1"] + ["0.25"] * 22
    put("csv", "poses.csv", ",".join(["frame"] + names) + "\n" +
        ",".join(row0) + "\n" + ",".join(row1) + "\n")
    put("csv", "poses_header_only.csv", ",".join(["frame"] + names) + "\n")
    put("csv", "poses_short_row.csv", ",".join(["frame"] + names) + "\n0,1,2\n")
    put("csv", "poses_nan.csv", ",".join(["frame"] + names) + "\n" +
        ",".join(["0", "nan", "inf"] + ["1e999"] * 24) + "\r\n")
    kps = ["wrist", "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip"]
    for f in fingers[1:]:
        kps += [f + "_" + j for j in ("mcp", "pip", "dip", "tip")]
    header = ",".join(["frame"] + [k + "_" + c for k in kps for c in "xyz"])
    put("csv", "keypoints.csv", header + "\n" +
        ",".join(["0"] + [str(0.5 * i) for i in range(63)]) + "\n")
    put("csv", "keypoints_gap.csv", header + "\n" +
        ",".join(["3"] + ["1"] * 63) + "\n" + ",".join(["1"] + ["2"] * 63) + "\n")
    put("csv", "empty.csv", "")


def track_corpus(hand_png):
    le = lambda *v: b"".join(struct.pack("<H", x) for x in v)
    put("track", "zeros", b"\0" + le(0))
    put("track", "all_65535", b"\0" + le(65535))
    put("track", "all_450", b"\0" + le(450))
    put("track", "single_pixel", b"\2" + le(160, 120, 440))
    put("track", "ramp", b"\1" + le(*range(300, 700)))
    put("track", "empty", b"")
    if hand_png:
        from PIL import Image  # Pillow reads 16-bit grey as mode I;16 / I
        im = Image.open(hand_png)
        w, h = im.size
        px = im.load()
        pts = [(x, y) for y in range(h) for x in range(w) if px[x, y]]
        x0 = min(p[0] for p in pts) & ~1
        x1 = max(p[0] for p in pts) | 1
        y0 = min(p[1] for p in pts) & ~1
        y1 = max(p[1] for p in pts) | 1
        pw = (x1 - x0 + 1) // 2
        vals = [px[x, y] for y in range(y0, y1 + 1, 2) for x in range(x0, x1 + 1, 2)]
        assert pw < 256
        put("track", "hand_default_pose", b"\3" + bytes([pw]) + le(*vals))


if __name__ == "__main__":
    png_corpus()
    json_corpus()
    csv_corpus()
    track_corpus(sys.argv[1] if len(sys.argv) > 1 else None)
