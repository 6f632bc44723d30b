#!/usr/bin/env python3
"""How the residue of a tilth run comes to rest after the pass (issue 15, the tracer end
state):

    python3 scripts/residue_settling.py RUN_DIR [FROM_TIME_S]

1. Per VTK frame from FROM_TIME_S on (default: the end of the tool's stage, from
   summary.json `residue.pass_end.time_s`, else 0): the largest and the mean centroid speed
   of the residue pieces (tracers included), the largest tracer speed, and the largest soil
   sphere speed (vtk/residue_*.vtu, vtk/spheres_*.vtu; frames.pvd gives the times).
2. Per tracer, from tracers.csv: the position at FROM_TIME_S and at the last sample, the
   change between them (mm), and the last time the tracer was more than 1 mm from its final
   position (when it came to rest, to the sampling interval).
"""
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ri_pieces import read_vtu  # noqa: E402  (the one .vtu reader of these scripts)




def frames(run):
    text = open(f"{run}/frames.pvd").read()
    seen = {}
    for m in re.finditer(r'timestep="([^"]+)"[^>]*file="vtk/spheres_(\d+)\.vtu"', text):
        seen[int(m.group(2))] = float(m.group(1))
    return sorted(seen.items())


def main():
    run = sys.argv[1]
    summary = json.load(open(f"{run}/summary.json"))
    res = summary.get("residue") or {}
    if len(sys.argv) > 2:
        t0 = float(sys.argv[2])
    else:
        t0 = (res.get("pass_end") or {}).get("time_s", 0.0)
    print(f"run {run}: 'after' taken at the end of stage '{res.get('after_stage')}', from t = {t0:.4f} s")
    print("frame  t [s]   t-t0 [s]  residue max  mean [m/s]  tracer max  soil max [m/s]")
    for k, t in frames(run):
        if t < t0 - 1e-9:
            continue
        r = read_vtu(f"{run}/vtk/residue_{k:05d}.vtu", {"speed", "tracer"})
        s = read_vtu(f"{run}/vtk/spheres_{k:05d}.vtu", {"speed"})
        sp = r["speed"]
        tr = [v for v, tag in zip(sp, r["tracer"]) if tag > 0]
        print(
            f"{k:5d}  {t:.4f}  {t - t0:8.4f}  {max(sp):11.4f}  {sum(sp) / len(sp):10.4f}  "
            f"{max(tr) if tr else float('nan'):10.4f}  {max(s['speed']):10.4f}"
        )
    rows = {}
    for line in open(f"{run}/tracers.csv").read().splitlines()[1:]:
        f = line.split(",")
        rows.setdefault(f[1], []).append((float(f[2]), float(f[4]), float(f[5]), float(f[6])))
    print("tracer  change from t0 to the end (mm: dx, dy, dz, |d|)   at rest (within 1 mm of the end) from t [s]")
    for name, rs in rows.items():
        at0 = min(rs, key=lambda r: abs(r[0] - t0))
        end = rs[-1]
        d = [1e3 * (end[c] - at0[c]) for c in (1, 2, 3)]
        still = end[0]
        for r in reversed(rs):
            if math.dist(r[1:], end[1:]) > 1e-3:
                break
            still = r[0]
        print(
            f"{name:6s}  {d[0]:+8.1f} {d[1]:+8.1f} {d[2]:+8.1f} {math.hypot(*d):8.1f}   {still:.4f} "
            f"(t - t0 = {still - t0:.4f})"
        )


if __name__ == "__main__":
    main()
