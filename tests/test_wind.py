import math

import numpy as np
import pytest

from kite_mj.wind import parse_wind

DT = 0.004


def speeds(name, seconds=400, seed=1):
    return np.linalg.norm(parse_wind(name).trace(int(seconds / DT), DT, seed), axis=1)


def test_same_seed_same_trace_and_other_seed_other_trace():
    w = parse_wind("gusty")
    a, b = w.trace(5000, DT, 3), w.trace(5000, DT, 3)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, w.trace(5000, DT, 4))


def test_presets_have_their_stated_character():
    assert np.all(speeds("constant") == 8.0)
    gusty = speeds("gusty")
    assert 7.6 < gusty.mean() < 8.4 and gusty.std() > 0.3 and gusty.min() > 5.4 and gusty.max() < 10.6
    storm = speeds("storm")
    assert storm.min() >= 5.0 and storm.max() <= 11.0 and storm.std() > gusty.std()
    trace = parse_wind("gusty").trace(1000, DT, 1)
    assert np.all(trace[:, 2] == 0) and np.all(trace[:, 1] == 0)  # horizontal, along +x without wander


def test_phases_follow_each_other_in_time():
    s = speeds("fig5", seconds=120)
    n = int(40 / DT)
    assert np.all(s[:n] == 8.0)
    assert s[n:2 * n].std() > 0.5
    assert np.all(np.diff(s[2 * n + int(10 / DT):]) * np.sign(8.0 - s[2 * n + int(10 / DT):-1]) >= -1e-12)  # back to 8
    assert parse_wind("constant:10,storm").phases[0][1] == 10.0


def test_wander_turns_the_wind_sideways():
    t = parse_wind("gusty", wander_deg=10).trace(int(300 / DT), DT, 2)
    psi = np.degrees(np.arctan2(t[:, 1], t[:, 0]))
    assert 4 < psi.std() < 20


def test_csv_trace_is_interpolated(tmp_path):
    path = tmp_path / "wind.csv"
    path.write_text("time,speed,direction\n0,6,0\n10,10,90\n")
    t = parse_wind(str(path)).trace(2501, DT, 0)
    assert np.linalg.norm(t[0]) == pytest.approx(6)
    assert np.linalg.norm(t[1250]) == pytest.approx(8)
    assert math.degrees(math.atan2(t[-1, 1], t[-1, 0])) == pytest.approx(90)
    with pytest.raises(ValueError, match="covers 0..10 s"):
        parse_wind(str(path)).trace(5000, DT, 0)


@pytest.mark.parametrize("text, message", [("breeze", "unknown wind 'breeze'"), ("gusty:x", "seconds must be a number"),
                                           ("constant:-3", "must be > 0"), ("nofile.csv", "does not exist")])
def test_bad_wind_names_what_is_allowed(text, message):
    with pytest.raises(ValueError, match=message):
        parse_wind(text)


def test_bad_csv_is_a_clear_error(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("time,speed\n0,abc\n")
    with pytest.raises(ValueError, match="every row must be numbers"):
        parse_wind(str(path)).trace(10, DT, 0)


def test_light_preset_stays_within_a_metre_per_second():
    from kite_mj.wind import parse_wind

    speeds = np.linalg.norm(parse_wind("light").traces(42 * 250, 0.004, range(10)), axis=2)
    assert speeds.min() >= 7.0 and speeds.max() <= 9.0 and speeds.std() > 0.05
