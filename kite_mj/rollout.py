"""Fly N kites for one trial each: the closed loop of the paper's Fig. 1.

Each physics step (dt = model timestep), for every kite still flying:
  1. the Table 1 readings are taken (tensions from the last constraint solve,
     angles from the current line geometry) with seeded noise;
  2. the steering policy maps time and readings (N, 5) to commands (N,) in
     [-0.5, 0.5]; the motor moves 1 - 0.99**(dt / 1 ms) of the way to the
     command (paper, section 2.2: 1 % of the difference per millisecond);
  3. the rear lines' length limits become rest + motor * d and rest - motor * d
     (left, right), d = geometry.steer_length_difference, so the command's
     extremes make a 1 m difference. A positive command shortens the right
     rear line: the kite turns to its right (-y);
  4. the aero forces for that step's wind are applied and MuJoCo steps.
A kite whose particle reaches the ground (z <= 0) has crashed and stops; one
whose MuJoCo step warns of a bad acceleration or whose state is not finite
has diverged and stops, flagged as such (never reset). Stopped kites keep
their last state and contribute zero force from then on.

Two steppers fly the same loop: `batch` (mujoco.batch.Batch on all cores,
aero written to qfrc_applied) and `callback` (one MjData per kite, aero from
the passive callback). They give the same trajectories (tests/test_rollout).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Callable, Protocol

import mujoco
import mujoco.batch
import numba
import numpy as np

from kite_mj.aero import AeroKernel, aero_forces, passive_callback
from kite_mj.controllers import network_step
from kite_mj.kite import REAR_LEFT, REAR_RIGHT, Kite
from kite_mj.sensors import NOISE_STD, line_readings
from kite_mj.tether import elastic_line_forces

COMMAND_LIMIT = 0.5  # paper, section 2.2: sigmoid output minus 0.5
MOTOR_RATE_PER_MS = 0.01  # paper: "modified by 1% of the difference ... each millisecond"


class Policy(Protocol):
    """Steering for N kites: called once per step."""

    def reset(self, n_kites: int) -> None: ...

    def __call__(self, time: float, readings: np.ndarray) -> np.ndarray:
        """readings (N, 5) SI (kite_mj.sensors); returns commands (N,) in [-0.5, 0.5]."""


class NoSteering:
    def reset(self, n_kites):
        self.n = n_kites

    def __call__(self, time, readings):
        return np.zeros(len(readings))


@dataclasses.dataclass
class SineSteering:
    """Open loop: command = amplitude * sin(2 pi t / period)."""

    amplitude: float
    period: float

    def __post_init__(self):
        if not 0 <= self.amplitude <= COMMAND_LIMIT:
            raise ValueError(f"sine amplitude must be in [0, {COMMAND_LIMIT}], got {self.amplitude}")
        if not self.period > 0:
            raise ValueError(f"sine period must be > 0 s, got {self.period}")

    def reset(self, n_kites):
        self.n = n_kites

    def __call__(self, time, readings):
        return np.full(len(readings), self.amplitude * math.sin(2 * math.pi * time / self.period))


def motor_gain(timestep: float) -> float:
    """Fraction of the remaining difference the motor moves in one step."""
    return 1.0 - (1.0 - MOTOR_RATE_PER_MS) ** (timestep / 1e-3)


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

    def apply(self, command: np.ndarray, flying: np.ndarray, tendon_range: np.ndarray) -> None:
        """command (N,) is clipped to [-0.5, 0.5] in place; stopped kites are left alone."""
        _steer(command, flying, self.gain, self.throw, self.rear_ids, self.rear_rest, self.position, tendon_range)

    @property
    def constants(self) -> tuple:
        """_steer's arguments after command and flying, but for tendon_range."""
        return (self.gain, self.throw, self.rear_ids, self.rear_rest, self.position)


