"""Which replayed cycles miss, and with what do the misses go? (docs/v3.md, "The misses")

Reads a `kite-mj replay --summary` directory's summary.json and the cycle files, and prints per cycle the
reel-out and reel-in force errors beside the conditions: the wind at the kite (from its airspeed), the 6 m
wind, their ratio (the shear the log law would need), the 6 m wind's gustiness (std / mean), the measured
reel-out force, the start's elevation; then the rank correlation of the reel-out error with each. Then the
reel-out energy against the force: the measured force's covariance with the measured reel speed (the
winch follows the force) over the product of their means, c = mean((F - F_mean)(v - v_mean)) / (F_mean
v_mean) (the reel-out energy is the means' product times 1 + c), and the energy error a replayed force of
that error in its mean but no such covariance would give, (1 + force error) / (1 + c) - 1, beside the
replay's.

Run: python scripts/v3_misses.py SUMMARY_DIR CYCLE_DIR
"""

from __future__ import annotations

import argparse
import json
import pathlib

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
            "reel_out_s": float(ro.sum() * 0.1), "covariance_share": covariance_share(cycle)}


def covariance_share(cycle) -> float:
    """c: the measured reel-out force's covariance with the measured reel speed over the product of their
    means (module docstring)."""
    ro = cycle.mask(REEL_OUT)
    force, speed = cycle.ground_force[ro], cycle.reel_speed[ro]
    return float(np.mean((force - force.mean()) * (speed - speed.mean())) / (force.mean() * speed.mean()))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("summary_dir", type=pathlib.Path, help="a `kite-mj replay --summary` folder")
    p.add_argument("cycle_dir", type=pathlib.Path, help="the folder of the cycle files it replayed")
    args = p.parse_args()
    summary_dir, cycle_dir = args.summary_dir, args.cycle_dir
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
    print("\nreel-out energy: c, the measured force's covariance with the reel speed over the product of their means,"
          "\nand the energy error of the replay's mean force with no covariance with the reel speed,"
          "\n(1 + force error) / (1 + c) - 1, beside the replay's:")
    gaps = []
    for r in flown:
        uncorrelated = (1 + r["reel_out_force_err"]) / (1 + r["covariance_share"]) - 1
        gaps.append(abs(uncorrelated - r["reel_out_energy_err"]))
        print(f"  {r['cycle']}  c {r['covariance_share']:.3f}  force {r['reel_out_force_err']:+.3f}  "
              f"energy {r['reel_out_energy_err']:+.3f}  uncorrelated {uncorrelated:+.3f}")
    print(f"  median c {np.median([r['covariance_share'] for r in flown]):.3f}; median |uncorrelated - replayed| "
          f"{np.median(gaps):.4f}")
    crashed = [r for r in table if r["crashed"]]
    if crashed:
        print(f"\n{len(crashed)} crashed: " + ", ".join(r["cycle"] for r in crashed))
        for k in ("wind_at_kite", "wind_6m"):
            print(f"  {k}: crashed median {np.median([r[k] for r in crashed]):.2f}, flown median "
                  f"{np.median([r[k] for r in flown]):.2f}")


if __name__ == "__main__":
    main()
