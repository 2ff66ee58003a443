"""The paper's task: steer the rear lines for force, 42 s trials from zenith.

Actuation (paper, section 2.2): the policy's command (N,) in [-0.5, 0.5]
moves the motor 1 - 0.99**(dt / 1 ms) of the way towards it each step (1 %
of the difference per millisecond); the rear lines' length limits become
rest + motor * d (left) and rest - motor * d (right), d =
geometry.steer_length_difference, so the command's extremes make a 1 m
difference. A positive command shortens the right rear line: the kite turns
to its right (-y). Inputs: the five Table 1 readings. Fitness: the mean aero
force along the lines ('line') or its magnitude ('total') over the whole
trial, zero after a crash.
"""

from __future__ import annotations

import numba
import numpy as np

from kite_mj.controllers import SENSOR_SCALE, network_step
from kite_mj.kite import REAR_LEFT, REAR_RIGHT, Kite
from kite_mj.sensors import SENSOR_NAMES
from kite_mj.sim import COMMAND_LIMIT, SimState, motor_gain, push, sense


class Figure8Task:
    """The paper's task (module docstring)."""

    name = "figure8"
    kite = "default"
    default_seconds = 42.0
    champion_traces = 10  # kite_mj.evolve: traces the final population is re-flown on
    further_stages = ()  # kite_mj.stages: one stage
    fitness_kinds = ("line", "total")
    input_names = SENSOR_NAMES
    input_scale = SENSOR_SCALE
    n_outputs = 1
    options: dict = {}

    def fit_geometry(self, geometry):
        """The kite geometry this task flies (for figure8: as given)."""
        return geometry

    def start(self, sim: SimState) -> "Figure8Run":
        return Figure8Run(sim)

    def fitness(self, flight, kind: str = "line") -> np.ndarray:
        return flight.fitness(kind)

    def champion_success(self, flight) -> None:
        """None: the champion is the final genome that crashes least (kite_mj.evolve)."""
        return None

    # The held-out verdict a grid cell reports (kite_mj.grid) and what it means.
    verdict_key = "robust_figure_eights"
    bar = "robust figure-eights"
    fitness_unit = "N"  # mean line force

    def held_out(self, kite, spec, genome, traces: int, seconds: float, qpos0=None) -> dict:
        """The held-out test battery (kite_mj.assess.battery): gusty, light, storm and fig5 traces, each from
        the zenith as the paper's tests, whatever qpos0 (a run's start) says."""
        from kite_mj.assess import battery

        return battery(kite, spec, genome, traces)

    def assessment_lines(self, kite, spec, genome, wind, traces: int, seconds: float, progress=None,
                         qpos0=None) -> list[str]:
        """kite-mj assess: the controller on `traces` fresh traces of `wind`, from qpos0 (None: the zenith)."""
        from kite_mj.assess import assess

        return assess(kite, spec, genome, wind, traces=traces, seconds=seconds, progress=progress,
                      qpos0=qpos0).lines()

    def adapt(self, policy, what: str, spec=None):
        """A steering policy flies this task as it is."""
        return policy, what

    def baseline(self, name: str, kite):
        raise ValueError(f"--steer {name} is the pumping task's hand-written baseline: use it with --task pumping "
                         "and without --controller")


class Motor:
    """The steering motors of N kites and the rear-line limits they set.

    position: (N,) in [-0.5, 0.5]; apply() moves it towards the commands and
    writes the rear lines' upper length limits into tendon_range (N, ntendon, 2).
    """

    def __init__(self, kite: Kite, n: int):
        self.gain = motor_gain(kite.timestep)
        self.rear_ids = kite.line_tendon_ids[[REAR_LEFT, REAR_RIGHT]]
        self.rear_rest = kite.line_rest_lengths[[REAR_LEFT, REAR_RIGHT]]
        self.throw = float(kite.geometry.steer_length_difference)
        self.position = np.zeros(n)
        self.constants = (self.gain, self.throw, self.rear_ids, self.rear_rest, self.position)

    def apply(self, command: np.ndarray, flying: np.ndarray, tendon_range: np.ndarray) -> None:
        """command (N,) is clipped to [-0.5, 0.5] in place; stopped kites are left alone."""
        _steer(command, flying, self.constants, tendon_range)


class Figure8Run:
    """One flight's steering motors (N kites) on a SimState: the task's per-step hooks."""

    record_arrays = staticmethod(lambda n_steps: {})

    def __init__(self, sim: SimState):
        self.sim = sim
        self.motor = Motor(sim.kite, sim.n)
        self.command_shape = (sim.n,)

    @property
    def motor_position(self) -> np.ndarray:
        return self.motor.position

    @property
    def step_reward(self) -> np.ndarray:
        """(N,) N: the aero force along the lines during the last step (the 'line' fitness per step)."""
        return self.sim.step_force[:, 3]

    def inputs(self, readings: np.ndarray) -> np.ndarray:
        return readings

    def actuate(self, command: np.ndarray, wind: np.ndarray) -> None:
        self.motor.apply(command, self.sim.flying, self.sim.tendon_range)

    def wind(self, wind: np.ndarray) -> np.ndarray:
        return wind

    def add_forces(self, wind: np.ndarray) -> None:
        pass

    def write_record(self, data: dict, step: int) -> None:
        pass

    def summary(self) -> None:
        return None

    def compile(self, policy):
        """A step function for networks (NetworkPolicy.compiled_step): sense .. push in one
        compiled call; returns step(noise, wind) -> the commands. None for other policies."""
        if not hasattr(policy, "compiled_step"):
            return None
        sim, network = self.sim, policy.compiled_step()
        groups = (sim.state, sim.lines, sim.aero, network, self.motor.constants, sim.readings, sim.flying)
        command = network[-1]

        def step(noise, wind):
            _closed_loop(*groups, noise, wind)
            return command

        return step


@numba.njit(cache=True, nogil=True)
def _closed_loop(state, lines, aero, network, motor, readings, flying, noise, wind):
    """One step's work before MuJoCo's, for networks steering N kites: the
    readings, the networks, the motor and rear lines, the aero forces."""
    sense(state, lines, noise, readings)
    scale, x, ctrnn, w_in, w, theta, tau, dt, net_state, scratch, command = network
    network_step(readings, scale, x, ctrnn, w_in, w, theta, tau, dt, net_state, scratch, command)
    _steer(command, flying, motor, state[4])
    push(state, lines, aero, wind)


@numba.njit(cache=True, nogil=True)
def _steer(command, flying, motor, tendon_range):
    """Motor lag and rear-line limits (left longer for a positive motor)."""
    gain, throw, rear_ids, rear_rest, position = motor
    for i in range(command.shape[0]):
        if not flying[i]:
            continue
        u = min(max(command[i], -COMMAND_LIMIT), COMMAND_LIMIT)
        command[i] = u
        position[i] += gain * (u - position[i])
        tendon_range[i, rear_ids[0], 1] = rear_rest[0] + throw * position[i]
        tendon_range[i, rear_ids[1], 1] = rear_rest[1] - throw * position[i]
