"""KiteSim: the one place a kite-step happens, for N kites in one mujoco.batch.Batch.

Every door steps through it: kite_mj.rollout.fly (evolution, assessment,
kite-mj fly and view), the Gymnasium envs (kite_mj.gym), and the dm_control
env (kite_mj.env), which runs the same per-step functions on its own MjData
through a `SimState` of one kite. The task (kite_mj.tasks) is the only thing
that varies: its run reads the inputs, drives the actuators and adds forces.

One step, for every kite still flying (world frame, SI units):
  sense()    line tensions (MuJoCo's limit forces of the last solve, or the
             elastic lines' own spring-damper forces, kite_mj.tether) and the
             noisy Table 1 readings (kite_mj.sensors);
  the task's run: inputs(readings) -> the policy -> actuate(command, wind)
             (motor, ground station: rest lengths into tendon_range), wind();
  push(wind) the aero forces (kite_mj.aero) plus the elastic lines' forces
             into qfrc_applied; the run adds its own (tether drag);
  advance()  MuJoCo's step; after_step(): implicit lines read the tension
             that acted (finish_lines) and the run books the step with it
             (the ground station's work); with KiteSim(ledger=True) the energy
             ledger (kite_mj.energy) books it too; then the books: a particle
             at z <= 0 has crashed, a bad-acceleration warning or a non-finite
             state has diverged (flagged, never reset); stopped kites keep
             their last state.
A task with networks does sense .. push in one compiled call a step
(Task.compile), on the same kernels; tests/test_digests.py holds every path
to its digest.

Kernels take their arrays in named groups (plain tuples: numba dispatches a
tuple of arrays as fast as loose arrays, a NamedTuple at twice the cost):
  state  (qpos, qvel, applied, sensordata, tendon_range, tensions, line_force)
  lines  LineConstants: the four lines' geometry and elasticity
  aero   AeroKernel.constants plus its outputs (alpha, slice_force)
"""

from __future__ import annotations

import copy
import math
from typing import NamedTuple

import mujoco
import mujoco.batch
import numba
import numpy as np

from kite_mj.aero import AeroKernel, aero_forces, passive_callback
from kite_mj.kite import Kite
from kite_mj.sensors import NOISE_STD, line_readings
from kite_mj.tether import EXPLICIT, IMPLICIT, LINE_MODELS, implicit_line_terms, line_forces

COMMAND_LIMIT = 0.5  # paper, section 2.2: sigmoid output minus 0.5
MOTOR_RATE_PER_MS = 0.01  # paper: "modified by 1% of the difference ... each millisecond"


def motor_gain(timestep: float) -> float:
    """Fraction of the remaining difference a motor moves in one step."""
    return 1.0 - (1.0 - MOTOR_RATE_PER_MS) ** (timestep / 1e-3)


def steps(seconds: float, timestep: float) -> int:
    """The number of steps of `seconds` of flight (the one place seconds become steps)."""
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"a flight's duration must be a finite number of seconds > 0, got {seconds}")
    return int(round(seconds / timestep))


def sensor_noise(seed: int, n_steps: int) -> np.ndarray:
    """(n_steps, 5) standard normal draws of one kite's sensor noise, from its seed."""
    return np.random.default_rng(int(seed)).standard_normal((n_steps, 5))


