"""Wind from the 6 m anemometer up to the kite: the logarithmic profile, and two other sources for a replay.

Frame: the project's (x downwind, z up, SI). A profile is a shape f(z) with f(z_ref) = 1; the wind at height z
is v_ref(t) * f(z), horizontal, along the measured direction.

Shapes:
  log    f(z) = ln(z / z0) / ln(z_ref / z0), z >= z0 (0 below): the neutral surface layer (Monin-Obukhov
         with no stability correction; Stull, "An Introduction to Boundary Layer Meteorology", 1988, ch. 9).
  power  f(z) = (z / z_ref)^alpha (Hellmann).
  table  f(z) interpolated linearly in a table of heights, constant above its top: one cycle's measured
         profile (source 'kite-profile').
Values:
  CITED: z0 = 0.03 m, Wieringa's class "open flat terrain; grass, few isolated obstacles" (J. Wieringa,
    "Representative roughness parameters for homogeneous terrain", Boundary-Layer Meteorology 63, 1993,
    table; the Davenport-Wieringa classification) for the Valkenburg airfield: flat open land with some
    vegetation (the data's README). Nothing in it is fitted to the flight.
  A fit to the given cycles would be tuning (none is made: WindProfile.fitted marks one); the replay records which
  profile it used.

Sources of v_ref(t), `reference_speed`:
  '6m'    the anemometer at 6 m, smoothed by a centred running mean of `smoothing` seconds (a gust at 6 m
          is not the gust at 170 m; the kite sees the mean shear);
  'kite'  the wind at the kite reconstructed from the kite's own measurements (an in-flight sensor, not a
          fit to the force): the one horizontal wind W for which |W - v_k| matches the Pitot airspeed |v_a|
          over the reel-out phase in least squares (`fitted_kite_wind`), carried to the reference height by
          the profile. Single samples (the wind along x alone: W = v_k.x + sqrt((v_k.x)^2 - |v_k|^2 +
          |v_a|^2), `kite_wind_estimate`) scatter by several m/s and blow up near the zenith. Schelbergen & Schmehl reconstruct the wind at the
          kite from the same flow measurement (Wind Energy Science 2024, "Swinging motion of a kite with
          suspended control unit", and the PhD thesis of Schelbergen 2024).
  'airspeed' the wind at the kite reconstructed SAMPLE BY SAMPLE from the kite's own Pitot airspeed and
          measured velocity, an input like the measured reel speed (`airspeed_wind`): the direction is the
          'kite' source's (fitted over the reel-out), the speed at each sample the root W of
          |W d - v_k| = |v_a| (d the horizontal unit direction, no vertical wind): W = b +- sqrt(b^2 - |v_k|^2
          + |v_a|^2), b = d . v_k, the root nearer the cycle's fitted wind. dW/d|v_a| = |v_a| / sqrt(...), so
          a sample is kept only where sqrt(...) >= 0.5 |v_a| (an airspeed error amplified at most twice;
          AIRSPEED_CONDITIONED); the others (no root, or worse conditioned: about 65 % of a crosswind reel-out,
          where the kite flies across the wind and its airspeed hardly depends on it) are interpolated in time
          between their neighbours; then a centred running mean of `smoothing` s (default 2 s) and the
          profile from the measured height down to the reference height. It gives the replay the gusts the
          Pitot saw, but a force test with it is partly a test GIVEN the airspeed (docs/v3.md).
  'kite-profile' the cycle's own wind profile, measured by the kite (`kite_profile`): the 'kite' source's
          direction; the speed in each PROFILE_BIN m band of height that the kite flew through for at least
          PROFILE_MIN_SAMPLES samples, in any phase, the one speed W for which |W d - v_k| best matches the
          Pitot there (least squares); at 6 m the anemometer's mean over the cycle; at 0 m none; linear in
          between, constant above the top band. Why: over these cycles the wind the kite measures rises
          steeply with height (from 2.8-7.3 m/s at about 140 m to 7.7-11.4 m/s in its top band, docs/v3.md), far more
          than the log law from its reel-out fit carries up, and the reel-in flies 90 m higher than the
          reel-out. Reconstructing the wind profile from the kite's flow measurement is how the flight's
          authors use these data (Schelbergen 2024, PhD thesis, TU Delft; the data's README). One profile a
          cycle, held over it: no gusts. An input measured by an in-flight sensor, not a fit to the force.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

REFERENCE_HEIGHT = 6.0  # m, the ground station's anemometer (the data's README)
CITED_ROUGHNESS = 0.03  # m, Wieringa 1993: open flat terrain (module docstring)
SOURCES = ("6m", "kite", "airspeed", "kite-profile")
# s, the centred running mean of each source's reference speed when WindProfile.smoothing is None: 30 s for
# the 6 m anemometer (a gust at 6 m is not the gust at the kite), 2 s for the per-sample airspeed wind (the
# data's 10 Hz samples scatter: the module docstring); the 'kite' source is one wind per cycle.
DEFAULT_SMOOTHING = {"6m": 30.0, "kite": 0.0, "airspeed": 2.0, "kite-profile": 0.0}
PROFILE_BIN = 25.0  # m, the height band of one point of a kite-profile (about 3 s of a climb at 8 m/s)
PROFILE_MIN_SAMPLES = 50  # a band needs 5 s of data at 10 Hz: fewer leave the speed ill-determined


@dataclasses.dataclass(frozen=True)
class WindProfile:
    """The profile's shape and where its reference speed comes from."""

    law: str = "log"  # 'log', 'power' or 'table'
    roughness: float = CITED_ROUGHNESS  # z0, m (log)
    exponent: float = 1.0 / 7.0  # alpha (power)
    reference_height: float = REFERENCE_HEIGHT
    source: str = "6m"  # '6m', 'kite', 'airspeed' or 'kite-profile' (module docstring)
    smoothing: float | None = None  # s, centred running mean of the reference speed; None: DEFAULT_SMOOTHING
    fitted: bool = False  # True when a parameter was fitted to flight data (tuning): say so in results
    heights: tuple[float, ...] = ()  # m, increasing from 0 (table)
    factors: tuple[float, ...] = ()  # f at those heights (table)

    def __post_init__(self):
        problems = []
        if self.law not in ("log", "power", "table"):
            problems.append(f"law must be 'log', 'power' or 'table', got {self.law!r}")
        if self.law == "table":
            h, f = np.asarray(self.heights, dtype=float), np.asarray(self.factors, dtype=float)
            if (len(h) < 2 or len(h) != len(f) or h[0] != 0 or not np.all(np.diff(h) > 0)
                    or not np.all(np.isfinite(f)) or not np.all(f >= 0)):
                problems.append("a table needs two or more increasing heights from 0 m and as many finite "
                                f"factors >= 0, got heights {self.heights} and factors {self.factors}")
        if not 0 < self.roughness < self.reference_height:
            problems.append(f"roughness must be in (0, {self.reference_height}) m, got {self.roughness}")
        if not 0 <= self.exponent < 1:
            problems.append(f"exponent must be in [0, 1), got {self.exponent}")
        if self.source not in SOURCES:
            problems.append(f"source must be one of {', '.join(SOURCES)}, got {self.source!r}")
        if self.smoothing is not None and not self.smoothing >= 0:
            problems.append(f"smoothing must be >= 0 s, got {self.smoothing}")
        if problems:
            raise ValueError("invalid wind profile: " + "; ".join(problems))

    @property
    def window(self) -> float:
        """s, the running mean actually used (smoothing, or the source's default)."""
        return DEFAULT_SMOOTHING.get(self.source, 0.0) if self.smoothing is None else float(self.smoothing)

    def factor(self, z: np.ndarray | float) -> np.ndarray:
        """f(z): the speed at height z (m) over the speed at the reference height."""
        z = np.asarray(z, dtype=float)
        if self.law == "log":
            zc = np.maximum(z, self.roughness)
            return np.log(zc / self.roughness) / math.log(self.reference_height / self.roughness)
        if self.law == "table":
            return np.interp(z, self.heights, self.factors)
        return (np.maximum(z, 0.0) / self.reference_height) ** self.exponent

    def describe(self) -> str:
        shape = {"log": f"log law, z0 = {self.roughness:g} m", "power": f"power law, alpha = {self.exponent:g}",
                 "table": f"a table of {len(self.heights)} heights"}[self.law]
        how = "FITTED to flight data (tuning)" if self.fitted else "cited"
        if self.source == "kite-profile":  # the same words before and after `kite_profile`: a replay rebuilds it
            return (f"the cycle's own profile, measured by the kite in {PROFILE_BIN:g} m bands of height from its "
                    "airspeed, the 6 m anemometer below them")
        if self.source == "kite":
            return f"{shape} ({how}), the wind at the kite fitted to its airspeed over the reel-out"
        if self.source == "airspeed":
            return (f"{shape} ({how}), the wind at the kite reconstructed per sample from its airspeed, "
                    f"{self.window:g} s running mean")
        return f"{shape} ({how}) from the 6 m anemometer, {self.window:g} s running mean"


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


