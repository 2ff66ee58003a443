"""The kite as a dm_control `control.Environment` (viewer-less RL-style use).

Two tasks (kite_mj.tasks), chosen by load(task=...):
figure8 (the paper's)
  observation: the five Table 1 readings (kite_mj.sensors), noisy, SI units
  action:      the steering command, one value in [-0.5, 0.5]
  reward:      the aero force along the lines ('line') or its magnitude
               ('total'), N, applied during the step just taken
pumping (kite_mj.pumping; the pumping kite's elastic lines)
  observation: the readings plus phase, reeled-out length (m), reel speed (m/s)
  action:      'controls', (2,) steering and depower (or 3 with the reel-out
               factor), each in [-0.5, 0.5]
  reward:      the ground mechanical power of the step, W
Episodes start at zenith; they end on a crash (discount 0) or the time limit.
A diverged step raises dm_control's PhysicsError (never a silent reset).

Without a screen (no DISPLAY on Linux) and no MUJOCO_GL set, importing this
module sets MUJOCO_GL to egl (or osmesa when no EGL library is found), so
dm_control does not try a windowed GLFW context.

The aero forces come from the passive callback, installed around each
physics step only. The physics uses plain mj_step (legacy_step off), so an
action and the wind act in the step they are given for, as in kite_mj.rollout.

    env = kite_mj.env.load(wind="gusty", seed=1)
    step = env.reset(); step = env.step(0.1)
"""

from __future__ import annotations

import collections
import copy
import ctypes.util
import os
import sys

# dm_control picks MuJoCo's OpenGL backend on import and, with none given,
# tries GLFW, which needs a screen. Without one, ask for an offscreen
# backend: EGL if its library is there, else OSMesa (software).
if (sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))):
    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_env import specs

from kite_mj.aero import passive_callback
from kite_mj.kite import Kite
from kite_mj.rollout import COMMAND_LIMIT, Motor
from kite_mj.sensors import NOISE_STD, SENSOR_NAMES, line_readings
from kite_mj.wind import parse_wind


class KitePhysics(dm_mujoco.Physics):
    """Physics with the kite's vocabulary: named quantities, one method each."""

    kite: Kite
    slice_force: np.ndarray  # (S, 3) N of the last step

    @classmethod
    def from_kite(cls, kite: Kite) -> "KitePhysics":
        physics = cls.from_model(wrapper.MjModel(copy.copy(kite.model)))
        physics.kite = kite
        physics.slice_force = np.zeros((kite.geometry.n_slices, 3))
        return physics

    def step(self, nstep: int = 1) -> None:
        with passive_callback(self.kite) as aero:
            super().step(nstep)
            self.slice_force = aero.slice_force[0].copy()

    def particle_positions(self) -> np.ndarray:
        """(P, 3) m, world frame."""
        return self.kite.reference_positions + self.data.qpos.reshape(-1, 3)

    def line_tensions(self) -> np.ndarray:
        """(4,) N in kite_mj.kite.LINES order (inextensible lines; PumpingTask keeps the elastic ones')."""
        return self.data.sensordata[self.kite.tension_sensor_adr].copy()

    def set_wind(self, wind: np.ndarray) -> None:
        """The wind (m/s, world frame) the aero callback reads."""
        self.data.userdata[:3] = wind

    def steer(self, motor: Motor, command: float) -> None:
        """Move the motor towards command and set the rear lines' limits."""
        motor.apply(np.array([command]), np.ones(1, bool), self.model.tendon_range[None])

    def aero_force(self) -> np.ndarray:
        """(3,) N: total aero force of the last step."""
        return self.slice_force.sum(axis=0)

    def line_direction(self) -> np.ndarray:
        """(3,) unit vector from the middle of the bar to the tether points."""
        d = self.particle_positions()[self.kite.line_tether_particles].mean(axis=0)
        d = d - self.kite.line_anchor_positions.mean(axis=0)
        return d / np.linalg.norm(d)

    def lowest_height(self) -> float:
        return float(self.particle_positions()[:, 2].min())


class KiteTask(control.Task):
    """Fly the kite for force; randomness from one seeded generator."""

    def __init__(self, wind: str = "gusty", reward: str = "line", duration: float = 42.0, seed: int = 0):
        if reward not in ("line", "total"):
            raise ValueError(f"reward must be 'line' or 'total', got {reward!r}")
        self.wind = parse_wind(wind)
        self.reward_kind = reward
        self.duration = float(duration)
        self.seeds = np.random.SeedSequence(seed)
        self.noise_rng = np.random.default_rng(self.seeds.spawn(1)[0])  # replaced each episode

    def initialize_episode(self, physics: KitePhysics) -> None:
        rng = np.random.default_rng(self.seeds.spawn(1)[0])
        kite = physics.kite
        n_steps = int(round(self.duration / kite.timestep)) + 1
        self.trace = self.wind.trace(n_steps, kite.timestep, int(rng.integers(2**62)))
        self.noise_rng = rng
        self.motor = Motor(kite, 1)
        self.step_index = 0
        physics.data.qpos[:] = kite.zenith_key
        physics.data.qvel[:] = 0.0
        physics.model.tendon_range[kite.line_tendon_ids, 1] = kite.line_rest_lengths
        physics.set_wind(self.trace[0])

    def action_spec(self, physics):
        return specs.BoundedArray((1,), np.float64, -COMMAND_LIMIT, COMMAND_LIMIT, name="steering")

    def observation_spec(self, physics):
        return collections.OrderedDict((name, specs.Array((1,), np.float64, name=name)) for name in SENSOR_NAMES)

    def before_step(self, action, physics: KitePhysics) -> None:
        physics.steer(self.motor, float(np.asarray(action, dtype=float).reshape(-1)[0]))
        physics.set_wind(self.trace[min(self.step_index, len(self.trace) - 1)])
        self.step_index += 1

    def get_observation(self, physics: KitePhysics):
        kite = physics.kite
        out = np.zeros((1, 5))
        line_readings(physics.data.qpos[None], physics.data.sensordata[None], kite.reference_positions,
                      kite.line_tether_particles, kite.line_anchor_positions, kite.tension_sensor_adr,
                      self.noise_rng.standard_normal((1, 5)), NOISE_STD, out)
        return collections.OrderedDict((name, np.array([v])) for name, v in zip(SENSOR_NAMES, out[0]))

    def get_reward(self, physics: KitePhysics) -> float:
        force = physics.aero_force()
        if self.reward_kind == "total":
            return float(np.linalg.norm(force))
        return float(force @ physics.line_direction())

    def get_termination(self, physics: KitePhysics):
        return 0.0 if physics.lowest_height() <= 0.0 else None


