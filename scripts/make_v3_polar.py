"""Write models/v3/polar_v3.csv (the default, CFD), polar_v3_tunnel.csv and polar_v3_blend.csv: V3 slice polars.

Data (models/v3/, TUDELFT_V3_KITE, MIT): whole-kite CL, CD of the V3 shape against the angle of attack, on the
projected area 19.75 m^2 (properties.yaml):
  - RANS CFD of the rigid shape at Re 3e6 (Vire 2022, corrected by Poland 2025): the default, polar_v3.csv.
    Re 3e6 is the flight's Reynolds number (18 m/s x 2.6 m chord / 1.5e-5 m^2/s);
  - wind tunnel, TU Delft Open Jet Facility, Re 5e5 (Poland 2025), polar_v3_tunnel.csv: about twice the CFD's
    drag at 12 deg (0.19 against 0.11), with a jump between 9.4 and 11.5 deg (0.10 to 0.18, a low-Reynolds
    separation);
  - a blend, polar_v3_blend.csv: the CFD's curves, the drag raised by the tunnel's excess at 12 deg (+0.084).
What the replays said (docs/v3.md): with the tunnel's polar the kite stalled within seconds at every rig trim
that did not fly at 8 deg: with d(CD/CL)/d(alpha) > 1 at the drag jump, a kite hung rigidly from its bridle
point is unstable in pitch (its equilibrium needs alpha - atan(CD/CL) to grow with alpha). With the blend the
kite flew, but slower than measured at the angles that gave the measured force (its L/D at CL 0.7 is 3.3, the
flight's about 4.5). With the CFD polar and the rig trim of kite_mj.v3.V3Geometry the replayed airspeed
matched the measured one (19.6 against 18.8 m/s on cycle 13's reel-out). The choice was made after seeing
cycles 13 and 43, so it is reported as a choice, not as an independent prediction.

From kite to slice. kite_mj's aero kernel (kite_mj/aero.py) gives each slice the table's CL, CD at the slice's
own angle of attack, on the slice's flat area, lift normal to the slice's span: the arc is resolved by the
geometry (outer slices are tilted, see a lower angle of attack, and their lift leans sideways). So the slice
table is not the kite's: it is found by measurement on the model. Starting from the CFD's coefficients rescaled
to the slices' flat area, repeat: fly nothing, blow the apparent wind at body angle alpha over the canopy in its
build pose, sum the kernel's slice forces, project on the kite's lift and drag directions, divide by q x 19.75
m^2, and move the slice table at each CFD angle by the difference to the CFD (a fixed point: 40 passes leave
the largest difference printed at the end).

Past the data, exactly as the default kite's polar (scripts/make_polar.py, `lei_polar`): the attached branch
from the zero-lift angle to the stall angle (the CL peak: 18 deg in both sweeps), Viterna-Corrigan beyond with
CD_max = 1.11 + 0.018 AR (AR 3.5, the projected aspect ratio), a flat plate's separated flow from behind and
the deflated wrong-side canopy.

Run: python scripts/make_v3_polar.py   (rewrites both files)
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys

import numpy as np
import scipy.optimize

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_polar import lei_polar  # noqa: E402  (the default kite's extension past stall, one implementation)

from kite_mj.aero import AeroKernel  # noqa: E402
from kite_mj.polar import Polar  # noqa: E402
from kite_mj.v3 import POLAR_FILE, V3_DIR, V3Geometry, V3Kite  # noqa: E402

CFD = V3_DIR / "CFD_RANS_Re3e6_alpha_sweep_beta_0_Vire2022_CorrectedByPoland2025.csv"
TUNNEL = V3_DIR / "WindTunnel_Re5e5_alpha_sweep_beta_0_Poland2025.csv"
OPERATING_ALPHA = 12.0  # deg: the flight's mean flow-vane angle in traction (cycles 1-85, 11-14 deg)


def blended_sweep():
    """The CFD's lift and drag curves, the drag raised by the wind tunnel's excess over the CFD at the
    operating angle (module docstring)."""
    a, cl, cd = read_sweep(CFD)
    ta, _, tcd = read_sweep(TUNNEL)
    excess = float(np.interp(OPERATING_ALPHA, ta, tcd) - np.interp(OPERATING_ALPHA, a, cd))
    return a, cl, cd + excess


OUTPUTS = {"cfd": (lambda: read_sweep(CFD), POLAR_FILE, "the CFD of Vire (2022) corrected by Poland (2025), Re 3e6"),
           "blend": (blended_sweep, V3_DIR / "polar_v3_blend.csv", "the CFD of Vire (2022) corrected by Poland "
                     "(2025), Re 3e6, its drag raised by the wind tunnel's (Poland 2025, Re 5e5) excess at 12 deg"),
           "tunnel": (lambda: read_sweep(TUNNEL), V3_DIR / "polar_v3_tunnel.csv",
                      "the wind tunnel of Poland (2025), Re 5e5")}
REFERENCE_AREA = 19.753  # m^2, projected (properties.yaml)
ASPECT_RATIO = 3.498  # projected (properties.yaml)
CD_MAX = 1.11 + 0.018 * ASPECT_RATIO  # Viterna & Corrigan 1982
CD_WEIGHT = 4.0  # drag's weight in the least squares: its values are about a quarter of the lift's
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


def make(source, verbose: bool = True) -> Polar:
    alpha, cl_kite, cd_kite = source()
    peak = int(np.argmax(cl_kite))
    alpha, cl_kite, cd_kite = alpha[:peak + 1], cl_kite[:peak + 1], cd_kite[:peak + 1]
    kite = V3Kite.build(V3Geometry(), polar=full_table(alpha, cl_kite, cd_kite))
    fit = cl_kite > 0  # the attached points (below the zero-lift angle the table is the extension's)

    def slice_table(p):
        # the kite's own curves, scaled (lift, drag) and stretched in angle: smooth by construction
        lift, drag, stretch = p
        return full_table(alpha * stretch, cl_kite * lift, cd_kite * drag)

    def model(p):
        return kite_coefficients(dataclasses.replace(kite, polar=slice_table(p)), alpha)

    def misfit(p):
        mcl, mcd = model(p)
        return float(np.sum(((mcl - cl_kite)[fit]) ** 2) + CD_WEIGHT * np.sum(((mcd - cd_kite)[fit]) ** 2))

    scale = REFERENCE_AREA / kite.slice_areas.sum()
    best = scipy.optimize.minimize(misfit, [scale, scale, 1.0], method="Nelder-Mead",
                                   options={"xatol": 1e-4, "fatol": 1e-8, "maxiter": 2000})
    polar = slice_table(best.x)
    mcl, mcd = model(best.x)
    if verbose:
        print(f"slice flat area {kite.slice_areas.sum():.2f} m^2, projected {kite.projected_area():.2f} m^2 "
              f"(published: 25 flat, 19.75 projected)")
        print(f"slice table = kite table x lift {best.x[0]:.3f}, x drag {best.x[1]:.3f}, "
              f"angles x {best.x[2]:.3f}")
        print("alpha_deg  CL_kite  CL_model  CD_kite  CD_model")
        for a, c1, c2, d1, d2 in zip(alpha[fit], cl_kite[fit], mcl[fit], cd_kite[fit], mcd[fit]):
            print(f"{a:8.2f} {c1:8.3f} {c2:9.3f} {d1:8.3f} {d2:9.3f}")
        print(f"largest difference on the attached points: CL {np.abs(mcl - cl_kite)[fit].max():.4f}, "
              f"CD {np.abs(mcd - cd_kite)[fit].max():.4f}")
    return polar


def write(polar: Polar, path: pathlib.Path, what: str) -> None:
    header = ("# V3 slice polar: CL and CD over the full circle, per slice of kite_mj's V3 canopy.\n"
              f"# Written by scripts/make_v3_polar.py from {what}\n"
              "# (TUDELFT_V3_KITE, MIT), fitted to the model's slices by measurement, extended past stall as the\n"
              f"# default kite's polar (Viterna-Corrigan, CD_max {CD_MAX:.3f}).\n"
              "alpha_deg,cl,cd\n")
    deg = np.degrees(polar.table[:, 0])
    rows = "".join(f"{d:.0f},{l:.6f},{c:.6f}\n" for d, l, c in zip(deg, polar.table[:, 1], polar.table[:, 2]))
    path.write_text(header + rows)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args()
    for source, path, what in OUTPUTS.values():
        print(f"== {what}")
        write(make(source), path, what)


if __name__ == "__main__":
    main()
