"""Wind from the 6 m anemometer up to the kite: the logarithmic profile, and two other sources for a replay.

Frame: the project's (x downwind, z up, SI). A profile is a shape f(z) with f(z_ref) = 1; the wind at height z
is v_ref(t) * f(z), horizontal, along the measured direction.

Shapes:
  log    f(z) = ln(z / z0) / ln(z_ref / z0), z >= z0 (0 below): the neutral surface layer (Monin-Obukhov
         with no stability correction; Stull, "An Introduction to Boundary Layer Meteorology", 1988, ch. 9).
  power  f(z) = (z / z_ref)^alpha (Hellmann).
Values:
  CITED: z0 = 0.03 m, Wieringa's class "open flat terrain; grass, few isolated obstacles" (J. Wieringa,
    "Representative roughness parameters for homogeneous terrain", Boundary-Layer Meteorology 63, 1993,
    table; the Davenport-Wieringa classification) for the Valkenburg airfield: flat open land with some
    vegetation (the data's README). Nothing in it is fitted to the flight.
  A fit to the given cycles is tuning: `fit_log_roughness` returns one and says so; the replay records which
  profile it used.

Sources of v_ref(t), `reference_speed`:
  '6m'    the anemometer at 6 m, smoothed by a centred running mean of `smoothing` seconds (a gust at 6 m
          is not the gust at 170 m; the kite sees the mean shear);
  'kite'  the wind at the kite reconstructed from the kite's own measurements (an in-flight sensor, not a
          fit): with the kite's velocity v_k and the Pitot airspeed |v_a|, and the wind along the frame's x
          (W x - v_k has length |v_a|): W = v_k.x + sqrt((v_k.x)^2 - |v_k|^2 + |v_a|^2), where real and
          well-conditioned; then v_ref = W / f(z_kite), one median per cycle (`reference_speed`). Schelbergen & Schmehl reconstruct the wind at the
          kite from the same flow measurement (Wind Energy Science 2024, "Swinging motion of a kite with
          suspended control unit", and the PhD thesis of Schelbergen 2024).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

REFERENCE_HEIGHT = 6.0  # m, the ground station's anemometer (the data's README)
CITED_ROUGHNESS = 0.03  # m, Wieringa 1993: open flat terrain (module docstring)


@dataclasses.dataclass(frozen=True)
class WindProfile:
    """The profile's shape and where its reference speed comes from."""

    law: str = "log"  # 'log' or 'power'
    roughness: float = CITED_ROUGHNESS  # z0, m (log)
    exponent: float = 1.0 / 7.0  # alpha (power)
    reference_height: float = REFERENCE_HEIGHT
    source: str = "6m"  # '6m' or 'kite' (module docstring)
    smoothing: float = 30.0  # s, centred running mean of the reference speed
    fitted: bool = False  # True when a parameter was fitted to flight data (tuning): say so in results

    def __post_init__(self):
        problems = []
        if self.law not in ("log", "power"):
            problems.append(f"law must be 'log' or 'power', got {self.law!r}")
        if not 0 < self.roughness < self.reference_height:
            problems.append(f"roughness must be in (0, {self.reference_height}) m, got {self.roughness}")
        if not 0 <= self.exponent < 1:
            problems.append(f"exponent must be in [0, 1), got {self.exponent}")
        if self.source not in ("6m", "kite"):
            problems.append(f"source must be '6m' or 'kite', got {self.source!r}")
        if not self.smoothing >= 0:
            problems.append(f"smoothing must be >= 0 s, got {self.smoothing}")
        if problems:
            raise ValueError("invalid wind profile: " + "; ".join(problems))

    def factor(self, z: np.ndarray | float) -> np.ndarray:
        """f(z): the speed at height z (m) over the speed at the reference height."""
        z = np.asarray(z, dtype=float)
        if self.law == "log":
            zc = np.maximum(z, self.roughness)
            return np.log(zc / self.roughness) / math.log(self.reference_height / self.roughness)
        return (np.maximum(z, 0.0) / self.reference_height) ** self.exponent

    def describe(self) -> str:
        shape = (f"log law, z0 = {self.roughness:g} m" if self.law == "log"
                 else f"power law, alpha = {self.exponent:g}")
        how = "FITTED to flight data (tuning)" if self.fitted else "cited"
        return f"{shape} ({how}) from the {self.source} reference, {self.smoothing:g} s running mean"


def running_mean(x: np.ndarray, samples: int) -> np.ndarray:
    """Centred running mean over `samples` (odd-ised), shrinking at the ends."""
    if samples <= 1:
        return np.asarray(x, dtype=float).copy()
    half = samples // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(len(x))
    lo, hi = np.maximum(idx - half, 0), np.minimum(idx + half + 1, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


WELL_CONDITIONED = 0.3  # the root must be >= this share of the airspeed (module docstring)


def kite_wind_estimate(velocity: np.ndarray, airspeed: np.ndarray) -> np.ndarray:
    """(n,) m/s, the wind along +x at the kite (module docstring); NaN where the speeds admit none or the
    estimate is ill-conditioned: dW/d|v_a| = |v_a| / root, so samples with root < 0.3 |v_a| (an error of
    more than 3x the airspeed's) are dropped."""
    b = velocity[:, 0]
    disc = b * b - np.sum(velocity * velocity, axis=1) + airspeed * airspeed
    out = np.full(len(b), np.nan)
    ok = disc >= (WELL_CONDITIONED * airspeed) ** 2
    out[ok] = b[ok] + np.sqrt(disc[ok])
    return out


def running_median(x: np.ndarray, samples: int) -> np.ndarray:
    """Centred running median over `samples`, ignoring NaN, shrinking at the ends."""
    half = max(samples, 1) // 2
    return np.array([np.nanmedian(x[max(i - half, 0):i + half + 1]) for i in range(len(x))])


def reference_speed(profile: WindProfile, cycle, sample_time: float = 0.1) -> np.ndarray:
    """(n,) m/s: v_ref at each sample of a FlightCycle (kite_mj.flightdata).

    '6m': the 6 m reading, centred running mean of `smoothing` s. 'kite': one value for the cycle, the median
    over its reel-out phase (the whole cycle if it has none) of the kite's well-conditioned estimates, each
    carried down to the reference height by the profile: single estimates scatter by several m/s (the Pitot
    sits off-centre at the bridle, the wind is not exactly along x) and blow up near the zenith.
    """
    if profile.source == "6m":
        return running_mean(cycle.wind_speed_6m, max(int(round(profile.smoothing / sample_time)), 1))
    w = kite_wind_estimate(cycle.velocity, cycle.airspeed) / profile.factor(cycle.position[:, 2])
    traction = cycle.phase == 1  # kite_mj.flightdata.REEL_OUT (not imported: no upward import)
    use = w[traction] if np.isfinite(w[traction]).sum() >= 10 else w
    if np.isfinite(use).sum() < 10:
        raise ValueError(f"{cycle.name}: the kite's airspeed and velocity give no wind estimate")
    return np.full(cycle.n, float(np.nanmedian(use)))


def fit_log_roughness(heights: np.ndarray, ratios: np.ndarray) -> float:
    """TUNING: the z0 (m) whose log law best matches speed ratios v(z)/v(6 m) at heights z (least squares
    in the ratio over a log grid of z0). Report any use of it as fitted, with the cycles it saw."""
    grid = np.logspace(-8, math.log10(REFERENCE_HEIGHT / 2), 400)
    err = [np.nanmean((WindProfile(roughness=z0).factor(heights) - ratios) ** 2) for z0 in grid]
    return float(grid[int(np.argmin(err))])