class LineConstants(NamedTuple):
    """The four lines of a kite, as the kernels read them."""

    reference: np.ndarray  # (P, 3) m: particle positions at qpos = 0
    tether: np.ndarray  # (4,) int: each line's particle (kite_mj.kite.LINES order)
    anchors: np.ndarray  # (4, 3) m: ground anchors
    tendon_ids: np.ndarray  # (4,) int: the lines' tendons, whose tendon_range[:, 1] is the rest length
    tension_adr: np.ndarray  # (4,) int: MuJoCo's tension sensors (inextensible lines; unused for elastic ones)
    columns: np.ndarray  # (4,) int 0..3: the readings read the tensions array through these
    elastic: bool  # spring-damper lines (kite_mj.tether) instead of MuJoCo's one-way limits
    stiffness: float  # EA, N (elastic only)
    damping: float  # N s (elastic only)
    # The line model (kite_mj.tether; geometry.line_model) and its per-kite arrays, updated in place:
    model: int  # EXPLICIT, PREDICTED or IMPLICIT
    dt: float  # s, the model's timestep
    last_rest: np.ndarray  # (N, 4) m: the rest lengths the lines last sensed
    damper: np.ndarray  # (N, 4) N: each tension's damper part (the energy ledger's line_damping)
    slope: np.ndarray  # (N, 4) N s/m: implicit only, the tendon dampers MuJoCo integrates (b)
    explicit: np.ndarray  # (N, 4) N: implicit only, the tension's part applied in qfrc_applied (T0)
    direction: np.ndarray  # (N, 4, 3): implicit only, each line's unit vector at the step's start
    damper_rate: np.ndarray  # (N, 4) N s/m: implicit only, the physical damper's coefficient this step
    tendon_damping: np.ndarray  # (N, ntendon): implicit only, MuJoCo's tendon dampers of each kite

    @classmethod
    def of(cls, kite: Kite, n: int = 1, tendon_damping: np.ndarray | None = None) -> "LineConstants":
        g = kite.geometry
        elastic = bool(g.elastic_lines)
        model = LINE_MODELS.index(g.line_model) if elastic else EXPLICIT
        if model == IMPLICIT and tendon_damping is None:
            raise ValueError("implicit lines need each kite's MuJoCo tendon dampers: fly them in a KiteSim")
        if tendon_damping is None:
            tendon_damping = np.zeros((n, kite.model.ntendon))
        return cls(kite.reference_positions, kite.line_tether_particles, kite.line_anchor_positions,
                   kite.line_tendon_ids, np.arange(4) if elastic else kite.tension_sensor_adr, np.arange(4), elastic,
                   float(g.line_stiffness or 0.0), float(g.line_damping), model, kite.timestep,
                   np.tile(kite.line_rest_lengths, (n, 1)), np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 4)),
                   np.zeros((n, 4, 3)), np.zeros((n, 4)), tendon_damping)


@numba.njit(cache=True, nogil=True)
def update_lines(state, lines):
    """The lines' tensions (N, 4) N for the current state; elastic lines also their forces (N, nv).

    Implicit lines: their tension depends on the step's end velocity, so the
    tensions stay those of the last step (finish_lines), as MuJoCo's limit
    sensors give the last solve's; their forces are made in push, once the
    actuators have set the step's rest lengths."""
    qpos, qvel, applied, sensordata, tendon_range, tensions, line_force = state
    (reference, tether, anchors, tendon_ids, tension_adr, columns, elastic, stiffness, damping, model, dt, last_rest,
     damper) = lines[:13]
    if elastic and model == IMPLICIT:
        for i in range(qpos.shape[0]):
            for j in range(4):
                last_rest[i, j] = tendon_range[i, tendon_ids[j], 1]
    elif elastic:
        line_forces(model, qpos, qvel, reference, tether, anchors, tendon_ids, tendon_range, last_rest, stiffness,
                    damping, dt, line_force, tensions, damper)
    else:
        for i in range(qpos.shape[0]):
            for j in range(4):
                tensions[i, j] = sensordata[i, tension_adr[j]]


@numba.njit(cache=True, nogil=True)
def sense(state, lines, noise, readings):
    """update_lines, then the noisy readings (N, 5) from the tensions and the line geometry."""
    update_lines(state, lines)
    qpos, tensions = state[0], state[5]
    reference, tether, anchors, columns = lines[0], lines[1], lines[2], lines[5]
    line_readings(qpos, tensions, reference, tether, anchors, columns, noise, NOISE_STD, readings)


@numba.njit(cache=True, nogil=True)
def push(state, lines, aero, wind):
    """qfrc_applied := the aero forces for `wind` (N, 3) m/s, plus the elastic lines' forces."""
    qpos, qvel, applied, sensordata, tendon_range, tensions, line_force = state
    reference, leading, trailing, members, shares, areas, air_density, polar, alpha_step, alpha, slice_force = aero
    aero_forces(qpos, qvel, wind, reference, leading, trailing, members, shares, areas, air_density, polar,
                alpha_step, applied, alpha, slice_force)
    if lines[6] and lines[9] == IMPLICIT:
        _implicit_push(state, lines)
    if lines[6]:
        for i in range(applied.shape[0]):
            for j in range(applied.shape[1]):
                applied[i, j] += line_force[i, j]


