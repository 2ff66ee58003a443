"""What the reel-out force's swings follow, measured and replayed (docs/v3.md, "The force's swings").

Two parts, both over the reel-out (`pp-ro`), every series high-passed (less its centred 20 s running mean,
so the cycle's trends drop out and the figure-eights' swings stay):

1. The tether's stretch, from the data alone, every cycle of FLIGHTDATA: the kite's distance from the
   ground station less the reeled-out length (the reel speed integrated from the cycle's start, so up to a
   constant) is the tether's stretch plus its sag, the bridle and the sensors' errors. Its swings are
   regressed on tension x length: a tether of axial stiffness EA stretches by T L / EA, L the unstretched
   length, distance / (1 + T / EA). Printed: the
   slope as an EA, the correlation, the swings' standard deviation and what the model's EA would make of
   the measured tension alone.
2. The kinematics, on the cycles given (replayed on the default model, `kite-mj replay`'s settings): the
   correlation of the ground force and of the airspeed (|wind - kite velocity| in the replay's wind, with
   the measured and with the replayed velocity) with the vertical speed, the tangential speed, the radial
   speed, the elevation, the absolute azimuth and the wind's radial part at the kite (its position in the
   wind window: what a quasi-steady kite's speed follows); the lag at which the airspeed best follows the sink
   rate (-vz), and the speed along the path's; the force's correlation with the measured reel speed; and
   the measured kite's airspeed with its speed along the path shifted against its course (how much the
   force's correlation depends on when the kite speeds up, relative to where it is heading).
3. The replayed kite's speed damping, on the first cycle given: the replay flown to --kick-at s (mid
   reel-out), there every particle but the tether's nodes (the canopy and the KCU) is given 2 m/s more
   along the canopy's velocity, and the speed's excess over the same replay unkicked is printed every
   0.1 s (how fast the model's speed along its path settles), with the change of the applied forces along
   the kick on the canopy and on the KCU 10 ms after it (what slows them).

Run: python scripts/v3_force_swings.py FLIGHTDATA [--cycles 13,52,70] [--kick-at 40]
"""

from __future__ import annotations

import argparse

import numpy as np

from kite_mj.flightdata import REEL_OUT, cycle_files, cycle_name, load_cycle
from kite_mj.replay import ReplayConfig, replay
from kite_mj.v3 import V3Geometry, V3Kite

WINDOW = 200  # samples: 20 s at 10 Hz


