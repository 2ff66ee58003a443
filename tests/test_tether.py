"""The line models (kite_mj.tether) and where they plug in (geometry.line_model, mjcf, sim)."""

import dataclasses

import mujoco
import numpy as np
import pytest

from kite_mj.geometry import KiteGeometry, kite_geometry
from kite_mj.kite import Kite
from kite_mj.sim import KiteSim, SimState
from kite_mj.tether import (EXPLICIT, PREDICTED, implicit_line_terms, line_forces, one_way_spring,
                            one_way_spring_slope)


@pytest.fixture(scope="module")
def pumping_kite():
    return Kite.build(kite_geometry("pumping"))


def test_one_way_spring_is_the_discrete_gradient_of_its_energy():
    rng = np.random.default_rng(0)
    k = 3400.0
    for s, s1 in rng.normal(0.0, 0.05, (200, 2)):
        e = lambda x: 0.5 * k * max(x, 0.0) ** 2  # noqa: E731
        assert one_way_spring(k, s, s1) * (s1 - s) == pytest.approx(e(s1) - e(s), abs=1e-9)
    assert one_way_spring(k, -0.1, -0.05) == 0.0  # slack throughout: no force


def test_explicit_line_model_is_the_spring_damper_of_the_state_at_the_step_start(pumping_kite):
    k, n = pumping_kite, 5
    rng = np.random.default_rng(1)
    qpos = rng.normal(0.0, 0.05, (n, k.model.nv))
    qvel = rng.normal(0.0, 3.0, (n, k.model.nv))
    ranges = np.tile(k.model.tendon_range, (n, 1, 1))
    ranges[:, k.line_tendon_ids, 1] -= rng.uniform(-0.05, 0.05, (n, 4))
    g = k.geometry
    consts = (k.reference_positions, k.line_tether_particles, k.line_anchor_positions, k.line_tendon_ids)
    f1, t1, damper = np.zeros((n, k.model.nv)), np.zeros((n, 4)), np.zeros((n, 4))
    last = ranges[:, k.line_tendon_ids, 1].copy()
    line_forces(EXPLICIT, qpos, qvel, *consts, ranges, last, g.line_stiffness, g.line_damping, k.timestep, f1, t1,
                damper)
    # the module docstring's formula, vectorised: T = max(0, (EA s + c ldot) / L) where s > 0
    p = k.line_tether_particles
    xyz = lambda q: q.reshape(n, -1, 3)[:, p]  # noqa: E731
    r = k.reference_positions[p] + xyz(qpos) - k.line_anchor_positions
    length = np.linalg.norm(r, axis=2)
    rest = ranges[:, k.line_tendon_ids, 1]
    ldot = np.einsum("nji,nji->nj", r / length[..., None], xyz(qvel))
    expected = np.where(length > rest, np.maximum(0.0, (g.line_stiffness * (length - rest)
                                                        + g.line_damping * ldot) / rest), 0.0)
    assert t1 == pytest.approx(expected, rel=1e-12, abs=1e-9)
    assert (t1 > 0).any() and (t1 == 0).any()  # the states tried have taut and slack lines
    # the predicted model pulls only along the lines, never pushes
    line_forces(PREDICTED, qpos, qvel, *consts, ranges, last, g.line_stiffness, g.line_damping, k.timestep, f1,
                t1, damper)
    assert (t1 >= 0).all()


def test_the_spring_slope_is_the_derivative_of_the_discrete_gradient():
    rng = np.random.default_rng(2)
    k, h = 3400.0, 1e-7
    for s, s1 in rng.normal(0.0, 0.05, (200, 2)):
        if min(abs(s1), abs(s1 - s)) < 1e-4:
            continue  # the kink itself
        numeric = (one_way_spring(k, s, s1 + h) - one_way_spring(k, s, s1 - h)) / (2 * h)
        assert one_way_spring_slope(k, s, s1) == pytest.approx(numeric, rel=1e-5, abs=1e-3)
        assert one_way_spring_slope(k, s, s1) >= 0.0


def test_implicit_terms_of_a_taut_line_are_the_trapezoid_plus_its_damper():
    # One kite, one particle 25.1 m above four anchors at the origin (all lines taut by 0.1 m when
    # their rest length is 25 m), rest length growing 1 cm this step.
    reference, anchors = np.zeros((1, 3)), np.zeros((4, 3))
    tether, ids = np.zeros(4, np.int64), np.arange(4)
    qpos, qvel = np.array([[0.0, 0.0, 25.1]]), np.array([[0.0, 0.0, 2.0]])
    ranges = np.zeros((1, 4, 2))
    ranges[..., 1] = 25.01
    before = np.full((1, 4), 25.0)
    ea, c, dt = 150_000.0, 100.0, 0.004
    force, b, t0 = np.zeros((1, 3)), np.zeros((1, 4)), np.zeros((1, 4))
    u, rate = np.zeros((1, 4, 3)), np.zeros((1, 4))
    implicit_line_terms(qpos, qvel, reference, tether, anchors, ids, ranges, before, ea, c, dt, force, b, t0, u,
                        rate)
    k, ldot1, ldot_rest = ea / 25.0, 1.7, 0.01 / dt  # any end velocity
    s, s1 = 0.1, 0.1 + dt * (ldot1 - ldot_rest)
    expected = k * (s + s1) / 2 + c / 25.0 * (ldot1 - ldot_rest)
    assert t0[0] + b[0] * ldot1 == pytest.approx(np.full(4, expected))
    assert np.allclose(u[0], [0.0, 0.0, 1.0]) and np.allclose(rate[0], c / 25.0)
    assert force[0] == pytest.approx([0.0, 0.0, -4 * t0[0, 0]])


def test_line_model_is_checked_and_leaves_the_shipped_hashes_alone():
    with pytest.raises(ValueError, match="line_model"):
        KiteGeometry(line_model="magic")
    assert Kite.build().model_hash.startswith("fdb0eb0d")  # the paper-claims study's
    assert Kite.build(kite_geometry("pumping")).model_hash.startswith("e3f1fca6")
    implicit = Kite.build(kite_geometry("pumping-implicit"))
    assert implicit.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    assert not implicit.model_hash.startswith("e3f1fca6")
    # inextensible lines ignore it: the default kite's XML is the same
    assert Kite.build(dataclasses.replace(KiteGeometry(), line_model="implicit")).xml == Kite.build().xml


def test_implicit_lines_have_each_kite_s_own_tendon_dampers():
    kite = Kite.build(kite_geometry("pumping-implicit"))
    data = mujoco.MjData(kite.model)
    one = SimState.of_data(kite, kite.model, data)  # the dm_control env's: the model's own dampers
    assert np.shares_memory(one.lines[-1], kite.model.tendon_damping)
    sim = KiteSim(kite, 2, nthread=1)
    assert sim.lines[-1].shape == (2, kite.model.ntendon)  # each kite's own tendon dampers
