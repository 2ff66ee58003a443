"""Judge a controller on wind it never saw: many fresh traces, one summary.

Force is judged as evolution judged it (kite_mj.analysis.PathAnalysis:
trial_line_force, zero after a crash); the mean over the time flown, which a
crash does not lower, is kept beside it as line_force.

Fresh traces are seeded from FRESH_SEED up; evolution draws its trace seeds
as 62-bit integers from its own generator, so a collision is vanishingly
unlikely (not impossible).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from kite_mj.analysis import PathAnalysis, analyze_record, count_patterns, path_angles
from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.kite import Kite
from kite_mj.rollout import fly
from kite_mj.sim import steps as to_steps
from kite_mj.wind import Wind, parse_wind

FRESH_SEED = 10**9


@dataclasses.dataclass(frozen=True)
class Assessment:
    flights: tuple[PathAnalysis, ...]
    launch_seconds: float  # failures before this count as launch failures
    # share of flying time in which some slice's angle of attack is past the
    # polar's stall angle (its CL peak), over all flights
    stall_share: float = float("nan")

    @property
    def crash_rate(self) -> float:
        return float(np.mean([f.crashed or f.diverged for f in self.flights]))

    @property
    def launch_crash_rate(self) -> float:
        return float(np.mean([(f.crashed or f.diverged) and f.seconds_flown < self.launch_seconds
                              for f in self.flights]))

    def mean(self, field: str) -> float:
        return float(np.mean([getattr(f, field) for f in self.flights]))

    def median_of_patterns(self, field: str) -> float:
        """Median of a field over the flights that flew at least one cycle (NaN if none)."""
        values = [getattr(f, field) for f in self.flights if f.cycles]
        return float(np.median(values)) if values else float("nan")

    def lines(self) -> list[str]:
        return [
            f"flights             {len(self.flights)}",
            f"crash rate          {self.crash_rate:.2f} (of which in the first {self.launch_seconds:g} s: "
            f"{self.launch_crash_rate:.2f})",
            f"figure-eight cycles {self.mean('cycles'):.1f} per flight (mean)",
            f"loops               {self.mean('loops'):.1f} per flight (mean)",
            f"mean line force     {self.mean('trial_line_force'):.0f} N over the whole trial, zero after a crash "
            f"(the fitness); {self.mean('mean_line_force'):.0f} N over the time flown",
            f"pattern centre      {self.median_of_patterns('centre_azimuth_deg'):+.0f} deg azimuth (median)",
            f"azimuth span        {self.median_of_patterns('azimuth_span_deg'):.0f} deg (median)",
            f"elevation span      {self.median_of_patterns('elevation_span_deg'):.0f} deg (median)",
            f"time past stall     {100 * self.stall_share:.1f} % (any slice)",
        ]


def assess(kite: Kite, spec: NetworkSpec, genome: np.ndarray, wind: Wind, traces: int = 20,
           seconds: float = 42.0, first_seed: int = FRESH_SEED, launch_seconds: float = 8.0,
           progress=None, qpos0=None) -> Assessment:
    """Fly the controller once on each of `traces` fresh traces, all at once, from the start pose qpos0
    (rollout.start_positions; None: the zenith)."""
    if traces < 1:
        raise ValueError(f"traces must be >= 1, got {traces}")
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    seeds = first_seed + np.arange(traces)
    steps = to_steps(seconds, kite.timestep)
    policy = NetworkPolicy.copies(spec, genome, traces, kite.timestep)
    flight = fly(kite, policy, wind.traces(steps, kite.timestep, seeds), seeds, record=True, progress=progress,
                 qpos0=qpos0)
    return Assessment(tuple(analyze_record(flight.record, i, steps) for i in range(traces)), launch_seconds,
                      stall_share(flight.record, kite.polar.summary()["cl_max_deg"]))


def stall_share(record: dict, stall_deg: float) -> float:
    """Share of all kites' flying steps in which any slice's alpha exceeds stall_deg."""
    flying = record["flying"]
    past = (np.degrees(record["alpha"]) > stall_deg).any(axis=2)
    return float(past[flying].mean()) if flying.any() else float("nan")


# ---- the held-out test set of the paper-claims study --------------------

# Traces seeded from here on are never drawn by an evolution (62-bit seeds
# from its own generator) nor by `kite-mj assess` (FRESH_SEED up).
BATTERY_SEED = 2 * 10**9
# (name, wind, traces, seconds): the fixed test set every champion flies, from zenith
BATTERY = (("gusty", "gusty", 20, 42.0), ("light", "light", 20, 42.0), ("storm", "storm", 20, 42.0),
           ("fig5", "fig5", 5, 120.0))
FIG5_PHASES = ((0.0, 40.0), (40.0, 80.0), (80.0, 120.0))  # A constant, B storm, C constant (s)
# Return to trajectory skips the launch dive at the start of A and the first
# seconds of C, where the kite leaves the storm's pattern.
RETURN_SKIP = (8.0, 5.0)
# A kite whose path in phase A (after the skip) stays within this many
# degrees on the sphere of directions (azimuth times cos elevation, and
# elevation) is parked: its return to trajectory is not a return, and is
# left out of the median (a figure-eight spans some 100 degrees of azimuth).
PARKED_SPAN_DEG = 10.0


def return_to_trajectory(azimuth_a, elevation_a, azimuth_c, elevation_c) -> float:
    """How far path C lies from path A: degrees on the sphere of directions.

    The symmetric mean nearest-point distance: for every sample of C the
    great-circle angle to the nearest sample of A, averaged, and the same
    from A to C; the mean of the two. 0 when C retraces A's pattern (whatever
    its phase along it), about d when C is A shifted by d degrees. Inputs rad.
    """
    def unit(az, el):
        az, el = np.asarray(az, float), np.asarray(el, float)
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)

    a, c = unit(azimuth_a, elevation_a), unit(azimuth_c, elevation_c)
    if not len(a) or not len(c):
        return float("nan")
    angle = np.degrees(np.arccos(np.clip(c @ a.T, -1.0, 1.0)))  # (C, A)
    return float(0.5 * (angle.min(axis=1).mean() + angle.min(axis=0).mean()))


def _fig5_phases(record: dict, i: int, dt: float) -> dict:
    """Cycles in each phase of a fig5 flight and its return to trajectory."""
    az, el = path_angles(record["positions"][:, i])
    flying = record["flying"][:, i]
    az, el = az[flying], el[flying]
    out = {}
    for name, (t0, t1) in zip("ABC", FIG5_PHASES):
        a, b = int(round(t0 / dt)), int(round(t1 / dt))
        out[f"cycles_{name}"] = count_patterns(az[a:b], el[a:b], dt)["cycles"] if len(az) > a else 0
    n_a0, n_a1 = int(round(RETURN_SKIP[0] / dt)), int(round(FIG5_PHASES[0][1] / dt))
    n_c0 = int(round((FIG5_PHASES[2][0] + RETURN_SKIP[1]) / dt))
    seg_az, seg_el = az[n_a0:n_a1], el[n_a0:n_a1]
    span = (max(np.ptp(seg_az * np.cos(seg_el)), np.ptp(seg_el)) if len(seg_az) else math.nan)
    out["parked"] = bool(np.degrees(span) < PARKED_SPAN_DEG)
    step = max(1, int(round(0.1 / dt)))  # 10 samples a second are plenty for a path
    out["return_deg"] = (return_to_trajectory(az[n_a0:n_a1:step], el[n_a0:n_a1:step], az[n_c0::step],
                                              el[n_c0::step]) if len(az) > n_c0 else float("nan"))
    return out


def battery(kite: Kite, spec: NetworkSpec, genome: np.ndarray, traces: int = 20, progress=None,
            only: tuple[str, ...] | None = None) -> dict:
    """The champion on the fixed held-out test set (BATTERY), all traces of a
    wind in one batch; `traces` scales BATTERY's counts (20: as listed, at
    least 1 each). Returns the JSON-able summary written as assessment.json.
    only: fly just these parts of the test set (their seeds as in the whole;
    robust_figure_eights needs 'gusty'), e.g. to re-judge a part whose measure changed."""
    test_set = [(name, wind, max(1, count * traces // 20), seconds) for name, wind, count, seconds in BATTERY]
    unknown = set(only or ()) - {b[0] for b in BATTERY}
    if unknown:
        raise ValueError(f"only: unknown test-set part(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(b[0] for b in BATTERY)}")
    result = {"test_set": [list(b) for b in test_set], "first_seed": BATTERY_SEED, "model_hash": kite.model_hash}
    for k, (name, wind_name, traces, seconds) in enumerate(test_set):
        if only is not None and name not in only:
            continue
        seeds = BATTERY_SEED + 1000 * k + np.arange(traces)
        steps = to_steps(seconds, kite.timestep)
        policy = NetworkPolicy.copies(spec, genome, traces, kite.timestep)
        flight = fly(kite, policy, parse_wind(wind_name).traces(steps, kite.timestep, seeds), seeds, record=True)
        flights = [analyze_record(flight.record, i, steps) for i in range(traces)]
        a = Assessment(tuple(flights), 8.0, stall_share(flight.record, kite.polar.summary()["cl_max_deg"]))
        entry = {"traces": traces, "seconds": seconds, "crash_rate": a.crash_rate,
                 "launch_crash_rate": a.launch_crash_rate, "diverged": int(sum(f.diverged for f in flights)),
                 "cycles_per_42s": float(np.mean([f.cycles * 42.0 / seconds for f in flights])),
                 "loops": a.mean("loops"),
                 # N over the whole trial, zero after a crash (the training fitness): the study's force
                 "trial_line_force": a.mean("trial_line_force"),
                 "line_force": a.mean("mean_line_force"),  # N over the time flown only: a crash costs nothing
                 "centre_azimuth_deg": a.median_of_patterns("centre_azimuth_deg"),
                 "azimuth_span_deg": a.median_of_patterns("azimuth_span_deg"),
                 "elevation_span_deg": a.median_of_patterns("elevation_span_deg"), "stall_share": a.stall_share}
        if name == "fig5":
            phases = [_fig5_phases(flight.record, i, kite.timestep) for i in range(traces)]
            entry["completion"] = float(np.mean([not (f.crashed or f.diverged) for f in flights]))
            for key in ("cycles_A", "cycles_B", "cycles_C"):
                entry[key] = float(np.mean([p[key] for p in phases]))
            # the median over the flights that reached phase C flying a pattern in A (not parked)
            returns = [p["return_deg"] for p in phases if np.isfinite(p["return_deg"]) and not p["parked"]]
            entry["return_deg"] = float(np.median(returns)) if returns else float("nan")
            entry["return_n"] = len(returns)
            entry["parked"] = int(sum(p["parked"] and np.isfinite(p["return_deg"]) for p in phases))
        result[name] = entry
        if progress is not None:
            progress(k + 1, len(test_set))
    if "gusty" not in result:
        return result
    g = result["gusty"]
    result["robust_figure_eights"] = bool(g["cycles_per_42s"] >= 3 and g["crash_rate"] <= 0.10)
    return result
