"""Judge a controller on wind it never saw: many fresh traces, one summary.

Fresh traces are seeded from FRESH_SEED up; evolution draws its trace seeds
as 62-bit integers from its own generator, so a collision is vanishingly
unlikely (not impossible).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from kite_mj.analysis import PathAnalysis, analyze_record
from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.kite import Kite
from kite_mj.rollout import fly
from kite_mj.wind import Wind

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
            f"mean line force     {self.mean('mean_line_force'):.0f} N",
            f"pattern centre      {self.median_of_patterns('centre_azimuth_deg'):+.0f} deg azimuth (median)",
            f"azimuth span        {self.median_of_patterns('azimuth_span_deg'):.0f} deg (median)",
            f"elevation span      {self.median_of_patterns('elevation_span_deg'):.0f} deg (median)",
            f"time past stall     {100 * self.stall_share:.1f} % (any slice)",
        ]


def assess(kite: Kite, spec: NetworkSpec, genome: np.ndarray, wind: Wind, traces: int = 20,
           seconds: float = 42.0, first_seed: int = FRESH_SEED, launch_seconds: float = 8.0,
           progress=None) -> Assessment:
    """Fly the controller once on each of `traces` fresh traces, all at once."""
    if traces < 1:
        raise ValueError(f"traces must be >= 1, got {traces}")
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    seeds = first_seed + np.arange(traces)
    steps = int(round(seconds / kite.timestep))
    policy = NetworkPolicy(spec, np.tile(genome, (traces, 1)), kite.timestep)
    flight = fly(kite, policy, wind.traces(steps, kite.timestep, seeds), seeds, record=True, progress=progress)
    return Assessment(tuple(analyze_record(flight.record, i) for i in range(traces)), launch_seconds,
                      stall_share(flight.record, kite.polar.summary()["cl_max_deg"]))


def stall_share(record: dict, stall_deg: float) -> float:
    """Share of all kites' flying steps in which any slice's alpha exceeds stall_deg."""
    flying = record["flying"]
    past = (np.degrees(record["alpha"]) > stall_deg).any(axis=2)
    return float(past[flying].mean()) if flying.any() else float("nan")
