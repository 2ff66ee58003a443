import math

import numpy as np
import pytest

from kite_mj.analysis import analyze_record, count_patterns

DT = 0.004
T = np.arange(0, 42, DT)
W = 2 * math.pi / 7.0  # one pattern every 7 s


def counts(az_deg, el_deg):
    return count_patterns(np.radians(az_deg), np.radians(el_deg), DT)


@pytest.mark.parametrize("half_width, height, up", [(50, 12, 1), (40, 8, -1), (70, 15, 1)])
def test_lemniscates_count_one_cycle_per_period(half_width, height, up):
    c = counts(half_width * np.sin(W * T), 35 + up * height * np.sin(2 * W * T))
    assert c["cycles"] == 6 and c["loops"] == 0


def test_noisy_lemniscate_still_counts():
    rng = np.random.default_rng(0)
    c = counts(50 * np.sin(W * T) + rng.normal(0, 0.3, T.size), 35 + 12 * np.sin(2 * W * T) + rng.normal(0, 0.3, T.size))
    assert c["cycles"] == 6


def test_circles_are_loops_not_eights():
    c = counts(30 * np.cos(W * T), 40 + 15 * np.sin(W * T))
    assert c["cycles"] == 0 and c["loops"] == 5


def test_back_and_forth_sweep_is_neither():
    c = counts(50 * np.sin(W * T), 35 + 0 * T)
    assert c["cycles"] == 0 and c["loops"] == 0 and c["lobes"] == 0


def test_sweeps_back_and_forth_along_a_curve_are_not_eights():
    """The path reverses on itself at the ends (cusps): no lobes, no crossing."""
    c = counts(50 * np.sin(W * T), 35 + 10 * np.cos(2 * W * T))
    assert c["cycles"] == 0 and c["lobes"] == 0


def test_parked_kite_has_no_pattern():
    rng = np.random.default_rng(1)
    c = counts(-54 + rng.normal(0, 0.2, T.size), 44 + rng.normal(0, 0.2, T.size))
    assert c["cycles"] == 0 and c["loops"] == 0


def synthetic_record(az_deg, el_deg, crash_at=None):
    az, el = np.radians(az_deg), np.radians(el_deg)
    r = 25.0
    centre = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], axis=1)
    steps = len(T) if crash_at is None else int(crash_at / DT)
    flying = np.zeros((len(T), 1), bool)
    flying[:steps] = True
    return {
        "timestep": np.array(DT), "flying": flying, "positions": np.repeat(centre[:, None, None, :], 2, axis=2),
        "aero_force": np.tile([0.0, 0.0, 300.0], (len(T), 1, 1)), "line_force": np.full((len(T), 1), 280.0),
        "crashed": np.array([crash_at is not None]), "diverged": np.array([False]),
    }


def test_record_analysis_reports_pattern_and_forces():
    a = analyze_record(synthetic_record(50 * np.sin(W * T), 35 + 12 * np.sin(2 * W * T)))
    assert a.cycles == 6 and not a.crashed
    assert a.mean_force == pytest.approx(300) and a.mean_line_force == pytest.approx(280)
    assert a.centre_azimuth_deg == pytest.approx(0, abs=1.0)
    assert a.azimuth_span_deg == pytest.approx(100, abs=2) and a.elevation_span_deg == pytest.approx(24, abs=2)


def test_crashed_record_counts_only_the_flight_before_the_crash():
    a = analyze_record(synthetic_record(50 * np.sin(W * T), 35 + 12 * np.sin(2 * W * T), crash_at=15.0))
    assert a.crashed and a.seconds_flown == pytest.approx(15.0)
    assert a.cycles == 2
