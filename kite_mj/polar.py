"""The lift and drag polar: CL(alpha), CD(alpha) from models/polar.csv."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from kite_mj.tables import read_numeric_csv

MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent / "models"
POLAR_CSV = MODELS_DIR / "polar.csv"


def polar_path(name: str) -> pathlib.Path:
    """A polar named by KiteGeometry.polar: a file in models/, else a path."""
    in_models = MODELS_DIR / name
    return in_models if in_models.is_file() else pathlib.Path(name)


@dataclasses.dataclass(frozen=True, eq=False)
class Polar:
    """A table on an even grid of angles of attack covering -180..180 deg.

    table: (n, 3) float64 rows of (alpha rad, CL, CD), alpha ascending with a
    constant step, first row -pi and last row +pi.
    """

    table: np.ndarray
    source: str = ""

    def __post_init__(self):
        t = self.table
        if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 3:
            raise ValueError(f"polar table must be (n >= 3, 3) rows of alpha, CL, CD; got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("polar table holds non-finite values")
        step = np.diff(t[:, 0])
        if not (np.allclose(step, step[0], rtol=1e-6) and step[0] > 0):
            raise ValueError("polar angles must be ascending with a constant step")
        if not (np.isclose(t[0, 0], -np.pi, atol=1e-9) and np.isclose(t[-1, 0], np.pi, atol=1e-9)):
            raise ValueError("polar angles must run from -180 to 180 degrees")

    @classmethod
    def load(cls, path: pathlib.Path | str = POLAR_CSV) -> "Polar":
        """Read a CSV of alpha_deg, cl, cd ('#' lines are comments)."""
        path = pathlib.Path(path)
        data = read_numeric_csv(path, "polar file", ("alpha_deg", "cl", "cd"))
        data[:, 0] = np.radians(data[:, 0])
        return cls(np.ascontiguousarray(data), source=str(path))

    @property
    def alpha_step(self) -> float:
        return float(self.table[1, 0] - self.table[0, 0])

    def coefficients(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CL and CD at alpha (rad, any shape), linearly interpolated; for plots and tests."""
        wrapped = (np.asarray(alpha) + np.pi) % (2 * np.pi) - np.pi
        return (np.interp(wrapped, self.table[:, 0], self.table[:, 1]),
                np.interp(wrapped, self.table[:, 0], self.table[:, 2]))


    def summary(self) -> dict:
        """The polar's landmarks on its own grid (angles in degrees).

        cl_0: CL at 0 deg; cl_max and cl_max_deg: the peak lift and its angle
        (the stall angle); ld_max and ld_max_deg: the best lift-to-drag ratio
        and its angle; the search runs over -90..90 deg.
        """
        alpha = np.degrees(self.table[:, 0])
        front = (alpha >= -90) & (alpha <= 90)
        a, cl, cd = alpha[front], self.table[front, 1], self.table[front, 2]
        i, j = int(np.argmax(cl)), int(np.argmax(cl / cd))
        return {"cl_0": float(self.coefficients(np.array(0.0))[0]), "cl_max": float(cl[i]),
                "cl_max_deg": float(a[i]), "ld_max": float(cl[j] / cd[j]), "ld_max_deg": float(a[j])}
