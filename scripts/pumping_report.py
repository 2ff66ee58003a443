"""Assess the pumping evolutions and write results/pumping/REPORT.md.

For each finished seed (results/pumping/seed<S>/champion.json): the champion
on 20 unseen gusty traces of 180 s (assessment.json beside it). The issue's
bar, strictly read: positive power of whole cycles (line paid out and not
reeled back is owed) with no crash, on each of the first 10. Then the two
hand-written baselines (kite_mj.baselines: the shipped figure-eight
champion's steering in traction, neutral steering and full depower in
retraction; and the heading controller) on the same 20 traces, and the power
curve (gusty around 6-12 m/s, 5 traces each) of the best champion and of
the baselines. Resumable: seeds already assessed are read back.

    .venv/bin/python scripts/pumping_report.py [--dir results/pumping]
"""

import argparse
import json
import pathlib

import numpy as np

from kite_mj import rundir
from kite_mj.baselines import FigureEightBaseline, HeadingBaseline
from kite_mj.checkpoint import atomic_write_text
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.plots import plot_power_curve, plot_pumping
from kite_mj.power import assess_policy, power_curve
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import TEST_SEED
from kite_mj.wind import parse_wind

TRACES = 20
BASELINE = "models/controllers/dtrnn_seed2.json"


def figure_eight_baseline(kite, n):
    """FigureEightBaseline for n kites: the shipped figure-eight champion's steering, full depower in retraction."""
    spec, genome, _ = load_controller(BASELINE)
    return FigureEightBaseline(NetworkPolicy.copies(spec, genome, n, kite.timestep), 1.0)


# name in the report, description, policy for n kites, cycle figure
BASELINES = [
    ("figure-eight baseline", "figure-eight champion steering; in retraction neutral, full depower",
     figure_eight_baseline, "baseline_cycle.png"),
    ("heading baseline", "course control to target points; in retraction a powered climb, then azimuth hold at full depower",
     lambda kite, n: HeadingBaseline(kite.timestep), "heading_baseline_cycle.png"),
]


