"""The V3 flying pumping cycles of its own (kite_mj.v3_pumping) against the measured flight, and its power curve.

    python scripts/v3_pumping.py cycles FLIGHTDATA --out results/v3/pumping [--seconds 450] [--processes 2]
    python scripts/v3_pumping.py cycles FLIGHTDATA/20191008_0013.csv.gz --out DIR   # one cycle's start
    python scripts/v3_pumping.py cycles FLIGHTDATA --out DIR --gusts gusty   # the same winds with gusts
    python scripts/v3_pumping.py cycles FLIGHTDATA --out DIR --wind kite-profile   # in the wind the kite measured
    python scripts/v3_pumping.py curve FLIGHTDATA/20191008_0013.csv.gz --out results/v3/pumping [--speeds 5 6 ... 12]
    python scripts/v3_pumping.py curve FLIGHTDATA/20191008_0013.csv.gz --out results/v3/pumping-scaled \
        --reel-in-reference-wind 6.16
    python scripts/v3_pumping.py reel-in-stats FLIGHTDATA   # where 6.16 m/s comes from
    ... cycles|curve ... --controller RUN/champion.json   # an evolved V3 controller (scripts/evolve_v3.py) flies

`cycles`: for every cycle file of a folder, the model flies its own cycles for `--seconds` from that cycle's
measured start, in that cycle's wind (kite_mj.windprofile, the kite's airspeed), and is compared with the
measured cycle's winch power (ground force x reel speed: the tether's power, as the model's; the data's
own ground_mech_power is the drum's, with its losses). `curve`: the same from one cycle's start, in steady
wind of each speed at 6 m carried up by the cited log law (z0 = 0.03 m). Resumable: one JSON per cycle or
speed; files already written are read back if they were flown on this model for as long, and a curve's
from the same cycle's start (else an error: a folder holds one run's results). Writes summary.csv /
curve.csv beside them. `reel-in-stats`:
the given cycles' median 6 m wind and reel-in force, and the correlation of the cycles' median reel-in
force with their mean 6 m wind squared (V3PumpingConfig.reel_in_reference_wind's source).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import json
import pathlib
import sys
import zlib

import numpy as np

from kite_mj.checkpoint import atomic_write_text
from kite_mj.flightdata import PHASE_CODES, cycle_files, cycle_name, load_cycle
from kite_mj.wind import parse_wind
from kite_mj.windprofile import WindProfile


def _flight_numbers(result: dict) -> dict:
    whole = result["whole_cycles"]
    return {"crashed": result["crashed"] or result["diverged"], "seconds_flown": result["seconds_flown"],
            "wind_reference": result["wind_reference"],
            "whole_cycles": whole["cycles"] if whole else 0,
            "cycle_power_W": whole["power"] if whole else float("nan"),
            # the KCU's motors' positive work over the same whole cycles (kite_mj.v3_energy.TapeMeter)
            "cycle_motor_power_W": whole["tape_power"] if whole else float("nan"),
            "reel_out_power_W": result["phase_power"]["traction"], "reel_in_power_W": result["phase_power"]["reel_in"],
            "model_hash": result["model_hash"]}


def _measured(cycle) -> dict:
    power = cycle.ground_force * cycle.reel_speed
    out = cycle.mask(PHASE_CODES["pp-ro"])
    return {"measured_cycle_power_W": float(power.mean()), "measured_reel_out_power_W": float(power[out].mean()),
            "measured_cycle_seconds": float(cycle.duration)}


def _controller_id(path) -> str:
    """What a results JSON records of its controller: the file's sha256, or 'hand-written'."""
    import hashlib

    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest() if path else "hand-written"


def _gust_seed(name: str, seed: int) -> int:
    """The gust trace's seed of a cycle's flight: its own for every cycle, the same on every run."""
    return seed + zlib.crc32(name.encode())


def _one_cycle(job):
    from kite_mj.v3_evolution import fly_controller

    path, seconds, controller, gusts, gust_seed, source = job
    cycle = load_cycle(path)
    wind = {} if gusts is None else {"gusts": parse_wind(gusts), "gust_seed": _gust_seed(cycle.name, gust_seed)}
    return {"cycle": cycle_name(path), "seconds_asked": seconds, **_measured(cycle),
            **_flight_numbers(fly_controller(cycle, seconds, controller or None, profile=WindProfile(source=source),
                                             **wind)),
            **({"gusts": gusts, "gust_seed": gust_seed} if gusts is not None else {}),
            **({"wind": source} if source != "kite" else {}),
            **({"controller": _controller_id(controller)} if controller else {})}