@dataclasses.dataclass
class Flight:
    """What N trials flew. Per-step arrays are (T, N, ...), T steps recorded.

    Summary fields (N,) are always filled; the per-step ones only with
    record=True. Forces are those applied during the step that ends at
    `time`; positions and velocities are the state at `time`.
    """

    timestep: float
    n_steps: int  # steps each trial was asked to fly
    steps_flown: np.ndarray  # (N,) int
    crashed: np.ndarray  # (N,) bool: a particle reached the ground
    diverged: np.ndarray  # (N,) bool: MuJoCo warned or the state went non-finite
    mean_force: np.ndarray  # (N,) N: |total aero force| summed over steps / n_steps
    mean_line_force: np.ndarray  # (N,) N: aero force along the lines, likewise
    record: dict[str, np.ndarray] | None = None
    task_summary: dict[str, np.ndarray] | None = None  # (N,) arrays a task's run adds (e.g. energy)

    @property
    def crash_time(self) -> np.ndarray:
        """(N,) s: time of the crash or divergence, NaN if the trial flew to the end."""
        t = self.steps_flown * self.timestep
        return np.where(self.crashed | self.diverged, t, np.nan)

    def fitness(self, kind: str) -> np.ndarray:
        """(N,) the paper's fitness: mean 'line' or 'total' force over the
        whole trial (zero after a crash); zero for a diverged trial."""
        if kind not in ("line", "total"):
            raise ValueError(f"fitness must be 'line' or 'total', got {kind!r}")
        value = self.mean_line_force if kind == "line" else self.mean_force
        return np.where(self.diverged, 0.0, value)


class _BatchStepper:
    def __init__(self, kite: Kite, n: int, nthread: int):
        self.batch = mujoco.batch.Batch(kite.model, n, nthread=nthread)
        self.kernel = AeroKernel(kite, n)
        b = self.batch
        self.qpos, self.qvel = b.bind("qpos"), b.bind("qvel")
        self.applied = b.bind("qfrc_applied")
        self.sensordata = b.bind("sensordata")
        self.tendon_range = b.expand("tendon_range")

    def start(self, qpos0: np.ndarray):
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[:] = qpos0
        self.qvel[:] = 0.0
        self.batch.forward()

    def step(self, wind: np.ndarray, active: np.ndarray | None):
        self.kernel(self.qpos, self.qvel, wind, force=self.applied)
        self.batch.step(ids=active)

    def advance(self, active: np.ndarray | None):
        """Step with the aero forces already in qfrc_applied (the compiled closed loop wrote them)."""
        self.batch.step(ids=active)

    def bad_acceleration(self) -> np.ndarray:
        return self.batch.warning[:, mujoco.mjtWarning.mjWARN_BADQACC, 0] > 0


class _CallbackStepper:
    def __init__(self, kite: Kite, n: int):
        self.kite = kite
        self.models = [copy.copy(kite.model) for _ in range(n)]
        self.datas = [mujoco.MjData(m) for m in self.models]
        nq, ns = kite.model.nq, kite.model.nsensor
        self.qpos, self.qvel = np.zeros((n, nq)), np.zeros((n, nq))
        self.sensordata = np.zeros((n, ns))
        self.tendon_range = np.stack([m.tendon_range for m in self.models])
        self.kernel = AeroKernel(kite, n)  # holds each kite's latest alpha and slice forces

    def _sync(self, i):
        d = self.datas[i]
        self.qpos[i], self.qvel[i], self.sensordata[i] = d.qpos, d.qvel, d.sensordata

    def start(self, qpos0):
        with passive_callback(self.kite):
            for i, (m, d) in enumerate(zip(self.models, self.datas)):
                mujoco.mj_resetData(m, d)
                d.qpos[:] = qpos0[i]
                mujoco.mj_forward(m, d)
                self._sync(i)

    def step(self, wind, active):
        with passive_callback(self.kite) as aero:
            for i in range(len(self.datas)) if active is None else active:
                m, d = self.models[i], self.datas[i]
                m.tendon_range[:] = self.tendon_range[i]
                d.userdata[:3] = wind[i]
                mujoco.mj_step(m, d)
                self.kernel.alpha[i] = aero.alpha[0]
                self.kernel.slice_force[i] = aero.slice_force[0]
                self._sync(i)

    def bad_acceleration(self):
        return np.array([d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 for d in self.datas])


