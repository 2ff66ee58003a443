"""Benchmark: microseconds per kite-step of each way to fly the kite.

Every path starts from the same flying state (the uncontrolled kite settled
downwind, lines taut) so that all of them solve the same constraints. The
floors step the physics with the aero force frozen in qfrc_applied (MuJoCo's
work without the aero kernel); the paths with aero compute it every step.
Rows are medians over repeats in this one run; ratios are to the floor of
the same kind (single or batch). Budget: the paper's 4,000 trials of 42 s.

    python scripts/bench.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import mujoco.batch
import numpy as np

from kite_mj.aero import passive_callback
from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.kite import Kite
from kite_mj.rollout import NoSteering, fly
from kite_mj.wind import parse_wind

BUDGET_KITE_STEPS = 4000 * 10500  # 4,000 trials of 42 s at dt 0.004


def flying_state(kite):
    f = fly(kite, NoSteering(), parse_wind("constant").traces(5000, kite.timestep, [1]), [1], record=True)
    qpos = f.record["positions"][-1, 0] - kite.reference_positions
    return qpos.ravel(), f.record["velocities"][-1, 0].ravel(), f.record["slice_force"][-1, 0]


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000, help="steps per repeat")
    args = ap.parse_args()
    kite = Kite.build()
    model = kite.model
    qpos, qvel, slice_force = flying_state(kite)
    frozen = np.zeros(model.nv)
    for s, members in enumerate(kite.slice_members):
        for p in members:
            frozen[3 * p:3 * p + 3] += slice_force[s] / len(members)
    n_steps = args.steps
    rows = {}

    data = mujoco.MjData(model)

    def single(with_aero):
        data.qpos[:], data.qvel[:] = qpos, qvel
        data.userdata[:3] = [8.0, 0, 0]
        data.qfrc_applied[:] = 0 if with_aero else frozen
        mujoco.mj_step(model, data, n_steps)

    floor = "single floor: mj_step, aero frozen"
    rows[floor] = (median_time(lambda: single(False), args.repeats) / n_steps, floor)
    with passive_callback(kite):
        single(True)  # compile and warm up
        rows["single: mj_step + passive aero callback"] = (
            median_time(lambda: single(True), args.repeats) / n_steps, floor)

    for n in (20, 100):
        batch = mujoco.batch.Batch(model, n)
        b_qpos, b_qvel, b_applied = batch.bind("qpos"), batch.bind("qvel"), batch.bind("qfrc_applied")

        def batch_floor():
            b_qpos[:], b_qvel[:], b_applied[:] = qpos, qvel, frozen
            for _ in range(n_steps):
                batch.step()

        floor = f"batch floor N={n}: Batch.step, aero frozen"
        rows[floor] = (median_time(batch_floor, args.repeats) / n_steps / n, floor)
        spec = NetworkSpec("dtrnn")
        genomes = spec.random_genomes(np.random.default_rng(0), n) * 0.1  # gentle: all keep flying
        winds = parse_wind("gusty").traces(n_steps, kite.timestep, range(n))
        start = np.tile(qpos, (n, 1))

        def closed_loop():
            fly(kite, NetworkPolicy(spec, genomes, kite.timestep), winds, np.arange(n), qpos0=start)

        closed_loop()  # compile
        rows[f"batch N={n}: aero + sensors + DTRNN population, all cores"] = (
            median_time(closed_loop, args.repeats) / n_steps / n, floor)

    print(f"mujoco {mujoco.__version__}, {n_steps} steps x {args.repeats} repeats, medians")
    print("| path | us/kite-step | x floor | paper budget (min) |")
    print("|---|---|---|---|")
    for name, (value, floor) in rows.items():
        ratio = value / rows[floor][0]
        print(f"| {name} | {value * 1e6:.1f} | {ratio:.2f} | {value * BUDGET_KITE_STEPS / 60:.1f} |")


if __name__ == "__main__":
    main()
