"""Evolve a V3 controller on its own pumping cycles, and assess it (kite_mj.v3_evolution).

  python scripts/evolve_v3.py run FLIGHTDATA --out DIR [--control residual|network] [--seed S]
      [--generations G] [--population P] [--sigma X] [--train 20191008_0013,20191008_0043] [--processes 2]
      [--depower-authority 0.2]   (0: the network steers only; the depower stays the flight's settings)
      rerunning the same command resumes DIR where it stopped (its checkpoint after every generation)
  python scripts/evolve_v3.py assess FLIGHTDATA DIR [--seconds 300] [--processes 2] [--hand-written-from A.json]
      flies DIR/champion.json and the hand-written controller from the start state and wind of every cycle in
      FLIGHTDATA that did not train it; writes DIR/assessment.json and prints a markdown table. With
      --hand-written-from, the hand-written flights of an earlier assessment on the same starts, model and
      code are reused (the first and last flown again as a check): the same table in about half the time

  python scripts/evolve_v3.py table DIR [DIR ...]
      the assessed runs (one per seed) side by side, and the interval over the seeds

FLIGHTDATA: the folder of measured cycles (20191008_NNNN.csv.gz; docs/v3.md, "Data and attribution").
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np

from kite_mj.checkpoint import CheckpointError, atomic_write_text
from kite_mj.controllers import load_controller
from kite_mj.flightdata import cycle_files, cycle_name
from kite_mj.v3_energy import window_steps
from kite_mj.stats import finite_median
from kite_mj.v3_evolution import TAPE_COSTS, TIMESTEP, V3Evolution, V3EvolutionConfig, default_model_hash, assess


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="evolve (resumable: rerun the same command)")
    r.add_argument("flightdata", type=pathlib.Path, help="the folder of the flight's cycle files")
    r.add_argument("--out", type=pathlib.Path, required=True, help="the run's folder (checkpoint, log, champion)")
    defaults = V3EvolutionConfig()
    r.add_argument("--control", default=defaults.control,
                   help="residual: the network adds to the hand-written controller (from it); network: the "
                        "network steers alone (from random)")
    r.add_argument("--seed", type=int, default=defaults.seed)
    r.add_argument("--generations", type=int, default=defaults.generations)
    r.add_argument("--population", type=int, default=defaults.population, help="CMA-ES candidates a generation")
    r.add_argument("--sigma", type=float, default=defaults.sigma, help="CMA-ES's first step, in genes of [-1, 1]")
    r.add_argument("--seconds", type=float, default=defaults.seconds,
                   help="a trial's longest flight, s (it ends at the first return to the shortest tether)")
    r.add_argument("--depower-authority", type=float, default=defaults.depower_authority,
                   help="the network's depower range, +- this fraction of the tape (0: steering only)")
    r.add_argument("--tape-cost", default=defaults.tape_cost, choices=TAPE_COSTS,
                   help="motors: the fitness is the winch's energy less the KCU's motors' work (their positive "
                        "work); none: the winch's alone (the runs before the tenth session)")
    r.add_argument("--motor-window", type=float, default=defaults.motor_window,
                   help="s: each motor's work is summed over windows this long before its positive part is "
                        "counted (0.002, one physics step: the tenth session's count, which also counts the "
                        "bridle's 2 ms chatter)")
    r.add_argument("--train", default=",".join(defaults.train_cycles),
                   help="the training cycles, by name, comma-separated: every candidate flies their starts")
    r.add_argument("--processes", type=int, default=2, help="trials in parallel")
    a = sub.add_parser("assess", help="fly the champion and the hand-written controller from the other cycles")
    a.add_argument("flightdata", type=pathlib.Path, help="the folder of the flight's cycle files")
    a.add_argument("run", type=pathlib.Path, help="a finished run's folder")
    a.add_argument("--seconds", type=float, default=300.0, help="each flight's length, s")
    a.add_argument("--processes", type=int, default=2, help="flights in parallel")
    a.add_argument("--motor-window", type=float, default=None,
                   help="s: the window the motors' work is counted over for the net powers (default: the run's own)")
    a.add_argument("--hand-written-from", type=pathlib.Path, metavar="ASSESSMENT",
                   help="an earlier assessment.json on the same starts, --seconds, window, model and code: its "
                        "hand-written flights are reused (two are flown again and must match), halving the cost")
    t = sub.add_parser("table", help="the seeds' assessments side by side, with the interval over the seeds")
    t.add_argument("runs", type=pathlib.Path, nargs="+", help="assessed runs' folders (one per seed)")
    t.add_argument("--net", action="store_true",
                   help="compare the first cycles net of the KCU's motors' work (assessments since the tenth session)")
    args = p.parse_args(argv)
    try:
        return {"run": _run, "assess": _assess, "table": _table}[args.command](args)
    except (ValueError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


def _run(args) -> int:
    config = V3EvolutionConfig(control=args.control, seed=args.seed, generations=args.generations,
                               population=args.population, sigma=args.sigma, seconds=args.seconds,
                               depower_authority=args.depower_authority, tape_cost=args.tape_cost,
                               motor_window=args.motor_window,
                               train_cycles=tuple(t.strip() for t in args.train.split(",") if t.strip()))
    evo = V3Evolution(config, args.out, args.flightdata, processes=args.processes)
    if evo.generation:
        print(f"resuming {args.out} at generation {evo.generation} of {config.generations}")
    print(f"{config.population} candidates a generation, each flying the starts of {', '.join(config.train_cycles)} "
          f"(about a minute a generation on 2 cores); Ctrl-C stops it, rerunning resumes", flush=True)
    try:
        champion = evo.run(progress=lambda line: print(line, flush=True))
    except KeyboardInterrupt:
        print(f"interrupted after generation {evo.generation} of {config.generations} (its checkpoint in "
              f"{args.out}): rerun the same command to resume", file=sys.stderr)
        return 130
    print(f"champion (the distribution mean) -> {champion}")
    return 0


def _assess(args) -> int:
    for needed in ("run.json", "champion.json"):
        if not (args.run / needed).is_file():
            raise ValueError(f"{args.run} has no {needed}: give the folder of a finished `run`")
    run = json.loads((args.run / "run.json").read_text())
    config = V3EvolutionConfig.from_dict(run["config"])
    _, genome, _ = load_controller(args.run / "champion.json")
    paths = [str(f) for f in cycle_files(args.flightdata) if cycle_name(f) not in config.train_cycles]
    if not paths:
        raise ValueError(f"no cycle in {args.flightdata} outside the training cycles {config.train_cycles}")
    window = config.motor_window if args.motor_window is None else args.motor_window
    window_steps(window, TIMESTEP)  # a whole number of physics steps, or a clear error before any flight
    reused = args.hand_written_from
    hand_written = _earlier_hand_written(reused, args.seconds, window) if reused else None
    rows = assess(genome, config, paths, args.seconds, args.processes, window, hand_written)
    keys = ("whole_cycle_power", "first_cycle_power", "whole_cycle_net_power", "first_cycle_net_power",
            "reel_out_power", "reel_in_power")
    summary = {}
    for who in ("champion", "hand_written"):
        summary[who] = {k: finite_median([r[who][k] for r in rows]) for k in keys}
        summary[who]["crashes"] = int(sum(r[who]["crashed"] for r in rows))
        summary[who]["whole_cycles"] = int(sum(r[who]["whole_cycles"] for r in rows))
    summary["first_cycle_ratio_median"] = float(np.median(first_cycle_ratios(first_cycle_pairs(rows))))
    summary["first_cycle_net_ratio_median"] = float(np.median(first_cycle_ratios(first_cycle_pairs(rows, NET))))
    report = {"cycles": len(rows), "seconds": args.seconds, "motor_window": window, "model_hash": default_model_hash(),
              "code_digest": code_digest(), "summary": summary, "rows": rows,
              "command": f"python scripts/evolve_v3.py assess FLIGHTDATA {args.run} --seconds {args.seconds:g}"
                         f" --motor-window {window:g}"
                         + (f" --hand-written-from {args.hand_written_from}" if args.hand_written_from else "")}
    atomic_write_text(args.run / "assessment.json", json.dumps(report, indent=1) + "\n")
    print(f"{len(rows)} cycle starts not trained on, {args.seconds:g} s each; medians over the flights that made "
          "each (the crashes and the whole cycles closed are counted beside them):")
    print("| controller | whole-cycle power (kW) | net of the motors | first cycle (kW) | net of the motors | "
          "reel-out (kW) | reel-in (kW) | crashes | whole cycles |")
    print("|---|---|---|---|---|---|---|---|---|")
    for who in ("champion", "hand_written"):
        s = summary[who]
        kw = lambda k: "-" if math.isnan(s[k]) else f"{s[k] / 1000:.2f}"
        print(f"| {who} | {kw('whole_cycle_power')} | {kw('whole_cycle_net_power')} | {kw('first_cycle_power')} | "
              f"{kw('first_cycle_net_power')} | {kw('reel_out_power')} | {kw('reel_in_power')} | {s['crashes']} | "
              f"{s['whole_cycles']} |")
    print(f"champion / hand-written, first cycle, median over the starts (a crash 0 W): "
          f"{summary['first_cycle_ratio_median']:.3f}; net of the motors' work "
          f"{summary['first_cycle_net_ratio_median']:.3f}")
    return 0


NET = "first_cycle_net_power"  # the first cycle's winch energy less the motors' work, over its time


def code_digest() -> str:
    """kite_mj's sources' digest (kite_mj.source_digest): an assessment records it, and its hand-written flights
    are reused only by an assessment on the same code."""
    import kite_mj

    return kite_mj.source_digest(pathlib.Path(kite_mj.__file__).parent)


def _earlier_hand_written(path: pathlib.Path, seconds: float, window: float) -> dict:
    """Cycle name -> the hand-written controller's row of the assessment at `path`, which must have been
    flown for `seconds` with the motors counted over `window`, on today's model and code."""
    if not path.is_file():
        raise ValueError(f"--hand-written-from {path}: no such file (give an earlier run's assessment.json)")
    earlier = json.loads(path.read_text())
    for key, value in (("seconds", seconds), ("motor_window", window)):
        if earlier.get(key) != value:
            raise ValueError(f"--hand-written-from {path} was flown with {key} {earlier.get(key)}, this one with "
                             f"{value}: its flights cannot be reused")
    for key, today in (("model_hash", default_model_hash()), ("code_digest", code_digest())):
        if key not in earlier:
            raise ValueError(f"--hand-written-from {path} records no {key} (assessed before reuse was possible): "
                             "assess without it")
        if earlier[key] != today:
            raise ValueError(f"--hand-written-from {path} was flown on another {key.replace('_', ' ')} "
                             f"({earlier[key][:8]}, today's {today[:8]}): assess without it")
    return {r["cycle"]: r["hand_written"] for r in earlier["rows"]}


