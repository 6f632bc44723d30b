#!/usr/bin/env python3
"""R_I of a tilth run split into the residue pieces' contributions, for its sampling
uncertainty:

    python3 scripts/ri_pieces.py RUN_DIR BEFORE_FRAME AFTER_FRAME

BEFORE_FRAME, AFTER_FRAME: the numbers of the VTK frames (vtk/spheres_NNNNN.vtu,
vtk/residue_NNNNN.vtu) at the top views before and after the pass (frames.pvd gives their
times: the end of the residue stage and the end of the run). For each piece (a capsule
of length L and diameter D, as the top view draws it) the plan area that lies in the view
and that neither a soil sphere nor another piece covers from above is sampled on a 2 mm
grid; its contribution is c_i = visible area before − after, and
R_I,est = Σ c_i / view area. The residue layout is random, so the pieces are treated as
independent draws: the standard error of R_I is sqrt(n) × SD(c_i) / view area. This covers
the noise of which pieces happen to lie in the disc's path, not that of the soil packing.
Prints R_I from summary.json beside R_I,est so the approximation can be judged, and the
measured R_I with the relative standard error of R_I,est (R_I,est differs from R_I by the
sampling of a 2 mm grid against the view's pixels).
"""
import json
import math
import re
import struct
import sys


def read_vtu(path, names=None):
    """The appended arrays of a tilth .vtu file by name (only `names`, if given)."""
    d = open(path, "rb").read()
    i = d.index(b"<AppendedData")
    j = d.index(b"_", i) + 1
    head = d[:i].decode()
    out = {}
    pat = r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="appended" offset="(\d+)"'
    for m in re.finditer(pat, head):
        t, name, nc, off = m.group(1), m.group(2), int(m.group(3) or 1), int(m.group(4))
        if names is not None and name not in names:
            continue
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

    # each piece as the renderer sees it: the points within its radius of the segment of
    # length L − D (a capsule), topped at the segment's height + √(r² − d²)
    caps = []
    for k, pid in enumerate(r["id"]):
        c, ax, length, rad = r["Points"][k], r["axis"][k], r["length"][k], r["radius"][k]
        half = 0.5 * length - rad
        caps.append((pid, [c[i] - half * ax[i] for i in range(3)], [c[i] + half * ax[i] for i in range(3)], rad))

    def top(cap, x, y):
        _, p, q, rad = cap
        dx, dy = q[0] - p[0], q[1] - p[1]
        l2 = dx * dx + dy * dy
        t = 0.0 if l2 < 1e-18 else max(0.0, min(1.0, ((x - p[0]) * dx + (y - p[1]) * dy) / l2))
        ex, ey = p[0] + t * dx - x, p[1] + t * dy - y
        d2 = ex * ex + ey * ey
        if d2 > rad * rad:
            return None
        return p[2] + t * (q[2] - p[2]) + math.sqrt(rad * rad - d2)

    h = 0.002
    shares = {}
    for k, cap in enumerate(caps):
        pid, p, q, rad = cap
        x0, x1 = min(p[0], q[0]) - rad, max(p[0], q[0]) + rad
        y0, y1 = min(p[1], q[1]) - rad, max(p[1], q[1]) + rad
        vis = 0.0
        x = x0 + 0.5 * h
        while x < x1:
            y = y0 + 0.5 * h
            while y < y1:
                z = top(cap, x, y)
                if z is not None and view[0][0] <= x <= view[1][0] and view[0][1] <= y <= view[1][1]:
                    hidden = covered(x, y, z)
                    if not hidden:
                        for m, other in enumerate(caps):
                            if m != k:
                                zo = top(other, x, y)
                                if zo is not None and (zo > z or (zo == z and m < k)):
                                    hidden = True
                                    break
                    if not hidden:
                        vis += h * h
                y += h
            x += h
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
