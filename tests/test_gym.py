"""Gymnasium: KiteEnv passes the checker, flies as kite_mj.rollout.fly does, and the
vector env's kites are exactly N single envs (autoreset included)."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env

import kite_mj.gym as kite_gym
from kite_mj.rollout import SineSteering, fly


def test_registered_env_passes_the_checker():
    env = gymnasium.make(kite_gym.ENV_ID, duration=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert obs.shape == (5,) and obs.dtype == np.float32 and np.all(np.isfinite(obs))


def test_env_flies_as_the_rollout_does():
    env = kite_gym.KiteEnv(wind="gusty", duration=3.0)
    env.reset(seed=3)
    trace_seed, noise_seed = seeding.np_random(3)[0].integers(0, 2**62, size=2)  # what reset drew
    steer = SineSteering(0.2, 8.0)
    kite = env.sim.kite
    rewards, positions, t = [], [], 0
    while True:
        _, r, terminated, truncated, _ = env.step(steer(t * kite.timestep, np.zeros((1, 5))))
        rewards.append(r)
        positions.append(kite.reference_positions + env.sim.sim.qpos[0].reshape(-1, 3))
        t += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and t == 750
    f = fly(kite, steer, env.sim.wind.traces(750, kite.timestep, [int(trace_seed)]), [int(noise_seed)], record=True)
    np.testing.assert_array_equal(rewards, f.record["line_force"][:, 0])
    np.testing.assert_array_equal(np.array(positions), f.record["positions"][:, 0])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))


def test_crash_terminates_with_info():
    env = kite_gym.KiteEnv(wind="constant", duration=20.0)
    env.reset(seed=0)
    for _ in range(5000):
        _, _, terminated, truncated, info = env.step(np.array([0.5]))  # full lock: spirals into the ground
        if terminated or truncated:
            break
    assert terminated and info["crashed"] and not info["diverged"]


def test_vector_env_is_n_single_envs_with_autoreset():
    n = 3
    vec = gymnasium.make_vec(kite_gym.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", duration=1.0)
    singles = [kite_gym.KiteEnv(duration=1.0) for _ in range(n)]
    obs, _ = vec.reset(seed=10)
    np.testing.assert_array_equal(obs, np.stack([s.reset(seed=10 + i)[0] for i, s in enumerate(singles)]))
    rng = np.random.default_rng(0)
    done = [False] * n
    ends = 0
    for _ in range(600):  # two 250-step episodes and autoresets, some crashing
        actions = rng.uniform(-0.5, 0.5, (n, 1)).astype(np.float32)
        o, r, te, tr, _ = vec.step(actions)
        for i, s in enumerate(singles):
            if done[i]:
                so, sr, ste, strc = s.reset()[0], 0.0, False, False
            else:
                so, sr, ste, strc, _ = s.step(actions[i])
            done[i] = ste or strc
            ends += done[i]
            np.testing.assert_array_equal(so, o[i])
            assert (sr, ste, strc) == (r[i], te[i], tr[i])
    assert ends >= 2 * n


def test_pumping_env_flies_as_the_rollout_does():
    """kite_mj/KitePumping-v0 is the rollout's pumping loop: replayed actions give the same power, bit for bit."""
    from kite_mj.tasks.pumping import INPUT_SCALE
    from kite_mj.tasks import make_task

    env = gymnasium.make(kite_gym.PUMPING_ENV_ID, wind="gusty", duration=6.0, options={"traction_force": 20.0})
    assert env.observation_space.shape == (8,) and env.action_space.shape == (2,)
    obs, _ = env.reset(seed=3)
    base = env.unwrapped
    actions = [np.array([0.15 * np.sin(i / 200), -0.5 + 0.3 * (i > 400)], np.float32) for i in range(1500)]
    rewards = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        rewards.append(reward)
        if terminated or truncated:
            break
    sim = base.sim

    class Replay:
        def reset(self, n):
            self.i = 0

        def __call__(self, t, x):
            self.i += 1
            return actions[self.i - 1][None].astype(float)

    f = fly(sim.kite, Replay(), sim.winds[:, :len(rewards)], [0], task=make_task("pumping", {"traction_force": 20.0}),
            record=True)
    assert np.array_equal(np.array(rewards), f.record["power"][:len(rewards), 0])
    assert np.abs(rewards).max() > 50
    # the winch inputs carry no noise: the last observation holds the recorded phase, length and speed
    winch = np.array([f.record["phase"][-1, 0], f.record["line_length"][-1, 0] - 25.0, f.record["reel_speed"][-1, 0]])
    np.testing.assert_allclose(obs[5:] * INPUT_SCALE[5:], winch, rtol=1e-6, atol=1e-6)
    check_env(gymnasium.make(kite_gym.PUMPING_ENV_ID, duration=1.0).unwrapped, skip_render_check=True)


def test_pumping_vector_env_steps_many_kites():
    envs = kite_gym.KiteVectorEnv(num_envs=4, duration=0.5, task="pumping")
    obs, _ = envs.reset(seed=1)
    assert obs.shape == (4, 8) and envs.action_space.shape == (4, 2)
    ended = np.zeros(4, bool)
    for _ in range(130):  # 125 steps to the time limit, then the autoreset
        obs, reward, terminated, truncated, info = envs.step(np.tile([0.0, -0.5], (4, 1)))
        ended |= terminated | truncated
        assert reward.shape == (4,) and np.isfinite(obs).all()
    assert ended.all()
