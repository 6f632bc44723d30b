#!/usr/bin/env python3
"""R_I of a tilth run split into the residue pieces' contributions, for its sampling
uncertainty:

    python3 scripts/ri_pieces.py RUN_DIR BEFORE_FRAME AFTER_FRAME

BEFORE_FRAME, AFTER_FRAME: the numbers of the VTK frames (vtk/spheres_NNNNN.vtu,
vtk/residue_NNNNN.vtu) at the top views before and after the pass (frames.pvd gives their
times: the end of the residue stage and the end of the run). For each piece, the plan area
of its top face (its axis projected, L·cos(tilt) × D) that lies in the view and that no
soil sphere covers from above is sampled on a 2 mm grid (other residue pieces are not
counted as cover); its contribution is c_i = visible area before − after, and
R_I,est = Σ c_i / view area. The residue layout is random, so the pieces are treated as
independent draws: the standard error of R_I is sqrt(n) × SD(c_i) / view area. This covers
the noise of which pieces happen to lie in the disc's path, not that of the soil packing.
Prints R_I from summary.json beside R_I,est so the approximation can be judged, and the
measured R_I with the relative standard error of R_I,est (the sampled visible areas miss
residue-on-residue cover, so R_I,est falls short of R_I; the relative error is the figure
carried over).
"""
import json
import math
import re
import struct
import sys


def read_vtu(path):
    d = open(path, "rb").read()
    i = d.index(b"<AppendedData")
    j = d.index(b"_", i) + 1
    head = d[:i].decode()
    out = {}
    pat = r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="appended" offset="(\d+)"'
    for m in re.finditer(pat, head):
        t, name, nc, off = m.group(1), m.group(2), int(m.group(3) or 1), int(m.group(4))
        p = j + off
        (n,) = struct.unpack("<Q", d[p:p + 8])
        fmt = {"Float64": "d", "Int32": "i", "Int64": "q", "UInt8": "B"}[t]
        vals = struct.unpack("<%d%s" % (n // struct.calcsize(fmt), fmt), d[p + 8:p + 8 + n])
        out[name] = [vals[k * nc:(k + 1) * nc] for k in range(len(vals) // nc)] if nc > 1 else list(vals)
    return out


def visible_shares(run, frame, view):
    s = read_vtu(f"{run}/vtk/spheres_{frame:05d}.vtu")
    r = read_vtu(f"{run}/vtk/residue_{frame:05d}.vtu")
    cell = 0.01
    grid = {}
    for p, rad in zip(s["Points"], s["radius"]):
        grid.setdefault((int(p[0] // cell), int(p[1] // cell)), []).append((p, rad))

    def covered(x, y, z):
        cx, cy = int(x // cell), int(y // cell)
        for a in range(cx - 2, cx + 3):
            for b in range(cy - 2, cy + 3):
                for p, rad in grid.get((a, b), ()):
                    d2 = (p[0] - x) ** 2 + (p[1] - y) ** 2
                    if d2 < rad * rad and p[2] + math.sqrt(rad * rad - d2) > z:
                        return True
        return False

    shares = {}
    for k, pid in enumerate(r["id"]):
        c, ax, length, rad = r["Points"][k], r["axis"][k], r["length"][k], r["radius"][k]
        h = math.hypot(ax[0], ax[1])
        # plan unit normal to the axis (any, for a vertical piece)
        wx, wy = (-ax[1] / h, ax[0] / h) if h > 1e-9 else (1.0, 0.0)
        nt, ns = max(2, int(length / 0.002)), max(2, int(2 * rad / 0.002))
        cell_area = length * h / nt * (2 * rad / ns)  # plan area of one sample
        vis = 0.0
        for i in range(nt):
            t = -0.5 * length + (i + 0.5) / nt * length
            for j in range(ns):
                q = -rad + (j + 0.5) / ns * 2 * rad
                x, y = c[0] + t * ax[0] + q * wx, c[1] + t * ax[1] + q * wy
                if not (view[0][0] <= x <= view[1][0] and view[0][1] <= y <= view[1][1]):
                    continue
                z = c[2] + t * ax[2] + math.sqrt(max(rad * rad - q * q, 0.0))
                vis += 0.0 if covered(x, y, z) else cell_area
        shares[pid] = vis
    return shares


def main():
    run, fb, fa = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    summary = json.load(open(f"{run}/summary.json"))
    tv = json.load(open(f"{run}/resolved_scenario.json"))["output"]["topview"]
    view = (tv["min"], tv["max"])
    area = (view[1][0] - view[0][0]) * (view[1][1] - view[0][1])
    before = visible_shares(run, fb, view)
    after = visible_shares(run, fa, view)
    c = [before[p] - after.get(p, 0.0) for p in before]
    n = len(c)
    mean = sum(c) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in c) / (n - 1))
    moved = sum(1 for x in c if abs(x) > 1e-5)
    res = summary["residue"]
    px2 = res["topview_pixel_m"] ** 2
    print(f"R_I (summary.json) {res['incorporation_rate_percent']:.4f} %; residue in the top views "
          f"{res['before']['residue_pixels'] * px2 * 1e4:.1f} -> {res['after']['residue_pixels'] * px2 * 1e4:.1f} cm², "
          f"pieces' visible area sampled here {sum(before.values()) * 1e4:.1f} -> {sum(after.values()) * 1e4:.1f} cm²")
    print(f"R_I,est (pieces) {sum(c) / area * 100:.4f} % ± {math.sqrt(n) * sd / area * 100:.4f} % "
          f"(SE over {n} pieces, {moved} of them changed by more than 10 mm²)")
    rel = math.sqrt(n) * sd / sum(c)
    print(f"relative SE {rel * 100:.0f} %: R_I = {res['incorporation_rate_percent']:.3f} ± "
          f"{rel * res['incorporation_rate_percent']:.3f} % (the measured R_I with this relative SE)")
    print("largest contributions [% of R_I,est]: " + ", ".join(f"{x / sum(c) * 100:.0f}" for x in sorted(c, reverse=True)[:6]))


if __name__ == "__main__":
    main()
