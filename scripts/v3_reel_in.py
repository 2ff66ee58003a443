"""How the replayed reel-in differs from the measured one (docs/v3.md, "Reel-in"), from a summary's records.

Reads the flight records (CYCLE.npz, written by `kite-mj replay --summary`, not committed) and the cycle
files, and prints per cycle flown to the end, over the measured reel-in split into five equal parts by
time: the reel-in speed, the measured and replayed airspeed (the replay's |wind at the canopy - canopy
velocity|, its velocity by differencing the 10 Hz canopy positions) and ground force; and over the whole
reel-in the RMS of the canopy's azimuthal speed (r cos(el) d az/dt), replayed and measured, and of the
steering command, replayed and measured. Then the medians over the cycles.

Run: python scripts/v3_reel_in.py SUMMARY_DIR CYCLE_DIR
"""

from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from kite_mj.flightdata import REEL_IN, cycle_file, load_cycle


def azimuthal_speed(position: np.ndarray, time: np.ndarray) -> np.ndarray:
    """(n,) m/s: r cos(elevation) d(azimuth)/dt of positions (n, 3)."""
    azimuth = np.unwrap(np.arctan2(position[:, 1], position[:, 0]))
    horizontal = np.hypot(position[:, 0], position[:, 1])
    return np.gradient(azimuth, time) * horizontal


def reel_in_study(record, cycle) -> dict:
    m = np.flatnonzero(record["measured_phase"] == REEL_IN)
    t = record["time"]
    p, wind = record["kite_position"][:, 0], record["wind"][:, 0]
    airspeed = np.linalg.norm(wind - np.gradient(p, t, axis=0), axis=1)
    parts = []
    for q in np.array_split(m, 5):
        parts.append({"reel_in_speed": float(-record["measured_reel_speed"][q].mean()),
                      "airspeed_measured": float(cycle.airspeed[q].mean()),
                      "airspeed_replayed": float(airspeed[q].mean()),
                      "force_measured": float(record["measured_ground_force"][q].mean()),
                      "force_replayed": float(record["line_force"][q, 0].mean())})
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))
    return {"parts": parts,
            "azimuthal_speed_rms_replayed": rms(azimuthal_speed(p, t)[m]),
            "azimuthal_speed_rms_measured": rms(azimuthal_speed(record["measured_position"], t)[m]),
            "steering_rms_replayed": rms(record["command"][m, 0]),
            "steering_rms_measured": rms(record["measured_steering"][m])}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("summary_dir", type=pathlib.Path, help="a `kite-mj replay --summary` folder")
    p.add_argument("cycle_dir", type=pathlib.Path, help="the folder of the cycle files it replayed")
    args = p.parse_args()
    summary_dir, cycle_dir = args.summary_dir, args.cycle_dir
    rows = json.loads((summary_dir / "summary.json").read_text())["rows"]
    studies = []
    for row in rows:
        if row["crashed"]:
            continue
        record = np.load(summary_dir / f"{row['cycle']}.npz")
        s = reel_in_study(record, load_cycle(cycle_file(cycle_dir, row['cycle'])))
        studies.append(s)
        first, last = s["parts"][0], s["parts"][-1]
        print(f"{row['cycle']}: reel-in force error {row['reel_in_force_err']:+.2f}; first/last fifth: reel-in "
              f"{first['reel_in_speed']:.1f}/{last['reel_in_speed']:.1f} m/s, airspeed measured "
              f"{first['airspeed_measured']:.1f}/{last['airspeed_measured']:.1f}, replayed "
              f"{first['airspeed_replayed']:.1f}/{last['airspeed_replayed']:.1f} m/s, force measured "
              f"{first['force_measured']:.0f}/{last['force_measured']:.0f}, replayed "
              f"{first['force_replayed']:.0f}/{last['force_replayed']:.0f} N; azimuthal speed RMS "
              f"{s['azimuthal_speed_rms_replayed']:.1f} (measured {s['azimuthal_speed_rms_measured']:.1f}) m/s; "
              f"steering RMS {s['steering_rms_replayed']:.2f} (measured {s['steering_rms_measured']:.2f})")
    med = lambda f: float(np.median([f(s) for s in studies]))
    print(f"\nmedians over {len(studies)} cycles flown to the end:")
    for k, name in ((0, "first"), (4, "last")):
        print(f"  {name} fifth of the reel-in: reel-in speed {med(lambda s: s['parts'][k]['reel_in_speed']):.1f} m/s, "
              f"airspeed measured {med(lambda s: s['parts'][k]['airspeed_measured']):.1f} / replayed "
              f"{med(lambda s: s['parts'][k]['airspeed_replayed']):.1f} m/s, force measured "
              f"{med(lambda s: s['parts'][k]['force_measured']):.0f} / replayed "
              f"{med(lambda s: s['parts'][k]['force_replayed']):.0f} N")
    print(f"  azimuthal speed RMS: replayed {med(lambda s: s['azimuthal_speed_rms_replayed']):.1f}, measured "
          f"{med(lambda s: s['azimuthal_speed_rms_measured']):.1f} m/s; steering RMS: replayed "
          f"{med(lambda s: s['steering_rms_replayed']):.2f}, measured {med(lambda s: s['steering_rms_measured']):.2f}")


if __name__ == "__main__":
    main()
