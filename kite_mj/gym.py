"""The kite for Gymnasium: `KiteEnv` (one kite) and `KiteVectorEnv` (N kites in one Batch).

Both are one simulation, `KiteBatch`, N kites in a mujoco.batch.Batch, so a
vector env's kite i flies exactly as a lone KiteEnv reset with the same seed
(tests/test_gym.py). Per kite, as in kite_mj.rollout:

observation  Box(5) float32: the Table 1 readings (kite_mj.sensors), noisy,
             divided by SENSOR_SCALE (300 N, 100 N, 1 rad, 1 rad, 0.1 rad),
             the scaling the evolved networks use, so each is of order 1;
             bounded by +-OBSERVATION_LIMIT (clipped into it: see there)
action       Box(1) float32 in [-0.5, 0.5]: the steering command (the motor
             lag and rear-line limits act on it); a value outside the box is
             clipped into it, as the motor's travel ends; a wrong shape is a
             ValueError
reward       the aero force along the lines during the step just taken (N),
             the dm_control env's 'line' reward, times `reward_scale` (default
             1; REWARD_SCALE = 1e-3 gives kN, rewards of order 1 a step)
terminated   the kite touched the ground (info["crashed"]), or the step
             diverged (info["diverged"]; never reset silently)
truncated    the time limit (`duration`, default the paper's 42 s: the spec's
             max_episode_steps, 10,500 steps of 4 ms)
render       render_mode="rgb_array": render() returns the scene of kite-mj
             render (kite_mj.render.Scene) as (height, width, 3) uint8, camera
             "bar" or "side"; metadata["render_fps"] is one frame a step (250)
An episode starts at zenith in a fresh wind trace; reset(seed=s) seeds the
trace and the sensor noise, later resets draw from that seed's generator.

    import gymnasium, kite_mj.gym
    env = gymnasium.make("kite_mj/Kite-v0", wind="gusty")
    envs = gymnasium.make_vec("kite_mj/Kite-v0", num_envs=64, vectorization_mode="vector_entry_point")

The pumping task (kite_mj.tasks.pumping): `kite_mj/KitePumping-v0`, or task="pumping"
in either class. Observation Box(8): the readings, phase, reeled-out length
and reel speed divided by kite_mj.tasks.pumping.INPUT_SCALE; action Box(2) (or 3
with the reel-out factor) in [-0.5, 0.5]: steering, depower; reward the
ground mechanical power of the step (W); 180 s episodes on the pumping kite
(elastic lines), the same arithmetic as kite_mj.rollout (tested).

The vector env follows Gymnasium 1.x's next-step autoreset: the step after
an episode ends resets that kite (its action is ignored) and returns the new
episode's first observation with reward 0.
"""

from __future__ import annotations

import os
import sys

# render_mode="rgb_array" draws offscreen. MuJoCo picks its OpenGL when first imported, and on a Linux
# machine without a screen only EGL (or OSMesa) can draw: ask for EGL then, unless MUJOCO_GL says
# otherwise (kite_mj.render does the same). No effect if mujoco was imported before this module.
if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.sim import COMMAND_LIMIT, KiteSim, sensor_noise, steps
from kite_mj.tasks import make_task
from kite_mj.wind import parse_wind

ENV_ID = "kite_mj/Kite-v0"
PUMPING_ENV_ID = "kite_mj/KitePumping-v0"
# Observation bounds (scaled units; each observation is clipped into them). No flight reaches them:
# the angles are within pi (azimuth), pi/2 (elevation) and 10 pi (their difference over 0.1 rad); the
# tension readings would need 30 kN (sum of the lines, / 300 N) or 10 kN (their difference, / 100 N).
# Measured: the shipped champion in the Fig. 5 storm (120 s, wind seed 2) peaks at 3.3 kN and 0.56 kN;
# a random policy on 64 kites for 42 s stayed within 6 in every scaled input. Pumping inputs: within 2.
OBSERVATION_LIMIT = 100.0
REWARD_SCALE = 1e-3  # the suggested reward_scale: kN (figure8) or kW (pumping), of order 1 a step
EPISODE_STEPS = {ENV_ID: 10_500, PUMPING_ENV_ID: 45_000}  # 42 s and 180 s of 4 ms steps (the tasks' trials)


