"""Where a pumping flight's traction power goes: its place in the wind window against the quasi-steady ideal's.

  python scripts/traction_geometry.py FLIGHT.npz [FLIGHT.npz ...] [--after 20]

For each kite of each pumping flight record (kite-mj fly --task pumping, or a record of
kite_mj.power.assess_policy), over its traction (phase 0) after the first --after seconds (the launch),
step by step: cos(beta), beta the angle between the kite's direction from the ground station and the
wind; the reel-out factor f (reel speed over wind speed); the kite's airspeed and tangential speed; the
tension over the dynamic pressure of its airspeed (the force area A C_R, m^2); and the quasi-steady
traction power factor (cos beta - f)^2 f (Schmehl et al. 2013, "Traction power generation with tethered
wings"; Loyd 1980 at cos beta = 1), whose ratio between two flights or to the ideal cycle's is the share
of traction power their places in the window allow. The quasi-steady crosswind airspeed at the kite's
place is v_w (cos beta - f) sqrt(1 + G^2), G the whole kite's glide ratio with its lines' drag at Loyd's
point (kite_mj.references.PowerReference.loyd at the flight's mean line length; G of the pumping kite
whatever the record's). Medians over the flight's traction steps, but the traction power (tension x reel
speed), a mean; one line per kite.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def traction_geometry(record, i: int, after: float, glide_ratio: float) -> dict | None:
    """The module docstring's medians for kite i of a flight record, or None (too little traction)."""
    dt = float(record["timestep"])
    n = int(np.asarray(record["flying"])[:, i].sum())
    steps = np.arange(n)
    keep = (np.asarray(record["phase"])[:n, i] == 0) & (steps * dt >= after)
    if keep.sum() * dt < 5.0:
        return None
    centre = np.asarray(record["positions"])[:n, i].mean(axis=1)[keep]
    velocity = np.asarray(record["velocities"])[:n, i].mean(axis=1)[keep]
    wind = np.asarray(record["wind"])[:n, i][keep]
    direction = centre / np.linalg.norm(centre, axis=1)[:, None]
    wind_speed = np.linalg.norm(wind, axis=1)
    cos_beta = np.einsum("ij,ij->i", direction, wind) / wind_speed
    tangential = velocity - np.einsum("ij,ij->i", velocity, direction)[:, None] * direction
    airspeed = np.linalg.norm(wind - velocity, axis=1)
    tension = np.asarray(record["winch_tension"])[:n, i][keep]
    factor = np.asarray(record["reel_speed"])[:n, i][keep] / wind_speed
    air_density = 1.225  # kg/m^3, the model's (kite_mj.geometry.KiteGeometry.air_density)
    quasi_steady = wind_speed * np.clip(cos_beta - factor, 0.0, None) * math.sqrt(1.0 + glide_ratio ** 2)
    return {"seconds": float(keep.sum() * dt), "cos_beta": float(np.median(cos_beta)),
            "elevation_deg": float(np.degrees(np.median(np.arcsin(direction[:, 2])))),
            "reel_out_factor": float(np.median(factor)), "airspeed": float(np.median(airspeed)),
            "quasi_steady_airspeed": float(np.median(quasi_steady)),
            "tangential_speed": float(np.median(np.linalg.norm(tangential, axis=1))),
            "force_area_m2": float(np.median(tension / (0.5 * air_density * airspeed ** 2))),
            "power_factor": float(np.median(np.clip(cos_beta - factor, 0.0, None) ** 2 * factor)),
            "traction_power_W": float(np.mean(tension * factor * wind_speed))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("flights", nargs="+", help="pumping flight records (.npz)")
    p.add_argument("--after", type=float, default=20.0, help="seconds of launch left out (default 20)")
    args = p.parse_args(argv)
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.power import is_pumping_record
    from kite_mj.references import PowerReference

    reference = PowerReference.of(Kite.build(kite_geometry("pumping-implicit")))
    print("| flight | kite | traction (s) | cos beta | elevation (deg) | f | airspeed (m/s) | quasi-steady (m/s) | "
          "tangential (m/s) | T/q (m^2) | (cos beta - f)^2 f | traction power (W) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in args.flights:
        try:
            with np.load(path) as data:
                record = dict(data)
        except (OSError, ValueError) as err:
            print(f"error: cannot read flight record {path}: {err}", file=sys.stderr)
            return 2
        if not is_pumping_record(record):
            print(f"error: {path} is not a pumping flight record", file=sys.stderr)
            return 2
        glide = reference.loyd(8.0, line_length=float(np.mean(record["line_length"])))["lift_to_drag"]
        for i in range(np.asarray(record["flying"]).shape[1]):
            g = traction_geometry(record, i, args.after, glide)
            if g is None:
                continue
            print(f"| {path} | {i} | {g['seconds']:.0f} | {g['cos_beta']:.3f} | {g['elevation_deg']:.1f} | "
                  f"{g['reel_out_factor']:.3f} | {g['airspeed']:.1f} | {g['quasi_steady_airspeed']:.1f} | "
                  f"{g['tangential_speed']:.1f} | {g['force_area_m2']:.2f} | {g['power_factor']:.4f} | "
                  f"{g['traction_power_W']:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
