"""The pumping task's two hand-written baselines (kite_mj.baselines) on the same unseen traces.

  python scripts/compare_baselines.py --traces 20 --station default field
  python scripts/compare_baselines.py --traces 20 --station field --kite pumping-inboard --depower-max 0.8
  python scripts/compare_baselines.py --traces 20 --station field100 --seconds 360 --start-elevation 45 \
      --baseline-option target_elevation=0.5
prints one markdown row per station and baseline: whole-cycle power (mean and worst flight), crash rate,
whole cycles per flight, and the medians of traction power, reel-out factor and duty cycle
(kite_mj.power.assess_policy), on gusty 180 s traces from kite_mj.tasks.pumping.TEST_SEED (--seconds,
--first-seed: others). --baseline-option KEY=VALUE sets a field of both baselines (each that has it).
--records DIR writes each row's flight record as DIR/STATION-BASELINE.npz (for scripts/traction_geometry.py).

Stations (PumpingConfig options):
  default  the task's defaults (reel-out factor law, fixed reel-in band), 25-50 m
  field    the ground station of real systems (issue 20): WinchControllers.jl's force-controlled
           reel-out (reel_out_law "force") and a reel-in band scaled with the wind's dynamic pressure
           (retraction_reference_wind 8 m/s), no transition hold, 25-50 m
  field75  the same on a 25-75 m stroke
  field100 the field station on a 50-100 m stroke with the reel-in speed at 2.25 m/s, the fastest at which
           the depowered kite held the downwind side reeled in from 50 m in steady 8 m/s
           (measure_pumping.py --reel-in-cap, docs/power.md): at 4 m/s the longer lines' retraction carried
           it over the zenith and it fell
  field100-wind  the same with the reel-in at most 0.28 x the wind (reel_in_wind_ratio: 2.25 m/s at 8 m/s,
           less in a lull, where the fixed 2.25 m/s carried the depowered kite over the zenith)
The kite flies from the zenith (or --start-elevation deg, straight downwind) with its line at min_length.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

import numpy as np

from kite_mj.baselines import FlightPathBaseline, HeadingBaseline
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import assess_policy
from kite_mj.rollout import start_positions
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import FIELD_STATION, TEST_SEED
from kite_mj.wind import parse_wind

STATIONS = {"default": {}, "field": FIELD_STATION, "field75": {**FIELD_STATION, "max_length": 75.0},
            "field100": {**FIELD_STATION, "min_length": 50.0, "max_length": 100.0, "reel_in_speed": 2.25}}
STATIONS["field100-wind"] = {**STATIONS["field100"], "reel_in_wind_ratio": 0.28}


def baselines(kite, task, settings: dict | None = None):
    """name -> make_policy(n) for both baselines on this kite and task; `settings` (field -> value) go to
    each baseline that has the field."""
    c, settings = task.config, settings or {}
    return {"heading": lambda n: HeadingBaseline(kite.timestep, **_own(HeadingBaseline, settings)),
            "flightpath": lambda n: FlightPathBaseline(kite.timestep, c.min_length,
                                                       **_own(FlightPathBaseline, settings))}


def _own(cls, settings: dict) -> dict:
    """The settings that are fields of baseline class `cls`."""
    return {k: v for k, v in settings.items() if k in {f.name for f in dataclasses.fields(cls)}}


def _settings(pairs: list[str]) -> dict:
    settings = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        try:
            settings[key] = float(value)
        except ValueError:
            sep = ""
        if not sep or not key:
            raise ValueError(f"--baseline-option must be KEY=NUMBER, got {pair!r}")
    known = {f.name for cls in (HeadingBaseline, FlightPathBaseline) for f in dataclasses.fields(cls)} - {
        "timestep", "min_length"}  # (the kite's and the station's)
    unknown = sorted(set(settings) - known)
    if unknown:
        raise ValueError(f"--baseline-option {unknown[0]}: not a field of either baseline; allowed: "
                         f"{', '.join(sorted(known))}")
    HeadingBaseline(0.004, **_own(HeadingBaseline, settings))  # bad values: one line, before any flight
    FlightPathBaseline(0.004, 25.0, **_own(FlightPathBaseline, settings))
    return settings


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traces", type=int, default=20)
    p.add_argument("--seconds", type=float, default=180.0)
    p.add_argument("--first-seed", type=int, default=TEST_SEED)
    p.add_argument("--station", nargs="+", choices=sorted(STATIONS), default=["default", "field"])
    p.add_argument("--kite", help="a geometry.KITES variant (default: the pumping task's)")
    p.add_argument("--depower-max", type=float, help="the depower throw, m (default: the task's)")
    p.add_argument("--start-elevation", type=float, default=90.0, help="deg, straight downwind (90: the zenith)")
    p.add_argument("--baseline-option", action="append", default=[], metavar="KEY=VALUE",
                   help="a baseline setting, e.g. target_elevation=0.5 (rad); repeatable")
    p.add_argument("--records", metavar="DIR", help="write each row's flight record as DIR/STATION-BASELINE.npz")
    args = p.parse_args(argv)
    try:
        if not 0 < args.start_elevation <= 90:
            raise ValueError(f"--start-elevation must be in (0, 90] deg, got {args.start_elevation}")
        if args.traces < 1 or not args.seconds > 0:
            raise ValueError(f"need --traces >= 1 and --seconds > 0, got {args.traces} and {args.seconds}")
        args.settings = _settings(args.baseline_option)
        stations = [_station(name, args) for name in args.station]  # every bad input said before any flight
        if args.records:
            pathlib.Path(args.records).mkdir(parents=True, exist_ok=True)
        return _compare(args, stations)
    except ValueError as err:  # a bad --kite, --depower-max or setting: one line, not a traceback
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"error: cannot write --records {args.records}: {err.strerror or err}", file=sys.stderr)
        return 2


def _station(name: str, args):
    """(name, task, kite, start pose) of station `name` with the command line's options."""
    options = dict(STATIONS[name])
    if args.depower_max is not None:
        options["depower_max"] = args.depower_max
    task = make_task("pumping", options)
    kite = Kite.build(task.fit_geometry(kite_geometry(args.kite or task.kite)))
    start = None if args.start_elevation == 90 else start_positions(kite, 0.0, math.radians(args.start_elevation))
    return name, task, kite, start


def _compare(args, stations) -> int:
    print("| station | baseline | whole cycles, mean (W) | worst flight (W) | crash rate | cycles per flight | "
          "traction power (W) | reel-out factor | duty cycle |")
    print("|---|---|---|---|---|---|---|---|---|")
    for station, task, kite, start in stations:
        for name, make in baselines(kite, task, args.settings).items():
            r, record = assess_policy(kite, make, task, parse_wind("gusty"), args.traces, args.seconds,
                                      args.first_seed, qpos0=start)
            print(f"| {station} | {name} | {r['cycle_power_mean']:.0f} | {r['cycle_power_min']:.0f} | "
                  f"{r['crash_rate']:.2f} | {r['cycles']:.1f} | {r['traction_power']:.0f} | "
                  f"{r['reel_out_factor']:.2f} | {r['duty_cycle']:.2f} |", flush=True)
            if args.records:
                np.savez_compressed(pathlib.Path(args.records) / f"{station}-{name}.npz", **record)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