def _one_speed(job):
    from kite_mj.v3_evolution import fly_controller
    from kite_mj.v3_pumping import V3PumpingConfig

    path, seconds, speed, reference, controller = job
    result = fly_controller(load_cycle(path), seconds, controller or None,
                            config=V3PumpingConfig(reel_in_reference_wind=reference), profile=WindProfile(source="6m"),
                            wind_speed=speed)
    return {"wind_at_6m": speed, "reel_in_reference_wind": reference, "seconds_asked": seconds,
            "start_cycle": cycle_name(path), **_flight_numbers(result),
            **({"controller": _controller_id(controller)} if controller else {})}


def _run(jobs, worker, out: pathlib.Path, name, processes, expect: dict):
    """Fly the jobs not yet in `out` (one JSON each); a JSON already there must match `expect` (the model's
    hash, the seconds asked, ...) or nothing is flown."""
    out.mkdir(parents=True, exist_ok=True)
    rows, todo = {}, []
    for key, job in jobs:
        path = out / f"{key}.json"
        if path.exists():
            row = json.loads(path.read_text())
            wrong = {k: row.get(k) for k, v in expect.items() if row.get(k) != v}
            if wrong:
                raise ValueError(f"{path} was flown with {wrong}, not {({k: expect[k] for k in wrong})}: "
                                 "give another --out, or remove that folder's JSON files to fly them again")
            rows[key] = row
        else:
            todo.append((key, job))
    with concurrent.futures.ProcessPoolExecutor(max_workers=processes) as pool:
        for (key, _), row in zip(todo, pool.map(worker, [job for _, job in todo])):
            atomic_write_text(out / f"{key}.json", json.dumps(row, indent=1))
            rows[key] = row
            print(f"{key}: {_line(row)}", flush=True)
    table = [rows[key] for key, _ in jobs]
    with open(out / name, "w", newline="") as f:
        # every row's fields (a folder flown before a field was added has rows without it)
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for row in table for k in row)))
        writer.writeheader()
        writer.writerows(table)
    return table


def _line(row: dict) -> str:
    """A flight's numbers in words (its JSON holds them all)."""
    kw = lambda w: "-" if not np.isfinite(w) else f"{w / 1e3:.2f} kW"
    motors = row.get("cycle_motor_power_W", float("nan"))
    text = (f"{row['whole_cycles']} whole cycles, {kw(row['cycle_power_W'])} over them"
            + (f" (the KCU's motors {motors:.0f} W)" if np.isfinite(motors) else "")
            + f", reel-out {kw(row['reel_out_power_W'])}, reel-in {kw(row['reel_in_power_W'])}")
    if "measured_cycle_power_W" in row:
        text += f" (the measured cycle: {kw(row['measured_cycle_power_W'])}, reel-out {kw(row['measured_reel_out_power_W'])})"
    return text + (f", crashed after {row['seconds_flown']:.0f} s" if row["crashed"] else "")


