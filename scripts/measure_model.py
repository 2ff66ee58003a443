"""Measure the model's physical behaviour: the numbers models/README.md reports.

- constraint quality: largest link drift and line overshoot in flight;
- the uncontrolled kite from zenith in constant 8 m/s wind: where it settles;
- an open-loop sine-steered flight: azimuth sweep, peak force, patterns;
- with --trim-sweep: the uncontrolled kite for several rear-line trims and
  centres of pressure (how the default trim was chosen).

    python scripts/measure_model.py [--kite NAME] [--controller champion.json] [--trim-sweep]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from kite_mj.analysis import analyze_record, path_angles
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.rollout import NoSteering, SineSteering, fly
from kite_mj.wind import parse_wind


def constraint_errors(kite, record):
    """(max link drift, max front-line overshoot, max rear-line overshoot) in m."""
    pos = record["positions"][:, 0]
    drift = 0.0
    for (ra, ca), (rb, cb) in kite.geometry.links():
        a, b = kite.geometry.particle_index(ra, ca), kite.geometry.particle_index(rb, cb)
        rest = np.linalg.norm(kite.reference_positions[a] - kite.reference_positions[b])
        drift = max(drift, float(np.abs(np.linalg.norm(pos[:, a] - pos[:, b], axis=1) - rest).max()))
    lengths = np.linalg.norm(pos[:, kite.line_tether_particles] - kite.line_anchor_positions, axis=2)
    limits = np.tile(kite.line_rest_lengths, (len(pos), 1))
    throw = kite.geometry.steer_length_difference * record["motor"][:, 0]
    limits[:, 2] += throw
    limits[:, 3] -= throw
    over = lengths - limits
    return drift, float(over[:, :2].max()), float(over[:, 2:].max())


def describe(name, kite, flight):
    r = flight.record
    a = analyze_record(r)
    az, el = path_angles(r["positions"][:, 0])
    drift, front, rear = constraint_errors(kite, r)
    tension = r["tensions"][:, 0].sum(axis=1)
    print(f"{name}:")
    print(f"  flew {a.seconds_flown:.1f} s{' (crashed)' if a.crashed else ''}; cycles {a.cycles}, loops {a.loops}")
    print(f"  azimuth {math.degrees(az.min()):+.0f}..{math.degrees(az.max()):+.0f} deg, "
          f"elevation {math.degrees(el.min()):.0f}..{math.degrees(el.max()):.0f} deg")
    print(f"  last 5 s: azimuth {math.degrees(az[-1250:].mean()):+.1f} deg, elevation "
          f"{math.degrees(el[-1250:].mean()):.1f} deg, total tension {tension[-1250:].mean():.0f} N")
    print(f"  mean line force {a.mean_line_force:.0f} N, peak |aero force| "
          f"{np.linalg.norm(r['aero_force'][:, 0], axis=1).max():.0f} N, peak total tension {tension.max():.0f} N")
    alpha = np.degrees(r["alpha"][:, 0][r["flying"][:, 0]])
    print(f"  slice angle of attack, median: outer {np.median(alpha[:, [0, -1]]):.1f} deg, inner "
          f"{np.median(alpha[:, 1:-1]):.1f} deg; 5-95 %: {np.percentile(alpha, 5):.1f}..{np.percentile(alpha, 95):.1f} "
          f"deg (stall at {kite.polar.summary()['cl_max_deg']:.0f} deg)")
    print(f"  largest link drift {drift * 1000:.1f} mm, largest line overshoot: front {front * 1000:.1f} mm, "
          f"rear {rear * 1000:.1f} mm (the rear limit moves with the motor, up to 39 mm a step)")


def trim_sweep(geometry):
    """The uncontrolled kite, constant 8 m/s, 42 s from zenith, per trim and centre of pressure."""
    n = int(42 / geometry.timestep)
    print("rear_trim (m) | pressure centre | crashed | elevation (deg) | total tension (N) | "
          "alpha outer / inner, last 5 s (deg)")
    for trim, centre in [(-0.15, 0.25), (-0.1, 0.25), (-0.05, 0.25), (0.0, 0.25), (0.03, 0.25), (0.06, 0.25),
                         (0.0, 0.5), (-0.1, 0.5)]:
        kite = Kite.build(dataclasses.replace(geometry, rear_trim=trim, pressure_centre=centre))
        r = fly(kite, NoSteering(), parse_wind("constant").traces(n, kite.timestep, [1]), [1], record=True).record
        _, el = path_angles(r["positions"][:, 0])
        alpha = np.degrees(r["alpha"][-1250:, 0])
        crashed = bool(r["crashed"][0] or r["diverged"][0])
        print(f"{trim:+.2f} | {centre:.2f} | {'yes at %.1f s' % r['crash_time'][0] if crashed else 'no'} | "
              f"{math.degrees(el[-1250:].mean()):.1f} | {r['tensions'][-1250:, 0].sum(axis=1).mean():.0f} | "
              + ("-" if crashed else f"{np.median(alpha[:, [0, -1]]):.1f} / {np.median(alpha[:, 1:-1]):.1f}"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kite", default="default", help="a kite variant (kite_mj.geometry.KITES)")
    ap.add_argument("--controller", help="also measure a controller's flight (gusty wind, seed 1)")
    ap.add_argument("--trim-sweep", action="store_true", help="also sweep the trim and centre of pressure")
    args = ap.parse_args()
    kite = Kite.build(kite_geometry(args.kite))
    dt, n = kite.timestep, int(42 / kite.timestep)
    constant = parse_wind("constant").traces(n, dt, [1])
    describe("uncontrolled, constant 8 m/s", kite, fly(kite, NoSteering(), constant, [1], record=True))
    for amplitude, period in ((0.08, 4.0), (0.2, 8.0)):
        describe(f"sine {amplitude:g} x {period:g} s, constant 8 m/s", kite,
                 fly(kite, SineSteering(amplitude, period), constant, [1], record=True))
    if args.controller:
        spec, genome, _ = load_controller(args.controller)
        gusty = parse_wind("gusty").traces(n, dt, [1])
        flight = fly(kite, NetworkPolicy(spec, genome[None], dt), gusty, [1], record=True)
        describe(f"{args.controller}, gusty", kite, flight)
    if args.trim_sweep:
        trim_sweep(kite.geometry)


if __name__ == "__main__":
    main()
