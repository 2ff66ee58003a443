"""The wind the V3 measured with its own Pitot, by height, against the replay's default (docs/v3.md, "The wind
the kite measured").

For each cycle file in FLIGHTDATA it prints:
  - the kite-profile (kite_mj.windprofile.kite_profile): the wind speed in each 25 m band of height the kite
    flew through, and the 6 m anemometer's mean;
  - the median height of the reel-out and of the reel-in;
  - the reel-in's airspeed, measured (the Pitot's mean) and as each wind gives it with the measured kite
    velocity: the 'kite' source (one wind fitted over the reel-out, carried up by the cited log law) and the
    kite-profile;
  - with --summary DIR (a `kite-mj replay --summary` folder, its per-cycle JSONs): the replay's reel-in force
    error, and at the end the Spearman correlation over the cycles not crashed of that error with the ratio of
    the reel-in airspeed the 'kite' wind gives to the measured one.

Run: python scripts/v3_wind_profile.py FLIGHTDATA [--summary DIR]
"""

from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from kite_mj.flightdata import REEL_IN, REEL_OUT, cycle_files, cycle_name, load_cycle
from kite_mj.replay import metrics_path
from kite_mj.windprofile import WindProfile, kite_profile, reference_speed


def airspeed_given(profile: WindProfile, cycle, mask) -> float:
    """m/s: the mean over `mask` of |W(z) - v_k|, W the profile's horizontal wind at the measured heights."""
    w = reference_speed(profile, cycle)[mask] * profile.factor(cycle.position[mask, 2])[:, None]
    rel = np.concatenate([w - cycle.velocity[mask, :2], -cycle.velocity[mask, 2:3]], axis=1)
    return float(np.mean(np.linalg.norm(rel, axis=1)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("flightdata", type=pathlib.Path)
    p.add_argument("--summary", type=pathlib.Path, help="a replay summary's folder: its reel-in force errors")
    args = p.parse_args(argv)
    log = WindProfile(source="kite")
    ratios, errors = [], []
    for path in cycle_files(args.flightdata):
        cycle, name = load_cycle(path), cycle_name(path)
        ro, ri = cycle.mask(REEL_OUT), cycle.mask(REEL_IN)
        table = kite_profile(cycle)
        w6 = float(np.linalg.norm(reference_speed(table, cycle)[0]))  # the table's speed at 6 m
        bands = " ".join(f"{h:.0f}:{w6 * f:.1f}" for h, f in zip(table.heights[2:], table.factors[2:]))
        measured = float(np.mean(cycle.airspeed[ri]))
        by_log = airspeed_given(log, cycle, ri)
        by_profile = airspeed_given(table, cycle, ri)
        line = (f"{name}: 6 m {w6:.1f} m/s; bands (m:m/s) {bands}; median height reel-out "
                f"{np.median(cycle.position[ro, 2]):.0f} m, reel-in {np.median(cycle.position[ri, 2]):.0f} m; "
                f"reel-in airspeed measured {measured:.1f}, by the 'kite' wind {by_log:.1f}, by the kite-profile "
                f"{by_profile:.1f} m/s")
        if args.summary:
            m = json.loads(metrics_path(args.summary, name).read_text())
            err = m["phases"]["reel-in"]["force_mean_rel_error"]
            line += f"; replayed reel-in force {err:+.0%}" + (" (crashed)" if m["crashed"] else "")
            if not m["crashed"]:
                ratios.append(by_log / measured)
                errors.append(err)
        print(line)
    if ratios:
        from scipy.stats import spearmanr

        rho = spearmanr(ratios, errors)
        print(f"over {len(ratios)} cycles not crashed: Spearman of the reel-in force error with the 'kite' wind's "
              f"reel-in airspeed over the measured {rho.statistic:+.2f} (p {rho.pvalue:.1g}); that ratio's median "
              f"{np.median(ratios):.2f} (least {min(ratios):.2f}, most {max(ratios):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
