"""Figure-eight analysis of a flight path seen from the ground.

The path is the kite's (azimuth, elevation) in radians: the direction of the
canopy's centroid from the middle of the bar. Its heading is the direction
of motion on the sphere of directions, atan2(d elevation, cos(elevation) d
azimuth); turning is the heading's unwrapped change.

Lobes: the path is resampled every MIN_STEP of arc (a kite at rest has no
heading) and the heading is split into runs of one turning direction, a run
ending only when the heading has come back by more than REVERSAL (hysteresis,
so that wiggles do not split a turn) or at a cusp (the path reversing on
itself). A lobe is a run turning through at least LOBE_TURN (well over 180
degrees: a sweep back and forth turns through only about 180 at each end)
whose path extends at least MIN_LOBE_SIZE.
A figure-eight cycle: two consecutive lobes of opposite direction with the
path crossing itself between the start of the first and the end of the
second (each widened by an eighth of the pair's length, since the crossing
lies where one lobe hands over to the next). Cycles do not share lobes. Loops: same-direction turning of full
turns; a run turning through N * 360 degrees counts N loops.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

REVERSAL = math.radians(45.0)
LOBE_TURN = math.radians(200.0)
SMOOTH_SECONDS = 0.2
MIN_STEP = math.radians(0.5)  # path samples closer than this are merged (no heading at rest)
CUSP = math.radians(150.0)  # a heading jump this big between samples is a reversal, not a turn
MIN_LOBE_SIZE = math.radians(5.0)  # a lobe's path must extend at least this far


@dataclasses.dataclass(frozen=True)
class PathAnalysis:
    seconds_flown: float
    crashed: bool
    diverged: bool
    mean_force: float  # N, |aero force| averaged over the time flown
    mean_line_force: float  # N, aero force along the lines, likewise
    cycles: int  # complete figure-eights
    loops: int
    lobes: int
    centre_azimuth_deg: float
    azimuth_span_deg: float
    elevation_span_deg: float
    # The training fitness's reading (kite_mj.rollout.Flight.fitness): the sum
    # over the steps flown over the trial's steps, zero after a crash, zero for
    # a diverged trial. A trial that crashes at t of T scores its flown mean
    # times t / T, so a crash costs what it costs in evolution.
    trial_seconds: float = math.nan  # s, the trial's asked length
    trial_force: float = math.nan  # N, |aero force| over the whole trial
    trial_line_force: float = math.nan  # N, aero force along the lines, likewise

    def lines(self) -> list[str]:
        state = "diverged" if self.diverged else "crashed" if self.crashed else "flew to the end"
        return [
            f"time flown          {self.seconds_flown:.2f} s ({state})",
            f"mean aero force     {self.mean_force:.1f} N",
            f"mean line force     {self.mean_line_force:.1f} N (aero force along the lines, over the time flown)",
            f"trial line force    {self.trial_line_force:.1f} N (over the {self.trial_seconds:g} s trial, "
            "zero after a crash: the fitness)",
            f"figure-eight cycles {self.cycles}",
            f"loops               {self.loops}",
            f"turning lobes       {self.lobes}",
            f"pattern centre      {self.centre_azimuth_deg:+.1f} deg azimuth",
            f"azimuth span        {self.azimuth_span_deg:.1f} deg",
            f"elevation span      {self.elevation_span_deg:.1f} deg",
        ]


def path_angles(positions: np.ndarray, origin: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """positions (T, P, 3) m -> azimuth, elevation (T,) rad of the centroid."""
    c = positions.mean(axis=1) - (0 if origin is None else origin)
    return np.arctan2(c[:, 1], c[:, 0]), np.arctan2(c[:, 2], np.hypot(c[:, 0], c[:, 1]))


def _runs(turn: np.ndarray) -> list[tuple[int, int, float]]:
    """Split cumulative heading into (start, end, signed turn) runs with hysteresis."""
    if len(turn) < 2:
        return []
    runs, start, extreme_i, direction = [], 0, 0, 0
    for i in range(1, len(turn)):
        if direction >= 0 and turn[i] >= turn[extreme_i]:
            extreme_i, direction = i, (1 if turn[i] > turn[start] else direction)
        elif direction <= 0 and turn[i] <= turn[extreme_i]:
            extreme_i, direction = i, (-1 if turn[i] < turn[start] else direction)
        if abs(turn[i] - turn[extreme_i]) > REVERSAL:
            runs.append((start, extreme_i, turn[extreme_i] - turn[start]))
            start, direction = extreme_i, -direction if direction else (1 if turn[i] > turn[extreme_i] else -1)
            extreme_i = i
    runs.append((start, len(turn) - 1, turn[-1] - turn[start]))
    return runs


def _crosses(x: np.ndarray, y: np.ndarray) -> bool:
    """Does the polyline (x, y) cross itself (segments not adjacent)?"""
    n = len(x) - 1
    if n < 3:
        return False
    ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
    dx, dy = bx - ax, by - ay
    for i in range(n - 2):
        j = slice(i + 2, n)
        d1 = dx[i] * (ay[j] - ay[i]) - dy[i] * (ax[j] - ax[i])
        d2 = dx[i] * (by[j] - ay[i]) - dy[i] * (bx[j] - ax[i])
        d3 = dx[j] * (ay[i] - ay[j]) - dy[j] * (ax[i] - ax[j])
        d4 = dx[j] * (by[i] - ay[j]) - dy[j] * (bx[i] - ax[j])
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return True
    return False


def count_patterns(azimuth: np.ndarray, elevation: np.ndarray, timestep: float) -> dict:
    """Lobes, figure-eight cycles and loops of a path (rad, sampled every timestep)."""
    az, el = np.asarray(azimuth, float), np.asarray(elevation, float)
    out = {"cycles": 0, "loops": 0, "lobes": 0, "span": None}
    window = max(1, int(round(SMOOTH_SECONDS / timestep)))
    if len(az) < 3 * window:
        return out
    kernel = np.ones(window) / window
    az_s = np.convolve(az, kernel, mode="valid")
    el_s = np.convolve(el, kernel, mode="valid")
    # resample by arc length so that slow stretches do not dominate
    keep = [0]
    for i in range(1, len(az_s)):
        d = math.hypot((az_s[i] - az_s[keep[-1]]) * math.cos(el_s[i]), el_s[i] - el_s[keep[-1]])
        if d >= MIN_STEP:
            keep.append(i)
    if len(keep) < 4:
        return out
    x = az_s[keep] * np.cos(el_s[keep])
    y = el_s[keep]
    raw = np.arctan2(np.diff(el_s[keep]), np.cos(el_s[keep][1:]) * np.diff(az_s[keep]))
    step = (np.diff(raw) + math.pi) % (2 * math.pi) - math.pi
    cusps = np.flatnonzero(np.abs(step) > CUSP) + 1
    step[np.abs(step) > CUSP] = 0.0
    turn = np.concatenate([[0.0], np.cumsum(step)])
    runs = []
    for lo, hi in zip(np.r_[0, cusps], np.r_[cusps, len(turn)]):
        runs += [(a + lo, b + lo, t) for a, b, t in _runs(turn[lo:hi] - turn[lo])]

    def extent(a, b):
        return max(np.ptp(x[a:b + 2]), np.ptp(y[a:b + 2]))

    lobes = [(a, b, t) for a, b, t in runs if abs(t) >= LOBE_TURN and extent(a, b) >= MIN_LOBE_SIZE]
    out["lobes"] = len(lobes)
    out["loops"] = int(sum(int(abs(t) // (2 * math.pi)) for _, _, t in runs))
    k = 0
    while k + 1 < len(lobes):
        (a0, _, t0), (_, b1, t1) = lobes[k], lobes[k + 1]
        if t0 * t1 < 0 and abs(t0) < 2 * math.pi and abs(t1) < 2 * math.pi:
            margin = max(2, (b1 - a0) // 8)
            lo, hi = max(0, a0 - margin), b1 + margin + 1
            if _crosses(x[lo:hi], y[lo:hi]):
                out["cycles"] += 1
                k += 2
                continue
        k += 1
    if lobes:
        # the pattern: from the end of the first lobe (which holds the entry
        # from the start, e.g. the dive from zenith) to the end of the last
        lo = lobes[0][1] if len(lobes) > 2 else lobes[0][0]
        hi = lobes[-1][1] + 1
        out["span"] = (np.asarray(keep)[lo] + window // 2, np.asarray(keep)[min(hi, len(keep) - 1)] + window // 2)
    return out


def analyze_record(record: dict, kite_index: int = 0, trial_steps: int | None = None) -> PathAnalysis:
    """Analyse one kite of a flight record (kite_mj.rollout.Flight.record or its NPZ).
    trial_steps: the steps the trial was asked to fly (a record ends with its
    last kite's flight, so it may be shorter); default the record's length."""
    dt = float(record["timestep"])
    flying = np.asarray(record["flying"])[:, kite_index]
    trial_steps = len(flying) if trial_steps is None else int(trial_steps)
    if trial_steps < len(flying) or trial_steps < 1:
        raise ValueError(f"trial_steps must be at least the record's {len(flying)} steps, got {trial_steps}")
    steps = int(flying.sum())
    pos = np.asarray(record["positions"])[:steps, kite_index]
    az, el = path_angles(pos)
    patterns = count_patterns(az, el, dt)
    lo, hi = patterns["span"] or (min(steps, int(5.0 / dt)), steps)
    if hi <= lo:
        lo, hi = 0, steps
    seg_az, seg_el = np.degrees(az[lo:hi]), np.degrees(el[lo:hi])
    force = np.linalg.norm(np.asarray(record["aero_force"])[:steps, kite_index], axis=1)
    line_force = np.asarray(record["line_force"])[:steps, kite_index]
    diverged = bool(np.asarray(record["diverged"])[kite_index])
    return PathAnalysis(
        seconds_flown=steps * dt,
        crashed=bool(np.asarray(record["crashed"])[kite_index]),
        diverged=diverged,
        mean_force=float(force.mean()) if steps else 0.0,
        mean_line_force=float(line_force.mean()) if steps else 0.0,
        trial_seconds=trial_steps * dt,
        trial_force=0.0 if diverged else float(force.sum() / trial_steps),
        trial_line_force=0.0 if diverged else float(line_force.sum() / trial_steps),
        cycles=patterns["cycles"],
        loops=patterns["loops"],
        lobes=patterns["lobes"],
        centre_azimuth_deg=float(0.5 * (seg_az.max() + seg_az.min())) if len(seg_az) else 0.0,
        azimuth_span_deg=float(np.ptp(seg_az)) if len(seg_az) else 0.0,
        elevation_span_deg=float(np.ptp(seg_el)) if len(seg_el) else 0.0,
    )
