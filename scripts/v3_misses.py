"""Which replayed cycles miss, and with what do the misses go? (docs/v3.md, "The misses")

Reads a `kite-mj replay --summary` directory's summary.json and the cycle files, and prints per cycle the
reel-out and reel-in force errors beside the conditions: the wind at the kite (from its airspeed), the 6 m
wind, their ratio (the shear the log law would need), the 6 m wind's gustiness (std / mean), the measured
reel-out force, the start's elevation; then the rank correlation of the reel-out error with each.

Run: python scripts/v3_misses.py SUMMARY_DIR CYCLE_DIR
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np
from scipy.stats import spearmanr

from kite_mj.flightdata import REEL_OUT, cycle_files, load_cycle
from kite_mj.windprofile import WindProfile


def conditions(cycle) -> dict:
    ro = cycle.mask(REEL_OUT)
    z = float(np.median(cycle.position[ro, 2]))
    v6 = float(cycle.wind_speed_6m[ro].mean())
    return {"wind_6m": v6, "gust_6m": float(cycle.wind_speed_6m[ro].std() / v6),
            "log_law_at_kite": v6 * float(WindProfile().factor(z)), "force_measured_kN": float(
                cycle.ground_force[ro].mean() / 1e3), "start_elevation_deg": float(np.degrees(cycle.elevation[0])),
            "reel_out_s": float(ro.sum() * 0.1)}


def main() -> None:
    summary_dir, cycle_dir = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    rows = {r["cycle"]: r for r in json.loads((summary_dir / "summary.json").read_text())["rows"]}
    table = []
    for path in cycle_files(cycle_dir):
        c = load_cycle(path)
        if c.name in rows:
            table.append(rows[c.name] | conditions(c))
    keys = ("wind_at_kite", "wind_6m", "log_law_at_kite", "gust_6m", "force_measured_kN", "start_elevation_deg",
            "reel_out_s")
    print("cycle          ro_err  ri_err  crash  " + "  ".join(f"{k[:14]:>14s}" for k in keys))
    for r in table:
        print(f"{r['cycle']}  {r['reel_out_force_err']:+.2f}  {r['reel_in_force_err']:+.2f}  {str(r['crashed'])[0]:>5s}  "
              + "  ".join(f"{r[k]:14.2f}" for k in keys))
    flown = [r for r in table if not r["crashed"]]
    print(f"\nSpearman rank correlation with the reel-out force error, {len(flown)} cycles flown to the end:")
    for k in keys:
        rho, p = spearmanr([r[k] for r in flown], [r["reel_out_force_err"] for r in flown])
        print(f"  {k:22s} rho {rho:+.2f}  (p {p:.3f})")
    crashed = [r for r in table if r["crashed"]]
    if crashed:
        print(f"\n{len(crashed)} crashed: " + ", ".join(r["cycle"] for r in crashed))
        for k in ("wind_at_kite", "wind_6m"):
            print(f"  {k}: crashed median {np.median([r[k] for r in crashed]):.2f}, flown median "
                  f"{np.median([r[k] for r in flown]):.2f}")


if __name__ == "__main__":
    main()
