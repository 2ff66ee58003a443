"""Tuning trials of a heading baseline for the inboard kite (docs/pumping.md, "A depower that depowers").

  python scripts/tune_inboard_baseline.py '[{"depower_max": 0.8, "steer_limit": 0.1, "limit_high": 0.25}]'
      [--kite pumping-inboard] [--traces 5] [--wind gusty]

Each JSON object is one variant: depower_max (m, the task's throw) and GlideHeading's settings (below);
it flies the tuning traces (gusty 180 s, seeds from 5e9, never the test seeds) at the field station and
prints whole-cycle power, crash rate, cycles, traction power, reel-out factor and duty cycle
(kite_mj.power.assess_policy).

GlideHeading is HeadingBaseline with what the inboard kite asked for, as measured: its steering authority
grows with the tension (steer_limit at zero total tension, limit_high from limit_tension up: at 0.25 from
the zenith its rear line went slack and it luffed in the launch dive), a larger limit in the powered climb
(climb_limit), and in the depowered hold a depower that rises with the elevation above hold_elevation
(glide_depower there, glide_gain per rad) instead of full depower (the fully depowered kite parked at the
zenith lost its tension and fell).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from kite_mj.baselines import HeadingBaseline
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import assess_policy
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import FIELD_STATION
from kite_mj.wind import parse_wind

TUNING_SEED = 5_000_000_000  # HeadingBaseline's tuning traces, apart from every test set


@dataclasses.dataclass
class GlideHeading(HeadingBaseline):
    """HeadingBaseline with a tension-scheduled steering limit and an elevation-held depower (module docstring)."""

    limit_high: float = 0.25  # steering limit at and above limit_tension
    limit_tension: float = 300.0  # N, total line tension
    climb_limit: float = 0.2  # the powered climb's steering limit (at least)
    hold_elevation: float = 1.05  # rad, 60 deg
    glide_depower: float = 0.6  # of the throw, at hold_elevation
    glide_gain: float = 2.0  # of the throw per rad above it

    def steering_limit(self, inputs: np.ndarray, climbing: np.ndarray):
        tension = np.clip(inputs[:, 0] / self.limit_tension, 0.0, 1.0)  # total tension, N
        limit = self.steer_limit + tension * (self.limit_high - self.steer_limit)
        return np.where(climbing, np.maximum(limit, self.climb_limit), limit)

    def hold_depower(self, elevation: np.ndarray):
        return np.clip(self.glide_depower + self.glide_gain * (elevation - self.hold_elevation), 0.0, 1.0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("variants", help="a JSON list of objects: depower_max and GlideHeading settings")
    p.add_argument("--kite", default="pumping-inboard")
    p.add_argument("--traces", type=int, default=5)
    p.add_argument("--wind", default="gusty")
    args = p.parse_args(argv)
    try:
        variants = json.loads(args.variants)
        for v in variants:
            settings = {k: x for k, x in v.items() if k != "depower_max"}
            task = make_task("pumping", {**FIELD_STATION, "depower_max": v.get("depower_max", 0.8)})
            kite = Kite.build(dataclasses.replace(kite_geometry(args.kite), line_length=task.config.min_length))
            GlideHeading(kite.timestep, **settings)  # bad settings: one line, before any flight
            r, _ = assess_policy(kite, lambda n: GlideHeading(kite.timestep, **settings), task,
                                 parse_wind(args.wind), args.traces, 180.0, TUNING_SEED)
            print(f"{json.dumps(v)}: {r['cycle_power_mean']:.0f} W of whole cycles, crash rate {r['crash_rate']:.2f}, "
                  f"{r['cycles']:.1f} cycles, traction {r['traction_power']:.0f} W, reel-out factor "
                  f"{r['reel_out_factor']:.2f}, duty {r['duty_cycle']:.2f}", flush=True)
    except (ValueError, TypeError, json.JSONDecodeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