def first_cycle_pairs(rows: list[dict], key: str = "first_cycle_power") -> list[tuple[float, float]]:
    """(champion, hand-written) first-cycle power per start, W (`key`: the winch's, or NET). A flight that
    finished no first cycle (it crashed, or did not return in the time flown) made 0 W there: a crash is a
    loss, not a start left out. Starts where neither finished one are left out."""
    made = lambda flight: flight[key] if math.isfinite(flight[key]) else 0.0
    pairs = [(made(r["champion"]), made(r["hand_written"])) for r in rows]
    return [(a, b) for a, b in pairs if a > 0 or b > 0]


def first_cycle_ratios(pairs: list[tuple[float, float]]) -> list[float]:
    """Champion over hand-written per start (first_cycle_pairs); inf where only the champion made one."""
    return [a / b if b > 0 else math.inf for a, b in pairs]


def _table(args) -> int:
    """A markdown row per run (seed): its first cycle's median power against the hand-written controller's on
    the same starts, the starts it beats, the median and least ratio, crashes; then the median ratio's mean
    over the seeds with its 95 % t-interval, and each seed's Wilcoxon signed-rank p (first cycles, paired).
    A start on which a controller finished no first cycle (it crashed, or did not return in the time flown)
    scores 0 W there: a crash is a loss, not a start left out. --net: the first cycles less the motors' work."""
    from scipy import stats

    from kite_mj.stats import wilcoxon_signed_rank

    ratios, windows = [], set()
    measure = "first cycle net of the motors" if args.net else "first cycle"
    print(f"| run | seed | {measure} (kW) | hand-written (kW) | starts better | median ratio | least ratio | "
          "Wilcoxon p | crashes |")
    print("|---|---|---|---|---|---|---|---|---|")
    for run in args.runs:
        if not (run / "assessment.json").is_file():
            raise ValueError(f"{run} has no assessment.json: assess it first (`assess FLIGHTDATA {run}`)")
        report = json.loads((run / "assessment.json").read_text())
        seed = json.loads((run / "run.json").read_text())["config"]["seed"]
        key = NET if args.net else "first_cycle_power"
        if key not in report["rows"][0]["champion"]:
            raise ValueError(f"{run}/assessment.json has no {key}: assess it again with this version")
        windows.add(report.get("motor_window", TIMESTEP))  # assessments before the window counted step by step
        if args.net and len(windows) > 1:
            raise ValueError(f"the runs' net powers count the motors over different windows ({sorted(windows)} s): "
                             "assess them again with one --motor-window")
        pairs = first_cycle_pairs(report["rows"], key)
        ratio = first_cycle_ratios(pairs)
        _, p_value, _ = wilcoxon_signed_rank([a for a, _ in pairs], [b for _, b in pairs])
        s = report["summary"]
        ratios.append(float(np.median(ratio)))
        print(f"| {run} | {seed} | {np.median([a for a, _ in pairs]) / 1e3:.2f} | "
              f"{np.median([b for _, b in pairs]) / 1e3:.2f} | {sum(r > 1 for r in ratio)} of {len(report['rows'])} | "
              f"{np.median(ratio):.3f} | {min(ratio):.3f} | {p_value:.2g} | {s['champion']['crashes']} |")
    n = len(ratios)
    if n >= 2:
        mean, half = float(np.mean(ratios)), float(stats.t.ppf(0.975, n - 1) * np.std(ratios, ddof=1) / math.sqrt(n))
        print(f"median ratio over the {n} seeds: mean {mean:.3f}, 95 % t-interval {mean - half:.3f}-{mean + half:.3f} "
              f"(range {min(ratios):.3f}-{max(ratios):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
