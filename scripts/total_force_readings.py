"""How far apart are the readings of the paper's "total force" fitness, in generation 1?

The paper scores a trial by "the average of the aerodynamic forces produced
by the whole kite, or the component of the aerodynamic force in line with
the lines" (section 2.4). Three readings are flown here on the first
populations of the study's seeds (random genomes: what selection first sees):

  line   the force along the lines (kite_mj.rollout, fitness 'line')
  total  |sum of the slices' forces|, the study's 'total'
  slices sum of |each slice's force|: an arched canopy's slices pull
         outwards as well as along the lines, which the vector sum cancels

Each is summed over the steps flown and divided by the trial's steps (zero
after a crash), as the fitness is. Printed per seed: the mean ratio of each
reading to 'line', and Spearman's rank correlation with 'line' over the
trials (selection compares ranks within a pair: a reading that ranks the
trials as 'line' does selects as 'line' does), and the share of the GA's
tournament pairs (consecutive members on one trace) whose winner changes.

    python scripts/total_force_readings.py [SEEDS] [TRACES]   (default 1,2,3 and 3)
    python scripts/total_force_readings.py --champions RUNDIR ...   (evolved champions, one trace each)

The second form asks the same of evolved champions (each on one trace, all
on the same): selection late in a run compares such controllers.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy import stats

from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.kite import Kite
from kite_mj.rollout import fly
from kite_mj.wind import parse_wind

POPULATION, SECONDS = 20, 42.0  # the study's


def readings(kite: Kite, genomes: np.ndarray, trace_seed: int) -> dict[str, np.ndarray]:
    steps = int(round(SECONDS / kite.timestep))
    n = len(genomes)
    winds = np.repeat(parse_wind("gusty").trace(steps, kite.timestep, trace_seed)[None], n, axis=0)
    flight = fly(kite, NetworkPolicy(NetworkSpec(kind="dtrnn"), genomes, kite.timestep), winds,
                 np.full(n, trace_seed), record=True)
    r = flight.record
    flying = r["flying"]  # (T, n)
    slices = np.linalg.norm(r["slice_force"], axis=3).sum(axis=2)  # (T, n)
    alive = ~flight.diverged
    return {"line": flight.fitness("line"), "total": flight.fitness("total"),
            "slices": np.where(alive, (slices * flying).sum(axis=0) / steps, 0.0)}


def compare(values: dict[str, np.ndarray], pairs: bool = True) -> str:
    line = values["line"]
    keep = line > 0
    parts = []
    for key in ("total", "slices"):
        ratio = values[key][keep] / line[keep]
        rho = stats.spearmanr(line, values[key]).statistic
        text = f"{key}/line {np.mean(ratio):.3f} ({np.min(ratio):.3f}-{np.max(ratio):.3f}), Spearman {rho:.3f}"
        if pairs:
            a, b = line.reshape(-1, 2), values[key].reshape(-1, 2)
            text += f", pair winners changed {np.mean(np.sign(a[:, 0] - a[:, 1]) != np.sign(b[:, 0] - b[:, 1])):.2f}"
        parts.append(text)
    return "; ".join(parts)


def champions(dirs: list[str]) -> int:
    from kite_mj.controllers import load_controller

    kite = Kite.build()
    genomes = np.stack([load_controller(f"{d}/champion.json")[1] for d in dirs])
    values = readings(kite, genomes, 3 * 10**9)
    for d, line, total, slices in zip(dirs, values["line"], values["total"], values["slices"]):
        print(f"{d}: line {line:.0f} N, total {total:.0f} N, slices {slices:.0f} N")
    print(f"{len(dirs)} champions: {compare(values, pairs=False)}")
    return 0


def main() -> int:
    if {"-h", "--help"} & set(sys.argv[1:]):
        print(__doc__)
        return 0
    if len(sys.argv) > 1 and sys.argv[1] == "--champions":
        return champions(sys.argv[2:])
    seeds = [int(s) for s in (sys.argv[1] if len(sys.argv) > 1 else "1,2,3").split(",")]
    traces = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    kite = Kite.build()
    spec = NetworkSpec(kind="dtrnn")
    for seed in seeds:
        genomes = spec.random_genomes(np.random.default_rng(seed), POPULATION)  # the run's first population
        got = [readings(kite, genomes, 3 * 10**9 + 100 * seed + k) for k in range(traces)]
        values = {key: np.concatenate([g[key] for g in got]) for key in got[0]}
        print(f"seed {seed}, {traces} traces x {POPULATION} genomes: {compare(values)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
