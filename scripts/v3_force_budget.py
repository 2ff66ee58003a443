"""Where the V3 replay's reel-out force error comes from: airspeed or force coefficient?
(docs/v3.md, "Where the force error comes from")

The tether force is F = q A C_R with q = rho |v_a|^2 / 2, so ln(F_sim / F_meas) = ln(q_sim / q_meas) +
ln(C_R,sim / C_R,meas) exactly. Per cycle, over the measured reel-out samples (label pp-ro, as the replay's
metrics) that the simulation still flew, this prints the mean ground force, the airspeed, kappa, C_R and the
angle of attack, measured and simulated:
  airspeed  measured: the Pitot; simulated: |wind_at_kite - v_kite| from the record (v_kite: the time
            derivative of the canopy's centre of mass, because the record's `velocities` are zeros)
  kappa     va_t / va_r, the apparent wind v_a = W - v_k split along the tether direction e_r (va_r = v_a.e_r)
            and across it: roughly the effective glide ratio, |v_a|^2 = va_r^2 (1 + kappa^2). Measured with
            the replay's own wind W at the measured height and the GPS velocity
  C_R       mean ground force / (rho A mean |v_a|^2 / 2), A the projected wing area, both sides alike
  alpha     simulated: the centre slice's; measured: the flow vane (front-bridle frame: not the same angle,
            so its trend against the wind counts, not its offset)
Then, over the cycles flown to the end, the Spearman correlation with the wind at the kite (the replay's
wind_at_kite_mean) of each sim/measured ratio, and the least-squares slopes against that wind of the exact
budget ln F = ln q + ln C_R.

Run: python scripts/v3_force_budget.py REPLAY_DIR FLIGHTDATA
  REPLAY_DIR: a `kite-mj replay --summary` output (<cycle>.npz and <cycle>.json); FLIGHTDATA: the cycle files
"""

from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np
from scipy.stats import spearmanr

from kite_mj.flightdata import REEL_OUT, SAMPLE_TIME, cycle_files, load_cycle
from kite_mj.v3 import V3Geometry
from kite_mj.windprofile import SOURCES, WindProfile, reference_speed

AREA = 19.75  # m^2, the V3's projected wing area (the flight data's README); C_R's ratio does not depend on it
RHO = V3Geometry().air_density  # kg/m^3, the replay's


def replay_profile(description: str) -> WindProfile:
    """The wind profile a replay used, from the description its JSON records."""
    for source in SOURCES:
        if WindProfile(source=source).describe() == description:
            return WindProfile(source=source)
    raise ValueError(f"the replay used a wind this script cannot rebuild: {description!r}")


def radial_split(position, va):
    """(va_r, va_t) m/s: the apparent wind along the tether direction (the kite's from the ground) and across."""
    er = position / np.linalg.norm(position, axis=1, keepdims=True)
    va_r = np.sum(va * er, axis=1)
    return va_r, np.linalg.norm(va - va_r[:, None] * er, axis=1)


