"""Measurements of the V3 model that choose its numbers (docs/v3.md).

--segments N1,N2,...: the tether's segment count. Replays the same stretch of a cycle with each count and
prints the mean ground force and its change against the next count: the model's count is the smallest one
after which more segments change the force by less than 2 %.

Run: python scripts/measure_v3.py --segments 4,8,12,16 --cycle CYCLE.csv.gz [--start 20 --stop 50]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from kite_mj.flightdata import load_cycle
from kite_mj.replay import ReplayConfig, replay
from kite_mj.v3 import V3Geometry


def segment_study(cycle, counts, config=ReplayConfig()) -> list[dict]:
    rows = []
    for n in counts:
        r = replay(cycle, config, dataclasses.replace(V3Geometry(), tether_segments=n))
        f = r.samples["ground_force"]
        rows.append({"segments": n, "mean_force_N": float(np.nanmean(f)), "crashed": r.metrics["crashed"],
                     "wall_s": r.seconds, "path_deg": r.metrics["path_distance_mean_deg"]})
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--segments", required=True, help="comma-separated counts, e.g. 4,8,12,16")
    p.add_argument("--cycle", required=True, help="a cycle file")
    p.add_argument("--start", type=float, default=20.0)
    p.add_argument("--stop", type=float, default=50.0)
    a = p.parse_args()
    counts = [int(x) for x in a.segments.split(",")]
    cycle = load_cycle(a.cycle).window(a.start, a.stop)
    rows = segment_study(cycle, counts)
    print(f"{cycle.name}, {a.start:g}-{a.stop:g} s: mean ground force by tether segments")
    for row, nxt in zip(rows, rows[1:] + [None]):
        change = "" if nxt is None else f"  change to {nxt['segments']}: {nxt['mean_force_N'] / row['mean_force_N'] - 1:+.2%}"
        print(f"  {row['segments']:3d} segments: {row['mean_force_N']:7.0f} N, path {row['path_deg']:.1f} deg, "
              f"{row['wall_s']:.1f} s wall{' CRASHED' if row['crashed'] else ''}{change}")


if __name__ == "__main__":
    main()
