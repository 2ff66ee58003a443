"""Signs and invariants of the slice aerodynamics (Eqs. 3-5)."""

import mujoco
import numpy as np
import pytest

from kite_mj.aero import AeroKernel, passive_callback


def slice_frames(kite, qpos):
    """Per slice (e, c, n) unit vectors as the module docstring defines them."""
    p = kite.reference_positions + qpos.reshape(-1, 3)
    le, te = kite.slice_leading_edge, kite.slice_trailing_edge
    e = p[le[:, 1]] - p[le[:, 0]]
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    c = 0.5 * (p[te[:, 0]] + p[te[:, 1]] - p[le[:, 0]] - p[le[:, 1]])
    c -= (c * e).sum(1, keepdims=True) * e
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    return e, c, np.cross(c, e)


def aero(kite, qpos, qvel, wind):
    k = AeroKernel(kite, 1)
    k(qpos[None], qvel[None], np.asarray(wind, float)[None])
    return k


def split(kite, slice_force, wind, qvel):
    """Lift (perpendicular to va) and drag (along va) parts of each slice's force."""
    v = qvel.reshape(-1, 3)[kite.slice_members].mean(axis=1)
    va = np.asarray(wind) - v
    u = va / np.linalg.norm(va, axis=1, keepdims=True)
    drag = (slice_force * u).sum(1, keepdims=True) * u
    return slice_force - drag, drag, u


def test_zero_apparent_wind_makes_no_force(kite):
    k = aero(kite, np.zeros(kite.model.nq), np.zeros(kite.model.nq), [0, 0, 0])
    assert np.all(k.force == 0) and np.all(k.slice_force == 0)
    moving_with_air = np.tile([3.0, -1.0, 0.5], kite.n_particles)
    k = aero(kite, np.zeros(kite.model.nq), moving_with_air, [3.0, -1.0, 0.5])
    assert np.all(k.force == 0)


@pytest.mark.parametrize("alpha_deg", [5, 20, 40, 70])
def test_lift_on_suction_side_and_drag_along_the_wind(kite, alpha_deg):
    """Wind from under the canopy at +alpha: lift away from the lines, drag downwind."""
    q = np.zeros(kite.model.nq)
    e, c, n = slice_frames(kite, q)
    # the top slices' chord is +x and normal +z at zenith; tilt the wind up by alpha
    a = np.radians(alpha_deg)
    wind = 8.0 * np.array([np.cos(a), 0.0, np.sin(a)])
    k = aero(kite, q, np.zeros(kite.model.nq), wind)
    lift, drag, u = split(kite, k.slice_force[0], wind, np.zeros(kite.model.nq))
    assert np.all((lift * n).sum(1) > 0), "lift must point to the suction side"
    np.testing.assert_allclose((lift * u).sum(1), 0, atol=1e-9)
    assert np.all((drag * u).sum(1) > 0), "drag must point along the apparent wind"
    for s in range(kite.geometry.n_slices):  # alpha of the wind's projection on the chord plane
        expected = np.arctan2(wind @ n[s], wind @ c[s])
        assert k.alpha[0, s] == pytest.approx(expected, abs=1e-12)
        assert 0 < k.alpha[0, s] <= a + 1e-12


def test_lift_magnitude_follows_the_polar(kite):
    q = np.zeros(kite.model.nq)
    wind = np.array([8.0, 0.0, 0.0])
    k = aero(kite, q, np.zeros(kite.model.nq), wind)
    lift, drag, _ = split(kite, k.slice_force[0], wind, np.zeros(kite.model.nq))
    cl, cd = kite.polar.coefficients(k.alpha[0])
    qa = 0.5 * kite.geometry.air_density * 64.0 * kite.slice_areas
    e, _, _ = slice_frames(kite, q)
    sweep_cos = np.linalg.norm(np.cross(wind / 8.0, e), axis=1)
    np.testing.assert_allclose(np.linalg.norm(drag, axis=1), qa * cd, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(lift, axis=1), qa * np.abs(cl) * sweep_cos, rtol=1e-9, atol=1e-9)


def test_force_is_shared_equally_and_sums_to_the_slice_forces(kite):
    rng = np.random.default_rng(0)
    q = rng.normal(0, 0.05, kite.model.nq)
    v = rng.normal(0, 3, kite.model.nq)
    k = aero(kite, q, v, [9, 1, -0.5])
    np.testing.assert_allclose(k.force[0].reshape(-1, 3).sum(0), k.slice_force[0].sum(0), rtol=1e-12)


def test_finite_for_every_finite_input(kite):
    rng = np.random.default_rng(1)
    for _ in range(300):
        q = rng.normal(0, rng.choice([0.01, 1, 30]), kite.model.nq)
        v = rng.normal(0, rng.choice([0.1, 10, 300]), kite.model.nq)
        wind = rng.normal(0, 20, 3)
        k = aero(kite, q, v, wind)
        assert np.all(np.isfinite(k.force)) and np.all(np.isfinite(k.alpha))
    collapsed = (kite.reference_positions[0] - kite.reference_positions).ravel()
    k = aero(kite, collapsed, np.zeros(kite.model.nq), [8, 0, 0])
    assert np.all(np.isfinite(k.force))


def test_callback_adds_to_passive_forces_and_is_always_removed(kite):
    m = kite.model
    d = mujoco.MjData(m)
    d.userdata[:3] = [8, 0, 0]
    assert mujoco.get_mjcb_passive() is None
    mujoco.mj_forward(m, d)
    without = d.qfrc_passive.copy()
    with passive_callback(kite) as kernel:
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qfrc_passive - without, kernel.force[0])
    assert mujoco.get_mjcb_passive() is None
    with pytest.raises(RuntimeError):
        with passive_callback(kite):
            raise RuntimeError("boom")
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize("centre, leading_share", [(0.25, 0.75), (0.5, 0.5), (0.0, 1.0)])
def test_force_acts_at_the_centre_of_pressure(centre, leading_share):
    """The rows share each slice's force by the lever rule, and nothing is lost."""
    import dataclasses

    from kite_mj.geometry import KiteGeometry
    from kite_mj.kite import Kite

    kite = Kite.build(dataclasses.replace(KiteGeometry(), pressure_centre=centre))
    q = np.zeros(kite.model.nq)
    k = aero(kite, q, q, [8.0 * np.cos(0.2), 0.0, 8.0 * np.sin(0.2)])
    per_particle = k.force[0].reshape(-1, 3)
    total = k.slice_force[0].sum(axis=0)
    np.testing.assert_allclose(per_particle.sum(axis=0), total, rtol=1e-12, atol=1e-9)
    g = kite.geometry
    leading = [g.particle_index(0, c) for c in range(g.n_cols)]
    np.testing.assert_allclose(per_particle[leading].sum(axis=0), leading_share * total, rtol=1e-12, atol=1e-9)
