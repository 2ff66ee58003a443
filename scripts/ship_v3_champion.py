"""Ship a V3 evolution's champion (scripts/evolve_v3.py) as models/controllers/NAME.json, with its figures.

    python scripts/ship_v3_champion.py RUN NAME --command "THE COMMAND THAT MADE RUN"

RUN is a results folder of one V3 evolution (champion.json, log.csv, assessment.json; optionally the power
curve of `scripts/v3_pumping.py curve ... --controller RUN/champion.json` in RUN/curve). Writes, in
models/controllers:
  - NAME.json: the champion, with `made_by` (the command) and `results` (RUN);
  - NAME_log.csv: its per-generation log;
  - NAME_cycle.png: its flight from the committed stretch's start (tests/data, cycle 19 at 60 s, the wind
    fitted to that stretch), two returns to the shortest tether (the flight tests/test_shipped_controller.py
    checks), and beside it the hand-written controller's numbers on the same start;
  - NAME_curve.png: with RUN/curve, its power curve beside the hand-written controller's
    (results/v3/pumping-scaled/curve).
"""

from __future__ import annotations

import argparse
import csv
import json
import pathlib
import shutil

from kite_mj.checkpoint import atomic_write_text
from kite_mj.flightdata import load_cycle
from kite_mj.plots import plot_v3_cycles, plot_v3_power_curve
from kite_mj.v3 import V3Geometry, V3Kite
from kite_mj.v3_evolution import CHECK_CYCLES, CHECK_SECONDS, fly_controller

ROOT = pathlib.Path(__file__).resolve().parent.parent
STRETCH = ROOT / "tests" / "data" / "v3_20191008_0019_60-75s.csv.gz"
HAND_WRITTEN_CURVE = ROOT / "results" / "v3" / "pumping-scaled" / "curve" / "curve.csv"


def fly_from_stretch(path=None) -> dict:
    """The shipped test's flight: a V3 controller file (or, None, the hand-written controller) from the
    committed stretch's start, until its second return to the shortest tether."""
    return fly_controller(load_cycle(STRETCH), CHECK_SECONDS, path, max_cycles=CHECK_CYCLES, record_every=0.2)


def _numbers(flight: dict) -> str:
    whole = flight["whole_cycles"]
    cycle = f"{whole['power'] / 1e3:.2f} kW over a whole cycle" if whole else "no whole cycle"
    return (f"{cycle}, {flight['phase_power']['traction'] / 1e3:.2f} kW in reel-out"
            + (", crashed" if flight["crashed"] else ""))


def _curve(path: pathlib.Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=pathlib.Path)
    p.add_argument("name")
    p.add_argument("--command", required=True, help="the command that made RUN (recorded in NAME.json)")
    args = p.parse_args(argv)
    for needed in ("champion.json", "log.csv", "assessment.json"):
        if not (args.run / needed).exists():
            raise SystemExit(f"{args.run} has no {needed}: give a finished and assessed V3 evolution's folder")
    out = ROOT / "models" / "controllers"
    champion = json.loads((args.run / "champion.json").read_text())
    if champion.get("model_hash") != V3Kite.build(V3Geometry()).model_hash:
        raise SystemExit(f"{args.run} was evolved on another V3 model than today's default: evolve it again")
    try:
        results = str(args.run.resolve().relative_to(ROOT))
    except ValueError:
        raise SystemExit(f"{args.run} is not inside the repository: commit its compact results first") from None
    champion.update(made_by=args.command, results=results)
    target = out / f"{args.name}.json"
    atomic_write_text(target, json.dumps(champion, indent=1) + "\n")
    shutil.copyfile(args.run / "log.csv", out / f"{args.name}_log.csv")
    flight, hand = fly_from_stretch(target), fly_from_stretch()
    plot_v3_cycles(flight, out / f"{args.name}_cycle.png",
                   f"{args.name} from cycle 19 at 60 s: {_numbers(flight)}\n(the hand-written controller: {_numbers(hand)})")
    print(f"{args.name}: {_numbers(flight)}; hand-written on the same start: {_numbers(hand)}")
    curve = args.run / "curve" / "curve.csv"
    if curve.exists():
        if not HAND_WRITTEN_CURVE.exists():
            raise SystemExit(f"no {HAND_WRITTEN_CURVE} to draw beside the curve (results/v3/pumping-scaled/README.md)")
        plot_v3_power_curve({"evolved": _curve(curve), "hand-written": _curve(HAND_WRITTEN_CURVE)},
                            out / f"{args.name}_curve.png")
    print(f"shipped {target} (+ _log.csv, _cycle.png{', _curve.png' if curve.exists() else ''})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