def reel_in_stats(folder) -> dict:
    """Per cycle the mean 6 m wind and the median reel-in force; their medians and the correlation."""
    winds, forces = [], []
    for path in cycle_files(folder):
        cycle = load_cycle(path)
        winds.append(float(cycle.wind_speed_6m.mean()))
        forces.append(float(np.median(cycle.ground_force[cycle.mask(PHASE_CODES["pp-ri"])])))
    winds, forces = np.array(winds), np.array(forces)
    return {"cycles": len(winds), "median_wind_6m": float(np.median(winds)),
            "median_reel_in_force": float(np.median(forces)),
            "correlation_force_wind_squared": float(np.corrcoef(winds ** 2, forces)[0, 1])}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("cycles", help="fly from each cycle's start, in its wind, beside the measured cycle")
    c.add_argument("folder", help="a folder of the flight's cycle files, or one cycle file")
    c.add_argument("--gusts", help="gusts on each cycle's wind: a gust preset of kite-mj's --wind (gusty, light, "
                   "storm or phases of them), its relative speed scaled to the cycle's wind (v3_pumping.fly)")
    c.add_argument("--gust-seed", type=int, default=0, help="with --gusts: added to each cycle's own gust seed")
    c.add_argument("--wind", choices=("kite", "kite-profile"), default="kite",
                   help="each cycle's wind: kite (one wind fitted to its airspeed over the reel-out, the cited log "
                   "law over heights; default) or kite-profile (the cycle's own profile measured by the kite, "
                   "kite-mj replay's --wind kite-profile)")
    k = sub.add_parser("curve", help="the power curve: steady winds at 6 m from one cycle's start")
    k.add_argument("cycle", help="the cycle file whose start state is flown")
    k.add_argument("--speeds", type=float, nargs="+", default=[5, 6, 7, 8, 9, 10, 11, 12], help="winds at 6 m, m/s")
    k.add_argument("--reel-in-reference-wind", type=float,
                   help="scale the reel-in band by (wind / this)^2, m/s at 6 m (V3PumpingConfig; the flight's "
                   "median: 6.16); default: the fixed 950 N band")
    r = sub.add_parser("reel-in-stats", help="the given cycles' 6 m wind and reel-in force")
    r.add_argument("folder", help="a folder of the flight's cycle files")
    for p in (c, k):
        p.add_argument("--out", required=True, help="the results folder (one JSON a flight; resumable)")
        p.add_argument("--seconds", type=float, default=450.0, help="each flight's length, s")
        p.add_argument("--processes", type=int, default=2, help="flights in parallel")
        p.add_argument("--controller", help="an evolved V3 controller (scripts/evolve_v3.py's champion.json); "
                       "default: the hand-written one")
    args = parser.parse_args(argv)
    try:
        if args.command == "reel-in-stats":
            print(json.dumps(reel_in_stats(args.folder), indent=1))
            return 0
        from kite_mj.v3 import V3Kite

        out = pathlib.Path(args.out)
        model_hash = V3Kite.build().model_hash  # what v3_pumping.fly flies
        if args.controller:
            from kite_mj.v3_evolution import controller_flight

            controller_flight(args.controller)  # a bad file: one line, before any process
        # the hand-written controller's JSONs carry no "controller": None, so neither folder takes the other's
        controller = {"controller": _controller_id(args.controller) if args.controller else None}
        if args.command == "cycles":
            one = pathlib.Path(args.folder)
            files = [one] if one.is_file() else cycle_files(one)
            if args.gusts is not None:
                parse_wind(args.gusts)  # a bad name: one line, before any process
            jobs = [(cycle_name(p), (str(p), args.seconds, args.controller, args.gusts, args.gust_seed, args.wind))
                    for p in files]
            gusts = {"gusts": args.gusts, "gust_seed": args.gust_seed} if args.gusts is not None else {"gusts": None}
            table = _run(jobs, _one_cycle, out / "cycles", "summary.csv", args.processes,
                         {"model_hash": model_hash, "seconds_asked": args.seconds, **controller, **gusts,
                          # the default wind's JSONs carry no "wind" (the committed folders predate it)
                          "wind": None if args.wind == "kite" else args.wind})
            flown = [r for r in table if not r["crashed"]]
            ratio = [r["cycle_power_W"] / r["measured_cycle_power_W"] for r in flown if np.isfinite(r["cycle_power_W"])]
            print(f"{len(table)} cycles, {len(table) - len(flown)} crashed; whole-cycle power over the measured "
                  f"cycle's (median) {np.median(ratio):.2f}" if ratio else "no whole cycle flown")
        else:
            from kite_mj.v3_pumping import V3PumpingConfig

            V3PumpingConfig(reel_in_reference_wind=args.reel_in_reference_wind)  # bad values refused before any process
            jobs = [(f"wind{v:g}", (args.cycle, args.seconds, v, args.reel_in_reference_wind, args.controller))
                    for v in args.speeds]
            _run(jobs, _one_speed, out / "curve", "curve.csv", args.processes,
                 {"model_hash": model_hash, "seconds_asked": args.seconds, **controller,
                  "reel_in_reference_wind": args.reel_in_reference_wind,
                  "start_cycle": cycle_name(args.cycle)})
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
