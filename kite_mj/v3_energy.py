"""The V3's energy books, step by step: where a replayed or self-flown cycle's energy comes from and goes.

`EnergyBooks` observes kite_mj.replay.replay or kite_mj.v3_pumping.fly (their `observer`) and keeps, per
physics step (2 ms), the books of the whole model (canopy, bridle, KCU and tether chain; world frame, SI, J), as
kite_mj.energy keeps the four-line kites'. MuJoCo's Euler step on these slide joints is semi-implicit
(v1 = v0 + dt M^-1 F, q1 = q0 + dt v1), so with the step-average velocity v_avg = (v0 + v1) / 2 the kinetic
energy changes by exactly the sum of every force's dt F . v_avg. The forces: the canopy's aero, the
chain's dampers and drag with the KCU's drag (`aero_and_drag`), the chain's springs, gravity, and the
constraints (the bridle's one-way limits and the canopy's links, MuJoCo's soft constraints; split below).
The state functions are the potential energy m g z and the chain's spring energy
E_el = sum 1/2 EA/l0 (l - l0)^2 over its taut segments (l0 = L/n). Against them the forces' work leaves
numerical terms:
  - `spring_stepping`: E_el(q1, L) - E_el(q0, L) + dt F_spring . v_avg, what the explicit springs made
    (positive) or lost beyond their potential;
  - `gravity_stepping`: m g (z1 - z0) - m g dt v_avg,z = m g dt (v1z - v0z) / 2;
  - `winch_springs`: E_el(q, L_next) - E_el(q, L) between steps, what the reeling takes out of the springs
    (negative: the ground station receives it).
The constraints' work splits by the bridle lines' limit forces T (their MuJoCo sensors, at q0) into
  - `tapes`: -sum (T_before + T) / 2 dL, L a line's length limit, which depower and steering move every
    step: the KCU's tapes' work on the kite (positive when they reel in a taut line). T is the limit force
    MuJoCo solves with the step's new limit; T_before the one it solves in the same state with the last
    step's limit. On these stiff limits one step's move changes T by up to kilonewtons, so taking T alone
    would double the tapes' work on the default model (the force is linear in L over the move, so the
    trapezoid is exact to rounding: Simpson's rule differs by 3 %);
  - `bridle_limits`: the limits' own, -sum T dt u . (v_particle - v_kcu)_avg less `tapes`: what the soft
    one-way limits dissipate (negative) or make, and the energy held in their violation;
  - `links`: the rest of the constraint work, the canopy's equality links.
The tether's mass follows its length once a second (ReplayRun.carry_tether): that step's jump in kinetic
and potential energy is `tether_mass`. `residual`: stored change less every term, the check that the books
are whole (the kinetic identity). The winch's energy from the ground force, the sum of T_0 x reel speed x
dt, is printed beside them.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from kite_mj.tether_chain import chain_forces

TERMS = ("aero_and_drag", "links", "bridle_limits", "tapes", "spring_stepping", "gravity_stepping", "winch_springs",
         "tether_mass", "kinetic", "potential", "elastic", "residual")


class EnergyBooks:
    """replay()'s observer: before(i) after the step's forces are written, after(i) after MuJoCo's step.
    The reeling between two steps is booked at the second's before(), when its length is known (the V3's
    own cycles set each step's length just before it)."""

    def __init__(self, sim, run, length):
        self.sim, self.run, self.length = sim, run, length
        kite = sim.kite
        self.g = kite.geometry
        self.reference = kite.reference_positions
        self.nodes = kite.chain_nodes
        self.sums = dict.fromkeys(TERMS, 0.0)
        self.ground_winch = 0.0
        self.constraint = sim.batch.bind("qfrc_constraint")  # the step's constraint forces, at q0
        self._masses = None
        self._masses_set = None  # run.masses_set when the books took the masses last
        self.pending = None  # the springs' energy after the last step, at its rest length
        self.bridle_particles = np.array([self.g.particle_index(*rc) for rc in self.g.bridle().values()])
        self.tapes = TapeMeter(sim, run)
        self.bridle_sensors = self.tapes.sensors  # the bridle lines' limit forces, in g.bridle()'s order

    def masses(self) -> np.ndarray:
        return self.run.dof_masses()

    def elastic(self, qpos, rest) -> float:
        pos = self.reference + qpos.reshape(-1, 3)
        ends = np.vstack([np.zeros(3), pos[self.nodes[1:]]])
        seg = np.linalg.norm(np.diff(ends, axis=0), axis=1)
        l0 = rest / (len(self.nodes) - 1)
        s = np.maximum(seg - l0, 0.0)
        return float(0.5 * self.g.tether_stiffness / l0 * (s * s).sum())

    def potential(self, qpos, m) -> float:
        z = self.reference[:, 2] + qpos.reshape(-1, 3)[:, 2]
        return float(self.g.gravity * (m[2::3] * z).sum())

    def spring_force(self, qpos, qvel, rest) -> np.ndarray:
        """The chain's springs alone, (3P,): no damping, no drag."""
        out = np.zeros((1, qpos.shape[0]))
        tension = np.zeros((1, len(self.nodes) - 1))
        profile, profile_dz = self.run.chain[12], self.run.chain[11]  # unused: no air density, no drag
        chain_forces(qpos[None], qvel[None], self.reference, self.nodes, np.array([rest]), self.g.tether_stiffness,
                     0.0, np.zeros((1, 3)), profile, profile_dz, 0.0, 0.0, self.g.tether_diameter, self.g.kcu_index,
                     0.0, out, tension)
        return out[0]

    def before(self, i: int) -> None:
        sim = self.sim
        m = self.masses() if self._masses_set != self.run.masses_set else self._masses
        self._masses_set = self.run.masses_set
        if self._masses is not None and m is not self._masses:  # carry_tether set them again
            v, z = sim.qvel[0], self.reference[:, 2] + sim.qpos[0].reshape(-1, 3)[:, 2]
            dm = m - self._masses
            kinetic, potential = float(0.5 * (dm * v * v).sum()), float(self.g.gravity * (dm[2::3] * z).sum())
            self.sums["tether_mass"] += kinetic + potential
            self.sums["kinetic"] += kinetic
            self.sums["potential"] += potential
        self._masses = m
        self.q0, self.v0 = sim.qpos[0].copy(), sim.qvel[0].copy()
        self.applied = sim.applied[0].copy()
        rest = float(self.length[i])
        el = self.elastic(self.q0, rest)
        if self.pending is not None:  # the reeling since the last step: its springs' energy at the new length
            self.sums["winch_springs"] += el - self.pending
            self.sums["elastic"] += el - self.pending
            self.ground_winch += self.force0 * (rest - self.rest)
        self.rest, self.el0 = rest, el
        self.spring = self.spring_force(self.q0, self.v0, self.rest)
        self.ke0 = float(0.5 * (m * self.v0 * self.v0).sum())
        self.pe0 = self.potential(self.q0, m)
        self.force0 = self.run.ground_force
        self.tapes.before(i)
        pos = self.reference + self.q0.reshape(-1, 3)
        r = pos[self.bridle_particles] - pos[self.g.kcu_index]
        self.bridle_u = r / np.linalg.norm(r, axis=1, keepdims=True)

    def after(self, i: int) -> None:
        sim, m, b = self.sim, self._masses, self.sums
        q1, v1 = sim.qpos[0], sim.qvel[0]
        dt = self.sim.kite.timestep
        constraint = self.constraint[0]
        ke1, pe1 = float(0.5 * (m * v1 * v1).sum()), self.potential(q1, m)
        el_same = self.elastic(q1, self.rest)
        v_avg = 0.5 * (self.v0 + v1)
        work = lambda force: float(dt * (force @ v_avg))
        w_spring = work(self.spring)
        w_gravity = -dt * self.g.gravity * float((m[2::3] * v_avg[2::3]).sum())
        b["aero_and_drag"] += work(self.applied) - w_spring
        tension = sim.sensordata[0, self.bridle_sensors]  # the step's limit forces, at q0 (>= 0)
        vel = v_avg.reshape(-1, 3)
        rate = np.einsum("ij,ij->i", self.bridle_u, vel[self.bridle_particles] - vel[self.g.kcu_index])
        bridle = -dt * float(tension @ rate)  # the limits' work on the particles
        tapes = self.tapes.after(i)  # the tapes' pull: + when reeling in taut lines
        b["links"] += work(constraint) - bridle
        b["bridle_limits"] += bridle - tapes
        b["tapes"] += tapes
        b["spring_stepping"] += el_same - self.el0 + w_spring
        b["gravity_stepping"] += pe1 - self.pe0 + w_gravity
        b["kinetic"] += ke1 - self.ke0
        b["potential"] += pe1 - self.pe0
        b["elastic"] += el_same - self.el0
        self.pending = el_same

    def close(self) -> dict:
        """The terms (TERMS, J) with the residual, and `ground_winch`, the sum of T_0 x dL."""
        b = dict(self.sums)
        stored = b["kinetic"] + b["potential"] + b["elastic"]
        inflow = sum(b[k] for k in ("aero_and_drag", "links", "bridle_limits", "tapes", "spring_stepping",
                                    "gravity_stepping", "winch_springs", "tether_mass"))
        b["residual"] = stored - inflow
        b["ground_winch"] = self.ground_winch
        return b


