import numpy as np
import pytest

from kite_mj.polar import Polar


def test_polar_covers_the_full_circle_and_is_physical():
    p = Polar.load()
    alpha = np.radians(np.arange(-180, 181))
    cl, cd = p.coefficients(alpha)
    assert np.all(cd > 0)
    assert cl[np.argmin(np.abs(alpha - np.radians(20)))] > 0  # lift at positive angles
    assert cd.max() == pytest.approx(1.3, abs=0.01)  # broadside plate
    np.testing.assert_allclose(p.coefficients(np.radians(190))[0], p.coefficients(np.radians(-170))[0])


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
