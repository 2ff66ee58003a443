"""Judge evolution runs' champions on wind they never saw: the results table of docs/results.md.

For each run directory: the champion flies one fresh 42 s gusty trace (the
issue's test: no crash and >= 3 figure-eight cycles), then N more fresh
traces for its crash rate, cycles and force (kite_mj.assess).

    python scripts/evaluate_runs.py runs/seed1 runs/seed2 ... [--traces 20] [--kite flat-plate]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import pathlib


from kite_mj.assess import assess
from kite_mj.controllers import load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.wind import parse_wind


def judge(kite, path: pathlib.Path, traces: int, wind: str):
    spec, genome, doc = load_controller(path / "champion.json")
    result = assess(kite, spec, genome, parse_wind(wind), traces=traces + 1)
    first, rest = result.flights[0], dataclasses.replace(result, flights=result.flights[1:])
    with open(path / "log.csv", newline="") as f:
        log = list(csv.DictReader(f))
    info = json.loads((path / "run.json").read_text())
    return {
        "run": path.name, "seed": info["config"]["seed"], "controller": info["config"]["controller"],
        "final_best": float(log[-1]["best"]), "champion_fitness": doc["champion"]["mean_fitness"],
        "fresh_crashed": first.crashed or first.diverged, "fresh_cycles": first.cycles,
        "fresh_force": first.mean_line_force,
        "pass": (not first.crashed and not first.diverged and first.cycles >= 3),
        "crash_rate": rest.crash_rate, "launch_crash_rate": rest.launch_crash_rate,
        "cycles": rest.mean("cycles"), "loops": rest.mean("loops"), "force": rest.mean("mean_line_force"),
        "centre": rest.median_of_patterns("centre_azimuth_deg"), "az_span": rest.median_of_patterns("azimuth_span_deg"),
        "el_span": rest.median_of_patterns("elevation_span_deg"), "stall": rest.stall_share,
        "wall": sum(float(r["wall_seconds"]) for r in log),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=pathlib.Path)
    ap.add_argument("--traces", type=int, default=20)
    ap.add_argument("--wind", default="gusty")
    ap.add_argument("--kite", default="default", help="the kite variant the runs were evolved on")
    args = ap.parse_args()
    kite = Kite.build(kite_geometry(args.kite))
    rows = [judge(kite, p, args.traces, args.wind) for p in args.runs]
    print(f"| run | seed | final best (N) | fresh trace: crashed / cycles / line force (N) | pass | "
          f"{args.traces} more traces: crash rate (at launch) / cycles / loops / line force (N) | "
          f"centre az, az span, el span (deg) | time past stall | generations wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['seed']} | {r['final_best']:.0f} | {'yes' if r['fresh_crashed'] else 'no'} / "
              f"{r['fresh_cycles']} / {r['fresh_force']:.0f} | {'yes' if r['pass'] else 'NO'} | "
              f"{r['crash_rate']:.2f} ({r['launch_crash_rate']:.2f}) / {r['cycles']:.1f} / {r['loops']:.1f} / "
              f"{r['force']:.0f} | {r['centre']:+.0f}, {r['az_span']:.0f}, {r['el_span']:.0f} | "
              f"{100 * r['stall']:.1f} % | {r['wall']:.0f} |")
    print(f"passed: {sum(r['pass'] for r in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()