def start_positions(kite: Kite, azimuth: float = 0.0, elevation: float = math.pi / 2) -> np.ndarray:
    """(nq,) qpos with the zenith kite swung to (azimuth, elevation), rad.

    The kite is turned about the origin (the middle of the bar) so that its
    lines point at the given angles, then moved in along them until no line
    is longer than its rest length. elevation = pi/2 is the zenith start.
    """
    if not 0 < elevation <= math.pi / 2 or not -math.pi / 2 <= azimuth <= math.pi / 2:
        raise ValueError("start elevation must be in (0, 90] deg and azimuth in [-90, 90] deg")
    tilt = math.pi / 2 - elevation  # rotation about y bringing +z towards +x
    ry = np.array([[math.cos(tilt), 0, math.sin(tilt)], [0, 1, 0], [-math.sin(tilt), 0, math.cos(tilt)]])
    rz = np.array([[math.cos(azimuth), -math.sin(azimuth), 0], [math.sin(azimuth), math.cos(azimuth), 0], [0, 0, 1]])
    ref = kite.reference_positions
    pos = ref @ (rz @ ry).T
    radial = pos.mean(axis=0) / np.linalg.norm(pos.mean(axis=0))
    lengths = np.linalg.norm(pos[kite.line_tether_particles] - kite.line_anchor_positions, axis=1)
    pos -= radial * max(0.0, float(np.max(lengths - kite.line_rest_lengths)) + 1e-6)
    return (pos - ref).ravel()


def parse_start(text: str) -> tuple[float, float] | str:
    """'zenith', 'random', or (azimuth, elevation) in degrees from 'AZ,EL'."""
    if text in ("zenith", "random"):
        return text
    try:
        az, el = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"start must be zenith, random or AZIMUTH,ELEVATION in degrees, got {text!r}") from None
    if not (-90 <= az <= 90 and 0 < el <= 90):
        raise ValueError(f"start azimuth must be in [-90, 90] and elevation in (0, 90] degrees, got {text!r}")
    return az, el