def budget(cycle, rec, metrics) -> dict | None:
    """The reel-out means of one replayed cycle (module docstring); None if it flew none of its reel-out."""
    n = len(rec["time"])
    if n != cycle.n:  # a replay of the cycle's first part, as kite_mj.replay.replay windows it
        cycle = cycle.window(0.0, n * SAMPLE_TIME)
    # measured: the replay's wind at the measured kite's height
    profile = replay_profile(metrics["wind_profile"])
    wind = np.pad(reference_speed(profile, cycle), ((0, 0), (0, 1))) * profile.factor(cycle.position[:, 2])[:, None]
    va_r_m, va_t_m = radial_split(cycle.position, wind - cycle.velocity)
    # simulated (NaN after a crash; the last flown sample's central difference is NaN too, so it drops out)
    pos = rec["kite_position"][:, 0]
    va_sim = rec["wind"][:, 0] - np.gradient(pos, rec["time"], axis=0)
    va_r_s, va_t_s = radial_split(pos, va_sim)
    speed_sim = np.linalg.norm(va_sim, axis=1)
    m = cycle.mask(REEL_OUT) & rec["flying"][:, 0] & np.isfinite(speed_sim)
    if not m.any():
        return None
    f_meas, f_sim = cycle.ground_force[m].mean(), rec["line_force"][m, 0].mean()
    v2_meas, v2_sim = np.mean(cycle.airspeed[m] ** 2), np.mean(speed_sim[m] ** 2)  # q = rho v2 / 2
    alpha = rec["alpha"][:, 0]
    return {
        "cycle": metrics["cycle"], "wind": metrics["wind_at_kite_mean"],
        "crashed": bool(metrics["crashed"] or metrics["diverged"]), "flown_s": m.sum() * SAMPLE_TIME,
        "F_meas": f_meas, "F_sim": f_sim,
        "va_meas": cycle.airspeed[m].mean(), "va_sim": speed_sim[m].mean(),
        "kappa_meas": va_t_m[m].mean() / va_r_m[m].mean(), "kappa_sim": va_t_s[m].mean() / va_r_s[m].mean(),
        "CR_meas": f_meas / (0.5 * RHO * AREA * v2_meas), "CR_sim": f_sim / (0.5 * RHO * AREA * v2_sim),
        "alpha_sim": np.degrees(alpha[m, alpha.shape[1] // 2]).mean(),
        "vane": np.degrees(cycle.angle_of_attack[m]).mean(),
        "F_ratio": f_sim / f_meas, "q_ratio": v2_sim / v2_meas,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("replay_dir", type=pathlib.Path, help="a kite-mj replay --summary output folder")
    p.add_argument("flightdata", type=pathlib.Path, help="the folder of the flight's cycle files")
    a = p.parse_args()
    if not a.replay_dir.is_dir():
        p.error(f"no folder {a.replay_dir}")
    try:
        flights = {f.name.split(".")[0]: f for f in cycle_files(a.flightdata)}
    except ValueError as err:
        p.error(str(err))
    records = sorted(r for r in a.replay_dir.glob("*.npz") if r.stem in flights and r.with_suffix(".json").is_file())
    if not records:
        p.error(f"{a.replay_dir} holds no replay record <cycle>.npz (with its .json) of a cycle in {a.flightdata}")
    rows, skipped = [], []
    for path in records:
        try:
            metrics = json.loads(path.with_suffix(".json").read_text())
            with np.load(path) as rec:
                row = budget(load_cycle(flights[path.stem]), dict(rec), metrics)
        except (ValueError, KeyError) as err:  # e.g. a record of another format or wind
            p.error(f"{path}: {err}")
        if row:
            rows.append(row)
        else:
            skipped.append(path.stem)
    rows.sort(key=lambda r: r["wind"])
    for r in rows:
        r["CR_ratio"], r["kappa_ratio"] = r["CR_sim"] / r["CR_meas"], r["kappa_sim"] / r["kappa_meas"]

    print(f"{a.replay_dir}: reel-out means (measured label), over the samples the replay flew\n")
    print("| cycle | wind at kite (m/s) | F meas (N) | F sim (N) | F sim/meas | airspeed meas (m/s) "
          "| airspeed sim (m/s) | kappa meas | kappa sim | C_R meas | C_R sim | alpha sim (deg) | vane meas (deg) |")
    print("|---|" + "---|" * 12)
    for r in rows:
        print(f"| {r['cycle']}{' (crash, %.0f s)' % r['flown_s'] if r['crashed'] else ''} | {r['wind']:.2f} | "
              f"{r['F_meas']:.0f} | {r['F_sim']:.0f} | {r['F_ratio']:.3f} | {r['va_meas']:.2f} | {r['va_sim']:.2f} | "
              f"{r['kappa_meas']:.2f} | {r['kappa_sim']:.2f} | {r['CR_meas']:.3f} | {r['CR_sim']:.3f} | "
              f"{r['alpha_sim']:.1f} | {r['vane']:.1f} |")
    if skipped:
        print(f"\nno reel-out flown, left out: {', '.join(skipped)}")
    flown = [r for r in rows if not r["crashed"]]
    if len(flown) < 3:
        print(f"\n{len(flown)} cycles flown to the end: too few for correlations")
        return
    w = np.array([r["wind"] for r in flown])
    ratios = {k: np.array([r[k] for r in flown]) for k in ("F_ratio", "q_ratio", "CR_ratio", "kappa_ratio")}
    print(f"\nSpearman with the wind at the kite, sim/measured, {len(flown)} cycles flown to the end: "
          + ", ".join(f"{k} {spearmanr(w, v)[0]:+.2f}" for k, v in ratios.items()))
    # ln F = ln q + ln C_R per cycle, so the least-squares slopes add up exactly
    slope = {k: np.polyfit(w, np.log(v), 1)[0] for k, v in ratios.items()}
    print(f"log-slope budget of the sim/measured ratios, per m/s of wind: d ln(F)/dW {slope['F_ratio']:+.3f} = "
          f"d ln(q)/dW {slope['q_ratio']:+.3f} + d ln(C_R)/dW {slope['CR_ratio']:+.3f}")


if __name__ == "__main__":
    main()