def high_pass(x: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """x less its centred running mean over `window` samples (the ends padded with the end values)."""
    pad = np.pad(x, (window // 2, window - window // 2 - 1), mode="edge")
    return x - np.convolve(pad, np.ones(window) / window, mode="valid")


def corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(high_pass(a), high_pass(b))[0, 1])


def reel_out(cycle) -> slice:
    i = np.flatnonzero(cycle.mask(REEL_OUT))
    return slice(i[0], i[-1] + 1)


def stretch_study(cycle, model_ea: float) -> dict:
    """The tether's stretch against tension x length over the reel-out (part 1)."""
    reeled = np.concatenate([[0.0], np.cumsum(cycle.reel_speed[:-1] * np.diff(cycle.time))])
    s = reel_out(cycle)
    residual = high_pass((cycle.distance - reeled)[s])
    tension, distance = cycle.ground_force[s], cycle.distance[s]
    slope = 0.0  # m per N m = 1 / EA; the unstretched length is distance / (1 + T / EA): a few rounds
    for _ in range(4):
        load = high_pass(tension * distance / (1.0 + tension * max(slope, 0.0)))  # T L, N m
        slope = float(np.dot(load, residual) / np.dot(load, load))
    return {"ea_N": 1.0 / slope if slope > 0 else float("nan"), "correlation": float(np.corrcoef(load, residual)[0, 1]),
            "residual_std_m": float(residual.std()), "model_stretch_std_m": float(load.std() / model_ea)}


def kinematics(position: np.ndarray, velocity: np.ndarray, wind: np.ndarray) -> dict:
    distance = np.linalg.norm(position, axis=1)
    radial = position / distance[:, None]
    vr = np.sum(velocity * radial, axis=1)
    return {"vz": velocity[:, 2], "vt": np.linalg.norm(velocity - vr[:, None] * radial, axis=1), "vr": vr,
            "elevation": np.arcsin(radial[:, 2]), "|azimuth|": np.abs(np.arctan2(radial[:, 1], radial[:, 0])),
            "wind_radial": np.sum(wind * radial, axis=1), "airspeed": np.linalg.norm(wind - velocity, axis=1)}


def best_lag(a: np.ndarray, b: np.ndarray, most: int = 50) -> tuple[float, float]:
    """(lag s, correlation): b shifted by the lag (positive: b later) that best correlates with a."""
    a, b = high_pass(a), high_pass(b)
    best = (0.0, -2.0)
    for lag in range(-most, most + 1):
        x, y = (a[:len(a) - lag], b[lag:]) if lag >= 0 else (a[-lag:], b[:len(b) + lag])
        c = float(np.corrcoef(x, y)[0, 1])
        if c > best[1]:
            best = (lag / 10.0, c)
    return best


def swing_study(cycle) -> None:
    """Part 2 for one cycle, printed."""
    result = replay(cycle, ReplayConfig())
    s, rec = reel_out(cycle), result.samples
    if not np.isfinite(rec["ground_force"][s]).all():
        print(f"\n{cycle.name}: the replay crashed or diverged before the reel-out's end: no swings to compare")
        return
    wind = rec["wind"][s]
    measured = kinematics(cycle.position[s], cycle.velocity[s], wind)
    replayed = kinematics(rec["position"][s], rec["velocity"][s], wind)
    f_meas, f_sim = cycle.ground_force[s], rec["ground_force"][s]
    print(f"\n{cycle.name}: reel-out force swings (std) {high_pass(f_meas).std():.0f} N measured, "
          f"{high_pass(f_sim).std():.0f} N replayed; their correlation {corr(f_meas, f_sim):+.2f}; "
          f"the measured force with the measured reel speed {corr(f_meas, cycle.reel_speed[s]):+.2f}, "
          f"the replayed {corr(f_sim, cycle.reel_speed[s]):+.2f}")
    print(f"  {'with':10s} {'force meas':>10s} {'replayed':>9s} {'airspeed meas':>13s} {'replayed':>9s} "
          f"{'meas vs replayed':>16s} {'std meas':>9s} {'replayed':>9s}")
    for key in ("vz", "vt", "vr", "elevation", "|azimuth|", "wind_radial"):
        print(f"  {key:10s} {corr(f_meas, measured[key]):+10.2f} {corr(f_sim, replayed[key]):+9.2f} "
              f"{corr(measured['airspeed'], measured[key]):+13.2f} {corr(replayed['airspeed'], replayed[key]):+9.2f} "
              f"{corr(measured[key], replayed[key]):+16.2f} {high_pass(measured[key]).std():9.2f} "
              f"{high_pass(replayed[key]).std():9.2f}")
    print(f"  {'airspeed':10s} {corr(f_meas, measured['airspeed']):+10.2f} {corr(f_sim, replayed['airspeed']):+9.2f} "
          f"{'':13s} {'':9s} {corr(measured['airspeed'], replayed['airspeed']):+16.2f} "
          f"{high_pass(measured['airspeed']).std():9.2f} {high_pass(replayed['airspeed']).std():9.2f}")
    for who, k in (("measured", measured), ("replayed", replayed)):
        lag, c = best_lag(-k["vz"], k["airspeed"])
        print(f"  the {who} airspeed follows the sink rate best {lag:+.1f} s later (correlation {c:+.2f})")
    for who, k in (("measured", measured), ("replayed", replayed)):
        lag, c = best_lag(-k["vz"], k["vt"])
        print(f"  the {who} speed along the path follows the sink rate best {lag:+.1f} s later (correlation {c:+.2f})")
    shifts = (-0.5, 0.0, 0.3, 0.5, 1.0)
    rows = [(t, shifted_airspeed(cycle.position[s], cycle.velocity[s], wind, int(round(t * 10)))) for t in shifts]
    print("  the measured kite with its speed along the path shifted against its course (+: earlier), the "
          "airspeed's and the measured force's correlation with it (squared): "
          + "; ".join(f"{t:+.1f} s {corr(measured['airspeed'], a):+.2f} / {corr(f_meas, a * a):+.2f}" for t, a in rows))


def shifted_airspeed(position: np.ndarray, velocity: np.ndarray, wind: np.ndarray, shift: int) -> np.ndarray:
    """The airspeed (m/s, |wind - v|) of a kite on this path whose speed along the path (tangential) is
    `shift` samples earlier than its own and whose course and radial speed are its own: how sensitive the
    airspeed is to when the kite speeds up against where it is heading (the ends held)."""
    radial = position / np.linalg.norm(position, axis=1)[:, None]
    vr = np.sum(velocity * radial, axis=1)[:, None] * radial
    tangential = velocity - vr
    speed = np.linalg.norm(tangential, axis=1)
    index = np.clip(np.arange(len(speed)) + shift, 0, len(speed) - 1)
    return np.linalg.norm(wind - vr - tangential * (speed[index] / speed)[:, None], axis=1)


class Kick:
    """A replay observer that adds `dv` m/s along the canopy's velocity to the canopy's and the KCU's
    particles before step `step` (kite_mj.replay.replay's observer), and keeps the applied forces (aero,
    drags, tether) along that direction on the canopy and on the KCU `probe` steps later."""

    def __init__(self, sim, run, members: list[int], kcu: int, step: int, dv: float, probe: int = 5):
        self.sim, self.run, self.members, self.kcu, self.step, self.dv = sim, run, members, kcu, step, dv
        self.probe, self.along, self.forces = probe, None, None

    def before(self, i: int) -> None:
        if i == self.step:
            _, velocity = self.run.canopy()
            self.along = velocity / np.linalg.norm(velocity)
            for k in self.members:
                self.sim.qvel[0, 3 * k:3 * k + 3] += self.dv * self.along
        elif i == self.step + self.probe:
            f = self.sim.applied[0].reshape(-1, 3) @ self.along
            self.forces = (float(sum(f[k] for k in self.members if k != self.kcu)), float(f[self.kcu]))

    def after(self, i: int) -> None:
        pass


def kick_study(cycle, at: float, dv: float = 2.0, seconds: float = 2.5) -> tuple[np.ndarray, tuple]:
    """Part 3: ((n,) m/s, the kicked replay's canopy speed less the unkicked one's every 0.1 s from the kick;
    (canopy, KCU) N, the change of the applied force along the kick 10 ms after it)."""
    geometry = V3Geometry()
    chain = V3Kite.build(geometry).chain_nodes
    nodes, kcu = {int(k) for k in chain[1:-1]}, int(chain[-1])
    members = [k for k in range(geometry.n_particles) if k not in nodes]
    step = int(round(at / geometry.timestep)) + 1  # just after the sample at `at`
    speeds, forces = [], []
    for push in (0.0, dv):
        kicks = []

        def observer(sim, run, length):
            kicks.append(Kick(sim, run, members, kcu, step, push))
            return kicks[-1]

        rec = replay(cycle, ReplayConfig(), geometry, seconds=at + seconds + 0.2, observer=observer).samples
        speeds.append(np.linalg.norm(rec["velocity"], axis=1))
        forces.append(kicks[-1].forces)
    first = int(round(at / 0.1)) + 1
    change = tuple(b - a for a, b in zip(*forces))
    return (speeds[1] - speeds[0])[first:first + int(round(seconds / 0.1))], change


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("flightdata", help="the folder of the flight's cycle files")
    p.add_argument("--cycles", default="13,52,70", help="the cycles to replay for part 2, by number")
    p.add_argument("--kick-at", type=float, default=40.0, help="part 3's kick, s from the first cycle's start")
    args = p.parse_args()
    model_ea = V3Geometry().tether_stiffness
    files = cycle_files(args.flightdata)
    print(f"1. The tether's stretch over the reel-out (the model's EA {model_ea / 1e3:.1f} kN)")
    print(f"{'cycle':14s} {'EA kN':>8s} {'corr':>6s} {'swings m':>9s} {'model EA would stretch m':>25s}")
    rows = []
    for path in files:
        cycle = load_cycle(path)
        r = stretch_study(cycle, model_ea)
        rows.append(r)
        print(f"{cycle.name:14s} {r['ea_N'] / 1e3:8.0f} {r['correlation']:+6.2f} {r['residual_std_m']:9.2f} "
              f"{r['model_stretch_std_m']:25.2f}")
    ea = np.array([r["ea_N"] for r in rows])
    ratio = np.array([r["residual_std_m"] / r["model_stretch_std_m"] for r in rows])
    print(f"median EA {np.nanmedian(ea) / 1e3:.0f} kN ({np.sum(np.isnan(ea))} cycles with no positive slope); "
          f"the measured swings are {ratio.min():.2f}-{ratio.max():.2f} of the stretch the model's EA gives")
    print("\n2. The kinematics (high-passed correlations over the reel-out)")
    wanted = [int(c) for c in args.cycles.split(",")]
    chosen = [load_cycle(p) for p in files if int(cycle_name(p).split("_")[-1]) in wanted]
    for cycle in chosen:
        swing_study(cycle)
    excess, (canopy, kcu) = kick_study(chosen[0], args.kick_at)
    print(f"\n3. {chosen[0].name}, kicked +2 m/s at {args.kick_at:g} s: the speed's excess every 0.1 s after, m/s")
    print("  " + " ".join(f"{x:+.2f}" for x in excess))
    print(f"  10 ms after the kick the applied force along it changed by {canopy:+.0f} N on the canopy, "
          f"{kcu:+.0f} N on the KCU")

if __name__ == "__main__":
    main()
