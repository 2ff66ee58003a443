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


def test_checker_is_clean_through_make_with_rendering():
    """check_env with every warning an error: finite observation bounds, render_mode, the spec."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(kite_gym.ENV_ID, duration=0.5, render_mode="rgb_array", width=64, height=48)
        check_env(env.unwrapped)
    assert env.spec.max_episode_steps == 10_500 == round(42.0 / env.unwrapped.sim.kite.timestep)
    assert gymnasium.spec(kite_gym.PUMPING_ENV_ID).max_episode_steps == round(180.0 / 0.004)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0  # a scene, not a blank
    env.close()
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array'"):
        kite_gym.KiteEnv(render_mode="human")


def test_wrong_action_shapes_and_scales_are_clear_errors():
    env = kite_gym.KiteEnv(duration=0.5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(1,\).*got shape \(2,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="reward_scale must be a number > 0"):
        kite_gym.KiteEnv(reward_scale=0)
    envs = kite_gym.KiteVectorEnv(num_envs=3, duration=0.5)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 1\)"):
        envs.step(np.zeros(2))


def test_reward_scale_scales_the_reward_only():
    raw, scaled = kite_gym.KiteEnv(duration=0.5), kite_gym.KiteEnv(duration=0.5, reward_scale=kite_gym.REWARD_SCALE)
    o1, _ = raw.reset(seed=4)
    o2, _ = scaled.reset(seed=4)
    for _ in range(50):
        o1, r1, *_ = raw.step(np.array([0.1], np.float32))
        o2, r2, *_ = scaled.step(np.array([0.1], np.float32))
    np.testing.assert_array_equal(o1, o2)
    assert r1 > 0 and r2 == pytest.approx(r1 * 1e-3, rel=1e-12)


def test_vector_env_ends_episodes_at_the_specs_step_limit():
    envs = gymnasium.make_vec(kite_gym.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", duration=1.0,
                              max_episode_steps=10)
    envs.reset(seed=0)
    for step in range(10):
        _, _, terminated, truncated, _ = envs.step(np.zeros((2, 1), np.float32))
    assert truncated.all() and not terminated.any()


def test_record_video_writes_a_video(tmp_path):
    """Gymnasium's RecordVideo wrapper (moviepy: the test extra) on render_mode="rgb_array"."""
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gymnasium.make(kite_gym.ENV_ID, duration=0.2, render_mode="rgb_array", width=64, height=48),
                      str(tmp_path / "videos"), episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
    import imageio_ffmpeg

    frames = imageio_ffmpeg.read_frames(str(videos[0]))
    assert next(frames)["size"] == (64, 48) and sum(1 for _ in frames) >= 40  # 50 steps of 4 ms


def test_the_id_works_in_a_fresh_interpreter_through_its_module():
    """Gymnasium 1.x has no entry-point plugins: "kite_mj.gym:kite_mj/Kite-v0" imports the module first."""
    import subprocess
    import sys

    code = ('import gymnasium; env = gymnasium.make("kite_mj.gym:kite_mj/Kite-v0", duration=0.1); '
            'print(env.reset(seed=0)[0].shape, env.spec.max_episode_steps)')
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["(5,)", "10500"], out.stderr[-1500:]