@numba.njit(cache=True, nogil=True)
def _implicit_push(state, lines):
    """The implicit lines' part of the step (kite_mj.tether.implicit_line_terms): their explicit
    forces into line_force, their tendon dampers into each kite's tendon_damping."""
    qpos, qvel, applied, sensordata, tendon_range, tensions, line_force = state
    (reference, tether, anchors, tendon_ids, tension_adr, columns, elastic, stiffness, damping, model, dt, last_rest,
     damper, slope, explicit, direction, damper_rate, tendon_damping) = lines
    implicit_line_terms(qpos, qvel, reference, tether, anchors, tendon_ids, tendon_range, last_rest, stiffness,
                        damping, dt, line_force, slope, explicit, direction, damper_rate)
    for i in range(qpos.shape[0]):
        for j in range(4):
            tendon_damping[i, tendon_ids[j]] = slope[i, j]


@numba.njit(cache=True, nogil=True)
def finish_lines(state, lines, flying):
    """After MuJoCo's step: the implicit lines' tensions that acted, T = T0 + b u . v1 (N, 4), their
    damper parts, and their whole force in line_force (the energy ledger's); nothing for other lines."""
    qpos, qvel, applied, sensordata, tendon_range, tensions, line_force = state
    (reference, tether, anchors, tendon_ids, tension_adr, columns, elastic, stiffness, damping, model, dt, last_rest,
     damper, slope, explicit, direction, damper_rate, tendon_damping) = lines
    if not (elastic and model == IMPLICIT):
        return
    for i in range(qpos.shape[0]):
        if not flying[i]:
            continue
        for k in range(line_force.shape[1]):
            line_force[i, k] = 0.0
        for j in range(4):
            p = tether[j]
            ux, uy, uz = direction[i, j, 0], direction[i, j, 1], direction[i, j, 2]
            rate = ux * qvel[i, 3 * p] + uy * qvel[i, 3 * p + 1] + uz * qvel[i, 3 * p + 2]
            t = explicit[i, j] + slope[i, j] * rate
            rest_rate = (tendon_range[i, tendon_ids[j], 1] - last_rest[i, j]) / dt
            tensions[i, j] = t
            damper[i, j] = damper_rate[i, j] * (rate - rest_rate)
            line_force[i, 3 * p] -= t * ux
            line_force[i, 3 * p + 1] -= t * uy
            line_force[i, 3 * p + 2] -= t * uz


