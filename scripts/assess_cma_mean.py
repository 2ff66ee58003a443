"""A CMA-ES pumping run's distribution mean, at its last checkpoint, on the held-out test traces.

  python scripts/assess_cma_mean.py RUNDIR [RUNDIR ...] [--traces 20] [--zero]

For each run (a CMA-ES run directory, finished or not): pycma's mean (xfavorite, in the gene box) is
flown on `traces` gusty 180 s traces from kite_mj.tasks.pumping.TEST_SEED, as every pumping assessment
(kite_mj.power.assess_pumping), from the run's start (its fixed AZ,EL, else the zenith); prints whole-cycle and net power, crash rate, cycles and the ledger's
worst residual. --zero also flies the zero genome on the same task (on a guided task: the baseline).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from kite_mj.checkpoint import CheckpointError
from kite_mj.evolve import Evolution
from kite_mj.power import assess_pumping
from kite_mj.rollout import start_pose
from kite_mj.tasks.pumping import TEST_SEED
from kite_mj.wind import parse_wind


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", metavar="RUNDIR")
    p.add_argument("--traces", type=int, default=20)
    p.add_argument("--zero", action="store_true", help="also fly the zero genome")
    a = p.parse_args(argv)
    for run in a.runs:
        try:
            evo = Evolution.resume(run)
        except (CheckpointError, ValueError) as err:
            print(f"error: {run}: {err}", file=sys.stderr)
            return 2
        if evo.config.optimizer != "cmaes" or evo.config.task != "pumping":
            print(f"error: {run} is not a CMA-ES pumping run", file=sys.stderr)
            return 2
        mean = np.clip(np.asarray(evo.optimizer.es.result.xfavorite, dtype=float), -1.0, 1.0)
        genomes = ([("zero genome", np.zeros_like(mean))] if a.zero else []) + [
            (f"mean at generation {evo.generation}", mean)]
        for name, genome in genomes:
            s = assess_pumping(evo.kite, evo.spec, genome, evo.task, parse_wind("gusty"), a.traces, 180.0,
                               first_seed=TEST_SEED, qpos0=start_pose(evo.kite, evo.config.start))
            print(f"{run}, {name}: whole cycles {s['cycle_power_mean']:.0f} W, net {s['net_power_mean']:.0f} W, "
                  f"crash rate {s['crash_rate']:.2f}, cycles {s['cycles']:.2f}, ledger worst "
                  f"{100 * s['ledger_residual_fraction_max']:+.2f} %", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
