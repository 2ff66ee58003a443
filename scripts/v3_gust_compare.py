"""The V3's hand-written controller and an evolved one, steady wind against gusts, on the same cycle starts.

    python scripts/v3_gust_compare.py results/v3/gusts results/v3/evolved-steering/assessment.json \
        --controller v3_steering_seed1

GUSTS: a folder with `hand-written/cycles/` and `CONTROLLER/cycles/` (scripts/v3_pumping.py cycles --gusts,
one JSON a cycle start, 300 s; --controller names the subfolder, needed when there is more than one
besides hand-written/); ASSESSMENT: the evolved run's
assessment.json (scripts/evolve_v3.py assess, the same starts in the steady wind, 300 s, both controllers).
Over the assessment's starts (those the run did not train on) prints, per controller and wind, the crashes,
the median whole-cycle power (over the flights that closed one) and reel-out power; then, in gusts, the
evolved controller against the hand-written one start by start.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np

from kite_mj.stats import finite_median


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("gusts", type=pathlib.Path)
    p.add_argument("assessment", type=pathlib.Path)
    p.add_argument("--controller", help="the evolved controller's subfolder of GUSTS")
    args = p.parse_args(argv)
    gusts, assessment = args.gusts, args.assessment
    steady = {r["cycle"]: r for r in json.loads(assessment.read_text())["rows"]}
    names = sorted(steady)
    evolved = [d.name for d in sorted(gusts.iterdir()) if d.is_dir() and d.name != "hand-written"]
    if args.controller:
        if args.controller not in evolved:
            p.error(f"{gusts} has no folder {args.controller}/ (it has {', '.join(evolved) or 'none'})")
        evolved = [args.controller]
    if len(evolved) != 1:
        p.error(f"{gusts} holds {len(evolved)} evolved controllers' folders ({', '.join(evolved)}): name one "
                "with --controller")
    gusty = {}
    for who in ("hand-written", evolved[0]):
        rows = {p.stem: json.loads(p.read_text()) for p in (gusts / who / "cycles").glob("*.json")}
        missing = [n for n in names if n not in rows]
        if missing:
            p.error(f"{gusts / who} has no gusty flight from {', '.join(missing)}")
        gusty[who] = rows
    print(f"{len(names)} cycle starts, 300 s each:")
    print("| controller | wind | crashes | whole cycles (kW, median) | closed one | reel-out (kW, median) |")
    print("|---|---|---|---|---|---|")
    for who, key in (("hand-written", "hand_written"), (evolved[0], "champion")):
        s = [steady[n][key] for n in names]
        g = [gusty[who][n] for n in names]
        print(f"| {who} | steady | {sum(r['crashed'] for r in s)} | {finite_median([r['whole_cycle_power'] for r in s]) / 1e3:.2f} | "
              f"{sum(np.isfinite(r['whole_cycle_power']) for r in s)} | {finite_median([r['reel_out_power'] for r in s]) / 1e3:.2f} |")
        print(f"| {who} | gusts | {sum(r['crashed'] for r in g)} | {finite_median([r['cycle_power_W'] for r in g]) / 1e3:.2f} | "
              f"{sum(np.isfinite(r['cycle_power_W']) for r in g)} | {finite_median([r['reel_out_power_W'] for r in g]) / 1e3:.2f} |")
    h, c = gusty["hand-written"], gusty[evolved[0]]
    both = [n for n in names if np.isfinite(h[n]["cycle_power_W"]) and np.isfinite(c[n]["cycle_power_W"])]
    whole = np.array([c[n]["cycle_power_W"] / h[n]["cycle_power_W"] for n in both])
    reel_out = np.array([c[n]["reel_out_power_W"] / h[n]["reel_out_power_W"] for n in names])
    print(f"in gusts, {evolved[0]} over the hand-written controller: whole cycles better on {(whole > 1).sum()} of the "
          f"{len(both)} starts where both closed one (median ratio {np.median(whole):.3f}, {whole.min():.3f}-"
          f"{whole.max():.3f}); reel-out better on {(reel_out > 1).sum()} of {len(names)} (median {np.median(reel_out):.3f})")
    motors = [c[n].get("cycle_motor_power_W", math.nan) for n in names]
    if np.isfinite(motors).any():  # flights made since the motors were metered
        print(f"{evolved[0]}'s KCU motors in gusts: median {finite_median(motors):.0f} W over the whole cycles")
    metered = [n for n in both if all(math.isfinite(r[n].get("cycle_motor_power_W", math.nan)) for r in (h, c))]
    if metered:  # both controllers' gust flights metered: the comparison net of the motors
        def net(r, n):
            return r[n]["cycle_power_W"] - r[n]["cycle_motor_power_W"]

        better = sum(net(c, n) > net(h, n) for n in metered)
        ratio = np.array([net(c, n) / net(h, n) for n in metered if net(h, n) > 0])  # a ratio only over a gain
        print(f"net of the KCU's motors, over the {len(metered)} starts where both closed a whole cycle with their "
              f"motors metered: {evolved[0]} better on {better} (median ratio {np.median(ratio):.3f}, "
              f"{ratio.min():.3f}-{ratio.max():.3f}, over the {len(ratio)} where the hand-written net is positive); "
              f"motors median {finite_median([c[n]['cycle_motor_power_W'] for n in metered]):.0f} W against the "
              f"hand-written controller's {finite_median([h[n]['cycle_motor_power_W'] for n in metered]):.0f} W")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
