"""The pumping task's two hand-written baselines (kite_mj.baselines) on the same unseen traces.

  python scripts/compare_baselines.py --traces 20 --station default field
  python scripts/compare_baselines.py --traces 20 --station field --kite pumping-inboard --depower-max 0.8
prints one markdown row per station and baseline: whole-cycle power (mean and worst flight), crash rate,
whole cycles per flight, and the medians of traction power, reel-out factor and duty cycle
(kite_mj.power.assess_policy), on gusty 180 s traces from kite_mj.tasks.pumping.TEST_SEED.

Stations (PumpingConfig options):
  default  the task's defaults (reel-out factor law, fixed reel-in band), 25-50 m
  field    the ground station of real systems (issue 20): WinchControllers.jl's force-controlled
           reel-out (reel_out_law "force") and a reel-in band scaled with the wind's dynamic pressure
           (retraction_reference_wind 8 m/s), no transition hold, 25-50 m
  field75  the same on a 25-75 m stroke
The kite flies from the zenith with its line at min_length.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from kite_mj.baselines import FlightPathBaseline, HeadingBaseline
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import assess_policy
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import FIELD_STATION, TEST_SEED
from kite_mj.wind import parse_wind

STATIONS = {"default": {}, "field": FIELD_STATION, "field75": {**FIELD_STATION, "max_length": 75.0}}


def baselines(kite, task):
    """name -> make_policy(n) for both baselines on this kite and task."""
    c = task.config
    return {"heading": lambda n: HeadingBaseline(kite.timestep),
            "flightpath": lambda n: FlightPathBaseline(kite.timestep, c.min_length)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traces", type=int, default=20)
    p.add_argument("--seconds", type=float, default=180.0)
    p.add_argument("--first-seed", type=int, default=TEST_SEED)
    p.add_argument("--station", nargs="+", choices=sorted(STATIONS), default=["default", "field"])
    p.add_argument("--kite", help="a geometry.KITES variant (default: the pumping task's)")
    p.add_argument("--depower-max", type=float, help="the depower throw, m (default: the task's)")
    args = p.parse_args(argv)
    try:
        return _compare(args)
    except ValueError as err:  # a bad --kite or --depower-max: one line, not a traceback
        print(f"error: {err}", file=sys.stderr)
        return 2


def _compare(args) -> int:
    print("| station | baseline | whole cycles, mean (W) | worst flight (W) | crash rate | cycles per flight | "
          "traction power (W) | reel-out factor | duty cycle |")
    print("|---|---|---|---|---|---|---|---|---|")
    for station in args.station:
        options = dict(STATIONS[station])
        if args.depower_max is not None:
            options["depower_max"] = args.depower_max
        task = make_task("pumping", options)
        geometry = kite_geometry(args.kite or task.kite)
        kite = Kite.build(dataclasses.replace(geometry, line_length=task.config.min_length))
        for name, make in baselines(kite, task).items():
            r, _ = assess_policy(kite, make, task, parse_wind("gusty"), args.traces, args.seconds, args.first_seed)
            print(f"| {station} | {name} | {r['cycle_power_mean']:.0f} | {r['cycle_power_min']:.0f} | "
                  f"{r['crash_rate']:.2f} | {r['cycles']:.1f} | {r['traction_power']:.0f} | "
                  f"{r['reel_out_factor']:.2f} | {r['duty_cycle']:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