class SimState:
    """The arrays N kites' kernels read and write, and the kite's constants.

    Per kite i (world frame, SI): qpos, qvel (N, 3P) particle displacements
    and velocities; applied (N, 3P) N, MuJoCo's qfrc_applied; sensordata;
    tendon_range (N, ntendon, 2), each kite's own line limits; tensions
    (N, 4) N; line_force (N, 3P) N (elastic lines); readings (N, 5);
    flying (N,) bool. KiteSim binds them to a Batch; kite_mj.env to one MjData.
    """

    def __init__(self, kite: Kite, qpos, qvel, applied, sensordata, tendon_range, tendon_damping=None):
        n = qpos.shape[0]
        self.kite, self.n = kite, n
        self.qpos, self.qvel, self.applied, self.sensordata, self.tendon_range = (
            qpos, qvel, applied, sensordata, tendon_range)
        self.tensions = np.zeros((n, 4))
        self.line_force = np.zeros((n, kite.model.nv))
        self.readings = np.zeros((n, 5))
        self.flying = np.ones(n, bool)
        self.aero_kernel = AeroKernel(kite, n)  # holds each kite's latest alpha (N, S) and slice forces (N, S, 3)
        self.lines = tuple(LineConstants.of(kite, n, tendon_damping))
        self.elastic = kite.geometry.elastic_lines
        self.implicit = self.elastic and self.lines[9] == IMPLICIT
        self.after_step_hook = None  # set by a task's run that books the step after it (kite_mj.tasks)
        self.state = (qpos, qvel, applied, sensordata, tendon_range, self.tensions, self.line_force)
        self.aero = (*self.aero_kernel.constants, self.aero_kernel.alpha, self.aero_kernel.slice_force)

    @classmethod
    def of_data(cls, kite: Kite, model, data) -> "SimState":
        """One kite's state over an MjData (and the model whose tendon_range, and for implicit lines
        tendon_damping, it steps with); call after_step() after each of its steps."""
        return cls(kite, data.qpos[None], data.qvel[None], data.qfrc_applied[None], data.sensordata[None],
                   model.tendon_range[None], model.tendon_damping[None])

    def update_lines(self) -> None:
        update_lines(self.state, self.lines)

    def sense(self, noise: np.ndarray) -> np.ndarray:
        """noise (N, 5) standard normal; returns the readings (N, 5), SI (kite_mj.sensors)."""
        sense(self.state, self.lines, noise, self.readings)
        return self.readings

    def push(self, wind: np.ndarray) -> None:
        push(self.state, self.lines, self.aero, wind)

    def push_lines(self) -> None:
        """qfrc_applied := the elastic lines' forces alone (the aero comes from MuJoCo's passive callback)."""
        if self.elastic and self.lines[9] == IMPLICIT:
            _implicit_push(self.state, self.lines)
        self.applied[:] = self.line_force if self.elastic else 0.0

    def after_step(self) -> None:
        """After MuJoCo's step, before the books: the tensions implicit lines acted with (nothing for
        other lines), then the task run's hook (after_step_hook: the ground station books its work)."""
        if self.implicit:  # no compiled call a step for the other lines
            finish_lines(self.state, self.lines, self.flying)
        if self.after_step_hook is not None:
            self.after_step_hook()

    def line_tensions(self) -> np.ndarray:
        """(N, 4) N after a step: MuJoCo's tension sensors of that step's solve, or the elastic lines'
        tensions that acted during it."""
        return self.tensions.copy() if self.elastic else self.sensordata[:, self.kite.tension_sensor_adr]

    @property
    def alpha(self) -> np.ndarray:
        return self.aero_kernel.alpha

    @property
    def slice_force(self) -> np.ndarray:
        return self.aero_kernel.slice_force


class _Books:
    """Crashes, divergence and the force sums of N kites (the accounting after each step)."""

    def __init__(self, kite: Kite, n: int):
        self.crashed, self.diverged = np.zeros(n, bool), np.zeros(n, bool)
        self.steps_flown = np.zeros(n, np.int64)
        self.sums = np.zeros((n, 2))  # |aero force| and its along-line component, summed over steps
        self.step_force = np.zeros((n, 4))  # the last step's total aero force (3) and along-line component
        self.constants = (kite.reference_positions, kite.line_tether_particles,
                          kite.line_anchor_positions.mean(axis=0))


