"""Write the kite's polars, CL and CD over -180..180 deg in 1 deg steps.

models/polar.csv, the default: a cambered leading-edge-inflatable (LEI)
traction-kite section, made the way wind-energy codes make full-range polars
(AirfoilPrep, Hansen's "Aerodynamics of Wind Turbines" ch. 8):

1. Pre-stall section data: Breukels' LEI correlations (J. Breukels, "An
   engineering methodology for kite design", PhD thesis, TU Delft, 2011,
   ch. 3 and app. A: 2-D CFD of LEI sections fitted as polynomials in angle
   of attack, tube thickness t and camber kappa; the coefficients as the TU
   Delft Vortex-Step-Method code uses them). Cl is cubic and Cd quadratic in
   alpha (degrees); valid to about +-20 deg.
   Section chosen: t = 0.10 (tube diameter / chord) and kappa = 0.08
   (camber / chord): mid-range values for LEI traction kites (Breukels ch. 3
   used 0.07-0.12 and 0.06-0.12; "moderate camber and thickness", paper
   section 2.1).
2. From section to kite: each slice is a piece of a low-aspect-ratio wing and
   nothing else in the model makes induced flow, so Prandtl's lifting line
   (Anderson, Fundamentals of Aerodynamics, ch. 5) turns the section into a
   wing polar: alpha = alpha_2d + CL / (pi e AR), CD = Cd_2d + CL^2 / (pi e AR).
   AR = 3.3, the kite's projected aspect ratio (projected span 4 m)^2 /
   7.35 m^2 area: the arc's trailing vortices are spaced by the projected span;
   e = 0.9, a typical span efficiency. The canopy's arc itself is not
   corrected for: the model's slices are tilted along the arc, so the
   simulation resolves it.
3. Stall: where the wing CL peaks. Beyond it to 90 deg, the Viterna-Corrigan
   extrapolation (L. A. Viterna and R. D. Corrigan, "Fixed pitch rotor
   performance of large horizontal axis wind turbines", NASA CP-2230, 1982),
   continuous at the stall point by construction, with
   CD_max = 1.11 + 0.018 AR (their aspect-ratio fit).
4. 90 deg to the back: the flow meets the canopy from behind; a flat plate's
   separated flow (lift 0.7 of the front side's, the AirfoilPrep convention),
   reaching zero lift and the zero-lift drag at zero-lift angle + 180 deg.
5. Below the zero-lift angle: the canopy seen from the wrong side. A
   membrane's camber is held only by the pressure on its lower face, so
   reversed, the canopy deflates into a loose plate: separated-flow lift
   0.5 of the front side's (|CL| <= 0.3), drag rising to CD_max broadside.
The lift-curve slope is discontinuous at the zero-lift angle (the canopy
changes state there); lift and drag are continuous everywhere and periodic.

models/polar_flat_plate.csv, the earlier default kept for comparison: the
flat-plate form of full-range thin-section data (Hoerner, Fluid-Dynamic
Drag, 1965, ch. 3; Sheldahl & Klimas, SAND80-2114, 1981):
    CL = 1.2 sin(2a), CD = 0.1 + 1.2 sin(a)^2
(slope 2.4 /rad; CD 0.1 at 0, 1.3 broadside), symmetric in a.

Run: python scripts/make_polar.py   (rewrites both files)
"""

from __future__ import annotations

import pathlib

import numpy as np

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"

# LEI section (Breukels 2011), see the docstring
THICKNESS = 0.10
CAMBER = 0.08
BREUKELS_VALID_DEG = 20.0
# wing (lifting line)
ASPECT_RATIO = 3.3
SPAN_EFFICIENCY = 0.9
CD_MAX = 1.11 + 0.018 * ASPECT_RATIO  # Viterna & Corrigan 1982
BACK_LIFT_FACTOR = 0.7  # AirfoilPrep: flow from behind
WRONG_SIDE_LIFT_FACTOR = 0.5  # a deflated canopy: low |CL|

# flat plate (the earlier default)
PLATE_CL_PEAK = 1.2
PLATE_CD_MIN = 0.1
PLATE_CD_90 = 1.2


def breukels_section(alpha_deg: np.ndarray, t: float = THICKNESS, kappa: float = CAMBER):
    """2-D LEI section Cl, Cd at alpha (deg): Breukels' correlations (thesis app. A)."""
    s9 = -0.008011 * t**2 - 0.000336 * t + 0.000992
    s10 = 0.013936 * t**2 - 0.003838 * t - 0.000161
    s11 = 0.001243 * t**2 - 0.009288 * t - 0.002124
    s12 = 0.012267 * t**2 - 0.002398 * t - 0.000274
    s14 = -3.371000 * t**2 + 0.858039 * t + 0.141600
    s15 = 7.201140 * t**2 - 0.676007 * t + 0.806629
    s16 = 0.170454 * t**2 - 0.390563 * t + 0.101966
    cl = np.polyval([s9 * kappa + s10, s11 * kappa + s12, s14, s15 * kappa + s16], alpha_deg)
    cd2 = (0.546094 * t + 0.022247) * kappa**2 + (-0.071462 * t - 0.006527) * kappa + (0.002733 * t + 0.000686)
    cd0 = (0.123685 * t + 0.143755) * kappa + (0.495159 * t**2 - 0.105362 * t + 0.033468)
    return cl, cd2 * alpha_deg**2 + cd0


