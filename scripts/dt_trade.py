#!/usr/bin/env python3
"""The dt trade of docs/accuracy.md from the summaries of studies/dt/*.toml (see scripts/dt-trade.sh).

Usage: dt_trade.py DIR   (DIR/sumDT/ holds `pucker-analyze summarize` output for each dt)

For each layout and each quantity O (A/A0, E/N, <m_st^2> at T = 0.15 and 0.3; alpha_T over
Delta T = 0.02 centred there; T_c(L) of the chi' peak), fits O(dt) = O_0 + c dt^2 by weighted least
squares through the five time steps, with errors from the independent runs (jackknife over runs,
written by summarize), and prints Markdown tables: per dt the value, its difference from O_0 in
units of the combined error, and the fitted bias c dt^2 with its error; per quantity O_0, c and
chi^2/dof. alpha_T(T) = (<A>(T + 0.01) - <A>(T - 0.01)) / (A0 * 0.02), its error from the two
temperatures' independent runs.
"""
import csv
import math
import sys
from pathlib import Path

DTS = [0.0005, 0.001, 0.002, 0.004, 0.005]
LAYOUTS = ["positive", "negative"]
TEMPS = [0.15, 0.3]
# (summary folder, layout) -> how its T_c(L) was found: reweighted or grid (peaks.csv).
METHODS = {}


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def measure(summary):
    """{(layout, quantity): (value, error)} of one dt's summary folder."""
    obs = {(r["layout"], round(float(r["temperature"]), 4)): r for r in rows(summary / "observables.csv") if r["n_side"] == "24"}
    out = {}
    for layout in LAYOUTS:
        for t in TEMPS:
            r = obs[(layout, t)]
            for name, col in [("A/A0", "area_ratio"), ("E/N", "energy_per_node"), ("<m^2>", "m2")]:
                out[(layout, f"{name} T={t}")] = (float(r[col]), float(r[col + "_err"]))
            lo, hi = obs[(layout, round(t - 0.01, 4))], obs[(layout, round(t + 0.01, 4))]
            alpha = (float(hi["area_ratio"]) - float(lo["area_ratio"])) / 0.02
            err = math.hypot(float(hi["area_ratio_err"]), float(lo["area_ratio_err"])) / 0.02
            out[(layout, f"alpha_T T={t}")] = (alpha, err)
        peaks = {r["layout"]: r for r in rows(summary / "peaks.csv") if r["n_side"] == "24"}
        p = peaks[layout]
        out[(layout, "T_c(L)")] = (float(p["tc_l"]), float(p["tc_l_err"]))
        METHODS[(summary.name, layout)] = p["method"]
    return out


def fit(points):
    """Weighted least squares of y = a + c x through (x, y, sigma): a, c, their errors, chi^2, dof."""
    w = [1 / s**2 for _, _, s in points]
    sw = sum(w)
    sx = sum(wi * x for wi, (x, _, _) in zip(w, points))
    sxx = sum(wi * x * x for wi, (x, _, _) in zip(w, points))
    sy = sum(wi * y for wi, (_, y, _) in zip(w, points))
    sxy = sum(wi * x * y for wi, (x, y, _) in zip(w, points))
    det = sw * sxx - sx * sx
    a = (sxx * sy - sx * sxy) / det
    c = (sw * sxy - sx * sy) / det
    var_a, var_c, cov = sxx / det, sw / det, -sx / det
    chi2 = sum(wi * (y - a - c * x) ** 2 for wi, (x, y, _) in zip(w, points))
    return a, c, math.sqrt(var_a), math.sqrt(var_c), cov, chi2, len(points) - 2


def main():
    root = Path(sys.argv[1])
    data = {dt: measure(root / f"sum{dt}") for dt in DTS}
    keys = list(data[DTS[0]].keys())
    print("| layout | quantity | O_0 (dt → 0) | c (O = O_0 + c·dt²) | χ²/dof |")
    print("|---|---|---|---|---|")
    fits = {}
    for key in keys:
        pts = [(dt * dt, *data[dt][key]) for dt in DTS]
        a, c, ea, ec, cov, chi2, dof = fit(pts)
        fits[key] = (a, c, ea, ec, cov)
        print(f"| {key[0]} | {key[1]} | {a:.6g} ± {ea:.2g} | {c:.4g} ± {ec:.2g} | {chi2:.1f}/{dof} |")
    print()
    print("Per dt: value ± error from 8 runs; Δ/σ = (value − O_0)/√(σ² + σ_0²); bias = c·dt² ± σ_c·dt².")
    print()
    header = "| layout | quantity | " + " | ".join(f"dt = {dt}" for dt in DTS) + " |"
    print(header)
    print("|---|---|" + "---|" * len(DTS))
    for key in keys:
        a, c, ea, ec, _ = fits[key]
        cells = []
        for dt in DTS:
            v, e = data[dt][key]
            z = (v - a) / math.hypot(e, ea)
            method = f", {METHODS[(f'sum{dt}', key[0])]}" if key[1] == "T_c(L)" else ""
            cells.append(f"{v:.5g} ± {e:.2g} (Δ/σ {z:+.1f}; bias {c * dt * dt:+.2g} ± {ec * dt * dt:.1g}{method})")
        print(f"| {key[0]} | {key[1]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