class PumpingTask(KiteTask):
    """The pumping cycle (kite_mj.pumping) as a dm_control task: the same
    ground station, elastic lines and tether drag as kite_mj.rollout, their
    forces written to qfrc_applied before each step."""

    def __init__(self, wind: str = "gusty", duration: float = 180.0, seed: int = 0, options: dict | None = None):
        from kite_mj.tasks import make_task

        super().__init__(wind=wind, duration=duration, seed=seed)
        self.task = make_task("pumping", options)

    def initialize_episode(self, physics: KitePhysics) -> None:
        super().initialize_episode(physics)
        kite = physics.kite
        self.tendon_range = physics.model.tendon_range[None]
        self.run = self.task.start(kite, 1, self.tendon_range)
        self.tensions = np.zeros((1, 4))
        self.line_force = np.zeros((1, kite.model.nv))
        self.readings = np.zeros((1, 5))
        self._lines_fresh = False  # _line_forces() computed for the current state

    def action_spec(self, physics):
        n = self.task.n_outputs
        return specs.BoundedArray((n,), np.float64, -COMMAND_LIMIT, COMMAND_LIMIT,
                                  name="steering_depower" + ("_reel_out_factor" if n == 3 else ""))

    def observation_spec(self, physics):
        return collections.OrderedDict((name, specs.Array((1,), np.float64, name=name))
                                       for name in self.task.input_names)

    def _line_forces(self, physics: KitePhysics) -> None:
        from kite_mj.tether import elastic_line_forces

        if self._lines_fresh:  # get_observation and the step after it share one state
            return
        self._lines_fresh = True
        kite, g = physics.kite, physics.kite.geometry
        if g.elastic_lines:
            elastic_line_forces(physics.data.qpos[None], physics.data.qvel[None], kite.reference_positions,
                                kite.line_tether_particles, kite.line_anchor_positions, kite.line_tendon_ids,
                                self.tendon_range, float(g.line_stiffness), float(g.line_damping), self.line_force,
                                self.tensions)
        else:
            self.line_force[:] = 0.0
            self.tensions[0] = physics.line_tensions()

    def before_step(self, action, physics: KitePhysics) -> None:
        data = physics.data
        self._line_forces(physics)
        command = np.array(action, dtype=float).reshape(1, -1)
        wind = self.trace[min(self.step_index, len(self.trace) - 1)][None]
        self.run.actuate(command, np.ones(1, bool), wind, self.tensions, self.tendon_range)
        here = self.run.wind(data.qpos[None], wind)
        physics.set_wind(here[0])
        applied = self.line_force.copy()
        self.run.add_forces(data.qpos[None], data.qvel[None], here, applied)
        data.qfrc_applied[:] = applied[0]
        self.step_index += 1

    def after_step(self, physics: KitePhysics) -> None:
        self._lines_fresh = False  # the state moved on

    def get_observation(self, physics: KitePhysics):
        kite = physics.kite
        self._line_forces(physics)
        line_readings(physics.data.qpos[None], self.tensions, kite.reference_positions, kite.line_tether_particles,
                      kite.line_anchor_positions, np.arange(4), self.noise_rng.standard_normal((1, 5)), NOISE_STD,
                      self.readings)
        inputs = self.run.inputs(self.readings)[0]
        return collections.OrderedDict((name, np.array([v])) for name, v in zip(self.task.input_names, inputs))

    def get_reward(self, physics: KitePhysics) -> float:
        from kite_mj.pumping import POWER

        return float(self.run.state[0, POWER])


def load(wind: str = "gusty", reward: str = "line", duration: float | None = None, seed: int = 0,
         kite: Kite | None = None, task: str = "figure8", options: dict | None = None) -> control.Environment:
    """A viewer-less dm_control environment of the kite: task 'figure8' (the
    paper's; reward 'line' or 'total', 42 s) or 'pumping' (kite_mj.pumping;
    options override PumpingConfig, 180 s, the pumping kite by default)."""
    from kite_mj.geometry import kite_geometry

    if task == "figure8":
        duration = 42.0 if duration is None else duration
        kite = kite or Kite.build()
        control_task = KiteTask(wind=wind, reward=reward, duration=duration, seed=seed)
    elif task == "pumping":
        duration = 180.0 if duration is None else duration
        kite = kite or Kite.build(kite_geometry("pumping"))
        control_task = PumpingTask(wind=wind, duration=duration, seed=seed, options=options)
    else:
        raise ValueError(f"task must be 'figure8' or 'pumping', got {task!r}")
    return control.Environment(KitePhysics.from_kite(kite), control_task, time_limit=duration, legacy_step=False)