def fly(
    kite: Kite,
    policy: Policy,
    winds: np.ndarray,
    noise_seeds,
    qpos0: np.ndarray | None = None,
    record: bool = False,
    stepper: str = "batch",
    nthread: int = 0,
    progress: Callable[[int, int], None] | None = None,
    task=None,
) -> Flight:
    """Fly N kites, one trial each, for winds.shape[1] steps.

    winds: (N, T, 3) m/s world-frame wind per kite and step (kite_mj.wind).
    noise_seeds: (N,) ints seeding each kite's sensor noise.
    qpos0: (nq,) or (N, nq) start; default zenith.
    stepper: 'batch' or 'callback'; nthread: batch threads, 0 for all cores.
    progress: called as progress(steps_done, T) every 250 steps.
    task: None flies the paper's figure-eight task (steering only); else an
    object whose start(kite, n, tendon_range) returns the flight's task run
    (kite_mj.tasks): the policy's inputs, the actuators, extra forces.
    """
    winds = np.asarray(winds, dtype=float)
    if winds.ndim != 3 or winds.shape[2] != 3 or winds.shape[1] < 1:
        raise ValueError(f"winds must be (N, T >= 1, 3), got shape {winds.shape}")
    n, n_steps = winds.shape[0], winds.shape[1]
    noise_seeds = np.asarray(noise_seeds)
    if noise_seeds.shape != (n,):
        raise ValueError(f"noise_seeds must be ({n},), got shape {noise_seeds.shape}")
    if stepper not in ("batch", "callback"):
        raise ValueError(f"stepper must be 'batch' or 'callback', got {stepper!r}")
    elastic = kite.geometry.elastic_lines
    if stepper == "callback" and (task is not None or elastic):
        raise ValueError("the callback stepper flies the figure-eight task on inextensible lines only; use batch")
    model = kite.model
    qpos0 = np.broadcast_to(kite.zenith_key if qpos0 is None else np.asarray(qpos0, float), (n, model.nq))
    sim = _BatchStepper(kite, n, nthread) if stepper == "batch" else _CallbackStepper(kite, n)
    sim.start(qpos0)
    dt = kite.timestep
    motor = Motor(kite, n)
    winds = np.ascontiguousarray(winds.transpose(1, 0, 2))  # (T, N, 3): one contiguous row per step
    noise = np.stack([np.random.default_rng(int(s)).standard_normal((n_steps, 5)) for s in noise_seeds], axis=1)
    # Line tensions: MuJoCo's limit forces (sensordata), or the elastic lines' own.
    if elastic:
        tensions = np.zeros((n, 4))
        line_force = np.zeros((n, model.nv))
        tension_source, tension_adr = tensions, np.arange(4)
        line_constants = (kite.reference_positions, kite.line_tether_particles, kite.line_anchor_positions,
                          kite.line_tendon_ids)
        line_coefficients = (float(kite.geometry.line_stiffness), float(kite.geometry.line_damping))
    else:
        tension_source, tension_adr = sim.sensordata, kite.tension_sensor_adr
    sensor_constants = (kite.reference_positions, kite.line_tether_particles, kite.line_anchor_positions,
                        tension_adr)
    account_constants = (kite.reference_positions, kite.line_tether_particles,
                         kite.line_anchor_positions.mean(axis=0))
    readings = np.zeros((n, 5))
    flying = np.ones(n, bool)
    crashed = np.zeros(n, bool)
    diverged = np.zeros(n, bool)
    steps_flown = np.zeros(n, np.int64)
    sums = np.zeros((n, 2))  # |aero force| and its along-line component, summed over steps
    step_force = np.zeros((n, 4))  # this step's total aero force (3) and along-line component
    active = None  # all kites
    rec = _Recorder(kite, n, n_steps) if record else None
    policy.reset(n)
    run = None if task is None else task.start(kite, n, sim.tendon_range)
    if rec is not None and run is not None:
        rec.data.update(run.record_arrays(n_steps))
    # Networks on the batch: readings, networks, motor and aero in one compiled call a step
    # (the same arithmetic as the Python path below; tests/test_rollout.py holds them equal).
    compiled = stepper == "batch" and hasattr(policy, "compiled_step") and run is None and not elastic
    # A task with a compiled loop of its own (kite_mj.pumping) gets the same treatment.
    compiled_task = (stepper == "batch" and hasattr(policy, "compiled_step") and run is not None
                     and hasattr(run, "bind"))
    if compiled_task:
        run.bind(policy.compiled_step(), policy.outputs, sim,
                 (line_constants, line_coefficients, line_force, tensions) if elastic else None)
        command = run.outputs
    if compiled:
        network = policy.compiled_step()
        command = network[-1]
        aero = (*sim.kernel.constants, sim.applied, sim.kernel.alpha, sim.kernel.slice_force)
    for step in range(n_steps):
        time = step * dt
        if compiled:
            _closed_loop_step(sim.qpos, sim.qvel, sim.sensordata, *sensor_constants, noise[step], NOISE_STD,
                              readings, *network, flying, *motor.constants, sim.tendon_range, winds[step], *aero)
            sim.advance(active)
        elif compiled_task:
            run.closed_loop_step(noise[step], winds[step], readings, flying)
            sim.advance(active)
        elif run is None and not elastic:
            line_readings(sim.qpos, sim.sensordata, *sensor_constants, noise[step], NOISE_STD, readings)
            command = np.asarray(policy(time, readings), dtype=float)
            if command.shape != (n,) or not np.all(np.isfinite(command)):
                raise ValueError(f"the steering policy must return ({n},) finite commands, got {command!r}")
            motor.apply(command, flying, sim.tendon_range)
            sim.step(winds[step], active)
        else:  # a task's actuators, or elastic lines: the same loop with their hooks
            if elastic:
                elastic_line_forces(sim.qpos, sim.qvel, *line_constants, sim.tendon_range, *line_coefficients,
                                    line_force, tensions)
            line_readings(sim.qpos, tension_source, *sensor_constants, noise[step], NOISE_STD, readings)
            inputs = readings if run is None else run.inputs(readings)
            command = np.asarray(policy(time, inputs), dtype=float)
            shape = (n,) if run is None else run.command_shape
            if command.shape != shape or not np.all(np.isfinite(command)):
                raise ValueError(f"the policy must return {shape} finite commands, got {command!r}")
            if run is None:
                motor.apply(command, flying, sim.tendon_range)
                wind = winds[step]
            else:
                line_tensions = tension_source[:, tension_adr]
                run.actuate(command, flying, winds[step], line_tensions, sim.tendon_range)
                wind = run.wind(sim.qpos, winds[step])
            sim.kernel(sim.qpos, sim.qvel, wind, force=sim.applied)
            if elastic:
                sim.applied += line_force
            if run is not None:
                run.add_forces(sim.qpos, sim.qvel, wind, sim.applied)
            sim.advance(active)
        bad = sim.bad_acceleration()
        if rec is not None:
            rec.write(step, time + dt, sim, winds[step], command, motor.position, readings, flying,
                      tension_source[:, tension_adr])
            if run is not None:
                run.write_record(rec.data, step)
        if _account(sim.qpos, sim.qvel, sim.kernel.slice_force, bad, *account_constants, flying, crashed,
                    diverged, steps_flown, sums, step_force):
            if not flying.any():
                if rec is not None:
                    rec.forces(step, step_force)
                break
            active = np.flatnonzero(flying)
        if rec is not None:
            rec.forces(step, step_force)
        if progress is not None and (step + 1) % 250 == 0:
            progress(step + 1, n_steps)
    if progress is not None:
        progress(n_steps, n_steps)
    flight = Flight(dt, n_steps, steps_flown, crashed, diverged, sums[:, 0] / n_steps, sums[:, 1] / n_steps)
    if run is not None:
        flight.task_summary = run.summary()
    if rec is not None:
        flight.record = rec.finish(int(steps_flown.max()), crashed, diverged, flight.crash_time)
        flight.record["steps_asked"] = np.array(n_steps)
    return flight


