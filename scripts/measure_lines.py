"""Energy of the lines: the issue-18 measurement from flight records, or a flight's energy ledger.

From records of `kite-mj fly --out x.npz` (no simulation):
  python scripts/measure_lines.py records /tmp/a.npz /tmp/b.npz
prints, per record, the work the kite does on its lines (start-, end- and
mid-step tension sampling, and the most generous), the winch's energy and the
rear-line snaps.

A ledger (kite_mj.energy) of flights on traces of the given seeds:
  python scripts/measure_lines.py ledger --task pumping --policy models/controllers/pumping_dtrnn_seed5.json \
      --seconds 180 --seeds 4242 3131 --line-model explicit
--policy: a controller JSON, heading, figure8-baseline (the shipped
figure-eight champion in traction), random, bang-bang or sine.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from kite_mj import energy
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.tasks import make_task

FIGURE8_CHAMPION = "models/controllers/dtrnn_seed2.json"


def _records(paths):
    kite = Kite.build(kite_geometry("default"))  # the line anchors and tether particles are the same on every kite
    print("record | kite's line work start / end / mid / generous, kJ | winch, kJ | rear snaps | rear slack")
    for path in paths:
        r = dict(np.load(path))
        w = energy.line_work(r, kite.line_tether_particles, kite.line_anchor_positions)
        winch = energy.winch_energy(r)[0] / 1e3 if "power" in r else float("nan")
        print(f"{path} | {w['start'][0] / 1e3:.2f} / {w['end'][0] / 1e3:.2f} / {w['mid'][0] / 1e3:.2f} / "
              f"{w['generous'][0] / 1e3:.2f} | {winch:.2f} | {energy.count_snaps(r['tensions'])[0]} | "
              f"{energy.slack_fraction(r['tensions'])[0]:.2f}")


def _policy(name, kite, task, n):
    from kite_mj.baselines import FigureEightBaseline, HeadingBaseline
    from kite_mj.controllers import NetworkPolicy, load_controller

    outputs = 1 if task.name == "figure8" else 2
    if name in energy.ProbePolicy.KINDS:
        return energy.ProbePolicy(name, outputs, period=4.0 if name == "sine" else 2.0)
    if name == "heading":
        return HeadingBaseline(kite.timestep)
    if name == "figure8-baseline":
        spec, genome, _ = load_controller(FIGURE8_CHAMPION)
        return FigureEightBaseline(NetworkPolicy.copies(spec, genome, n, kite.timestep))
    spec, genome, _ = load_controller(name)
    return NetworkPolicy.copies(spec, genome, n, kite.timestep, task.input_scale)


def _ledger(args):
    task = make_task(args.task)
    geometry = kite_geometry(args.kite or task.kite)
    if args.line_model:
        geometry = dataclasses.replace(geometry, line_model=args.line_model)
    if args.timestep:
        geometry = dataclasses.replace(geometry, timestep=args.timestep)
    kite = Kite.build(geometry)
    policy = _policy(args.policy, kite, task, len(args.seeds))
    led = energy.measure(kite, task, policy, args.seconds, args.seeds, wind=args.wind)
    names = list(energy.TERMS) + ["largest_term", "residual_fraction", "net_energy", "net_power", "flown",
                                  "crashed"] + [k for k in ("task_energy", "banked_energy", "cycles") if k in led]
    print(f"{args.policy} on {args.task}, kite {args.kite or task.kite}, lines {geometry.line_model}, "
          f"dt {kite.timestep} s, wind {args.wind}; seeds {' '.join(map(str, args.seeds))}")
    for name in names:
        print(f"  {name:18s} " + "  ".join(f"{float(v):12.4f}" for v in led[name]))
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("records", help="the kite's line work, winch energy and snaps of flight records")
    r.add_argument("paths", nargs="+")
    led = sub.add_parser("ledger", help="fly and print the energy ledger")
    led.add_argument("--task", choices=("figure8", "pumping"), default="pumping")
    led.add_argument("--kite", help="a kite variant (default: the task's)")
    led.add_argument("--policy", default="heading")
    led.add_argument("--seconds", type=float, default=60.0)
    led.add_argument("--seeds", type=int, nargs="+", default=[4242])
    led.add_argument("--wind", default="gusty")
    led.add_argument("--line-model", choices=("explicit", "predicted", "implicit"))
    led.add_argument("--timestep", type=float, help="override the kite's timestep, s (sub-stepping the physics)")
    args = p.parse_args(argv)
    try:
        if args.command == "records":
            _records(args.paths)
            return 0
        return _ledger(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