class KiteBatch:
    """N kites stepped together in one KiteSim; each with its own episode, trace and noise."""

    def __init__(self, n: int, wind: str = "gusty", duration: float | None = None, kite: Kite | None = None,
                 nthread: int = 0, task: str = "figure8", options: dict | None = None):
        if n < 1:
            raise ValueError(f"the number of kites must be >= 1, got {n}")
        self.task = make_task(task, options)
        self.kite = kite or Kite.build(self.task.fit_geometry(kite_geometry(self.task.kite)))
        if self.kite.geometry.elastic_lines and self.task.name == "figure8":
            raise ValueError("the figure8 environment flies inextensible lines only; elastic ones: task='pumping'")
        self.n_steps = steps(self.task.default_seconds if duration is None else duration, self.kite.timestep)
        self.n_inputs, self.n_outputs = len(self.task.input_names), self.task.n_outputs
        self.wind = parse_wind(wind)
        self.n = n
        self.sim = KiteSim(self.kite, n, nthread)
        self.sim.start(np.broadcast_to(self.kite.zenith_key, (n, self.kite.model.nq)))
        self.run = self.task.start(self.sim)
        self.winds = np.zeros((n, self.n_steps, 3))
        self.noise = np.zeros((n, self.n_steps + 1, 5))
        self.step_index = np.zeros(n, np.int64)
        self.flying = np.zeros(n, bool)  # the episode goes on
        self._rows = np.arange(n)
        self._scaled = np.zeros((n, self.n_inputs))
        self._moving = np.zeros(n, bool)

    @property
    def crashed(self) -> np.ndarray:
        return self.sim.crashed

    @property
    def diverged(self) -> np.ndarray:
        return self.sim.diverged

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start a new episode for kites `ids`, each drawing its trace and noise from its generator."""
        k = self.kite
        for i, rng in zip(ids, rngs):
            trace_seed, noise_seed = rng.integers(0, 2**62, size=2)
            self.winds[i] = self.wind.trace(self.n_steps, k.timestep, int(trace_seed))
            self.noise[i] = sensor_noise(noise_seed, self.n_steps + 1)
        ids = np.asarray(ids)
        self.sim.reset(ids, k.zenith_key)
        self.run.motor_position[ids] = 0.0
        if hasattr(self.run, "reset"):
            self.run.reset(ids)
        self.step_index[ids] = 0
        self.flying[ids] = True

    def observe(self) -> np.ndarray:
        """(N, n_inputs) float32 scaled inputs at each kite's current step."""
        readings = self.sim.sense(self.noise[self._rows, self.step_index])
        np.divide(self.run.inputs(readings), self.task.input_scale, out=self._scaled)
        return self._scaled.astype(np.float32)

    def step(self, actions: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Step kites `ids` (all flying) with commands (N,) or (N, n_outputs); returns the rewards (N,),
        0 for the others. The tensions are those of the last observe(), as in kite_mj.rollout."""
        command = np.array(actions, dtype=float).reshape(self.run.command_shape)
        if not np.isfinite(command).all():
            raise ValueError(f"actions must be finite commands in [-0.5, 0.5], got {actions!r}")
        moving = self._moving
        moving[:] = False
        moving[ids] = True
        sim, run = self.sim, self.run
        sim.stepping(moving)
        wind = self.winds[self._rows, np.minimum(self.step_index, self.n_steps - 1)]
        run.actuate(command, wind)
        here = run.wind(wind)
        sim.push(here)
        run.add_forces(here)
        sim.advance()
        self.flying[ids] = sim.flying[ids]
        self.step_index[ids] += 1
        reward = run.step_reward
        return np.where(moving & ~sim.diverged, reward, 0.0)


def _check_scale(reward_scale: float) -> float:
    if not (isinstance(reward_scale, (int, float)) and reward_scale > 0 and np.isfinite(reward_scale)):
        raise ValueError(f"reward_scale must be a number > 0 (e.g. kite_mj.gym.REWARD_SCALE = {REWARD_SCALE:g}), "
                         f"got {reward_scale!r}")
    return float(reward_scale)


def _observation(sim: KiteBatch) -> np.ndarray:
    """(N, n_inputs) float32 observations inside the observation space."""
    return np.clip(sim.observe(), -OBSERVATION_LIMIT, OBSERVATION_LIMIT)


def _box(shape: tuple, limit: float) -> spaces.Box:
    return spaces.Box(-limit, limit, shape, np.float32)


class KiteEnv(gymnasium.Env):
    """One kite (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 250}  # one frame a 4 ms step

    def __init__(self, wind: str = "gusty", duration: float | None = None, kite: Kite | None = None,
                 task: str = "figure8", options: dict | None = None, reward_scale: float = 1.0,
                 render_mode: str | None = None, width: int = 640, height: int = 480, camera: str = "bar"):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.reward_scale = _check_scale(reward_scale)
        self.sim = KiteBatch(1, wind, duration, kite, nthread=1, task=task, options=options)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.sim.kite.timestep}
        self.observation_space = _box((self.sim.n_inputs,), OBSERVATION_LIMIT)
        self.action_space = _box((self.sim.n_outputs,), COMMAND_LIMIT)
        self.render_mode = render_mode
        self._scene = None
        if render_mode == "rgb_array":
            from kite_mj.render import TRAIL_SECONDS, Scene

            self._scene = Scene(width, height, camera)
            self._trail = np.zeros((int(TRAIL_SECONDS / self.sim.kite.timestep), 3))
        self._reward, self._trail_len = 0.0, 0  # the last step's reward (unscaled), for the overlay

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.sim.reset(np.array([0]), [self.np_random])
        self._reward, self._trail_len = 0.0, 0
        return _observation(self.sim)[0], {}

    def step(self, action):
        if not self.sim.flying[0]:
            raise RuntimeError("step() after the episode ended: call reset()")
        action = np.asarray(action, dtype=float)
        if action.size != self.sim.n_outputs:
            raise ValueError(f"action must have shape {self.action_space.shape} (commands in "
                             f"[-{COMMAND_LIMIT:g}, {COMMAND_LIMIT:g}]), got shape {action.shape}")
        reward = float(self.sim.step(action.reshape(1, -1), np.array([0]))[0])
        terminated = bool(self.sim.crashed[0] or self.sim.diverged[0])
        truncated = bool(not terminated and self.sim.step_index[0] >= self.sim.n_steps)
        if truncated:
            self.sim.flying[0] = False
        info = {"crashed": bool(self.sim.crashed[0]), "diverged": bool(self.sim.diverged[0]),
                "time": float(self.sim.step_index[0] * self.sim.kite.timestep)}
        self._reward = reward
        return _observation(self.sim)[0], reward * self.reward_scale, terminated, truncated, info

    def _particles(self) -> np.ndarray:
        """(P, 3) m, world frame: the kite's particles now."""
        kite = self.sim.kite
        return kite.reference_positions + self.sim.sim.qpos[0].reshape(-1, 3)

    def render(self):
        """render_mode "rgb_array": the scene now, (height, width, 3) uint8; else None."""
        if self._scene is None:
            return None
        positions = self._particles()
        trail = self._trail
        if self._trail_len == len(trail):
            trail[:-1] = trail[1:]
        self._trail_len = min(self._trail_len + 1, len(trail))
        trail[self._trail_len - 1] = positions.mean(axis=0)
        k = self.sim.step_index[0]
        wind = np.linalg.norm(self.sim.winds[0, min(k, self.sim.n_steps - 1)])
        unit = "W" if self.sim.task.name == "pumping" else "N"
        what = "power" if unit == "W" else "line force"
        return self._scene.frame(positions, trail[:self._trail_len:12], f"t {k * self.sim.kite.timestep:5.1f} s   "
                                 f"wind {wind:4.1f} m/s   {what} {self._reward:6.0f} {unit}")

    def close(self):
        if self._scene is not None:
            self._scene.close()
            self._scene = None


