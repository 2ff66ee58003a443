import numpy as np
import pytest

from kite_mj.env import load
from kite_mj.sensors import SENSOR_NAMES


def run_episode(env, actions):
    ts = env.reset()
    obs, rewards = [ts.observation], []
    for a in actions:
        ts = env.step(a)
        obs.append(ts.observation)
        rewards.append(ts.reward)
        if ts.last():
            break
    return obs, rewards, ts


def test_specs_and_finite_observations(kite):
    env = load(duration=2.0, seed=1, kite=kite)
    assert list(env.observation_spec()) == list(SENSOR_NAMES)
    spec = env.action_spec()
    assert spec.shape == (1,) and spec.minimum == -0.5 and spec.maximum == 0.5
    obs, rewards, ts = run_episode(env, [np.array([0.1])] * 600)
    assert ts.last() and len(rewards) == 500  # 2 s at 4 ms
    for o in obs:
        for name, value in o.items():
            assert value.shape == env.observation_spec()[name].shape and np.all(np.isfinite(value))
    assert np.all(np.isfinite(rewards)) and max(rewards) > 10


def test_same_seed_same_episode(kite):
    actions = [np.array([0.2 * np.sin(i / 50)]) for i in range(300)]
    a = run_episode(load(duration=1.2, seed=7, kite=kite), actions)
    b = run_episode(load(duration=1.2, seed=7, kite=kite), actions)
    c = run_episode(load(duration=1.2, seed=8, kite=kite), actions)
    assert a[1] == b[1]
    assert a[1] != c[1]


def test_matches_the_rollout_reward(kite):
    """The env and kite_mj.rollout fly the same physics: uncontrolled, constant wind."""
    from kite_mj.rollout import NoSteering, fly
    from kite_mj.wind import parse_wind

    env = load(wind="constant", duration=4.0, seed=1, kite=kite)
    _, rewards, _ = run_episode(env, [np.array([0.0])] * 1000)
    f = fly(kite, NoSteering(), parse_wind("constant").traces(1000, 0.004, [1]), [1], record=True)
    np.testing.assert_allclose(rewards, f.record["line_force"][:, 0], rtol=1e-6, atol=1e-6)


def test_crash_ends_the_episode_with_zero_discount(kite):
    env = load(wind="constant", duration=30.0, seed=1, kite=kite)
    _, rewards, ts = run_episode(env, [np.array([0.5])] * 7500)
    assert ts.last() and ts.discount == 0.0 and len(rewards) < 7500


def test_bad_reward_is_named():
    with pytest.raises(ValueError, match="reward must be"):
        load(reward="power")


def test_action_moves_the_rear_lines(kite):
    env = load(duration=1.0, seed=1, kite=kite)
    env.reset()
    for _ in range(50):
        env.step(np.array([0.5]))
    limits = env.physics.model.tendon_range[kite.line_tendon_ids, 1]
    assert limits[2] > 25.3 and limits[3] < 24.7 and np.all(limits[:2] == 25.0)


@pytest.mark.parametrize("kite_name", ["pumping", "pumping-implicit"])
def test_pumping_env_flies_the_rollout_physics(kite_name):
    """The pumping env and kite_mj.rollout share the ground station, elastic lines and tether drag:
    a fixed action sequence gives the same states and power (W) step by step, to round-off. (The env
    adds aero in qfrc_passive, the rollout in qfrc_applied: sums in another order, so after the first
    slack/taut event the two part as chaotic flights do; compared up to there.)"""
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.tasks.pumping import INPUT_NAMES
    from kite_mj.rollout import fly
    from kite_mj.tasks import make_task

    kite = Kite.build(kite_geometry(kite_name))
    options = {"traction_force": 20.0}  # reel out from the first second
    env = load(task="pumping", wind="gusty", duration=4.0, seed=3, kite=kite, options=options)
    assert list(env.observation_spec()) == list(INPUT_NAMES)
    spec = env.action_spec()
    assert spec.shape == (2,) and spec.name == "steering_depower"
    actions = [np.array([0.15 * np.sin(i / 200), -0.5 + 0.3 * (i > 300)]) for i in range(1000)]
    env.reset()
    qpos, rewards = [], []
    for a in actions:
        ts = env.step(a)
        qpos.append(env.physics.data.qpos.copy())
        rewards.append(ts.reward)
        assert all(np.isfinite(v).all() for v in ts.observation.values())

    class Replay:
        def reset(self, n):
            self.i = 0

        def __call__(self, t, x):
            self.i += 1
            return actions[self.i - 1][None].copy()

    f = fly(kite, Replay(), env.task.trace[None, :len(actions)], [0], task=make_task("pumping", options), record=True)
    rollout_qpos = f.record["positions"][:, 0].reshape(len(actions), -1) - kite.reference_positions.ravel()
    same = np.abs(np.array(qpos) - rollout_qpos).max(axis=1) < 1e-9
    agree = int(np.argmin(same)) if not same.all() else len(same)
    assert agree >= 300
    power = f.record["power"][:agree, 0]
    assert np.abs(power).max() > 1  # the winch moved under tension in the compared stretch
    np.testing.assert_allclose(rewards[:agree], power, rtol=1e-6, atol=1e-6)