@numba.njit(cache=True, nogil=True)
def _closed_loop_step(qpos, qvel, sensordata, reference, tether, anchors, tension_adr, noise, noise_std, readings,
                      scale, x, ctrnn, w_in, w, theta, tau, dt, state, scratch, command,
                      flying, gain, throw, rear_ids, rear_rest, motor, tendon_range,
                      wind, aero_reference, leading, trailing, members, shares, areas, air_density, polar,
                      alpha_step, force, alpha_out, slice_force):
    """One step's work before MuJoCo's, for networks steering N kites: the
    readings, the networks, the motor and rear lines, the aero forces."""
    line_readings(qpos, sensordata, reference, tether, anchors, tension_adr, noise, noise_std, readings)
    network_step(readings, scale, x, ctrnn, w_in, w, theta, tau, dt, state, scratch, command)
    _steer(command, flying, gain, throw, rear_ids, rear_rest, motor, tendon_range)
    aero_forces(qpos, qvel, wind, aero_reference, leading, trailing, members, shares, areas, air_density, polar,
                alpha_step, force, alpha_out, slice_force)


@numba.njit(cache=True, nogil=True)
def _steer(command, flying, gain, throw, rear_ids, rear_rest, motor, tendon_range):
    """Motor lag and rear-line limits (left longer for a positive motor)."""
    for i in range(command.shape[0]):
        if not flying[i]:
            continue
        u = min(max(command[i], -COMMAND_LIMIT), COMMAND_LIMIT)
        command[i] = u
        motor[i] += gain * (u - motor[i])
        tendon_range[i, rear_ids[0], 1] = rear_rest[0] + throw * motor[i]
        tendon_range[i, rear_ids[1], 1] = rear_rest[1] - throw * motor[i]


