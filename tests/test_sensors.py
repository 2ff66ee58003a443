import math

import mujoco
import numpy as np
import pytest

from kite_mj.rollout import start_positions
from kite_mj.sensors import NOISE_STD, line_readings


def readings(kite, qpos, noise=None):
    m = kite.model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    out = np.zeros((1, 5))
    line_readings(d.qpos[None], d.sensordata[None], kite.reference_positions, kite.line_tether_particles,
                  kite.line_anchor_positions, kite.tension_sensor_adr,
                  np.zeros((1, 5)) if noise is None else noise, NOISE_STD, out)
    return out[0], d


@pytest.mark.parametrize("az_deg, el_deg", [(0, 60), (30, 45), (-40, 25)])
def test_angles_follow_the_kite(kite, az_deg, el_deg):
    r, _ = readings(kite, start_positions(kite, math.radians(az_deg), math.radians(el_deg)))
    assert math.degrees(r[2]) == pytest.approx(az_deg, abs=2.0)  # azimuth, + to the left (+y)
    assert math.degrees(r[3]) == pytest.approx(el_deg, abs=2.5)


def test_tensions_sum_and_left_right_difference(kite):
    q = np.zeros(kite.model.nq)
    q[2::3] = 0.01
    q[1::3] = 0.02  # and 2 cm left: unequal tensions
    r, d = readings(kite, q)
    t = d.sensordata[kite.tension_sensor_adr]
    assert r[0] == pytest.approx(t.sum())
    assert r[1] == pytest.approx(t[0] + t[2] - t[1] - t[3])


def test_rear_elevation_difference_sign(kite):
    """Lowering the left trailing-edge wingtip lowers the rear-left line."""
    q = np.zeros(kite.model.nq)
    p = kite.line_tether_particles[2]  # rear_left
    q[3 * p + 2] = -0.3
    r, _ = readings(kite, q)
    assert r[4] < 0


def test_noise_has_the_stated_size(kite):
    rng = np.random.default_rng(0)
    clean, _ = readings(kite, np.zeros(kite.model.nq))
    noisy = np.array([readings(kite, np.zeros(kite.model.nq), rng.standard_normal((1, 5)))[0] for _ in range(400)])
    np.testing.assert_allclose(noisy.std(axis=0), NOISE_STD, rtol=0.15)
    assert np.all(np.abs(noisy.mean(axis=0) - clean) < 4 * NOISE_STD / np.sqrt(400))
