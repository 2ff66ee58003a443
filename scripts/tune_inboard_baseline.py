"""Tuning trials of a hand-written baseline for the inboard kite (docs/pumping.md, "A depower that depowers").

  python scripts/tune_inboard_baseline.py '[{"depower_max": 0.8, "steer_limit": 0.1, "limit_high": 0.25}]'
      [--kite pumping-inboard] [--traces 5] [--wind gusty] [--base heading|flightpath] [--start-elevation DEG]
      [--seconds 180]

Each JSON object is one variant: depower_max (m, the task's throw), "task" (more pumping-task options, e.g.
{"reel_in_speed": 2.0}) and the baseline's settings (GlideHeading's or GlidePath's, below); it flies the
tuning traces (gusty, 180 s or --seconds, seeds from 5e9, never the test seeds) at the field station, from the zenith or
from --start-elevation deg straight downwind, and prints whole-cycle power, crash rate, cycles, traction
power, reel-out factor and duty cycle (kite_mj.power.assess_policy).

GlideHeading is HeadingBaseline with what the inboard kite asked for, as measured: its steering authority
grows with the tension (steer_limit at zero total tension, limit_high from limit_tension up: at 0.25 from
the zenith its rear line went slack and it luffed in the launch dive), a larger limit in the powered climb
(climb_limit), and in the depowered hold a depower that rises with the elevation above hold_elevation
(glide_depower there, glide_gain per rad) instead of full depower (the fully depowered kite parked at the
zenith lost its tension and fell).

GlidePath (--base flightpath) is FlightPathBaseline with the retraction's depower at retraction_depower of
the throw, the commanded depower changed by at most depower_rate of the throw per second both ways (0: at
once, through the motor's lag alone), the retraction's depower kept into traction until the elevation first
falls below repower_elevation, in traction below slow_speed (its speed estimate, m/s) a steering limit of
slow_steer_limit (it only tightens FlightPathBaseline's steer_limit), and in the depowered hold a steering
limit of hold_steer_limit (which may be wider).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

import math

from kite_mj.baselines import COMMAND_LIMIT, PHASE_INPUT, FlightPathBaseline, HeadingBaseline
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import assess_policy
from kite_mj.rollout import start_positions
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


@dataclasses.dataclass
class GlidePath(FlightPathBaseline):
    """FlightPathBaseline with a partial, rate-limited depower and a guarded repower (module docstring)."""

    retraction_depower: float = 1.0  # of the throw
    depower_rate: float = 0.0  # of the throw per s; 0: no limit
    repower_elevation: float = math.pi / 2  # rad: the zenith, i.e. off
    slow_steer_limit: float = 1.0  # 1: off (the command's range is +-0.5)
    slow_speed: float = 10.0  # m/s
    hold_steer_limit: float = 0.0  # the depowered hold's steering limit; 0: steer_limit's

    def __post_init__(self):
        super().__post_init__()
        problems = [f"{name} must be in [{low:g}, {high:g}], got {getattr(self, name)}"
                    for name, low, high in (("retraction_depower", 0, 1), ("depower_rate", 0, math.inf),
                                            ("slow_steer_limit", 0, 1), ("slow_speed", 0, math.inf),
                                            ("hold_steer_limit", 0, COMMAND_LIMIT))
                    if not low <= getattr(self, name) <= high]
        if problems:
            raise ValueError("GlidePath: " + "; ".join(problems))

    def reset(self, n_kites: int) -> None:
        super().reset(n_kites)
        self.depower_now = np.zeros(n_kites)  # of the throw
        self.keeping = np.zeros(n_kites, bool)  # the retraction's depower still kept in traction

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        out = super().__call__(time, inputs)  # sets self.depowered (the retraction's latch) and the steering
        traction = inputs[:, PHASE_INPUT] < 0.5
        self.keeping = self.depowered | (self.keeping & (self.angles[:, 1] > self.repower_elevation))
        wanted = np.where(self.keeping, self.retraction_depower, 0.0)
        if self.depower_rate > 0:
            step = self.depower_rate * self.timestep
            wanted = self.depower_now + np.clip(wanted - self.depower_now, -step, step)
        self.depower_now = wanted
        out[:, 1] = wanted - COMMAND_LIMIT
        slow = traction & (self.speed(inputs) < self.slow_speed)
        limit = np.where(slow, self.slow_steer_limit, self.steer_limit)
        if self.hold_steer_limit > 0:  # the hold's command again, within its own limit
            elevation = self.angles[:, 1]
            held = self.depowered & (elevation >= self.hold_guard)
            hold = self.hold_azimuth * self.angles[:, 0] + self.hold_rate * self.rates[:, 0]
            out[:, 0] = np.where(held, hold, out[:, 0])
            limit = np.where(held, self.hold_steer_limit, limit)
        out[:, 0] = np.clip(out[:, 0], -limit, limit)
        return out


BASES = {"heading": GlideHeading, "flightpath": GlidePath}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("variants", help="a JSON list of objects: depower_max, task (pumping-task options) and the "
                   "base's settings (GlideHeading's or GlidePath's)")
    p.add_argument("--kite", default="pumping-inboard")
    p.add_argument("--traces", type=int, default=5)
    p.add_argument("--wind", default="gusty")
    p.add_argument("--base", choices=sorted(BASES), default="heading",
                   help="GlideHeading (heading) or GlidePath (flightpath)")
    p.add_argument("--start-elevation", type=float, default=90.0, help="deg, straight downwind (90: the zenith)")
    p.add_argument("--seconds", type=float, default=180.0, help="seconds a flight (default 180)")
    args = p.parse_args(argv)
    try:
        if not args.seconds > 0:
            raise ValueError(f"--seconds must be > 0, got {args.seconds}")
        if not 0 < args.start_elevation <= 90:
            raise ValueError(f"--start-elevation must be in (0, 90] deg, got {args.start_elevation}")
        variants = json.loads(args.variants)
        for v in variants:
            settings = {k: x for k, x in v.items() if k not in ("depower_max", "task")}
            task = make_task("pumping", {**FIELD_STATION, "depower_max": v.get("depower_max", 0.8),
                                         **v.get("task", {})})
            kite = Kite.build(task.fit_geometry(kite_geometry(args.kite)))
            base = BASES[args.base]
            extra = (task.config.min_length,) if base is GlidePath else ()
            base(kite.timestep, *extra, **settings)  # bad settings: one line, before any flight
            start = (None if args.start_elevation == 90 else
                     start_positions(kite, 0.0, math.radians(args.start_elevation)))
            r, _ = assess_policy(kite, lambda n: base(kite.timestep, *extra, **settings), task,
                                 parse_wind(args.wind), args.traces, args.seconds, TUNING_SEED, qpos0=start)
            print(f"{json.dumps(v)}: {r['cycle_power_mean']:.0f} W of whole cycles, crash rate {r['crash_rate']:.2f}, "
                  f"{r['cycles']:.1f} cycles, traction {r['traction_power']:.0f} W, reel-out factor "
                  f"{r['reel_out_factor']:.2f}, duty {r['duty_cycle']:.2f}", flush=True)
    except (ValueError, TypeError, json.JSONDecodeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