def attached_wing():
    """The wing's attached-flow branch from its zero-lift angle to stall.

    Returns (alpha rad, CL, CD) arrays, alpha ascending, from the zero-lift
    angle (CL = 0) to the stall angle (CL at its peak).
    """
    a2d = np.linspace(-10.0, BREUKELS_VALID_DEG, 3001)
    cl, cd = breukels_section(a2d)
    k = 1.0 / (np.pi * SPAN_EFFICIENCY * ASPECT_RATIO)
    alpha = np.radians(a2d) + k * cl
    cd = cd + k * cl**2
    zero = np.flatnonzero((cl[:-1] < 0) & (cl[1:] >= 0))[0]
    w = -cl[zero] / (cl[zero + 1] - cl[zero])  # zero lift, interpolated
    start = (alpha[zero] + w * (alpha[zero + 1] - alpha[zero]), 0.0, cd[zero] + w * (cd[zero + 1] - cd[zero]))
    peak = int(np.argmax(cl))
    if peak == len(cl) - 1:
        raise RuntimeError("the section's lift does not peak within Breukels' valid range")
    keep = slice(zero + 1, peak + 1)
    return (np.concatenate([[start[0]], alpha[keep]]), np.concatenate([[0.0], cl[keep]]),
            np.concatenate([[start[2]], cd[keep]]))


def lei_polar(alpha_deg: np.ndarray, attached=None, cd_max: float = CD_MAX):
    """(CL, CD) of the LEI kite polar at alpha_deg (any angles; periodic).

    attached: the attached branch (alpha rad, CL, CD) from zero lift to stall, default attached_wing();
    cd_max: Viterna-Corrigan's broadside drag. scripts/make_v3_polar.py passes the V3's.
    """
    att_a, att_cl, att_cd = attached_wing() if attached is None else attached
    CD_MAX = cd_max  # noqa: N806 (the module constant's name, for the formulas below)
    a0, cd0 = att_a[0], att_cd[0]  # zero-lift angle (rad) and drag there
    a_s, cl_s, cd_s = att_a[-1], att_cl[-1], att_cd[-1]  # stall
    # Viterna-Corrigan coefficients (continuous at the stall point)
    b1 = CD_MAX
    b2 = (cd_s - CD_MAX * np.sin(a_s) ** 2) / np.cos(a_s)
    a1 = CD_MAX / 2
    a2 = (cl_s - CD_MAX * np.sin(a_s) * np.cos(a_s)) * np.sin(a_s) / np.cos(a_s) ** 2
    alpha = np.radians(np.asarray(alpha_deg, dtype=float))
    alpha = (alpha - a0 + np.pi) % (2 * np.pi) + a0 - np.pi  # into [a0 - pi, a0 + pi)
    cl, cd = np.empty_like(alpha), np.empty_like(alpha)

    attached = (alpha >= a0) & (alpha <= a_s)
    cl[attached] = np.interp(alpha[attached], att_a, att_cl)
    cd[attached] = np.interp(alpha[attached], att_a, att_cd)

    stalled = (alpha > a_s) & (alpha <= np.pi / 2)
    x = alpha[stalled]
    cl[stalled] = a1 * np.sin(2 * x) + a2 * np.cos(x) ** 2 / np.sin(x)
    cd[stalled] = b1 * np.sin(x) ** 2 + b2 * np.cos(x)

    back = alpha > np.pi / 2  # up to a0 + pi: beta runs 0 .. 90 deg
    beta = (alpha[back] - np.pi / 2) / (a0 + np.pi / 2) * (np.pi / 2)
    cl[back] = -BACK_LIFT_FACTOR * a1 * np.sin(2 * beta)
    cd[back] = CD_MAX * np.cos(beta) ** 2 + cd0 * np.sin(beta) ** 2

    wrong = alpha < a0  # the canopy seen from the wrong side: gamma in [-180, 0) deg
    gamma = alpha[wrong] - a0
    cl[wrong] = WRONG_SIDE_LIFT_FACTOR * a1 * np.sin(2 * gamma)
    cd[wrong] = cd0 + (CD_MAX - cd0) * np.sin(gamma) ** 2
    return cl, cd


def flat_plate_polar(alpha_deg: np.ndarray):
    a = np.radians(alpha_deg)
    return PLATE_CL_PEAK * np.sin(2 * a), PLATE_CD_MIN + PLATE_CD_90 * np.sin(a) ** 2


def write(path: pathlib.Path, description: str, cl: np.ndarray, cd: np.ndarray, alpha: np.ndarray) -> None:
    header = ("# Kite lift and drag coefficients over the full circle of angles of attack.\n"
              f"# Written by scripts/make_polar.py, which gives the model and its sources: {description}\n"
              "# alpha_deg: angle of attack in degrees, -180..180 in 1 degree steps.\n"
              "alpha_deg,cl,cd\n")
    rows = "".join(f"{d},{l:.6f},{c:.6f}\n" for d, l, c in zip(alpha, cl, cd))
    path.write_text(header + rows)
    print(f"wrote {path}")


def main() -> None:
    alpha = np.arange(-180, 181)
    write(MODELS / "polar.csv",
          f"LEI section (Breukels 2011, t {THICKNESS}, camber {CAMBER}), lifting line (AR {ASPECT_RATIO}, "
          f"e {SPAN_EFFICIENCY}), Viterna-Corrigan past stall (CD_max {CD_MAX:.3f}).",
          *lei_polar(alpha), alpha)
    write(MODELS / "polar_flat_plate.csv",
          "flat-plate form CL = 1.2 sin(2a), CD = 0.1 + 1.2 sin(a)^2 (Hoerner 1965).",
          *flat_plate_polar(alpha), alpha)


if __name__ == "__main__":
    main()
