"""Write models/polar.csv: the kite's lift and drag coefficients, -180..180 deg.

The model is analytic (no measured LEI polar is published over the full
circle of angles). It has the flat-plate form used for full-range airfoil
data (Hoerner, Fluid-Dynamic Drag, 1965, ch. 3; Sheldahl & Klimas,
SAND80-2114, 1981, post-stall data of thin sections):

    CL(a) = CL_PEAK * sin(2 a)          peak at +-45 deg, zero at 0 and +-90
    CD(a) = CD_MIN + CD_90 * sin(a)^2   least at 0, greatest broadside

- CL_PEAK = 1.2: slope 2.4 /rad at small a, about 2/3 of Helmbold's
  low-aspect-ratio slope for this kite's projected aspect ratio of 3.3
  (3.6 /rad), the rest lost to the canopy's arc (anhedral) and flexing;
  a peak near 1.2 is the upper end of traction-kite values, as the paper
  asks for "relatively high drag and lift".
- CD_MIN = 0.1: an LEI section's drag at small a is 0.05-0.15 (the tube's
  bluff leading edge; Breukels 2011, TU Delft thesis).
- CD_90 = 1.2: a low-aspect-ratio plate broadside to the flow has
  CD = 1.1-1.3 (Hoerner); with CD_MIN that gives 1.3 at 90 deg.
The section is treated as symmetric in a, as a thin plate is.

Run: python scripts/make_polar.py   (rewrites models/polar.csv)
"""

import pathlib

import numpy as np

CL_PEAK = 1.2
CD_MIN = 0.1
CD_90 = 1.2

HEADER = """# Kite lift and drag coefficients over the full circle of angles of attack.
# Written by scripts/make_polar.py, which gives the model and its sources:
# CL = 1.2 sin(2a), CD = 0.1 + 1.2 sin(a)^2 (flat-plate form, Hoerner 1965).
# alpha_deg: angle of attack in degrees, -180..180 in 1 degree steps.
alpha_deg,cl,cd
"""


def main() -> None:
    alpha = np.arange(-180, 181)
    a = np.radians(alpha)
    cl = CL_PEAK * np.sin(2 * a)
    cd = CD_MIN + CD_90 * np.sin(a) ** 2
    rows = "".join(f"{d},{l:.6f},{c:.6f}\n" for d, l, c in zip(alpha, cl, cd))
    path = pathlib.Path(__file__).resolve().parent.parent / "models" / "polar.csv"
    path.write_text(HEADER + rows)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