@numba.njit(cache=True, nogil=True)
def _account(qpos, qvel, slice_force, bad, reference, tether, mid_anchor, flying, crashed, diverged,
             steps_flown, sums, step_force):
    """Book one step for every kite that flew it; True if a kite stopped."""
    stopped = False
    n_particles = reference.shape[0]
    f = np.zeros(3)  # scratch: this kite's total aero force and line direction
    d = np.zeros(3)
    for i in range(qpos.shape[0]):
        for k in range(4):
            step_force[i, k] = 0.0
        if not flying[i]:
            continue
        steps_flown[i] += 1
        finite = True
        lowest = np.inf
        for p in range(n_particles):
            for k in range(3):
                if not (math.isfinite(qpos[i, 3 * p + k]) and math.isfinite(qvel[i, 3 * p + k])):
                    finite = False
            lowest = min(lowest, reference[p, 2] + qpos[i, 3 * p + 2])
        if bad[i] or not finite:
            diverged[i] = True
            flying[i] = False
            stopped = True
            continue
        f[:] = 0.0
        for s in range(slice_force.shape[1]):
            for k in range(3):
                f[k] += slice_force[i, s, k]
        d[:] = 0.0
        for j in range(tether.shape[0]):
            p = tether[j]
            for k in range(3):
                d[k] += (reference[p, k] + qpos[i, 3 * p + k]) / tether.shape[0]
        for k in range(3):
            d[k] -= mid_anchor[k]
        d_norm = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        along = (f[0] * d[0] + f[1] * d[1] + f[2] * d[2]) / d_norm
        step_force[i, 0], step_force[i, 1], step_force[i, 2], step_force[i, 3] = f[0], f[1], f[2], along
        sums[i, 0] += math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        sums[i, 1] += along
        if lowest <= 0.0:
            crashed[i] = True
            flying[i] = False
            stopped = True
    return stopped


class _Recorder:
    """Per-step arrays of a flight (the NPZ keys documented in README.md)."""

    def __init__(self, kite: Kite, n: int, n_steps: int):
        g = kite.geometry
        p, s = g.n_particles, g.n_slices
        self.kite = kite
        self.n = n
        self.data = {
            "time": np.zeros(n_steps),
            "positions": np.zeros((n_steps, n, p, 3)),
            "velocities": np.zeros((n_steps, n, p, 3)),
            "alpha": np.zeros((n_steps, n, s)),
            "slice_force": np.zeros((n_steps, n, s, 3)),
            "aero_force": np.zeros((n_steps, n, 3)),
            "line_force": np.zeros((n_steps, n)),
            "tensions": np.zeros((n_steps, n, 4)),
            "wind": np.zeros((n_steps, n, 3)),
            "command": np.zeros((n_steps, n)),
            "motor": np.zeros((n_steps, n)),
            "readings": np.zeros((n_steps, n, 5)),
            "flying": np.zeros((n_steps, n), bool),
        }

    def write(self, step, time, sim, wind, command, motor, readings, flying, tensions):
        d, k = self.data, self.kite
        d["time"][step] = time
        d["positions"][step] = k.reference_positions + sim.qpos.reshape(self.n, -1, 3)
        d["velocities"][step] = sim.qvel.reshape(self.n, -1, 3)
        d["alpha"][step] = sim.kernel.alpha
        d["slice_force"][step] = sim.kernel.slice_force
        d["tensions"][step] = tensions
        d["wind"][step] = wind
        d["command"][step] = command if command.ndim == 1 else command[:, 0]
        d["motor"][step] = motor
        d["readings"][step] = readings
        d["flying"][step] = flying

    def forces(self, step, step_force):
        self.data["aero_force"][step] = step_force[:, :3]
        self.data["line_force"][step] = step_force[:, 3]

    def finish(self, steps, crashed, diverged, crash_time):
        out = {key: value[:steps] for key, value in self.data.items()}
        out.update(crashed=crashed, diverged=diverged, crash_time=crash_time,
                   timestep=np.array(self.kite.timestep), model_hash=np.array(self.kite.model_hash))
        return out
