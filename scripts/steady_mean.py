#!/usr/bin/env python3
"""Steady-window mean of a tool force in a tilth run, with the uncertainty of the mean.

    python3 scripts/steady_mean.py RUN_DIR [TOOL [FROM_M TO_M]]

Reads RUN_DIR/forces.csv and the steady window (travel range) of RUN_DIR/summary.json, or
the travel range FROM_M–TO_M when given.
For draft, lateral and vertical it prints the mean, the sample SD, n (rows in the window),
the effective sample size n_eff = n / (1 + 2 Σ ρ_k), with the autocorrelation ρ_k summed
up to the first lag where it turns negative (initial positive sequence), the standard
error SD/sqrt(n_eff), and as a cross-check the standard error from 8 block means
(SD of the block means / sqrt(8)). Also R_I from summary.json.
"""
import csv
import json
import math
import sys


def stats(x):
    n = len(x)
    m = sum(x) / n
    var = sum((v - m) ** 2 for v in x) / (n - 1)
    sd = math.sqrt(var)
    # autocorrelation, summed to the first non-positive lag
    c0 = sum((v - m) ** 2 for v in x) / n
    tau = 1.0
    for k in range(1, n // 2):
        ck = sum((x[i] - m) * (x[i + k] - m) for i in range(n - k)) / n
        rho = ck / c0
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    n_eff = n / tau
    nb = 8
    size = n // nb
    blocks = [sum(x[b * size:(b + 1) * size]) / size for b in range(nb)]
    bm = sum(blocks) / nb
    bsd = math.sqrt(sum((b - bm) ** 2 for b in blocks) / (nb - 1))
    return dict(mean=m, sd=sd, n=n, n_eff=n_eff, se=sd / math.sqrt(n_eff), se_blocks=bsd / math.sqrt(nb))


def main():
    run = sys.argv[1]
    tool = sys.argv[2] if len(sys.argv) > 2 else "disc"
    summary = json.load(open(f"{run}/summary.json"))
    t = next(t for t in summary["tools"] if t["name"] == tool)
    lo, hi = t["window_m"]
    if len(sys.argv) > 4:
        lo, hi = float(sys.argv[3]), float(sys.argv[4])
    rows = list(csv.DictReader(open(f"{run}/forces.csv")))
    sel = [r for r in rows if lo <= float(r[f"{tool}_travel_m"]) <= hi]
    out = {"window_m": [lo, hi]}
    for q in ["draft", "lateral", "vertical"]:
        out[q] = stats([float(r[f"{tool}_{q}_N"]) for r in sel])
        s = out[q]
        print(
            f"{q:8s} mean {s['mean']:8.2f} N  SD {s['sd']:7.2f}  n {s['n']}  n_eff {s['n_eff']:6.1f}  "
            f"SE {s['se']:6.2f} N  (8 block means: SE {s['se_blocks']:6.2f} N)  (summary.json: {t[q + '_n']['mean']:.2f} over {t['window_m'][0]:.3f}-{t['window_m'][1]:.3f} m)"
        )
    res = summary.get("residue")
    if res:
        print(f"R_I {res['incorporation_rate_percent']:.4f} %  (before {res['before']['residue_pixels']} px, after "
              f"{res['after']['residue_pixels']} px of {res['before']['total_pixels']})")
    print(f"window {lo:.3f}-{hi:.3f} m")


if __name__ == "__main__":
    main()
