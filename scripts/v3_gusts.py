"""Are the V3's force swings gusts? The measurements behind docs/v3.md, "Gusts".

Per cycle file given, from the measurement alone (no replay):
  - r_pitot: the correlation, over the reel-out, of the measured tether force with the Pitot airspeed squared;
  - r_const: the same with |W f(z) - v_k|^2, the airspeed that ONE wind per cycle (the 'kite' source of
    kite_mj.windprofile, carried by the cited log profile) gives with the measured kite velocity v_k: if it
    is as high as r_pitot, the swings are in the kite's own velocity, not in gusts;
  - no_root, solved: the shares of the reel-out samples for which the per-sample wind along the fitted
    direction ('airspeed' source) has no root, and has a root >= 0.5 |v_a| (kept by airspeed_wind);
  - wind_ro, wind_ri: the median per-sample wind at the kite (m/s) over the solved samples of the reel-out
    and over the reel-in (where every sample is well conditioned), beside the cycle's one wind at the
    reel-out's median height;
  - k, W6_k, rms_k against W6, rms: least squares of k |W f(z) - v_k| = |v_a| over the whole cycle with a
    Pitot scale k free (and the reference wind W free) against k = 1: the Pitot reads k times the
    airspeed the log-profile wind and the kite's measured velocity give (an analysis, not used by replay).
  - k_ro: the same over the reel-out alone.
With --replay CYCLE: also replays that one cycle (the default replay) and prints the replayed airspeed's
spread, its correlation with the measured one, and the force coefficient F / v_a^2 of both.

Run: python scripts/v3_gusts.py CYCLE.csv.gz [...] [--replay CYCLE.csv.gz]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.optimize import least_squares

from kite_mj.flightdata import REEL_IN, REEL_OUT, load_cycle
from kite_mj.windprofile import AIRSPEED_CONDITIONED, WindProfile, fitted_kite_wind


def pitot_scale(cycle, mask, profile: WindProfile) -> tuple[float, float, float, float, float]:
    """(k, W6 with k free, rms with k free, W6 at k = 1, rms at k = 1) over the masked samples."""
    f = profile.factor(cycle.position[:, 2])

    def residual(x, k):
        wind = np.stack([x[0] * f, x[1] * f, 0 * f], axis=1)
        return (k * np.linalg.norm(wind - cycle.velocity, axis=1) - cycle.airspeed)[mask]

    free = least_squares(lambda x: residual(x[:2], x[2]), [4.0, 0.0, 1.0])
    one = least_squares(lambda x: residual(x, 1.0), [4.0, 0.0])
    rms = lambda r: float(np.sqrt(np.mean(r.fun ** 2)))
    return float(free.x[2]), float(np.hypot(*free.x[:2])), rms(free), float(np.hypot(*one.x)), rms(one)


def analyse(path) -> dict:
    c = load_cycle(path)
    p = WindProfile(source="kite")
    ro = c.mask(REEL_OUT)
    w = fitted_kite_wind(c.velocity[ro], c.airspeed[ro])
    f = p.factor(c.position[:, 2])
    w6 = w / float(p.factor(np.median(c.position[ro, 2])))
    wind = np.concatenate([w6[None] * f[:, None], np.zeros((c.n, 1))], axis=1)
    va_const = np.linalg.norm(wind - c.velocity, axis=1)
    r = lambda a, b: float(np.corrcoef(a[ro], b[ro])[0, 1])
    d = w / np.linalg.norm(w)
    b = c.velocity[:, :2] @ d
    disc = b * b - np.sum(c.velocity ** 2, axis=1) + c.airspeed ** 2
    solved = disc >= (AIRSPEED_CONDITIONED * c.airspeed) ** 2
    root = np.sqrt(np.maximum(disc, 0))
    expected = np.linalg.norm(w6) * f
    per_sample = np.where(np.abs(b + root - expected) <= np.abs(b - root - expected), b + root, b - root)
    ri = c.mask(REEL_IN)
    k, w6k, rmsk, w6_1, rms1 = pitot_scale(c, np.ones(c.n, bool), p)
    return {"cycle": c.name[-4:], "r_pitot": r(c.ground_force, c.airspeed ** 2),
            "r_const": r(c.ground_force, va_const ** 2), "no_root": float((disc[ro] < 0).mean()),
            "solved": float(solved[ro].mean()), "wind_cycle": float(np.linalg.norm(w)),
            "wind_ro": float(np.median(per_sample[ro & solved])) if (ro & solved).any() else float("nan"),
            "wind_ri": float(np.median(per_sample[ri])) if ri.any() else float("nan"),
            "k": k, "W6_k": w6k, "rms_k": rmsk, "W6": w6_1, "rms": rms1,
            "k_ro": pitot_scale(c, ro, p)[0]}


def replayed_airspeed(path) -> None:
    from kite_mj.replay import replay

    c = load_cycle(path)
    s = replay(c).samples
    ro = c.mask(REEL_OUT) & np.isfinite(s["ground_force"])
    va = np.linalg.norm(s["wind"] - s["velocity"], axis=1)
    print(f"{c.name} reel-out, replayed against measured: airspeed mean {va[ro].mean():.1f} / "
          f"{c.airspeed[ro].mean():.1f} m/s, std {va[ro].std():.2f} / {c.airspeed[ro].std():.2f}; correlation of "
          f"the two airspeeds {np.corrcoef(va[ro], c.airspeed[ro])[0, 1]:.2f}; F / v_a^2 "
          f"{np.mean(s['ground_force'][ro] / va[ro] ** 2):.2f} / {np.mean(c.ground_force[ro] / c.airspeed[ro] ** 2):.2f}"
          f" N s^2/m^2; correlation of the replayed force with the replayed airspeed squared "
          f"{np.corrcoef(s['ground_force'][ro], va[ro] ** 2)[0, 1]:.2f}")


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cycles", nargs="*", help="cycle files to analyse from the measurement alone")
    p.add_argument("--replay", help="also replay this cycle file")
    args = p.parse_args(argv)
    if not args.cycles and not args.replay:
        p.error("give cycle files, --replay CYCLE, or both")
    replay_path = args.replay
    rows = [analyse(c) for c in args.cycles]
    if rows:
        keys = list(rows[0])
        print(" ".join(f"{k:>9s}" for k in keys))
        for row in rows:
            print(" ".join(f"{v:9.3f}" if isinstance(v, float) else f"{v:>9s}" for v in row.values()))
        for key in ("r_pitot", "r_const", "no_root", "solved", "k", "k_ro"):
            vals = np.array([row[key] for row in rows])
            print(f"{key}: median {np.median(vals):.3f}, range {vals.min():.3f} .. {vals.max():.3f}")
    if replay_path:
        replayed_airspeed(replay_path)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
