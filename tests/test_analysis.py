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


def test_a_crash_costs_the_force_it_costs_in_training():
    # crashed at t = 15 s of T = 42 s: credited the force over [0, t] times t / T (the fitness), not
    # the force over [0, t]; the record may end before T (it stops with its last kite)
    record = synthetic_record(50 * np.sin(W * T), 35 + 12 * np.sin(2 * W * T), crash_at=15.0)
    a = analyze_record(record, trial_steps=len(T))
    assert a.mean_line_force == pytest.approx(280) and a.mean_force == pytest.approx(300)
    assert a.trial_line_force == pytest.approx(280 * 15.0 / 42.0, rel=1e-3)
    assert a.trial_force == pytest.approx(300 * 15.0 / 42.0, rel=1e-3)
    short = {k: (v[: int(15.0 / DT)] if k in ("flying", "positions", "aero_force", "line_force") else v)
             for k, v in record.items()}
    assert analyze_record(short, trial_steps=len(T)).trial_line_force == pytest.approx(a.trial_line_force)
    whole = analyze_record(synthetic_record(50 * np.sin(W * T), 35 + 12 * np.sin(2 * W * T)))
    assert whole.trial_line_force == pytest.approx(whole.mean_line_force)  # no crash: the same
    record["diverged"] = np.array([True])
    assert analyze_record(record, trial_steps=len(T)).trial_line_force == 0.0  # as the fitness scores it
    with pytest.raises(ValueError, match="trial_steps must be at least"):
        analyze_record(record, trial_steps=10)


def test_the_held_out_force_is_the_training_fitness():
    from kite_mj.controllers import NetworkPolicy, NetworkSpec
    from kite_mj.kite import Kite
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    kite = Kite.build()
    spec = NetworkSpec(kind="dtrnn")
    genomes = spec.random_genomes(np.random.default_rng(3), 4)
    steps = int(round(6.0 / kite.timestep))
    seeds = np.arange(4)
    flight = fly(kite, NetworkPolicy(spec, genomes, kite.timestep), parse_wind("gusty").traces(steps, kite.timestep,
                                                                                             seeds), seeds, record=True)
    assert flight.crashed.any()  # random controllers crash: the test sees a crash
    trial = [analyze_record(flight.record, i, trial_steps=steps).trial_line_force for i in range(4)]
    np.testing.assert_allclose(trial, flight.fitness("line"), rtol=1e-9, atol=1e-9)
