"""Benchmark: microseconds per kite-step of each way to fly the kite.

Every path flies the same flight: an open-loop sine-steered figure-eight
from zenith in constant wind, so that all of them solve the same constraints.
The floors replay that flight's recorded aero forces into qfrc_applied, one
step at a time (MuJoCo's work without the aero kernel); the paths with aero
compute them every step.
Each variant is timed alternately with its floor, repeat by repeat, so that
both meet the same machine load; times are medians, ratios the median of the
per-repeat ratios. Budget: the paper's 4,000 trials of 42 s.

    python scripts/bench.py [--repeats 5] [--controller FILE] [--envs] [--pumping]

--envs adds the environments: the dm_control env, the Gymnasium KiteEnv and
KiteVectorEnv at N = 16, 64, 256 (random steering, autoreset), each against
the batch floor at its N (the single envs against the single floor).
"""

from __future__ import annotations

import argparse
import pathlib
import time

import mujoco
import mujoco.batch
import numpy as np

from kite_mj.aero import passive_callback
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.kite import Kite
from kite_mj.rollout import SineSteering, fly
from kite_mj.wind import parse_wind

BUDGET_KITE_STEPS = 4000 * 10500  # 4,000 trials of 42 s at dt 0.004
CHAMPION = pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers" / "dtrnn_seed2.json"


def recorded_flight(kite, n_steps):
    """(n_steps, nv) per-dof aero forces of a sine-steered flight, and its steering."""
    steer = SineSteering(0.08, 4.0)  # open-loop eights the default kite flies for 42 s (9 cycles)
    f = fly(kite, steer, parse_wind("constant").traces(n_steps, kite.timestep, [1]), [1], record=True)
    if f.crashed[0] or f.diverged[0]:
        raise RuntimeError("the benchmark flight crashed")
    forces = np.zeros((n_steps, kite.model.nv))
    for s, (members, shares) in enumerate(zip(kite.slice_members, kite.slice_member_shares)):
        for p, w in zip(members, shares):
            forces[:, 3 * p:3 * p + 3] += f.record["slice_force"][:, 0, s] * w
    return forces, f.record["motor"][:, 0]


def batch_replay(kite, n, forces, motor):
    """The batch floor: N kites replaying the recorded aero forces and steering, one Batch.step a step."""
    batch = mujoco.batch.Batch(kite.model, n)
    applied, ranges = batch.bind("qfrc_applied"), batch.expand("tendon_range")
    rest, rear = kite.line_rest_lengths, kite.line_tendon_ids[2:]
    throw = kite.geometry.steer_length_difference

    def run():
        batch.reset()
        for t in range(len(forces)):
            ranges[:, rear, 1] = rest[2:] + np.array([1.0, -1.0]) * throw * motor[t]
            applied[:] = forces[t]
            batch.step()

    return run


def interleaved(floor, variant, repeats, per_floor, per_variant=None):
    """Time floor and variant alternately, so both meet the same machine load.

    Returns medians (s per unit) of floor and variant and the median of the
    per-repeat ratios. per_floor / per_variant: units of work in one call
    (a callable for the variant, read after each call, when it varies)."""
    floors, variants, ratios = [], [], []
    for _ in range(repeats):
        start = time.perf_counter()
        floor()
        f = (time.perf_counter() - start) / per_floor
        start = time.perf_counter()
        variant()
        units = per_variant() if callable(per_variant) else (per_variant or per_floor)
        v = (time.perf_counter() - start) / units
        floors.append(f)
        variants.append(v)
        ratios.append(v / f)
    return float(np.median(floors)), float(np.median(variants)), float(np.median(ratios))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2500, help="steps per repeat")
    ap.add_argument("--controller", default=str(CHAMPION), help="the controller the batched rows fly")
    ap.add_argument("--envs", action="store_true", help="also the dm_control and Gymnasium environments")
    ap.add_argument("--pumping", action="store_true", help="also the pumping task: its compiled step against "
                    "the hook-by-hook loop")
    args = ap.parse_args()
    kite = Kite.build()
    spec, genome, _ = load_controller(args.controller)
    model = kite.model
    n_steps = args.steps
    forces, motor = recorded_flight(kite, n_steps)
    rest = kite.line_rest_lengths
    rear = kite.line_tendon_ids[2:]
    throw = kite.geometry.steer_length_difference
    wind = np.array([8.0, 0.0, 0.0])
    data = mujoco.MjData(model)

    def single(replay):
        mujoco.mj_resetData(model, data)
        data.userdata[:3] = wind
        for t in range(n_steps):
            model.tendon_range[rear, 1] = rest[2:] + np.array([1.0, -1.0]) * throw * motor[t]
            if replay:
                data.qfrc_applied[:] = forces[t]
            mujoco.mj_step(model, data)

    def single_with_callback():
        with passive_callback(kite):
            single(False)

    single_with_callback()  # compile and warm up
    f, v, r = interleaved(lambda: single(True), single_with_callback, args.repeats, n_steps)
    rows = [("single floor: mj_step, recorded aero replayed", f, 1.0),
            ("single: mj_step + passive aero callback", v, r)]
    model.tendon_range[rear, 1] = rest[2:]

    for n in (20, 100):
        batch_floor = batch_replay(kite, n, forces, motor)

        winds = parse_wind("gusty").traces(n_steps, kite.timestep, range(n))
        policy = NetworkPolicy.copies(spec, genome, n, kite.timestep)
        flown = []

        def closed_loop():
            flown.append(int(fly(kite, policy, winds, np.arange(n)).steps_flown.sum()))

        closed_loop()  # compile
        f, v, r = interleaved(batch_floor, closed_loop, args.repeats, n_steps * n, lambda: flown[-1])
        rows += [(f"batch floor N={n}: Batch.step, recorded aero replayed", f, 1.0),
                 (f"batch N={n}: aero + sensors + DTRNN champion, all cores", v, r)]

    if args.envs:
        rows += env_rows(kite, forces, motor, n_steps, args.repeats, single)
    if args.pumping:
        rows += pumping_rows(n_steps, args.repeats)

    print(f"mujoco {mujoco.__version__}, {n_steps} steps x {args.repeats} repeats, medians")
    print("| path | us/kite-step | kite-steps/s | x its floor (median of per-repeat ratios) | paper budget (min) |")
    print("|---|---|---|---|---|")
    for name, value, ratio in rows:
        print(f"| {name} | {value * 1e6:.1f} | {1 / value:,.0f} | {ratio:.2f} | {value * BUDGET_KITE_STEPS / 60:.1f} |")


