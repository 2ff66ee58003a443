"""The pumping model's measurements: the depower curve, and line-tension chatter.

Depower: the pumping kite held at 25 m (reel-out factor 0) in constant 8 m/s
wind, no steering, at fixed depower levels; mean angle of attack of the
slices, elevation and tension over the second half of 30 s.

Chatter: the shipped figure-eight champion, inextensible vs elastic lines.
A stiff one-way limit bounces between slack and taut: the tension jumps by
hundreds of newtons within one 4 ms step. Measured here per line over
gusty 42 s flights: the share of steps in which a line's tension changes by
more than 100 N in one step, and the share of steps in which a line is slack
(< 1 N) while its 0.1 s neighbourhood averages more than 100 N.

    .venv/bin/python scripts/measure_pumping.py [--traces 10]
"""

import argparse

import numpy as np

from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import LINES, Kite
from kite_mj.analysis import path_angles
from kite_mj.rollout import fly
from kite_mj.tasks import make_task
from kite_mj.wind import parse_wind

CHAMPION = "models/controllers/dtrnn_seed2.json"


def chatter(tensions: np.ndarray, flying: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(jump share, bounce share) per line over all flying steps; tensions (T, N, 4)."""
    jumps, bounces, steps = np.zeros(4), np.zeros(4), 0
    kernel = np.ones(25) / 25
    for i in range(tensions.shape[1]):
        t = tensions[flying[:, i], i]
        steps += len(t) - 1
        jumps += (np.abs(np.diff(t, axis=0)) > 100).sum(axis=0)
        for j in range(4):
            local = np.convolve(t[:, j], kernel, mode="same")
            bounces[j] += ((t[1:, j] < 1) & (local[1:] > 100)).sum()
    return jumps / steps, bounces / steps


def depower_curve(levels=np.linspace(0.0, 1.0, 11)):
    task = make_task("pumping", {"reel_out_factor": 0.0})
    kite = Kite.build(kite_geometry(task.kite))
    steps = int(round(30.0 / kite.timestep))

    class Hold:
        def reset(self, n):
            self.out = np.zeros((n, 2))
            self.out[:, 1] = levels - 0.5

        def __call__(self, t, x):
            return self.out

    flight = fly(kite, Hold(), parse_wind("constant").traces(steps, kite.timestep, range(len(levels))),
                 np.arange(len(levels)), task=task, record=True)
    r, half = flight.record, steps // 2
    print(f"Depower curve: pumping kite held at 25 m, constant 8 m/s, no steering, 15-30 s means "
          f"(depower_max {task.config.depower_max} m)")
    print("| depower (m of rear line) | mean alpha (deg) | outer / inner slices (deg) | elevation (deg) | tension (N) |")
    print("|---|---|---|---|---|")
    for i, level in enumerate(levels):
        alpha = np.degrees(r["alpha"][half:, i]).mean(axis=0)
        _, el = path_angles(r["positions"][half:, i])
        print(f"| {level * task.config.depower_max:.2f} | {alpha.mean():.1f} | {alpha[0]:.1f} / {alpha[1]:.1f} | "
              f"{np.degrees(el).mean():.0f} | {r['tensions'][half:, i].sum(axis=1).mean():.0f} |"
              + (" crashed" if flight.crashed[i] or flight.diverged[i] else ""))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--traces", type=int, default=10)
    args = parser.parse_args()
    depower_curve()
    print()
    spec, genome, _ = load_controller(CHAMPION)
    seeds = 5 * 10**9 + np.arange(args.traces)
    print(f"{CHAMPION}, {args.traces} gusty traces of 42 s (seeds from {seeds[0]}), figure-eight task")
    print("| lines | line | steps with a >100 N jump | steps slack amid tension | crashes |")
    print("|---|---|---|---|---|")
    for name in ("default", "pumping"):
        kite = Kite.build(kite_geometry(name))
        steps = int(round(42.0 / kite.timestep))
        policy = NetworkPolicy.copies(spec, genome, args.traces, kite.timestep)
        flight = fly(kite, policy, parse_wind("gusty").traces(steps, kite.timestep, seeds), seeds, record=True)
        jumps, bounces = chatter(flight.record["tensions"], flight.record["flying"])
        label = "inextensible (default)" if name == "default" else "elastic 2 mm Dyneema (pumping kite)"
        for j, line in enumerate(LINES):
            print(f"| {label} | {line} | {100 * jumps[j]:.2f} % | {100 * bounces[j]:.2f} % | "
                  f"{int((flight.crashed | flight.diverged).sum())} of {args.traces} |")


if __name__ == "__main__":
    main()
