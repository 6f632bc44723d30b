#!/usr/bin/env python3
"""R_I of a tilth run recomputed from its binarised top views, and its sampling uncertainty
from strips along travel:

    python3 scripts/ri_strips.py RUN_DIR [STRIPS] [X_FROM_M X_TO_M]

Reads RUN_DIR/images/topview_before_binary.png and topview_after_binary.png (white =
residue; row 0 is the +y edge, x to the right, one pixel = topview_pixel_m of summary.json)
and the top view's origin from RUN_DIR/resolved_scenario.json. R_I = (residue pixels before −
after) / all pixels (studies.md §2.9). The columns between X_FROM and X_TO (default: the
whole view) are cut into STRIPS (default 6) equal strips across travel; per strip
R_I,j = (before_j − after_j) / pixels_j. Prints R_I of the whole view, the mean of the
strips over the X range and its standard error SD_j / sqrt(STRIPS), scaled to the whole
view (× the X range's share of the view's pixels). The strips are not independent (pieces
are pushed from one strip into the next), so this standard error is an estimate.
"""
import json
import math
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w, h, ctype, depth = 8, b"", 0, 0, 0, 0
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert body[12] == 0, "interlaced PNG"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    assert depth == 8, f"bit depth {depth}"
    bpp = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for r in range(h):
        f = raw[r * (stride + 1)]
        line = bytearray(raw[r * (stride + 1) + 1:(r + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        rows.append(bytes(line[::bpp]))  # first channel: white 255, black 0
        prev = line
    return w, h, rows


def column_counts(path):
    w, h, rows = read_png(path)
    cols = [0] * w
    for row in rows:
        for i, v in enumerate(row):
            if v > 127:
                cols[i] += 1
    return w, h, cols


def main():
    run = sys.argv[1]
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    summary = json.load(open(f"{run}/summary.json"))
    px = summary["residue"]["topview_pixel_m"]
    view = json.load(open(f"{run}/resolved_scenario.json"))["output"]["topview"]
    x0 = view["min"][0]
    w, h, before = column_counts(f"{run}/images/topview_before_binary.png")
    _, _, after = column_counts(f"{run}/images/topview_after_binary.png")
    total = w * h
    ri = (sum(before) - sum(after)) / total * 100
    lo = int(round((float(sys.argv[3]) - x0) / px)) if len(sys.argv) > 4 else 0
    hi = int(round((float(sys.argv[4]) - x0) / px)) if len(sys.argv) > 4 else w
    size = (hi - lo) // k
    strips = []
    for j in range(k):
        a, b = lo + j * size, lo + (j + 1) * size
        strips.append((sum(before[a:b]) - sum(after[a:b])) / (size * h) * 100)
    m = sum(strips) / k
    sd = math.sqrt(sum((s - m) ** 2 for s in strips) / (k - 1))
    share = k * size / w
    print(f"R_I (whole view, from the PNGs) {ri:.4f} %   (summary.json: {summary['residue']['incorporation_rate_percent']:.4f} %)")
    print(f"strips over x {x0 + lo * px:.3f}-{x0 + (lo + k * size) * px:.3f} m: " + ", ".join(f"{s:.3f}" for s in strips))
    print(f"strip mean {m:.4f} % of the strips' pixels; as R_I of the whole view {m * share:.4f} ± {sd / math.sqrt(k) * share:.4f} % (SE of {k} strips)")


if __name__ == "__main__":
    main()