class KiteSim(SimState):
    """N kites in one mujoco.batch.Batch on nthread threads (0: all cores).

    After each advance(): crashed, diverged (N,) bool; steps_flown (N,);
    sums (N, 2) the |aero force| and its component along the lines summed
    over the steps flown; step_force (N, 4) the last step's. A Batch takes no
    Python callbacks, so the aero forces go to qfrc_applied between steps.
    """

    def __init__(self, kite: Kite, n: int, nthread: int = 0, ledger: bool = False):
        if n < 1:
            raise ValueError(f"the number of kites must be >= 1, got {n}")
        self.batch = b = mujoco.batch.Batch(kite.model, n, nthread=nthread)
        g = kite.geometry
        implicit = g.elastic_lines and g.line_model == "implicit"
        super().__init__(kite, b.bind("qpos"), b.bind("qvel"), b.bind("qfrc_applied"), b.bind("sensordata"),
                         b.expand("tendon_range"), b.expand("tendon_damping") if implicit else None)
        # The energy ledger (kite_mj.energy), kept across the steps when asked for: its books are
        # self.ledger.books, its result self.ledger.result(seconds).
        self.ledger = None
        if ledger:
            from kite_mj.energy import Ledger

            self.ledger = Ledger(kite, n)
            self._constraint = b.bind("qfrc_constraint")
        self._bind_books(_Books(kite, n))
        self._active = None  # the ids to step, None for all: recomputed when a kite stops

    def _bind_books(self, books: "_Books") -> None:
        self._books = books
        self.crashed, self.diverged = books.crashed, books.diverged
        self.steps_flown, self.sums, self.step_force = books.steps_flown, books.sums, books.step_force

    def start(self, qpos0: np.ndarray) -> None:
        """Every kite at rest at qpos0 (N, nq), flying, books cleared."""
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[:] = qpos0
        self.qvel[:] = 0.0
        self.batch.forward()
        self.flying[:] = True
        self._active = None
        if self.ledger is not None:
            self.ledger.start(self.tendon_range)

    def reset(self, ids: np.ndarray, qpos0: np.ndarray) -> None:
        """Kites `ids` at rest at qpos0 (nq,), lines at rest length, flying, their books cleared."""
        k = self.kite
        self.batch.reset(ids=ids, stage=0)
        self.qpos[ids] = qpos0
        self.qvel[ids] = 0.0
        self.tendon_range[ids[:, None], k.line_tendon_ids[None, :], 1] = k.line_rest_lengths
        self.batch.forward(ids=ids)
        self.tensions[ids] = 0.0  # implicit lines read the last step's tensions: a new flight had none
        self.flying[ids] = True
        self.crashed[ids] = self.diverged[ids] = False
        self._active = np.flatnonzero(self.flying)

    def stepping(self, mask: np.ndarray) -> None:
        """Step only the kites of mask (N,) bool from now on (kite_mj.gym: some kites wait for a reset)."""
        self.flying[:] = mask
        self._active = None if mask.all() else np.flatnonzero(mask)

    def bad_acceleration(self) -> np.ndarray:
        return self.batch.warning[:, mujoco.mjtWarning.mjWARN_BADQACC, 0] > 0

    def advance(self) -> bool:
        """MuJoCo's step for the kites flying, then the books; True if a kite stopped."""
        ledger = self.ledger
        if ledger is not None:
            ledger.before(self.qpos, self.qvel, self.applied, self.line_force, self.flying)
        self.batch.step(ids=self._active)
        self.after_step()
        if ledger is not None:
            ledger.after(self.qpos, self.qvel, self._constraint, self.line_tensions(), self.lines[12],
                         self.line_force, self.tendon_range)
        return self.account(self.bad_acceleration())

    def account(self, bad: np.ndarray) -> bool:
        b = self._books
        stopped = _account(self.qpos, self.qvel, self.slice_force, bad, *b.constants, self.flying, b.crashed,
                           b.diverged, b.steps_flown, b.sums, b.step_force)
        if stopped:
            self._active = np.flatnonzero(self.flying)
        return stopped


class CallbackSim(KiteSim):
    """The parity oracle: N kites each on its own MjData, the aero from MuJoCo's
    passive callback (kite_mj.aero.passive_callback) inside plain mj_step.
    Flies the figure-eight task on inextensible lines; tests/test_rollout.py
    holds KiteSim to it."""

    def __init__(self, kite: Kite, n: int, nthread: int = 0):
        if kite.geometry.elastic_lines:
            raise ValueError("the callback oracle flies inextensible lines only")
        self.models = [copy.copy(kite.model) for _ in range(n)]
        self.datas = [mujoco.MjData(m) for m in self.models]
        nq, ns = kite.model.nq, kite.model.nsensor
        SimState.__init__(self, kite, np.zeros((n, nq)), np.zeros((n, nq)), np.zeros((n, nq)), np.zeros((n, ns)),
                          np.stack([m.tendon_range for m in self.models]))
        self._bind_books(_Books(kite, n))
        self._active = None
        self.ledger = None  # the energy ledger is KiteSim's
        self._wind = np.zeros((n, 3))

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
        self.flying[:] = True

    def push(self, wind):
        self._wind[:] = wind  # the callback computes the aero inside each step

    def advance(self) -> bool:
        with passive_callback(self.kite) as aero:
            for i in range(self.n) if self._active is None else self._active:
                m, d = self.models[i], self.datas[i]
                m.tendon_range[:] = self.tendon_range[i]
                d.userdata[:3] = self._wind[i]
                mujoco.mj_step(m, d)
                self.alpha[i] = aero.alpha[0]
                self.slice_force[i] = aero.slice_force[0]
                self._sync(i)
        bad = np.array([d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 for d in self.datas])
        return self.account(bad)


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