class KiteVectorEnv(VectorEnv):
    """N kites in one mujoco.batch.Batch (module docstring); nthread 0: all cores."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 16, wind: str = "gusty", duration: float | None = None,
                 kite: Kite | None = None, nthread: int = 0, task: str = "figure8", options: dict | None = None,
                 reward_scale: float = 1.0, max_episode_steps: int | None = None):
        self.reward_scale = _check_scale(reward_scale)
        self.sim = KiteBatch(num_envs, wind, duration, kite, nthread, task=task, options=options)
        if max_episode_steps is not None and not (isinstance(max_episode_steps, int) and max_episode_steps >= 1):
            raise ValueError(f"max_episode_steps must be an integer >= 1, got {max_episode_steps!r}")
        # the episode ends at the first of `duration` and max_episode_steps (make_vec passes the spec's)
        self.max_episode_steps = min(self.sim.n_steps, max_episode_steps or self.sim.n_steps)
        self.num_envs = num_envs
        k, m = self.sim.n_inputs, self.sim.n_outputs
        self.single_observation_space = _box((k,), OBSERVATION_LIMIT)
        self.single_action_space = _box((m,), COMMAND_LIMIT)
        self.observation_space = _box((num_envs, k), OBSERVATION_LIMIT)
        self.action_space = _box((num_envs, m), COMMAND_LIMIT)
        self._rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self._needs_reset = np.zeros(num_envs, bool)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset needs one seed or {self.num_envs} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self.sim.reset(np.arange(self.num_envs), self._rngs)
        self._needs_reset[:] = False
        return _observation(self.sim), {}

    def step(self, actions):
        sim, n = self.sim, self.num_envs
        actions = np.asarray(actions, dtype=float)
        if actions.size != n * sim.n_outputs:
            raise ValueError(f"actions must have shape {self.action_space.shape} (commands in "
                             f"[-{COMMAND_LIMIT:g}, {COMMAND_LIMIT:g}]), got shape {actions.shape}")
        starting = np.flatnonzero(self._needs_reset)
        stepping = np.flatnonzero(~self._needs_reset)
        reward = sim.step(actions.reshape(n, -1), stepping) if len(stepping) else np.zeros(n)
        terminated = np.zeros(n, bool)
        truncated = np.zeros(n, bool)
        terminated[stepping] = sim.crashed[stepping] | sim.diverged[stepping]
        truncated[stepping] = ~terminated[stepping] & (sim.step_index[stepping] >= self.max_episode_steps)
        info = {"crashed": sim.crashed.copy(), "diverged": sim.diverged.copy()}
        if len(starting):
            sim.reset(starting, [self._rngs[i] for i in starting])
        done = terminated | truncated
        sim.flying[done] = False
        self._needs_reset[:] = done
        reward[starting] = 0.0
        return _observation(sim), reward * self.reward_scale, terminated, truncated, info


# Gymnasium 1.x finds these ids once this module is imported, or by naming it in the id:
# gymnasium.make("kite_mj.gym:kite_mj/Kite-v0") imports it first (Gymnasium 1.0 removed the
# "gymnasium.envs" entry-point plugins that registered ids at Gymnasium's own import).
gymnasium.register(id=ENV_ID, entry_point="kite_mj.gym:KiteEnv", vector_entry_point="kite_mj.gym:KiteVectorEnv",
                   max_episode_steps=EPISODE_STEPS[ENV_ID])
gymnasium.register(id=PUMPING_ENV_ID, entry_point="kite_mj.gym:KiteEnv",
                   vector_entry_point="kite_mj.gym:KiteVectorEnv", kwargs={"task": "pumping"},
                   max_episode_steps=EPISODE_STEPS[PUMPING_ENV_ID])
