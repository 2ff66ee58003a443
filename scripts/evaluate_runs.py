"""Judge evolution runs' champions on wind they never saw: the README's table.

For each run directory: the champion flies one fresh 42 s gusty trace (the
issue's test: no crash and >= 3 figure-eight cycles), then N more fresh
traces for its crash rate, cycles and force. Fresh traces use seeds from
10**9 up, which evolution never draws (it draws 62-bit seeds from its own
generator; a collision is vanishingly unlikely, not impossible).

    python scripts/evaluate_runs.py runs/seed1 runs/seed2 ... [--traces 20]
"""

from __future__ import annotations

import argparse
import csv
import json
import pathlib

import numpy as np

from kite_mj.analysis import analyze_record
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.kite import Kite
from kite_mj.rollout import fly
from kite_mj.wind import parse_wind

FRESH_SEED = 10**9


def judge(kite, path: pathlib.Path, traces: int, wind: str):
    spec, genome, doc = load_controller(path / "champion.json")
    n = traces + 1
    seeds = FRESH_SEED + np.arange(n)
    steps = int(round(42.0 / kite.timestep))
    flight = fly(kite, NetworkPolicy(spec, np.tile(genome, (n, 1)), kite.timestep),
                 parse_wind(wind).traces(steps, kite.timestep, seeds), seeds, record=True)
    results = [analyze_record(flight.record, i) for i in range(n)]
    with open(path / "log.csv", newline="") as f:
        log = list(csv.DictReader(f))
    info = json.loads((path / "run.json").read_text())
    first, rest = results[0], results[1:]
    return {
        "run": path.name, "seed": info["config"]["seed"], "controller": info["config"]["controller"],
        "final_best": float(log[-1]["best"]), "champion_fitness": doc["champion"]["mean_fitness"],
        "fresh_crashed": first.crashed or first.diverged, "fresh_cycles": first.cycles,
        "fresh_force": first.mean_line_force,
        "pass": (not first.crashed and not first.diverged and first.cycles >= 3),
        "crash_rate": float(np.mean([r.crashed or r.diverged for r in rest])),
        "cycles": float(np.mean([r.cycles for r in rest])),
        "loops": float(np.mean([r.loops for r in rest])),
        "force": float(np.mean([r.mean_line_force for r in rest])),
        "centre": float(np.median([r.centre_azimuth_deg for r in rest if r.cycles])) if any(r.cycles for r in rest) else float("nan"),
        "az_span": float(np.median([r.azimuth_span_deg for r in rest if r.cycles])) if any(r.cycles for r in rest) else float("nan"),
        "el_span": float(np.median([r.elevation_span_deg for r in rest if r.cycles])) if any(r.cycles for r in rest) else float("nan"),
        "wall": sum(float(r["wall_seconds"]) for r in log),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=pathlib.Path)
    ap.add_argument("--traces", type=int, default=20)
    ap.add_argument("--wind", default="gusty")
    args = ap.parse_args()
    kite = Kite.build()
    rows = [judge(kite, p, args.traces, args.wind) for p in args.runs]
    print(f"| run | seed | final best (N) | fresh trace: crashed / cycles / line force | pass | "
          f"{args.traces} more traces: crash rate / cycles / loops / line force | centre az, az span, el span (deg) | "
          f"generations wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['seed']} | {r['final_best']:.0f} | {'yes' if r['fresh_crashed'] else 'no'} / "
              f"{r['fresh_cycles']} / {r['fresh_force']:.0f} | {'yes' if r['pass'] else 'NO'} | "
              f"{r['crash_rate']:.2f} / {r['cycles']:.1f} / {r['loops']:.1f} / {r['force']:.0f} | "
              f"{r['centre']:+.0f}, {r['az_span']:.0f}, {r['el_span']:.0f} | {r['wall']:.0f} |")
    print(f"passed: {sum(r['pass'] for r in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()
