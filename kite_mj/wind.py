"""Wind: the paper's gust and lull generator, presets, phases and recorded traces.

The wind is horizontal and uniform: speed s(t) along the direction
(cos psi, sin psi, 0) in the world frame, psi = 0 meaning along +x. A trace
is an (n_steps, 3) array of wind vectors, m/s, one per physics step, made in
advance from a seed so that two controllers can fly the identical wind.

Gusts (paper, section 2.1.1): each step a gust or lull starts with a small
probability; its peak deviation from the base speed, its onset and its decay
time constants are drawn then. Each step the speed moves the fraction
1 - exp(-dt / tau) of the way to the target: the peak during onset, then
the base speed once the peak is (nearly) reached. A new gust may start at any
time and replaces the current one.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numba
import numpy as np

from kite_mj.tables import read_numeric_csv


@dataclasses.dataclass(frozen=True)
class GustModel:
    """Parameters of one stretch of gusty wind (SI units)."""

    base_speed: float = 8.0  # paper: "a base windspeed of 8m/s"
    gust_rate: float = 0.0  # expected gusts or lulls started per second
    max_deviation: float = 0.0  # peak |speed - base| is drawn from U(0, this)
    onset_time: tuple[float, float] = (0.5, 1.5)  # s, tau of the approach, drawn uniformly
    decay_time: tuple[float, float] = (2.0, 4.0)  # s, tau of the return to base
    min_speed: float = 0.0  # speeds are clipped to [min_speed, max_speed]
    max_speed: float = 100.0
    wander: float = 0.0  # rad, standard deviation of the direction psi (0: none)
    wander_time: float = 10.0  # s, correlation time of the direction

    def __post_init__(self):
        problems = []
        if not self.base_speed >= 0:
            problems.append(f"base_speed must be >= 0, got {self.base_speed}")
        if not self.gust_rate >= 0 or not self.max_deviation >= 0 or not self.wander >= 0:
            problems.append("gust_rate, max_deviation and wander must be >= 0")
        for name in ("onset_time", "decay_time"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                problems.append(f"{name} must be (lo, hi) with 0 < lo <= hi, got {(lo, hi)}")
        if not 0 <= self.min_speed <= self.base_speed <= self.max_speed:
            problems.append("need 0 <= min_speed <= base_speed <= max_speed")
        if not self.wander_time > 0:
            problems.append("wander_time must be > 0")
        if problems:
            raise ValueError("invalid GustModel: " + "; ".join(problems))


PRESETS = {
    # Paper, Fig. 5 A and C: "unchanging wind velocity".
    "constant": GustModel(),
    # The evolution default: about one gust or lull every 5 s, up to
    # +-2.5 m/s, approached in about 1 s, gone in about 3 s.
    "gusty": GustModel(gust_rate=0.2, max_deviation=2.5),
    # Paper, section 3: controllers evolved in constant wind "crashed in
    # slight gusts". Slight: the gusty preset's timing, deviations of at most
    # 1 m/s, and never outside 7-9 m/s.
    "light": GustModel(gust_rate=0.2, max_deviation=1.0, min_speed=7.0, max_speed=9.0),
    # Paper, Fig. 5 B: "severe fast onset and offset gusts", 5 to 11 m/s.
    "storm": GustModel(gust_rate=0.6, max_deviation=3.0, onset_time=(0.1, 0.4), decay_time=(0.3, 1.0),
                       min_speed=5.0, max_speed=11.0),
}
# Paper, Fig. 5: 40 s constant, 40 s storm, 40 s constant.
NAMED_PHASES = {"fig5": (("constant", 40.0), ("storm", 40.0), ("constant", 40.0))}


@dataclasses.dataclass(frozen=True)
class Wind:
    """Wind as phases of gust models, or a recorded trace (csv_path).

    phases: ((GustModel, seconds), ...); the last phase lasts to the end of
    any flight. name: how it was asked for, for records and messages.
    """

    phases: tuple[tuple[GustModel, float], ...] = ((PRESETS["gusty"], math.inf),)
    csv_path: str | None = None
    name: str = "gusty"

    @classmethod
    def constant(cls, speed: float) -> "Wind":
        """Unchanging wind of `speed` m/s along +x for the whole flight."""
        c = PRESETS["constant"]
        model = dataclasses.replace(c, base_speed=speed, max_speed=max(c.max_speed, speed))
        return cls(phases=((model, math.inf),), name=f"constant {speed:g} m/s")

    def trace(self, n_steps: int, timestep: float, seed: int) -> np.ndarray:
        """(n_steps, 3) m/s world-frame wind, the same for the same seed."""
        if self.csv_path is not None:
            return _csv_trace(pathlib.Path(self.csv_path), n_steps, timestep)
        rng = np.random.default_rng(seed)
        out = np.empty((n_steps, 3))
        state = np.array([self.phases[0][0].base_speed, self.phases[0][0].base_speed, 0.0, 0.0, 0.0])
        start = 0
        for i, (model, seconds) in enumerate(self.phases):
            last = i == len(self.phases) - 1
            stop = n_steps if last else min(n_steps, start + int(round(seconds / timestep)))
            if stop > start:
                _gusts(model, stop - start, timestep, rng, state, out[start:stop])
            start = stop
        return out

    def traces(self, n_steps: int, timestep: float, seeds) -> np.ndarray:
        """(len(seeds), n_steps, 3): one trace per seed."""
        return np.stack([self.trace(n_steps, timestep, int(s)) for s in seeds])


def _gusts(model: GustModel, n: int, dt: float, rng: np.random.Generator, state: np.ndarray, out: np.ndarray):
    draws = rng.random((n, 4))
    normals = rng.standard_normal(n)
    _gust_kernel(n, dt, model.base_speed, model.gust_rate * dt, model.max_deviation, model.onset_time[0],
                 model.onset_time[1], model.decay_time[0], model.decay_time[1], model.min_speed, model.max_speed,
                 model.wander, model.wander_time, draws, normals, state, out)


@numba.njit(cache=True)
def _gust_kernel(n, dt, base, p_start, max_dev, on_lo, on_hi, off_lo, off_hi, s_min, s_max, wander, wander_time,
                 draws, normals, state, out):
    """state: (speed, target, phase 0 none/1 onset/2 decay, onset k, decay k) carried across phases."""
    speed, target, phase, k_on, k_off = state[0], state[1], state[2], state[3], state[4]
    psi = 0.0
    a = math.exp(-dt / wander_time)
    b = wander * math.sqrt(1.0 - a * a)
    for t in range(n):
        if draws[t, 0] < p_start:
            target = base + max_dev * (2.0 * draws[t, 1] - 1.0)
            k_on = 1.0 - math.exp(-dt / (on_lo + (on_hi - on_lo) * draws[t, 2]))
            k_off = 1.0 - math.exp(-dt / (off_lo + (off_hi - off_lo) * draws[t, 3]))
            phase = 1.0
        if phase == 1.0:
            speed += k_on * (target - speed)
            if abs(target - speed) <= 0.05 * abs(target - base) + 1e-9:
                phase = 2.0
        elif phase == 2.0:
            speed += k_off * (base - speed)
            if abs(base - speed) < 1e-3:
                phase = 0.0
        else:
            speed += k_off * (base - speed) if k_off > 0 else (base - speed)
        speed = min(max(speed, s_min), s_max)
        psi = a * psi + b * normals[t]
        out[t, 0] = speed * math.cos(psi)
        out[t, 1] = speed * math.sin(psi)
        out[t, 2] = 0.0
    state[0], state[1], state[2], state[3], state[4] = speed, target, phase, k_on, k_off


def _csv_trace(path: pathlib.Path, n_steps: int, dt: float) -> np.ndarray:
    """Wind from a CSV of time (s), speed (m/s)[, direction (deg from +x)]."""
    data = read_numeric_csv(path, "wind file", ("time", "speed", "direction"), optional=1)
    t, speed, direction = data.T
    if not np.all(np.isfinite(data)) or np.any(np.diff(t) <= 0) or np.any(speed < 0):
        raise ValueError(f"wind file {path}: times must increase and speeds be finite and >= 0")
    need = (n_steps - 1) * dt
    if t[0] > 0 or t[-1] < need - 1e-9:
        raise ValueError(f"wind file {path} covers {t[0]:g}..{t[-1]:g} s; the flight needs 0..{need:g} s")
    times = np.arange(n_steps) * dt
    s = np.interp(times, t, speed)
    psi = np.radians(np.interp(times, t, direction))
    return np.stack([s * np.cos(psi), s * np.sin(psi), np.zeros(n_steps)], axis=1)


def parse_wind(text: str, wander_deg: float = 0.0) -> Wind:
    """A wind from its command-line form.

    NAME                      a preset: constant, gusty, storm, or fig5
    NAME:SECONDS,NAME,...     phases in time (the last runs on to the end)
    PATH.csv                  a recorded trace: time, speed[, direction deg]
    wander_deg adds a lateral direction wander of that standard deviation.
    """
    allowed = f"one of {', '.join([*PRESETS, *NAMED_PHASES])}, phases like constant:40,storm:40,constant, or a .csv file"
    text = text.strip()
    if text.lower().endswith(".csv"):
        if not pathlib.Path(text).is_file():
            raise ValueError(f"wind file {text} does not exist")
        if wander_deg:  # a recorded trace carries its own direction (the CSV's third column)
            raise ValueError(f"--wander {wander_deg:g} applies to the gust presets; a .csv trace ({text}) gives "
                             "its own direction column: drop --wander")
        return Wind(phases=(), csv_path=text, name=text)
    if not wander_deg >= 0:
        raise ValueError(f"wind wander must be >= 0 degrees, got {wander_deg}")
    items = NAMED_PHASES.get(text)
    if items is None:
        items = []
        for part in text.split(","):
            name, _, seconds = part.strip().partition(":")
            if name not in PRESETS:
                raise ValueError(f"unknown wind {name!r}: use {allowed}")
            try:
                duration = float(seconds) if seconds else math.inf
            except ValueError:
                raise ValueError(f"wind phase {part!r}: seconds must be a number") from None
            if not duration > 0:
                raise ValueError(f"wind phase {part!r}: seconds must be > 0")
            items.append((name, duration))
    phases = tuple(
        (dataclasses.replace(PRESETS[name], wander=math.radians(wander_deg)), seconds) for name, seconds in items
    )
    return Wind(phases=phases, name=text + (f"+wander{wander_deg:g}" if wander_deg else ""))
