"""Measurements of the V3 model that choose its numbers (docs/v3.md).

--segments N1,N2,...: the tether's segment count. Replays the same stretch of a cycle with each count and
prints the mean ground force and its change against the next count: the model's count is the smallest one
after which more segments change the force by less than 2 %.

Run: python scripts/measure_v3.py --segments 4,8,12,16 --cycle CYCLE.csv.gz [--start 20 --stop 50]

--rig-fit CYCLE [CYCLE ...]: the rig trim and depower pulley ratio (V3Geometry.rig_trim,
depower_pulley_ratio) over a grid, by default the first fit's trims {0.1, 0.15, 0.175, 0.2, 0.225} m x ratios
{0.5, 0.75, 1.0} (the default model's fit: docs/v3.md, "What was fitted", with --trims and --ratios), each
replaying the whole given cycles; the fit is the smallest sum over them of the absolute reel-out and
reel-in mean force errors (docs/v3.md, "What was fitted"). --bridle-solref T Z and --timestep S fit it on
that bridle and step; --trims and --ratios replace the grid.

Run: python scripts/measure_v3.py --rig-fit FLIGHTDATA/20191008_0013.csv.gz FLIGHTDATA/20191008_0043.csv.gz
         [--bridle-solref 0.008 4] [--timestep 0.002] [--trims 0.2,0.25,0.3] [--ratios 0.5,0.75,1.0]

--load-drag-fit FOLDER: the load-dependent drag (V3Geometry.load_drag_area, load_drag_onset) over a grid of
--areas (m^2 per kN) x --onsets (N), each replaying every cycle in FOLDER as `kite-mj replay --summary`
does (its outputs in --out/area_A_onset_O/); prints each one's headline measures and the Spearman
correlation of the reel-out force error with the wind at the kite. The fit is the most cycles with the
reel-out force within 10 %, then the smallest median error.

Run: python scripts/measure_v3.py --load-drag-fit FLIGHTDATA --areas 0,0.5,1 --onsets 2500,3000 --out DIR
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib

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


def rig_fit(paths, geometry: V3Geometry, trims=(0.1, 0.15, 0.175, 0.2, 0.225), ratios=(0.5, 0.75, 1.0)):
    """Print each (trim, ratio)'s reel-out and reel-in force errors per cycle and the sum; return the best."""
    cycles = [load_cycle(p) for p in paths]
    best = None
    print(f"rig fit on {', '.join(c.name for c in cycles)}; bridle_solref {geometry.bridle_solref}, "
          f"timestep {geometry.timestep}")
    print("| rig trim (m) | pulley ratio | " + " | ".join(f"{c.name} out / in" for c in cycles) + " | sum | crashes |")
    print("|---|---|" + "---|" * len(cycles) + "---|---|")
    for trim in trims:
        for ratio in ratios:
            g = dataclasses.replace(geometry, rig_trim=trim, depower_pulley_ratio=ratio)
            errors, crashes, total = [], 0, 0.0
            for c in cycles:
                m = replay(c, geometry=g).metrics
                phases = m["phases"]
                out = phases["reel-out"]["force_mean_rel_error"]
                inn = phases["reel-in"]["force_mean_rel_error"]
                errors.append(f"{out:+.2f} / {inn:+.2f}")
                crashes += m["crashed"] or m["diverged"]
                total += abs(out) + abs(inn)
            print(f"| {trim} | {ratio} | " + " | ".join(errors) + f" | {total:.2f} | {crashes} |", flush=True)
            if crashes == 0 and (best is None or total < best[0]):
                best = (total, trim, ratio)
    print(f"fit: rig_trim {best[1]}, depower_pulley_ratio {best[2]} (sum {best[0]:.2f})" if best else "no fit flew")
    return best


