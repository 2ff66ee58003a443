import dataclasses

import numpy as np
import pytest

from kite_mj.geometry import KiteGeometry
from kite_mj.kite import Kite
from kite_mj.polar import Polar, polar_path


@pytest.fixture(scope="module")
def lei():
    return Polar.load()


def degrees(polar, alpha_deg):
    return polar.coefficients(np.radians(alpha_deg))


def test_default_polar_is_cambered(lei):
    cl0, cd0 = degrees(lei, 0.0)
    assert cl0 > 0.02  # camber: lift at zero angle of attack
    assert 0 < cd0 < 0.1
    assert degrees(lei, -3.0)[0] < 0 < degrees(lei, 1.0)[0]  # zero lift just below 0 deg


def test_default_polar_stalls(lei):
    stats = lei.summary()
    assert 15 < stats["cl_max_deg"] < 30 and 1.0 < stats["cl_max"] < 2.0
    after = degrees(lei, np.arange(stats["cl_max_deg"] + 1, 60))[0]
    assert np.all(np.diff(after) < 0), "lift must fall past its peak"
    assert degrees(lei, stats["cl_max_deg"] + 10)[0] < 0.9 * stats["cl_max"]
    assert 3 < stats["ld_max"] < 12 and 2 < stats["ld_max_deg"] < stats["cl_max_deg"]


def test_wrong_side_lift_is_low(lei):
    cl = degrees(lei, np.arange(-180, -3))[0]
    assert np.abs(cl).max() < 0.4


@pytest.mark.parametrize("name", ["polar.csv", "polar_flat_plate.csv"])
def test_polars_are_continuous_and_periodic(name):
    p = Polar.load(polar_path(name))
    t = p.table
    np.testing.assert_allclose(t[0, 1:], t[-1, 1:], atol=1e-9)  # -180 deg == +180 deg
    assert np.abs(np.diff(t[:, 1])).max() < 0.1  # no jumps in a 1 deg step
    assert np.abs(np.diff(t[:, 2])).max() < 0.05
    assert np.all(t[:, 2] > 0)
    np.testing.assert_allclose(p.coefficients(np.radians(190)), p.coefficients(np.radians(-170)))


def test_flat_plate_is_the_symmetric_plate():
    p = Polar.load(polar_path("polar_flat_plate.csv"))
    cl, cd = degrees(p, np.array([-30.0, 0.0, 30.0, 45.0, 90.0]))
    np.testing.assert_allclose(cl, [-1.2 * np.sin(np.radians(60)), 0, 1.2 * np.sin(np.radians(60)), 1.2, 0], atol=1e-6)
    assert cd[4] == pytest.approx(1.3, abs=1e-6)


def test_geometry_chooses_the_polar(lei):
    flat = Kite.build(KiteGeometry(polar="polar_flat_plate.csv"))
    default = Kite.build()
    assert np.array_equal(default.polar.table, lei.table)
    assert not np.array_equal(flat.polar.table, lei.table)
    assert flat.model_hash != default.model_hash
    moved = Kite.build(dataclasses.replace(KiteGeometry(), pressure_centre=0.5))
    assert moved.model_hash != default.model_hash  # aero settings outside the MJCF count too
    with pytest.raises(ValueError, match="cannot read polar"):
        Kite.build(KiteGeometry(polar="no_such_polar.csv"))


def test_unreadable_polar_is_a_clear_error(tmp_path):
    bad = tmp_path / "polar.csv"
    bad.write_text("alpha_deg,cl,cd\n0,1,x\n")
    with pytest.raises(ValueError, match="cannot read polar"):
        Polar.load(bad)
    with pytest.raises(ValueError, match="cannot read polar"):
        Polar.load(tmp_path / "missing.csv")
    short = tmp_path / "short.csv"
    short.write_text("0,1,0.1\n10,1.1,0.2\n20,1.2,0.3\n")
    with pytest.raises(ValueError, match="-180 to 180"):
        Polar.load(short)