def fitted_kite_wind(velocity: np.ndarray, airspeed: np.ndarray, iterations: int = 30) -> np.ndarray:
    """(2,) m/s: the one horizontal wind W (x, y) for which |W - v_k| best matches the Pitot airspeed over the
    samples given, in least squares (Gauss-Newton from W = (median single-sample estimate, 0)). Over a
    traction phase the kite flies every direction of its figure-eights, so W's speed and direction are both
    determined where a single sample's (the wind along x alone, `kite_wind_estimate`) is not."""
    first = kite_wind_estimate(velocity, airspeed)
    w = np.array([float(np.nanmedian(first)) if np.isfinite(first).any() else 5.0, 0.0])
    vk, vz = velocity[:, :2], velocity[:, 2]
    for _ in range(iterations):
        rel = w[None, :] - vk
        norm = np.sqrt(np.sum(rel * rel, axis=1) + vz * vz)
        step = np.linalg.lstsq(rel / norm[:, None], airspeed - norm, rcond=None)[0]
        w = w + step
        if np.abs(step).max() < 1e-4:
            break
    return w


AIRSPEED_CONDITIONED = 0.5  # a per-sample root is kept where it is >= this share of the airspeed (docstring)


def airspeed_wind(velocity: np.ndarray, airspeed: np.ndarray, direction: np.ndarray, expected: np.ndarray,
                  window_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """((n,) m/s, (n,) bool): the horizontal wind speed along `direction` (2,) unit at each sample, for which
    |W d - v_k| = |v_a| (module docstring, 'airspeed'), and which samples were solved (the rest interpolated).

    velocity (n, 3) m/s, the kite's; airspeed (n,) m/s; expected (n,) m/s, the wind each sample's root is
    chosen nearest to (the cycle's fitted wind at the kite's height); window_samples, the running mean's.
    """
    b = velocity[:, :2] @ direction
    disc = b * b - np.sum(velocity * velocity, axis=1) + airspeed * airspeed
    root = np.sqrt(np.maximum(disc, 0.0))
    hi, lo = b + root, b - root
    w = np.where(np.abs(hi - expected) <= np.abs(lo - expected), hi, lo)
    solved = (disc >= (AIRSPEED_CONDITIONED * airspeed) ** 2) & (w > 0)
    if not solved.any():
        return expected.astype(float).copy(), solved
    idx = np.arange(len(b))
    w = np.interp(idx, idx[solved], w[solved])
    return running_mean(w, window_samples), solved


MIN_REEL_OUT_SAMPLES = 50  # 5 s at 10 Hz: a cycle with less reel-out is fitted over all its samples


def _reel_out(cycle) -> np.ndarray:
    """The samples the 'kite' source fits over: the reel-out phase, the whole cycle if it has under 5 s."""
    use = cycle.phase == 1  # kite_mj.flightdata.REEL_OUT (not imported: no upward import)
    return use if use.sum() >= MIN_REEL_OUT_SAMPLES else np.ones(cycle.n, bool)


def _kite_direction(cycle) -> np.ndarray:
    """(2,) unit: the horizontal direction of the one wind fitted over the reel-out (`fitted_kite_wind`)."""
    use = _reel_out(cycle)
    w = fitted_kite_wind(cycle.velocity[use], cycle.airspeed[use])
    return w / np.linalg.norm(w)


def profile_reference_wind(cycle) -> np.ndarray:
    """(2,) m/s: a kite-profile's wind at 6 m, the anemometer's mean speed along the kite's direction."""
    return _anemometer_mean(cycle) * _kite_direction(cycle)


def _anemometer_mean(cycle) -> float:
    """m/s, the 6 m anemometer's mean over the cycle (its missing samples left out); ValueError if none."""
    w6 = float(np.nanmean(cycle.wind_speed_6m)) if np.isfinite(cycle.wind_speed_6m).any() else math.nan
    if not w6 > 0:
        raise ValueError(f"a kite-profile needs the 6 m anemometer's wind; it read a mean of {w6} m/s")
    return w6


def band_speed(velocity: np.ndarray, airspeed: np.ndarray, direction: np.ndarray, iterations: int = 30) -> float:
    """m/s: the one wind speed W along `direction` (2,) unit for which |W d - v_k| best matches the Pitot
    airspeed over the samples given, in least squares (Gauss-Newton from the samples' mean airspeed)."""
    w = float(np.mean(airspeed))
    d3 = np.array([direction[0], direction[1], 0.0])
    for _ in range(iterations):
        rel = w * d3[None, :] - velocity
        norm = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)  # (a sample moving with the air: no slope)
        slope = rel @ d3 / norm
        step = float(np.dot(slope, airspeed - norm) / max(np.dot(slope, slope), 1e-12))
        w += step
        if abs(step) < 1e-5:
            break
    return w


