"""kite_mj.flightdata: units, frames, phases and the metrics, on a stretch cut from a measured cycle.

tests/data/v3_20191008_0019_60-75s.csv.gz: 15 s (samples 600-749, all reel-out) of cycle 19 of the Kitepower
V3 flight of 8 October 2019 (awegroup/Flightdata08102019, M. Schelbergen, R. Schmehl, B. Buchholz, J. Breuer,
J. Peschel; CC BY 4.0), unchanged rows with the original header.
"""

import csv
import gzip
import math
import pathlib

import numpy as np
import pytest

from kite_mj.flightdata import (G0, REEL_IN, REEL_OUT, angular_distance, cycle_file, cycle_metrics, frame_axes,
                               load_cycle)

DATA = pathlib.Path(__file__).parent / "data" / "v3_20191008_0019_60-75s.csv.gz"


def raw(column):
    with gzip.open(DATA, "rt") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r[column]) for r in rows])


@pytest.fixture(scope="module")
def cycle():
    return load_cycle(DATA)


def test_units_force_in_newtons_and_depower_fraction(cycle):
    assert np.allclose(cycle.ground_force, raw("ground_tether_force") * G0)
    assert 1000 < cycle.ground_force.mean() < 6000  # ~300 kg of pull: the flight summary's 298 kg mean
    assert np.allclose(cycle.depower, raw("kite_actual_depower") / 100)
    assert np.all(cycle.time[1:] - cycle.time[:-1] == pytest.approx(0.1, abs=1e-3))


def test_frame_x_downwind_y_left_z_up():
    # a westerly wind (from 270 deg): downwind is east, left of an observer looking east is north
    axes = frame_axes(math.radians(270.0))
    assert np.allclose(axes[0], [1, 0, 0], atol=1e-12)
    assert np.allclose(axes[1], [0, 1, 0], atol=1e-12)
    assert np.allclose(axes[2], [0, 0, 1])
    assert np.isclose(np.linalg.det(axes), 1.0)


def test_kite_downwind_and_geometry_consistent_with_the_data(cycle):
    assert np.all(cycle.position[:, 0] > 0)  # the kite flies downwind of the ground station
    assert np.allclose(cycle.distance, raw("kite_distance"), rtol=0.01)
    assert np.allclose(cycle.elevation, raw("kite_elevation"), atol=0.01)
    # the data's azimuth is clockwise from above (to the right looking downwind); ours is positive to the left
    assert np.corrcoef(cycle.azimuth, raw("kite_azimuth"))[0, 1] < -0.99
    # NED velocities turned into the frame agree with the positions' rate of change
    rate = np.gradient(cycle.position, 0.1, axis=0)
    assert np.median(np.abs(rate - cycle.velocity)) < 1.5


def test_phases(cycle):
    assert np.all(cycle.phase == REEL_OUT)
    assert not cycle.mask(REEL_IN).any()


def test_window_and_bad_files(cycle, tmp_path):
    w = cycle.window(2.0, 4.0)
    assert w.n == 20 and w.time[0] == 0.0
    with pytest.raises(ValueError, match="fewer than 2"):
        cycle.window(100.0, 200.0)
    with pytest.raises(ValueError, match="no flight cycle file"):
        load_cycle(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("time,foo\n1,2\n")
    with pytest.raises(ValueError, match="missing columns"):
        load_cycle(bad)


def test_metrics_perfect_and_scaled(cycle):
    perfect = cycle_metrics(cycle, cycle.ground_force.copy(), cycle.position.copy())
    ro = perfect["phases"]["reel-out"]
    assert ro["force_mean_rel_error"] == pytest.approx(0.0, abs=1e-12)
    assert ro["energy_rel_error"] == pytest.approx(0.0, abs=1e-12)
    assert ro["force_correlation"] == pytest.approx(1.0)
    assert perfect["path_distance_mean_deg"] == pytest.approx(0.0, abs=1e-6)
    high = cycle_metrics(cycle, 1.1 * cycle.ground_force, cycle.position)["phases"]["reel-out"]
    assert high["force_mean_rel_error"] == pytest.approx(0.1)
    assert high["energy_rel_error"] == pytest.approx(0.1)
    assert high["force_correlation"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="force must be"):
        cycle_metrics(cycle, cycle.ground_force[:-1], cycle.position)


def test_angular_distance():
    a = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    b = np.array([[2.0, 0, 0], [1.0, 1.0, 0]])
    assert np.allclose(np.degrees(angular_distance(a, b)), [0.0, 45.0])


def test_a_cycle_is_found_as_the_data_repository_holds_it_or_gzipped(tmp_path):
    """awegroup/Flightdata08102019 holds plain .csv files; the committed stretch is gzipped: either is found,
    both at once or neither is a clear error."""
    plain = tmp_path / "20191008_0019.csv"
    plain.write_bytes(gzip.decompress(DATA.read_bytes()))
    assert cycle_file(tmp_path, "20191008_0019") == plain
    assert load_cycle(plain).n == load_cycle(DATA).n
    (tmp_path / "20191008_0019.csv.gz").write_bytes(DATA.read_bytes())
    with pytest.raises(ValueError, match="both 20191008_0019.csv.gz and 20191008_0019.csv"):
        cycle_file(tmp_path, "20191008_0019")
    with pytest.raises(ValueError, match="no file 20191008_0013.csv.gz or 20191008_0013.csv"):
        cycle_file(tmp_path, "20191008_0013")