def load_drag_fit(folder, out, areas, onsets, geometry: V3Geometry = V3Geometry()):
    """Print each (area, onset)'s headline over the cycles in `folder`; return the best (module docstring)."""
    from scipy.stats import spearmanr

    from kite_mj.replay import summarize

    print("| area (m^2/kN) | onset (N) | reel-out force within 10 % | median abs error | Spearman with wind | "
          "reel-out energy within 10 % | reel-in energy within 15 % | correlation | path (deg) | crashes |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    best = None
    for area in areas:
        for onset in onsets:
            g = dataclasses.replace(geometry, load_drag_area=area, load_drag_onset=onset)
            result = summarize(folder, pathlib.Path(out) / f"area_{area:g}_onset_{onset:g}", geometry=g, processes=1)
            h, rows = result["headline"], [r for r in result["rows"] if not r["crashed"]]
            rho = spearmanr([r["wind_at_kite"] for r in rows], [r["reel_out_force_err"] for r in rows])[0]
            print(f"| {area:g} | {onset:g} | {h['reel_out_force_within_10pct']:.2f} | "
                  f"{h['median_abs_reel_out_force_err']:.3f} | {rho:+.2f} | {h['reel_out_energy_within_10pct']:.2f} | "
                  f"{h['reel_in_energy_within_15pct']:.2f} | {h['median_reel_out_correlation']:.2f} | "
                  f"{h['median_path_deg']:.2f} | {h['crashed']} |", flush=True)
            key = (h["reel_out_force_within_10pct"], -h["median_abs_reel_out_force_err"])
            if best is None or key > best[0]:
                best = (key, area, onset)
    print(f"fit: load_drag_area {best[1]:g} m^2/kN, load_drag_onset {best[2]:g} N")
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--segments", help="comma-separated counts, e.g. 4,8,12,16")
    p.add_argument("--cycle", help="a cycle file (with --segments)")
    p.add_argument("--start", type=float, default=20.0)
    p.add_argument("--stop", type=float, default=50.0)
    p.add_argument("--rig-fit", nargs="+", metavar="CYCLE", help="fit the rig trim and pulley ratio on these cycles")
    p.add_argument("--bridle-solref", type=float, nargs=2, metavar=("TIME", "DAMPING"))
    p.add_argument("--timestep", type=float, help="with --rig-fit: V3Geometry.timestep, s")
    p.add_argument("--trims", help="with --rig-fit: comma-separated rig trims, m")
    p.add_argument("--ratios", help="with --rig-fit: comma-separated depower pulley ratios")
    p.add_argument("--load-drag-fit", metavar="FOLDER", help="fit the load-dependent drag on the cycles in FOLDER")
    p.add_argument("--areas", default="0.5,0.75,1.0", help="with --load-drag-fit: comma-separated m^2 per kN")
    p.add_argument("--onsets", default="3000", help="with --load-drag-fit: comma-separated N")
    p.add_argument("--out", default="load-drag-fit", help="with --load-drag-fit: the replays' folder")
    a = p.parse_args()
    if a.load_drag_fit:
        try:
            areas = tuple(float(x) for x in a.areas.split(","))
            onsets = tuple(float(x) for x in a.onsets.split(","))
            for area, onset in ((x, y) for x in areas for y in onsets):
                dataclasses.replace(V3Geometry(), load_drag_area=area, load_drag_onset=onset)
        except ValueError as err:
            p.error(f"--areas and --onsets must be comma-separated numbers of a valid V3Geometry ({err})")
        load_drag_fit(a.load_drag_fit, a.out, areas, onsets)
        return
    if a.rig_fit and a.segments:
        p.error("give --rig-fit or --segments, not both")
    fit_only = [name for name in ("bridle_solref", "timestep", "trims", "ratios") if getattr(a, name) is not None]
    if fit_only and not a.rig_fit:
        p.error(f"--{fit_only[0].replace('_', '-')} goes with --rig-fit")
    if a.rig_fit and a.cycle:
        p.error("--cycle goes with --segments; --rig-fit takes its cycles itself")
    if a.rig_fit:
        grid = {}
        try:
            for name in ("trims", "ratios"):
                if getattr(a, name) is not None:
                    try:
                        grid[name] = tuple(float(x) for x in getattr(a, name).split(","))
                    except ValueError:
                        raise ValueError(f"--{name} must be comma-separated numbers, got {getattr(a, name)!r}")
            changes = {k: v for k, v in (("bridle_solref", tuple(a.bridle_solref) if a.bridle_solref else None),
                                         ("timestep", a.timestep)) if v is not None}
            geometry = V3Geometry(**changes)
        except ValueError as err:
            p.error(str(err))
        rig_fit(a.rig_fit, geometry, **grid)
        return
    if not a.segments or not a.cycle:
        p.error("give --segments and --cycle, or --rig-fit")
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
