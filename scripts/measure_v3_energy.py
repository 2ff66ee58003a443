"""The V3's energy books over a replayed cycle, or over its own pumping cycles (kite_mj.v3_energy).

    python scripts/measure_v3_energy.py FLIGHTDATA/20191008_0013.csv.gz [--seconds 130]
    python scripts/measure_v3_energy.py FLIGHTDATA/20191008_0013.csv.gz --own --seconds 450 [--wind-6m 8]
        [--bridle-solref 0.008 4] [--solref 0.008 1] [--timestep 0.002]   (V3Geometry fields; default: the model's)
        [--steering-rate 0.3]   (the replay tracker's KCU rate limit)
        [--controller RUN/champion.json]   (with --own: an evolved V3 controller, scripts/evolve_v3.py)

Replays the cycle as `kite-mj replay` does, or with --own flies the V3's own pumping cycles from its start
(kite_mj.v3_pumping.fly, as scripts/v3_pumping.py does; --wind-6m: in that steady wind at 6 m, as its
`curve`), and prints the books' terms (kite_mj.v3_energy) in kJ, and the KCU's motors' positive work
counted over windows of 2 ms to 1 s (kite_mj.v3_energy.MOTOR_WINDOW: 0.1 s).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from kite_mj.flightdata import load_cycle
from kite_mj.v3 import V3Geometry
from kite_mj.v3_energy import TERMS, Recorder, positive_work, window_steps


def main(argv=None) -> int:
    from kite_mj import replay as replay_module

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("cycle")
    p.add_argument("--seconds", type=float, help="replay only the first SECONDS (default: the whole cycle)")
    p.add_argument("--bridle-solref", type=float, nargs=2, metavar=("TIME", "DAMPING"),
                   help="V3Geometry.bridle_solref: the bridle limits' MuJoCo solref")
    p.add_argument("--solref", type=float, nargs=2, metavar=("TIME", "DAMPING"),
                   help="V3Geometry.solref: the canopy links' (and, without --bridle-solref, the bridle's)")
    p.add_argument("--timestep", type=float, help="V3Geometry.timestep, s")
    p.add_argument("--steering-rate", type=float, help="the replay tracker's steering rate limit, range fraction "
                   "per s (ReplayConfig.steering_rate; the flight's KCU: at most 0.32)")
    p.add_argument("--own", action="store_true",
                   help="the V3's own pumping cycles (kite_mj.v3_pumping), not the replay")
    p.add_argument("--wind-6m", type=float, help="with --own: steady wind at 6 m (m/s), the cited log law above")
    p.add_argument("--controller", help="with --own: an evolved V3 controller file (default: the hand-written one)")
    args = p.parse_args(argv)
    changes = {k: (tuple(v) if isinstance(v, list) else v) for k, v in
               (("bridle_solref", args.bridle_solref), ("solref", args.solref), ("timestep", args.timestep))
               if v is not None}
    recorder = StepLog()
    if args.seconds is not None and not args.seconds > 0:
        p.error(f"--seconds must be > 0, got {args.seconds}")
    if args.own and args.steering_rate is not None:
        p.error("--steering-rate sets the replay's tracker; the own cycles fly V3PumpingConfig's")
    if args.wind_6m is not None and not args.own:
        p.error("--wind-6m goes with --own (a replay flies its cycle's wind)")
    if args.controller and not args.own:
        p.error("--controller goes with --own (a replay follows the measured path)")
    try:
        geometry = V3Geometry(**changes)
        cycle = load_cycle(args.cycle)
        if args.controller:
            from kite_mj.v3_evolution import controller_flight

            flight = controller_flight(args.controller)
        else:
            flight = {}
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.own:
        from kite_mj import v3_pumping
        from kite_mj.windprofile import WindProfile

        profile = WindProfile(source="6m") if args.wind_6m else WindProfile(source="kite")
        seconds = 450.0 if args.seconds is None else args.seconds
        result = v3_pumping.fly(cycle, seconds, geometry=geometry, profile=profile, wind_speed=args.wind_6m,
                                observer=recorder, **flight)
        flown, crashed = result["seconds_flown"], result["crashed"] or result["diverged"]
    else:
        config = replay_module.ReplayConfig()
        if args.steering_rate is not None:
            config = dataclasses.replace(config, steering_rate=args.steering_rate)
        result = replay_module.replay(cycle, config, geometry=geometry, seconds=args.seconds, observer=recorder)
        flown, crashed = result.metrics["seconds_flown"], result.metrics["crashed"]
    b = recorder.books.close()
    steps = np.array(recorder.steps).reshape(-1, 2)
    counts = [(w, positive_work(steps, window_steps(w, geometry.timestep)).sum()) for w in WINDOWS
              if w >= geometry.timestep]
    largest = max(abs(v) for k, v in b.items() if k not in ("residual", "ground_winch"))
    settings = ", ".join(f"{k}={v}" for k, v in changes.items())
    print(f"{args.cycle}, V3Geometry({settings}): {flown:.1f} s flown{' (crashed)' if crashed else ''}"
          f"{', own cycles' if args.own else ', replayed'}; kJ")
    print("| term | kJ |")
    print("|---|---|")
    for k in TERMS:
        print(f"| {k} | {b[k] / 1e3:+.3f} |")
    print(f"| ground force x reel-out (the winch's energy in the metrics) | {b['ground_winch'] / 1e3:+.3f} |")
    winch = abs(b["ground_winch"]) or float("nan")  # no reeling, no share
    share = lambda k: f"{k} {100 * b[k] / winch:+.2f} %"
    print(f"of the winch's energy: {share('spring_stepping')}, {share('links')}, {share('bridle_limits')}, "
          f"{share('tapes')}; "
          f"residual {100 * b['residual'] / largest:+.4f} % of the largest term")
    print(f"the KCU's motors' positive work, each motor's summed over windows before its positive part (kite_mj."
          f"v3_energy.TapeMeter; net {b['tapes'] / 1e3:.2f} kJ): "
          + ", ".join(f"{w * 1e3:g} ms {kj / 1e3:.2f} kJ" for w, kj in counts))
    return 0


WINDOWS = (0.002, 0.01, 0.02, 0.05, 0.1, 0.2, 1.0)  # s


class StepLog(Recorder):
    """A Recorder whose books also log each step's tape work by motor (TapeMeter.last_step)."""

    def __call__(self, sim, run, length):
        books, self.steps = super().__call__(sim, run, length), []
        log = self

        class Logged:
            def before(self, i):
                books.before(i)

            def after(self, i):
                books.after(i)
                log.steps.append(books.tapes.last_step)

        return Logged()


if __name__ == "__main__":
    sys.exit(main())
