"""Write models/v3/polar_v3.csv: the V3's slice polar, so that the particle canopy flies the measured kite.

Data (models/v3/, TUDELFT_V3_KITE, MIT): whole-kite CL, CD of the rigid V3 shape against the angle of attack,
RANS CFD at Re 3e6 (Vire 2022, corrected by Poland 2025) -- the flight's Reynolds number (18 m/s x 2.6 m chord
/ 1.5e-5 m^2/s = 3e6); the wind tunnel (Poland 2025, Re 5e5) is a lower Reynolds number with about twice the
CFD's drag at 12 deg and is kept for comparison (`--compare`). Coefficients on the projected area 19.75 m^2
(properties.yaml).

From kite to slice. kite_mj's aero kernel (kite_mj/aero.py) gives each slice the table's CL, CD at the slice's
own angle of attack, on the slice's flat area, lift normal to the slice's span: the arc is resolved by the
geometry (outer slices are tilted, see a lower angle of attack, and their lift leans sideways). So the slice
table is not the kite's: it is found by measurement on the model. Starting from the CFD's coefficients rescaled
to the slices' flat area, repeat: fly nothing, blow the apparent wind at body angle alpha over the canopy in its
build pose, sum the kernel's slice forces, project on the kite's lift and drag directions, divide by q x 19.75
m^2, and move the slice table at each CFD angle by the difference to the CFD (a fixed point: 40 passes leave
the largest difference printed at the end).

Past the data, exactly as the default kite's polar (scripts/make_polar.py, `lei_polar`): the attached branch
from the zero-lift angle to the stall angle (the CL peak, 18 deg in the CFD), Viterna-Corrigan beyond with
CD_max = 1.11 + 0.018 AR (AR 3.5, the projected aspect ratio), a flat plate's separated flow from behind and
the deflated wrong-side canopy.

Run: python scripts/make_v3_polar.py [--compare]
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_polar import lei_polar  # noqa: E402  (the default kite's extension past stall, one implementation)

from kite_mj.aero import AeroKernel  # noqa: E402
from kite_mj.polar import Polar  # noqa: E402
from kite_mj.v3 import POLAR_FILE, V3_DIR, V3Geometry, V3Kite  # noqa: E402

CFD = V3_DIR / "CFD_RANS_Re3e6_alpha_sweep_beta_0_Vire2022_CorrectedByPoland2025.csv"
TUNNEL = V3_DIR / "WindTunnel_Re5e5_alpha_sweep_beta_0_Poland2025.csv"
REFERENCE_AREA = 19.753  # m^2, projected (properties.yaml)
ASPECT_RATIO = 3.498  # projected (properties.yaml)
CD_MAX = 1.11 + 0.018 * ASPECT_RATIO  # Viterna & Corrigan 1982
PASSES = 40
RELAXATION = 0.5  # of the difference moved per pass: a damped fixed point
SPEED = 20.0  # m/s, any: coefficients do not depend on it


def read_sweep(path: pathlib.Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = [r.split(",") for r in path.read_text().splitlines()[1:] if r.strip()]
    a = np.array([float(r[0]) for r in rows])
    head = path.read_text().splitlines()[0].split(",")
    cl = np.array([float(r[head.index("CL")]) for r in rows])
    cd = np.array([float(r[head.index("CD")]) for r in rows])
    return a, cl, cd


def attached_branch(alpha_deg: np.ndarray, cl: np.ndarray, cd: np.ndarray):
    """(alpha rad, CL, CD) from the interpolated zero-lift angle to the CL peak."""
    zero = np.flatnonzero((cl[:-1] < 0) & (cl[1:] >= 0))[0]
    w = -cl[zero] / (cl[zero + 1] - cl[zero])
    a0 = alpha_deg[zero] + w * (alpha_deg[zero + 1] - alpha_deg[zero])
    cd0 = cd[zero] + w * (cd[zero + 1] - cd[zero])
    peak = int(np.argmax(cl))
    keep = slice(zero + 1, peak + 1)
    return (np.radians(np.concatenate([[a0], alpha_deg[keep]])), np.concatenate([[0.0], cl[keep]]),
            np.concatenate([[cd0], cd[keep]]))


def full_table(alpha_deg, cl, cd) -> Polar:
    grid = np.arange(-180, 181)
    tcl, tcd = lei_polar(grid, attached=attached_branch(alpha_deg, cl, cd), cd_max=CD_MAX)
    return Polar(np.ascontiguousarray(np.stack([np.radians(grid.astype(float)), tcl, tcd], axis=1)))


def kite_coefficients(kite: V3Kite, alpha_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whole-kite CL, CD (on REFERENCE_AREA) of the model in its build pose at body angles alpha_deg."""
    kernel = AeroKernel(kite, len(alpha_deg))
    a = np.radians(alpha_deg)
    # build pose: facing -x, up +z; the air moves backwards (+x) and upwards onto the pressure side
    wind = SPEED * np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], axis=1)
    q = np.zeros((len(a), kite.model.nq))
    kernel(q, q.copy(), wind)
    total = kernel.slice_force.sum(axis=1)
    lift_dir = np.stack([-np.sin(a), np.zeros_like(a), np.cos(a)], axis=1)
    qa = 0.5 * kite.geometry.air_density * SPEED**2 * REFERENCE_AREA
    return np.sum(total * lift_dir, axis=1) / qa, np.sum(total * wind / SPEED, axis=1) / qa