def kite_profile(cycle) -> WindProfile:
    """The cycle's own wind profile (the module docstring's 'kite-profile'): a 'table' WindProfile whose
    f(z) is the wind the kite measured at height z over the anemometer's mean at 6 m. Raises ValueError
    when the kite's data hold no band of PROFILE_MIN_SAMPLES samples or the anemometer read no wind."""
    w6 = _anemometer_mean(cycle)
    d = _kite_direction(cycle)
    z = cycle.position[:, 2]
    # (kite_mj.flightdata.load_cycle interpolates the data's dropouts; a FlightCycle made otherwise may hold NaN)
    ok = np.isfinite(cycle.airspeed) & np.all(np.isfinite(cycle.velocity), axis=1) & np.isfinite(z)
    band = np.floor(np.where(ok, z, 0.0) / PROFILE_BIN).astype(np.int64)
    heights, speeds = [0.0, REFERENCE_HEIGHT], [0.0, w6]
    bands = np.unique(band[ok])
    for b in bands[bands > REFERENCE_HEIGHT // PROFILE_BIN]:  # increasing, above the anemometer's band
        m = ok & (band == b)
        if m.sum() >= PROFILE_MIN_SAMPLES:
            heights.append(float(np.mean(z[m])))
            # (a speed below zero, a wind against the fitted direction, is taken as calm)
            speeds.append(max(band_speed(cycle.velocity[m], cycle.airspeed[m], d), 0.0))
    if len(heights) == 2:
        raise ValueError(f"a kite-profile needs {PROFILE_MIN_SAMPLES} samples in one {PROFILE_BIN:g} m band of "
                         "height above the anemometer; this cycle has none")
    return WindProfile(law="table", source="kite-profile", heights=tuple(heights),
                       factors=tuple(s / w6 for s in speeds))


def resolved(profile: WindProfile, cycle) -> WindProfile:
    """The profile a replay of `cycle` flies: a kite-profile made from `cycle` (always: a table made from
    another cycle is relative to that cycle's anemometer)."""
    return kite_profile(cycle) if profile.source == "kite-profile" else profile


def reference_speed(profile: WindProfile, cycle, sample_time: float = 0.1) -> np.ndarray:
    """(n, 2) m/s: the horizontal wind (x, y) at the reference height at each sample of a FlightCycle.

    '6m': the 6 m reading along its measured direction, centred running means of `window` s. 'kite': one
    wind for the cycle, `fitted_kite_wind` over its reel-out phase (the whole cycle if it has none), carried
    down to the reference height by the profile at the kite's median height there: the wind at the kite
    from the kite's own measurements, not a fit to the force. 'airspeed': that wind's direction, the speed
    per sample (`airspeed_wind`), each sample carried down by the profile at its measured height.
    """
    n = max(int(round(profile.window / sample_time)), 1)
    if profile.source == "6m":
        speed = running_mean(cycle.wind_speed_6m, n)
        d = np.unwrap(cycle.wind_direction_6m)
        d = np.arctan2(running_mean(np.sin(d), n), running_mean(np.cos(d), n))
        return np.stack([speed * np.cos(d), speed * np.sin(d)], axis=1)
    if profile.source == "kite-profile":
        return np.tile(profile_reference_wind(cycle), (cycle.n, 1))
    use = _reel_out(cycle)
    w = fitted_kite_wind(cycle.velocity[use], cycle.airspeed[use])
    w = w / float(profile.factor(np.median(cycle.position[use, 2])))
    if profile.source == "kite":
        return np.tile(w, (cycle.n, 1))
    speed, direction = float(np.linalg.norm(w)), w / np.linalg.norm(w)
    f = profile.factor(cycle.position[:, 2])
    at_kite, _ = airspeed_wind(cycle.velocity, cycle.airspeed, direction, speed * f, n)
    # below the profile's roughness height f is 0 (no wind there): keep the cycle's wind
    ref = np.where(f > 0, at_kite / np.maximum(f, 1e-9), speed)
    return ref[:, None] * direction[None, :]