def pumping_rows(n_steps, repeats, n=20):
    """The pumping task (elastic lines, winch, tether drag) on N kites: its one
    compiled call a step (the floor of this pair) against the same loop taken
    hook by hook in Python. Zero-weight networks: no steering, half depower,
    a kite that hovers and is reeled out (no crash, so both fly every step)."""
    from kite_mj.controllers import NetworkSpec
    from kite_mj.geometry import kite_geometry
    from kite_mj.tasks import make_task

    task = make_task("pumping")
    kite = Kite.build(kite_geometry(task.kite))
    spec = NetworkSpec(n_inputs=len(task.input_names), n_outputs=task.n_outputs)
    policy = NetworkPolicy(spec, np.zeros((n, spec.genome_size)), kite.timestep, task.input_scale)
    winds = parse_wind("gusty").traces(n_steps, kite.timestep, range(n))

    class Hooks:  # no compiled_step: rollout calls the task's hooks one by one
        def reset(self, count):
            policy.reset(count)

        def __call__(self, t, x):
            return policy(t, x)

    def compiled():
        fly(kite, policy, winds, np.arange(n), task=task)

    def hooks():
        fly(kite, Hooks(), winds, np.arange(n), task=task)

    compiled()
    hooks()  # compile both
    f, v, r = interleaved(compiled, hooks, repeats, n_steps * n)
    return [(f"pumping N={n}: winch, elastic lines, tether drag, DTRNN, one compiled call a step", f, 1.0),
            (f"pumping N={n}: the same, hook by hook in Python (x: against the compiled row)", v, r)]


def env_rows(kite, forces, motor, n_steps, repeats, single):
    """Environment rows: (name, seconds per kite-step, ratio to its floor)."""
    import kite_mj.gym as kite_gym
    from kite_mj.env import load

    rows = []
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.05, 0.05, (n_steps, 1))
    duration = (n_steps + 1) * kite.timestep  # one episode a repeat unless a kite crashes
    dm = load(wind="gusty", duration=duration, kite=kite)

    def dm_steps():
        dm.reset()
        for t in range(n_steps):
            if dm.step(actions[t]).last():
                dm.reset()

    single_env = kite_gym.KiteEnv(duration=duration, kite=kite)

    def gym_steps():
        single_env.reset(seed=0)
        for t in range(n_steps):
            _, _, terminated, truncated, _ = single_env.step(actions[t])
            if terminated or truncated:
                single_env.reset()

    for name, variant in (("dm_control env (kite_mj.env), one kite", dm_steps),
                          ("Gymnasium KiteEnv, one kite", gym_steps)):
        variant()
        f, v, r = interleaved(lambda: single(True), variant, repeats, n_steps)
        rows.append((name + f" (floor {f * 1e6:.1f} us: single mj_step)", v, r))
    for n in (16, 64, 256):
        batch_floor = batch_replay(kite, n, forces, motor)

        vec = kite_gym.KiteVectorEnv(num_envs=n, duration=duration, kite=kite)
        vec_actions = rng.uniform(-0.05, 0.05, (n_steps, n, 1))

        def vec_steps():
            vec.reset(seed=0)
            for t in range(n_steps):
                vec.step(vec_actions[t])

        vec_steps()
        f, v, r = interleaved(batch_floor, vec_steps, repeats, n_steps * n)
        rows.append((f"Gymnasium KiteVectorEnv N={n} (floor {f * 1e6:.1f} us: Batch.step N={n})", v, r))
    return rows


if __name__ == "__main__":
    main()