def make(verbose: bool = True) -> Polar:
    alpha, cl_kite, cd_kite = read_sweep(CFD)
    peak = int(np.argmax(cl_kite))
    alpha, cl_kite, cd_kite = alpha[:peak + 1], cl_kite[:peak + 1], cd_kite[:peak + 1]
    geometry = V3Geometry()
    probe = V3Kite.build(geometry, polar=full_table(alpha, cl_kite, cd_kite))
    scale = REFERENCE_AREA / probe.slice_areas.sum()
    cl, cd = cl_kite * scale, cd_kite * scale
    fit = cl_kite > 0
    for _ in range(PASSES):
        kite = V3Kite.build(geometry, polar=full_table(alpha, cl, cd))
        mcl, mcd = kite_coefficients(kite, alpha)
        # only the attached branch's points move (below the zero-lift angle the table is the extension's)
        cl[fit] += RELAXATION * (cl_kite - mcl)[fit]
        cd[fit] += RELAXATION * (cd_kite - mcd)[fit]
    polar = full_table(alpha, cl, cd)
    mcl, mcd = kite_coefficients(V3Kite.build(geometry, polar=polar), alpha)
    if verbose:
        print(f"slice flat area {probe.slice_areas.sum():.2f} m^2, projected {probe.projected_area():.2f} m^2 "
              f"(published: 25 flat, 19.75 projected)")
        print("alpha_deg  CL_cfd  CL_model  CD_cfd  CD_model  CL_slice  CD_slice")
        for a, c1, c2, d1, d2, s1, s2 in zip(alpha, cl_kite, mcl, cd_kite, mcd, cl, cd):
            print(f"{a:8.2f} {c1:7.3f} {c2:9.3f} {d1:7.3f} {d2:9.3f} {s1:9.3f} {s2:9.3f}")
        fit = cl_kite > 0
        print(f"largest difference after {PASSES} passes, attached points: CL {np.abs(mcl - cl_kite)[fit].max():.4f}, "
              f"CD {np.abs(mcd - cd_kite)[fit].max():.4f}")
    return polar


def write(polar: Polar, path: pathlib.Path = POLAR_FILE) -> None:
    header = ("# V3 slice polar: CL and CD over the full circle, per slice of kite_mj's V3 canopy.\n"
              "# Written by scripts/make_v3_polar.py from the CFD of Vire (2022) corrected by Poland (2025), Re 3e6\n"
              "# (TUDELFT_V3_KITE, MIT), fitted to the model's slices by measurement, extended past stall as the\n"
              f"# default kite's polar (Viterna-Corrigan, CD_max {CD_MAX:.3f}).\n"
              "alpha_deg,cl,cd\n")
    deg = np.degrees(polar.table[:, 0])
    rows = "".join(f"{d:.0f},{l:.6f},{c:.6f}\n" for d, l, c in zip(deg, polar.table[:, 1], polar.table[:, 2]))
    path.write_text(header + rows)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", action="store_true", help="print the wind-tunnel sweep beside the CFD")
    args = parser.parse_args()
    write(make())
    if args.compare:
        a, cl, cd = read_sweep(TUNNEL)
        print("wind tunnel Re 5e5 (Poland 2025): alpha_deg CL CD")
        for row in zip(a, cl, cd):
            print("  %7.2f %6.3f %6.3f" % row)


if __name__ == "__main__":
    main()