# The window over which a motor's work is summed before its positive part is counted (s). The bridle's limit
# forces fluctuate from one 2 ms step to the next (its soft constraints' own time constant is 8 ms), which a
# count step by step takes for work: over 60 s from the committed stretch's start (the hand-written
# controller) the net tape work is 5.1 kJ, the positive work 10.4, 8.8, 8.0, 6.6, 6.4, 6.2 and 5.7 kJ counted
# over 2, 10, 20, 50, 100, 200 and 1000 ms (scripts/measure_v3_energy.py --own --seconds 60). From 50 ms on
# the count hardly depends on the window: there it counts the steering's own strokes, not the solver's chatter.
MOTOR_WINDOW = 0.1


def window_steps(window: float, timestep: float) -> int:
    """The motors' window (s) in physics steps; a ValueError unless it is a whole number of them, at least one."""
    steps = window / timestep
    if not (math.isfinite(steps) and steps >= 1 and abs(steps - round(steps)) < 1e-6):
        raise ValueError(f"the motors' window must be a whole number of physics steps ({timestep:g} s), at least "
                         f"one, got {window} s")
    return int(round(steps))


def positive_work(step_work: np.ndarray, steps: int) -> np.ndarray:
    """(2,) J: each motor's positive work from its work step by step, (n, 2) (TapeMeter.last_step's), summed
    over windows of `steps` steps (the last window as far as it goes), as TapeMeter counts it."""
    n = len(step_work)
    edges = np.arange(0, n, steps)
    return np.maximum(np.add.reduceat(step_work, edges, axis=0), 0.0).sum(axis=0) if n else np.zeros(2)


