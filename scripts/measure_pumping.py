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
    .venv/bin/python scripts/measure_pumping.py --depower-only --depower-max 0.8 --wind-speed 14
    .venv/bin/python scripts/measure_pumping.py --depower-only --kite pumping-inboard --depower-max 0.8
    .venv/bin/python scripts/measure_pumping.py --steering-step pumping-implicit pumping-inboard
    .venv/bin/python scripts/measure_pumping.py --pitch-moment pumping-implicit pumping-inboard
    .venv/bin/python scripts/measure_pumping.py --reel-in-cap [--wind-speed 8]
"""

import argparse

import numpy as np

from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import LINES, Kite
from kite_mj.analysis import path_angles
from kite_mj.rollout import FixedCommands, fly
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


def depower_curve(levels=np.linspace(0.0, 1.0, 11), depower_max=None, wind_speed=8.0, kite_name=None):
    """The kite held at 25 m in constant wind of `wind_speed` m/s at fixed depower levels (fractions of
    depower_max, m; default the task's): mean angle of attack, the whole kite's CL at its centre slices'
    angle (kite_mj.references), elevation, tension and the rear lines' share. `kite_name`: a
    geometry.KITES variant (default: the task's)."""
    from kite_mj.references import whole_kite_polar
    from kite_mj.wind import Wind

    options = {"reel_out_factor": 0.0}
    if depower_max is not None:
        options["depower_max"] = depower_max
    task = make_task("pumping", options)
    kite = Kite.build(kite_geometry(kite_name or task.kite))
    whole = whole_kite_polar(kite)
    steps = int(round(30.0 / kite.timestep))
    wind = Wind.constant(wind_speed)

    class Hold:
        def reset(self, n):
            self.out = np.zeros((n, 2))
            self.out[:, 1] = levels - 0.5

        def __call__(self, t, x):
            return self.out

    flight = fly(kite, Hold(), wind.traces(steps, kite.timestep, range(len(levels))),
                 np.arange(len(levels)), task=task, record=True)
    r, half = flight.record, steps // 2
    centre = kite.geometry.n_slices // 2
    print(f"Depower curve: pumping kite held at 25 m, constant {wind_speed:g} m/s, no steering, 15-30 s means "
          f"(depower_max {task.config.depower_max} m)")
    print("| depower (m of rear line) | mean alpha (deg) | outer / inner slices (deg) | whole-kite CL at the centre "
          "| elevation (deg) | tension (N) | rear lines (N) |")
    print("|---|---|---|---|---|---|---|")
    for i, level in enumerate(levels):
        alpha = np.degrees(r["alpha"][half:, i]).mean(axis=0)
        centre_alpha = np.radians(0.5 * (alpha[centre - 1] + alpha[centre]))
        _, el = path_angles(r["positions"][half:, i])
        tensions = r["tensions"][half:, i]
        print(f"| {level * task.config.depower_max:.2f} | {alpha.mean():.1f} | {alpha[0]:.1f} / {alpha[1]:.1f} | "
              f"{np.interp(centre_alpha, whole.alpha, whole.cl):.2f} | {np.degrees(el).mean():.0f} | "
              f"{tensions.sum(axis=1).mean():.0f} | {tensions[:, 2:].sum(axis=1).mean():.0f} |"
              + (" crashed" if flight.crashed[i] or flight.diverged[i] else ""))


def reel_in_cap(speeds=(1.0, 1.5, 2.0, 2.25, 2.5, 3.0, 4.0), wind_speed=8.0, seconds=16.0, settle=4.0):
    """The fully depowered kite reeled in from 50 m at fixed speeds (m/s) in constant wind, no steering
    (no force band: full speed above 1 mN), started at 75 deg elevation (near where it rests, 71 deg): over
    `settle` to `seconds` s, the reel
    speed reached, the line's range, the elevation's range, the mean tension, and whether it flew over
    the zenith (azimuth 180 deg). The quasi-steady reference (kite_mj.references: on the downwind side
    a depowered kite of L/D kappa reels in at most 1 / kappa of the wind) against the model."""
    import dataclasses
    import math

    from kite_mj.references import PowerReference
    from kite_mj.rollout import start_positions
    from kite_mj.wind import Wind

    kite = Kite.build(dataclasses.replace(kite_geometry("pumping-implicit"), line_length=50.0))
    start = start_positions(kite, 0.0, math.radians(75.0))
    steps = int(round(seconds / kite.timestep))
    window = slice(int(round(settle / kite.timestep)), steps)
    own = PowerReference.of(kite).own_depower_cycle(wind_speed)
    print(f"Reel-in at fixed speeds from 50 m and 75 deg, full depower, constant {wind_speed:g} m/s, no steering; "
          f"{settle:g} to {seconds:g} s (the reference's bound: {own['speed_in']:.2f} m/s, at the zenith)")
    print("| reel-in asked (m/s) | reached (m/s) | line (m) | elevation (deg) | tension (N) | over the zenith |")
    print("|---|---|---|---|---|---|")

    for v in speeds:
        task = make_task("pumping", {"reel_out_factor": 0.0, "min_length": 5.0, "max_length": 50.0,
                                     "reel_in_speed": v, "min_force": 1e-3, "retraction_force": 1e9})
        flight = fly(kite, FixedCommands(0.0, 0.5), Wind.constant(wind_speed).traces(steps, kite.timestep, [0]),
                     np.arange(1), task=task, record=True, qpos0=start)  # no steering, full depower
        r = flight.record
        az, el = (np.degrees(a[window]) for a in path_angles(r["positions"][:, 0]))
        line = r["line_length"][window, 0]
        over = bool(np.any(np.abs(az) > 90))
        print(f"| {v:g} | {-np.mean(r['reel_speed'][window, 0]):.2f} | {line[0]:.0f}-{line[-1]:.0f} | "
              f"{el.min():.0f}-{el.max():.0f} | {np.mean(r['winch_tension'][window, 0]):.0f} | "
              f"{'yes' if over else 'no'} |" + (" crashed" if flight.crashed[0] or flight.diverged[0] else ""))


def steering_step(kite_names, levels=(0.05, 0.1, 0.2)):
    """Each kite hovering at 25 m in constant 8 m/s wind, then a steering step at 10 s: the azimuth
    (deg) 1 s after the step, how fast it turns."""
    import math

    from kite_mj.wind import Wind

    levels = np.asarray(levels, float)
    task = make_task("pumping", {"reel_out_factor": 0.0})
    wind = Wind.constant(8.0)

    class Step:
        def reset(self, n):
            self.out = np.zeros((n, 2))
            self.out[:, 1] = -0.5

        def __call__(self, t, x):
            self.out[:, 0] = levels if t >= 10.0 else 0.0
            return self.out

    print("Steering step at 10 s from a hover at 25 m, constant 8 m/s: azimuth (deg) at 11 s")
    print("| kite | " + " | ".join(f"steering {s:g}" for s in levels) + " |")
    print("|---|" + "---|" * len(levels))
    for name in kite_names:
        kite = Kite.build(kite_geometry(name))
        steps = int(round(11.0 / kite.timestep))
        flight = fly(kite, Step(), wind.traces(steps, kite.timestep, range(len(levels))), np.arange(len(levels)),
                     task=task, record=True)
        az = [math.degrees(path_angles(flight.record["positions"][:, i])[0][-1]) for i in range(len(levels))]
        print(f"| {name} | " + " | ".join(f"{a:.1f}" for a in az) + " |")


def pitch_moment(kite_name="pumping-implicit", wind_speed=10.0, angles=np.arange(-6.0, 12.1, 1.0)):
    """The rigid kite at its zenith pose in wind from below at each angle (deg, no gravity): the whole
    kite's CL and the pitch moment (N m) of the model's own aero forces (kite_mj.aero.AeroKernel) about
    the line through its two front-line attachments; positive pitches the nose up. Where it crosses
    zero is where the kite hung from its front lines alone settles (docs/pumping.md)."""
    from kite_mj.aero import AeroKernel

    kite = Kite.build(kite_geometry(kite_name))
    g = kite.geometry
    theta = np.radians(np.asarray(angles, float))
    kernel = AeroKernel(kite, len(theta))
    wind = wind_speed * np.stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)], axis=1)
    zeros = np.zeros((len(theta), kite.model.nv))
    kernel(zeros, zeros, wind)
    force = kernel.force.reshape(len(theta), -1, 3)
    pos = g.zenith_positions().reshape(-1, 3)
    pivot = pos[g.particle_index(g.front_row, g.front_line_column)]  # the axis is along y through it
    r = pos - pivot
    moment = (r[None, :, 2] * force[..., 0] - r[None, :, 0] * force[..., 2]).sum(axis=1)
    lift = np.stack([-np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=1)
    cl = (force.sum(axis=1) * lift).sum(axis=1) / (0.5 * g.air_density * wind_speed**2 * kite.slice_areas.sum())
    print(f"Pitch moment about the front-line attachments, {kite_name}, {wind_speed:g} m/s, no gravity")
    print("| wind angle (deg) | centre slices' angle (deg) | whole-kite CL | moment (N m, + nose up) |")
    print("|---|---|---|---|")
    centre = g.n_slices // 2
    for k, a in enumerate(angles):
        mid = np.degrees(0.5 * (kernel.alpha[k, centre - 1] + kernel.alpha[k, centre]))
        print(f"| {a:.0f} | {mid:.1f} | {cl[k]:.3f} | {moment[k]:+.1f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--traces", type=int, default=10)
    parser.add_argument("--depower-max", type=float, help="the depower throw, m (default: the task's)")
    parser.add_argument("--wind-speed", type=float, default=8.0, help="the depower curve's constant wind, m/s")
    parser.add_argument("--depower-only", action="store_true", help="skip the chatter measurement")
    parser.add_argument("--kite", help="the depower curve's kite variant (default: the pumping task's)")
    parser.add_argument("--steering-step", nargs="+", metavar="KITE",
                        help="only the steering step (steering_step) of these kite variants")
    parser.add_argument("--pitch-moment", nargs="+", metavar="KITE",
                        help="only the pitch moment about the front-line attachments (pitch_moment) of these kites")
    parser.add_argument("--reel-in-cap", action="store_true",
                        help="only the depowered kite reeled in at fixed speeds (reel_in_cap)")
    args = parser.parse_args()
    if args.reel_in_cap:
        reel_in_cap(wind_speed=args.wind_speed)
        return
    if args.pitch_moment:
        for name in args.pitch_moment:
            pitch_moment(name)
        return
    if args.steering_step:
        steering_step(args.steering_step)
        return
    try:
        depower_curve(depower_max=args.depower_max, wind_speed=args.wind_speed, kite_name=args.kite)
    except ValueError as err:  # a bad --kite or --depower-max: one line, not a traceback
        parser.error(str(err))
    if args.depower_only:
        return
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