def median(flights, key):
    values = [f[key] for f in flights if np.isfinite(f[key])]
    return float(np.median(values)) if values else float("nan")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dir", default="results/pumping")
    parser.add_argument("--no-curves", action="store_true", help="skip the power curves (about 2 min each)")
    args = parser.parse_args()
    root = pathlib.Path(args.dir)
    task = make_task("pumping")
    kite = Kite.build(kite_geometry(task.kite))
    wind = parse_wind("gusty")
    rows = []
    for seed_dir in sorted(root.glob("seed*"), key=lambda p: int(p.name[4:])):
        champion = seed_dir / "champion.json"
        if not champion.exists():
            print(f"{seed_dir}: not finished")
            continue
        path = seed_dir / rundir.ASSESSMENT
        result = json.loads(path.read_text()) if path.exists() else rundir.assess(seed_dir, TRACES)
        result["meets_bar"] = task.meets_bar(result)
        rows.append((seed_dir.name, result))
        print(f"{seed_dir.name}: whole cycles {result['cycle_power_mean']:.0f} W, crash {result['crash_rate']:.2f}, "
              f"bar {'met' if result['meets_bar'] else 'not met'}")
    baselines = []  # on the same traces
    for name, what, make_policy, figure in BASELINES:
        result, record = assess_policy(kite, lambda n, make=make_policy: make(kite, n), task, wind, TRACES, 180.0,
                                       TEST_SEED)
        plot_pumping(record, root / figure)
        result["meets_bar"] = task.meets_bar(result)
        baselines.append((f"{name} ({what})", result))
        print(f"{name}: whole cycles {result['cycle_power_mean']:.0f} W, crash {result['crash_rate']:.2f}")
    if (root / "stage.toml").exists():  # a warm-started stage (results/pumping-safe)
        intro = ["# Pumping-cycle power: the safety stage (seeds 1-5)", "",
                 "Written by `.venv/bin/python scripts/pumping_report.py --dir " + str(root) + "` from the run "
                 "directories made by `bash scripts/pumping_seeds.sh` (at commit a0dc235): each `kite-mj evolve --config "
                 f"{root}/stage.toml --single-stage --seed S --init-from results/pumping/seedS --out {root}/seedS`, "
                 "the final population of the first stage evolved on with a crash cost (`stage.toml`): the second "
                 "of the two stages `kite-mj evolve --task pumping --seed S` runs by default. Each champion is the "
                 "final genome with the most of 30 fresh traces flown with positive whole-cycle energy and no "
                 "crash, less those it crashed on (the task's rule)."]
    else:
        intro = ["# Pumping-cycle power: 5 evolutions from random (seeds 1-5, defaults)", "",
                 "Written by `.venv/bin/python scripts/pumping_report.py` from the run directories made by",
                 "`bash scripts/pumping_seeds.sh` (at commit a0dc235) (each `kite-mj evolve --task pumping --single-stage --seed S --out "
                 "results/pumping/seedS`: the first of the two stages `kite-mj evolve --task pumping` runs by "
                 "default). Each champion is the final genome with the most of 30 fresh traces "
                 "flown with positive whole-cycle energy and no crash, less those it crashed on (the task's rule); "
                 "these runs predate that rule and were re-chosen by it with "
                 "`kite-mj evolve --resume results/pumping/seedS --champion-traces 30`."]
    lines = intro + [
        f"Every champion flies the same {TRACES} unseen gusty traces of 180 s from zenith (seeds "
        f"{TEST_SEED}..{TEST_SEED + TRACES - 1}); the bar: positive power of whole cycles and no crash on "
        f"each of the first {task.bar_traces}. Powers are ground mechanical powers over the 180 s: 'whole cycles' "
        "counts the energy to the last return to 25 m, 'net' all of it (line paid out and not reeled back "
        "counted as made; the fitness charges it at 200 N instead); medians over the flights except where said.",
        "", "| run | whole cycles, mean (W) | worst flight (W) | net, mean (W) | crash rate | traction power (W) | "
        "Loyd fraction | cycle time (s) | energy/cycle (kJ) | duty cycle | reel-out factor | bar |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(name, r, flights):
        def cell(key, spec, scale=1.0):  # '-': no flight closed a whole cycle
            value = median(flights, key)
            return "-" if value != value else format(value / scale, spec)

        return (f"| {name} | {r['cycle_power_mean']:.0f} | {r['cycle_power_min']:.0f} | {r['net_power_mean']:.0f} | "
                f"{r['crash_rate']:.2f} | {cell('traction_power', '.0f')} | {cell('loyd_fraction', '.3f')} | "
                f"{cell('cycle_time', '.1f')} | {cell('energy_per_cycle', '.2f', 1e3)} | {cell('duty_cycle', '.2f')} | "
                f"{cell('reel_out_factor', '.2f')} | {'met' if r['meets_bar'] else 'not met'} |")

    for name, r in rows:
        lines.append(row(name, r, r["flights"]))
    for name, r in baselines:
        lines.append(row(name, r, r["flights"]))
    met = sum(r["meets_bar"] for _, r in rows)
    lines += ["", f"{met} of {len(rows)} finished seeds meet the bar."]
    if rows and not args.no_curves:
        best_name, best = max(rows, key=lambda nr: nr[1]["net_power_mean"])
        spec, genome, _ = load_controller(root / best_name / "champion.json")
        curve = power_curve(kite, task, lambda n: NetworkPolicy.copies(spec, genome, n, kite.timestep,
                                                                       task.input_scale))
        base_curves = {name: power_curve(kite, task, lambda n, make=make_policy: make(kite, n))  # the same traces
                       for name, _, make_policy, _ in BASELINES}
        plot_power_curve(curve, root / "power_curve.png", base_curves)
        atomic_write_text(root / "power_curve.json", json.dumps({"champion": best_name, "curve": curve,
                                                                  "baselines": base_curves}, indent=1) + "\n")
        names = list(base_curves)
        lines += ["", f"Power curve of the best champion ({best_name}) and the baselines: gusty wind around each "
                  "base speed, 5 fresh traces of 180 s each (`power_curve.png`).", "",
                  "| wind (m/s) | whole cycles (W) | traction (W) | crash rate | "
                  + " | ".join(f"{n}: whole cycles (W), crash rate" for n in names) + " | Loyd limit (W) |",
                  "|---|---|---|---|" + "---|" * len(names) + "---|"]
        for k, c in enumerate(curve):
            bases = " | ".join(f"{base_curves[n][k]['cycle_power']:.0f}, {base_curves[n][k]['crash_rate']:.2f}"
                               for n in names)
            lines.append(f"| {c['wind_speed']:.0f} | {c['cycle_power']:.0f} | {c['traction_power']:.0f} | "
                         f"{c['crash_rate']:.2f} | {bases} | {c['loyd_power']:.0f} |")
    atomic_write_text(root / "REPORT.md", "\n".join(lines) + "\n")
    print(f"wrote {root / 'REPORT.md'}")


if __name__ == "__main__":
    main()