class TapeMeter:
    """The KCU's tapes' work on the kite (J), the books' `tapes` term (module docstring), split by motor:
    the depower motor moves both rear groups by the same length dd, its work -(T_rear_left + T_rear_right) dd;
    the steering motor does the rest. `net` is their sum; `motors` counts each motor's positive work only,
    summed over windows of `window` s (MOTOR_WINDOW; one physics step counts step by step, the tenth
    session's count): what the motor must deliver, one that a taut line pulls back is not credited as
    regenerating (the paper kite's rule for its actuators, docs/energy.md). An upper bound on the motors'
    mechanical work, not their electrical draw (which adds their losses).
    kite_mj.v3_pumping.fly keeps one on every flight: before(i) after the step's inputs are written,
    after(i) after MuJoCo's step (one more constraint solve a step when a limit moved)."""

    def __init__(self, sim, run, window: float = MOTOR_WINDOW):
        self.sim, self.run = sim, run
        kite = sim.kite
        model = kite.model
        self.window_steps = window_steps(window, kite.timestep)
        names = list(kite.geometry.bridle())
        self.tendons = np.array([model.tendon(n).id for n in names])
        self.sensors = np.array([model.sensor_adr[model.sensor(f"tension_{n}").id] for n in names])
        rear_left, rear_right = (np.isin(self.tendons, kite.bridle_tendon_ids[k]) for k in ("rear_left", "rear_right"))
        self.rear = rear_left | rear_right
        # one line of each rear group: depower moves both by dd, steering them apart by +-ds
        self.left_one, self.right_one = int(np.flatnonzero(rear_left)[0]), int(np.flatnonzero(rear_right)[0])
        self.last_limits = None  # the length limits of the last step (the first step's set-up is not work)
        self.limits = self.tension_before = None
        self.net = 0.0
        self._closed = np.zeros(2)  # each motor's positive work over the windows closed (depower, steering)
        self._open = np.zeros(2)  # their work in the window under way
        self._steps = 0
        # a scratch copy of the model, to solve a step's constraints again with the last step's limits
        self._model = copy.copy(model)
        self._data = mujoco.MjData(self._model)
        self._masses_set = None  # run.masses_set when the scratch model took the masses last

    def limit_forces(self, limits: np.ndarray, qpos, qvel, applied) -> np.ndarray:
        """The bridle lines' limit forces (N) MuJoCo solves in this state (the step's start, its applied
        forces) with these length limits."""
        m, d, sim = self._model, self._data, self.sim
        m.tendon_range[:] = sim.tendon_range[0]
        m.tendon_range[self.tendons, 1] = limits
        if self._masses_set != self.run.masses_set:  # the tether's length changed them
            m.body_mass[:] = self.run.body_masses()
            mujoco.mj_setConst(m, d)
            self._masses_set = self.run.masses_set
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = qpos, qvel, applied
        mujoco.mj_forward(m, d)
        return d.sensordata[self.sensors].copy()

    def before(self, i: int) -> None:
        self.limits = self.sim.tendon_range[0, self.tendons, 1].copy()
        if self.last_limits is None:
            self.last_limits = self.limits
        moved = np.any(self.limits != self.last_limits)
        sim = self.sim
        self.tension_before = self.limit_forces(self.last_limits, sim.qpos[0], sim.qvel[0], sim.applied[0]) \
            if moved else None

    def after(self, i: int) -> float:
        """The step's work (J), added to the sums."""
        tension = self.sim.sensordata[0, self.sensors]  # the step's limit forces, at its start (>= 0)
        mean = tension if self.tension_before is None else 0.5 * (self.tension_before + tension)
        move = self.limits - self.last_limits
        self.last_limits = self.limits
        work = -float(mean @ move)  # + when reeling in taut lines
        depower = -float(mean[self.rear].sum()) * 0.5 * (move[self.left_one] + move[self.right_one])
        self.net += work
        self.last_step = np.array([depower, work - depower])  # this step's work by motor (depower, steering)
        self._open += self.last_step
        self._steps += 1
        if self._steps == self.window_steps:
            self._closed += np.maximum(self._open, 0.0)
            self._open[:] = 0.0
            self._steps = 0
        return work

    @property
    def depower(self) -> float:
        """J: the depower motor's positive work (the window under way counted as it stands)."""
        return float(self._closed[0] + max(self._open[0], 0.0))

    @property
    def steering(self) -> float:
        """J: the steering motor's positive work."""
        return float(self._closed[1] + max(self._open[1], 0.0))

    @property
    def motors(self) -> float:
        """J: the two motors' positive work."""
        return self.depower + self.steering


class Recorder:
    """An `observer` for kite_mj.replay.replay or kite_mj.v3_pumping.fly that keeps the EnergyBooks it
    makes: after the flight, `recorder.books.close()`."""

    books: EnergyBooks | None = None

    def __call__(self, sim, run, length) -> EnergyBooks:
        self.books = EnergyBooks(sim, run, length)
        return self.books
