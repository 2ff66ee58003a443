"""The kite as a dm_control `control.Environment` (viewer-less RL-style use).

Two tasks (kite_mj.tasks), chosen by load(task=...):
figure8 (the paper's)
  observation: the five Table 1 readings (kite_mj.sensors), noisy, SI units
  action:      the steering command, one value in [-0.5, 0.5]
  reward:      the aero force along the lines ('line') or its magnitude
               ('total'), N, applied during the step just taken
pumping (kite_mj.tasks.pumping; the pumping kite's elastic lines)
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
from kite_mj.sim import COMMAND_LIMIT, SimState, steps
from kite_mj.tasks import make_task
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

    def sim_state(self) -> SimState:
        """The kite's arrays as kite_mj.sim's kernels and a task's run read and write them (one kite)."""
        return SimState.of_data(self.kite, self.model, self.data)

    def set_wind(self, wind: np.ndarray) -> None:
        """The wind (m/s, world frame) the aero callback reads."""
        self.data.userdata[:3] = wind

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


class KiteControl(control.Task):
    """A kite_mj task (kite_mj.tasks) as a dm_control Task: its run's hooks
    read and actuate through kite_mj.sim's functions before each physics
    step, whose aero comes from the passive callback. Randomness from one
    seeded generator: each episode its trace and its sensor noise."""

    def __init__(self, task, wind: str = "gusty", reward: str = "line", duration: float | None = None,
                 seed: int = 0):
        if reward not in task.fitness_kinds:
            raise ValueError(f"reward must be one of {', '.join(task.fitness_kinds)} for the {task.name} task, "
                             f"got {reward!r}")
        self.task = task
        self.wind = parse_wind(wind)
        self.reward_kind = reward
        self.duration = float(task.default_seconds if duration is None else duration)
        self.seeds = np.random.SeedSequence(seed)
        self.noise_rng = np.random.default_rng(self.seeds.spawn(1)[0])  # replaced each episode

    def initialize_episode(self, physics: KitePhysics) -> None:
        rng = np.random.default_rng(self.seeds.spawn(1)[0])
        kite = physics.kite
        self.trace = self.wind.trace(steps(self.duration, kite.timestep) + 1, kite.timestep,
                                     int(rng.integers(2**62)))
        self.noise_rng = rng
        self.step_index = 0
        physics.data.qpos[:] = kite.zenith_key
        physics.data.qvel[:] = 0.0
        physics.model.tendon_range[kite.line_tendon_ids, 1] = kite.line_rest_lengths
        physics.set_wind(self.trace[0])
        self.sim = physics.sim_state()
        self.run = self.task.start(self.sim)

    def action_spec(self, physics):
        n = self.task.n_outputs
        name = "steering" if n == 1 else "steering_depower" + ("_reel_out_factor" if n == 3 else "")
        return specs.BoundedArray((n,), np.float64, -COMMAND_LIMIT, COMMAND_LIMIT, name=name)

    def observation_spec(self, physics):
        return collections.OrderedDict((name, specs.Array((1,), np.float64, name=name))
                                       for name in self.task.input_names)

    def before_step(self, action, physics: KitePhysics) -> None:
        sim, run = self.sim, self.run
        sim.update_lines()
        command = np.array(action, dtype=float).reshape(run.command_shape)
        wind = self.trace[min(self.step_index, len(self.trace) - 1)][None]
        run.actuate(command, wind)
        here = run.wind(wind)
        physics.set_wind(here[0])
        sim.push_lines()
        run.add_forces(here)
        self.step_index += 1

    def after_step(self, physics: KitePhysics) -> None:
        self.sim.after_step()

    def get_observation(self, physics: KitePhysics):
        readings = self.sim.sense(self.noise_rng.standard_normal((1, 5)))
        inputs = self.run.inputs(readings)[0]
        return collections.OrderedDict((name, np.array([v])) for name, v in zip(self.task.input_names, inputs))

    def get_reward(self, physics: KitePhysics) -> float:
        if self.reward_kind == "line":
            return float(physics.aero_force() @ physics.line_direction())
        if self.reward_kind == "total":
            return float(np.linalg.norm(physics.aero_force()))
        return float(self.run.step_reward[0])

    def get_termination(self, physics: KitePhysics):
        return 0.0 if physics.lowest_height() <= 0.0 else None


def load(wind: str = "gusty", reward: str | None = None, duration: float | None = None, seed: int = 0,
         kite: Kite | None = None, task: str = "figure8", options: dict | None = None) -> control.Environment:
    """A viewer-less dm_control environment of the kite: task 'figure8' (the
    paper's; reward 'line' or 'total', 42 s) or 'pumping' (kite_mj.tasks.pumping;
    options override PumpingConfig, reward 'power', 180 s, the pumping kite by
    default)."""
    from kite_mj.geometry import kite_geometry
    from kite_mj.tasks import TASK_NAMES

    if task not in TASK_NAMES:
        raise ValueError(f"task must be one of {', '.join(TASK_NAMES)}, got {task!r}")
    the_task = make_task(task, options)
    kite = kite or Kite.build(the_task.fit_geometry(kite_geometry(the_task.kite)))
    control_task = KiteControl(the_task, wind=wind, reward=reward or the_task.fitness_kinds[0], duration=duration,
                               seed=seed)
    return control.Environment(KitePhysics.from_kite(kite), control_task, time_limit=control_task.duration,
                               legacy_step=False)
