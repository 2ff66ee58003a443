"""Where a flight's energy goes: the kite's work on its lines, and a ledger of every term.

Two doors on the same physics:
  - from a flight record (kite-mj fly --out): `line_work` (what the kite does
    on its four lines, from the recorded positions and tensions), the winch's
    energy and the rear-line snaps: the issue-18 measurement, no simulator;
  - per step, inside the simulator: `ledger_step`, one compiled kernel over
    the arrays of N kites, accumulating the ledger's terms (TERMS).

The step (MuJoCo's default integrator, semi-implicit Euler): from state
(q0, v0) the forces F(q0, v0) give v1 = v0 + dt M^-1 F, q1 = q0 + dt v1. With
a constant diagonal mass matrix M (slide-joint particles) the kinetic energy
changes by exactly
    1/2 v1' M v1 - 1/2 v0' M v0 = dt F . (v0 + v1) / 2,
so every force's work over a step is dt F . v_avg with the step-average
velocity v_avg = (v0 + v1) / 2 (`ledger_step` checks the identity: the
'integrator' column). Terms, J, per kite, summed over the steps it flew
(world frame; 'stored' terms are changes of state functions):

  kinetic       stored: sum of 1/2 m v^2 over the particles
  potential     stored: sum of m g z
  elastic       stored: sum over elastic lines of 1/2 (EA / L) (l - L)^2, l > L
                (l = |particle - anchor|, L the rest length then in force)
  aero          input: work of every applied force but the lines' (the slice
                aero forces and the tethers' lumped drag) on the particles
  winch         output: what the winch receives, sum_j T_j dL_j with the
                front lines' dL (all four lines are on its drum)
  depower       output: (T_rl + T_rr) dD, dD the rear lines' common change
                beyond the winch's (signed: negative when the depower motor
                reels line in under tension, doing work)
  steering      output: (T_rl - T_rr) dS, dS half the rear lines' difference change
  line_damping  lost: each elastic line's damper force times its stretch
                (kite-end displacement dt u . v_avg minus dL)
  links         lost: minus the work of the link equality constraints
                (qfrc_constraint less the limit lines' part, . v_avg dt)
  limit_lines   lost: inextensible (limited-tendon) lines: the kite's work on
                the line minus what its ground end received (T dL): the soft
                limit's dissipation
  stepping      numerical, elastic lines: sum Ts_j dt u_j . (v1 - v0) / 2 with
                Ts the tension less its damper part: the energy the lines gain
                (positive) or lose because semi-implicit Euler moves their
                particles by dt v1 while the kinetic energy pays the lines'
                force over dt v_avg (measured a loss on every flight)
  sweep         numerical, elastic lines: sum Ts_j (l1_j - l0_j - dt u_j . v1),
                the line's lengthening that its force, along the step's start
                direction u, does no work for: a particle stepping sideways
                by dt v_perp lengthens its line by about (dt v_perp)^2 / (2 l)
                (a gain, a few W on the pumping champion)
  residual      unexplained: (kinetic + potential + elastic) - (aero - winch
                - depower - steering - line_damping - links - limit_lines
                + stepping + sweep); positive = energy the model created
  integrator    check: dt F_total . v_avg - d(kinetic); ~1e-12 of the terms
  depower_spent, steering_spent  the actuators' positive work (energy drawn
                from the ground station), per step, never netted against
                energy an actuator received: that is dissipated in its brake
                (neither actuator may generate)
  links_made, limit_lines_made  the positive steps of the constraint work
                (energy a constraint gave the kite in a step), for the default
                kite's question: do its limit lines make energy?
  line_work     the kite's work on its four lines, sum_j T_j dt u_j . v_avg
                (what the winch and actuators can at most receive, less what
                the lines store and dissipate)
  snaps         count (not J): steps at which a rear line went from slack
                (tension 0) to more than SNAP_FORCE
The residual is then the line model's own error (a discrete gradient's, over a
slack-to-taut step): the explicit lines' snaps show there.
Net ground energy = winch - depower_spent - steering_spent.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

TERMS = ("kinetic", "potential", "elastic", "aero", "winch", "depower", "steering", "line_damping", "links",
         "limit_lines", "residual", "integrator", "depower_spent", "steering_spent", "links_made",
         "limit_lines_made", "line_work", "snaps", "stepping", "sweep")
(KINETIC, POTENTIAL, ELASTIC, AERO, WINCH, DEPOWER, STEERING, LINE_DAMPING, LINKS, LIMIT_LINES, RESIDUAL,
 INTEGRATOR, DEPOWER_SPENT, STEERING_SPENT, LINKS_MADE, LIMIT_LINES_MADE, LINE_WORK, SNAPS, STEPPING, SWEEP) = range(len(TERMS))
# The terms whose largest |value| scales the residual (the integrator check is not energy of the flight).
BALANCE_TERMS = ("kinetic", "potential", "elastic", "aero", "winch", "depower", "steering", "line_damping",
                 "links", "limit_lines", "stepping", "sweep")
SNAP_FORCE = 100.0  # N: a snap is a line slack at one step and above this at the next (issue 18)
REAR_LINES = (2, 3)  # kite_mj.kite.LINES: rear_left, rear_right


# ----------------------------------------------------------------------------------------------------------
# From a flight record


def line_lengths(positions: np.ndarray, tether, anchors) -> np.ndarray:
    """(T, N, 4) m: |tether particle - ground anchor| of each line, from positions (T, N, P, 3)."""
    return np.linalg.norm(positions[:, :, np.asarray(tether), :] - np.asarray(anchors)[None, None], axis=-1)


def line_work(record: dict, tether, anchors) -> dict:
    """The work (J, (N,) each) the kite does on its four lines over a recorded flight:
    sum over lines and steps of T * dl, dl the change of |particle - anchor|
    between consecutive recorded states, T sampled at the start of that
    interval ('start': the tension applied during it, record index k for the
    interval k-1 -> k), at its end ('end', index k + 1) or their mean ('mid');
    'generous' is the largest of the three for each kite."""
    lengths = line_lengths(record["positions"], tether, anchors)
    tensions = record["tensions"]
    if tensions.shape != lengths.shape:
        raise ValueError(f"record tensions {tensions.shape} do not match line lengths {lengths.shape}")
    dl = np.diff(lengths, axis=0)[:-1]  # intervals k-1 -> k for k = 1 .. T-2 (an end tension exists)
    start, end = tensions[1:-1], tensions[2:]
    out = {"start": np.sum(start * dl, axis=(0, 2)), "end": np.sum(end * dl, axis=(0, 2)),
           "mid": np.sum(0.5 * (start + end) * dl, axis=(0, 2))}
    out["generous"] = np.maximum(np.maximum(out["start"], out["end"]), out["mid"])
    return out


def ground_energy(record: dict) -> dict:
    """The energy (J, (N,) each) a pumping flight's ground station received: 'winch', its recorded
    winch_power times dt, and 'net', its recorded power (the winch less the motors' positive work)."""
    if "power" not in record or "winch_power" not in record:
        raise ValueError("the record has no winch power: not a pumping flight")
    dt = float(record["timestep"])
    return {"winch": np.sum(record["winch_power"], axis=0) * dt, "net": np.sum(record["power"], axis=0) * dt}


def within_line_work(received: np.ndarray, work: np.ndarray) -> np.ndarray:
    """(N,) bool: the issue-18 bar, received <= work within 5 % + 100 J. Held to the ground station's
    net energy: its steering and depower motors also do work on the lines, which the winch then
    collects, so the winch alone may receive more than the kite gave (docs/energy.md)."""
    return np.asarray(received) <= 1.05 * np.asarray(work) + 100.0


def count_snaps(tensions: np.ndarray, lines=REAR_LINES, force: float = SNAP_FORCE) -> np.ndarray:
    """(N,) int: steps at which one of `lines` went from slack (tension 0) to more than `force` N.

    tensions: (T, N, 4) N, one row per step."""
    t = np.asarray(tensions)[:, :, list(lines)]
    return np.sum((t[:-1] <= 0.0) & (t[1:] > force), axis=(0, 2))


def slack_fraction(tensions: np.ndarray, lines=REAR_LINES) -> np.ndarray:
    """(N,) the fraction of steps with the `lines` slack (tension 0), averaged over those lines."""
    return np.mean(np.asarray(tensions)[:, :, list(lines)] <= 0.0, axis=(0, 2))


# ----------------------------------------------------------------------------------------------------------
# Per step, in the simulator


class LedgerConstants(NamedTuple):
    """What ledger_step needs of a kite, built once (`of`); passed to the kernel as tuple(...)."""

    dt: float  # s
    mass: np.ndarray  # (nv,) kg: the diagonal of M, one entry per particle dof
    gravity: float  # m/s^2, downward along -z
    reference: np.ndarray  # (P, 3) m
    tether: np.ndarray  # (4,) int particle of each line
    anchors: np.ndarray  # (4, 3) m
    elastic: bool  # elastic lines (stored energy, dampers) or MuJoCo's limit lines (constraints)
    stiffness: float  # EA, N

    @classmethod
    def of(cls, kite) -> "LedgerConstants":
        m, g = kite.model, kite.geometry
        mass = np.repeat(kite.particle_masses, 3)
        # The identity needs M constant and diagonal: slide joints, no armature (checked, not assumed).
        import mujoco

        full = np.zeros((m.nv, m.nv))
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        if not np.allclose(full, np.diag(mass), rtol=1e-12, atol=1e-12):
            raise ValueError("the energy ledger needs the particle kite's constant diagonal mass matrix")
        return cls(float(m.opt.timestep), mass, float(-m.opt.gravity[2]), kite.reference_positions,
                   kite.line_tether_particles, kite.line_anchor_positions, bool(g.elastic_lines),
                   float(g.line_stiffness or 0.0))


@numba.njit(cache=True, nogil=True)
def _elastic_energy(qpos, i, reference, tether, anchors, rest, stiffness):
    """Kite i's four lines' stored energy, J: 1/2 (EA / L) (l - L)^2 where l > L."""
    e = 0.0
    for j in range(4):
        p = tether[j]
        l2 = 0.0
        for k in range(3):
            r = reference[p, k] + qpos[i, 3 * p + k] - anchors[j, k]
            l2 += r * r
        s = math.sqrt(l2) - rest[i, j]
        if s > 0.0:
            e += 0.5 * stiffness / rest[i, j] * s * s
    return e


@numba.njit(cache=True, nogil=True)
def ledger_step(constants, before, after, forces, flew, books):
    """Add one step of N kites to their books (N, len(TERMS)), J.

    constants: tuple(LedgerConstants). before = (qpos0, qvel0, rest0), after =
    (qpos1, qvel1, rest1): the states (N, nv) around the step and the lines'
    rest lengths (N, 4) m in force at each. forces = (applied, line_force,
    constraint, tensions, damper): qfrc_applied (N, nv) N used in the step,
    the elastic lines' part of it (N, nv), qfrc_constraint (N, nv), the line
    tensions (N, 4) N that acted and their dampers' part (N, 4).
    flew (N,) bool: the kites that took this step.
    """
    dt, mass, gravity, reference, tether, anchors, elastic, stiffness = constants
    qpos0, qvel0, rest0 = before
    qpos1, qvel1, rest1 = after
    applied, line_force, constraint, tensions, damper = forces
    nv = qpos0.shape[1]
    for i in range(qpos0.shape[0]):
        if not flew[i]:
            continue
        b = books[i]
        kinetic = 0.0
        potential = 0.0
        aero = 0.0
        total = 0.0  # dt F_total . v_avg
        constraint_work = 0.0
        lines_work = 0.0  # dt F_lines . v_avg: the lines' work on the kite (elastic forces or limit forces)
        for k in range(nv):
            v = 0.5 * (qvel0[i, k] + qvel1[i, k])
            kinetic += 0.5 * mass[k] * (qvel1[i, k] * qvel1[i, k] - qvel0[i, k] * qvel0[i, k])
            f_gravity = 0.0
            if k % 3 == 2:
                potential += mass[k] * gravity * (qpos1[i, k] - qpos0[i, k])
                f_gravity = -mass[k] * gravity
            aero += dt * (applied[i, k] - line_force[i, k]) * v
            lines_work += dt * line_force[i, k] * v
            constraint_work += dt * constraint[i, k] * v
            total += dt * (applied[i, k] + constraint[i, k] + f_gravity) * v
        # Each line's kite-end displacement along it (dt u . v_avg) and the rest-length changes.
        stretch = np.zeros(4)  # each line's kite end moved along it, m: dt u . v_avg
        shift = np.zeros(4)  # dt u . (v1 - v0) / 2: the position update's extra move along the line
        sweep = np.zeros(4)  # l1 - l0 - dt u . v1: the lengthening no move along u accounts for, m
        kite_work = np.zeros(4)  # the kite's work on each line, J
        for j in range(4):
            p = tether[j]
            l2 = 0.0
            uv = 0.0
            for k in range(3):
                r = reference[p, k] + qpos0[i, 3 * p + k] - anchors[j, k]
                l2 += r * r
                uv += r * 0.5 * (qvel0[i, 3 * p + k] + qvel1[i, 3 * p + k])
            stretch[j] = dt * uv / math.sqrt(l2)
            du = 0.0
            for k in range(3):
                r = reference[p, k] + qpos0[i, 3 * p + k] - anchors[j, k]
                du += r * 0.5 * (qvel1[i, 3 * p + k] - qvel0[i, 3 * p + k])
            shift[j] = dt * du / math.sqrt(l2)
            l1 = 0.0
            for k in range(3):
                r = reference[p, k] + qpos1[i, 3 * p + k] - anchors[j, k]
                l1 += r * r
            sweep[j] = math.sqrt(l1) - math.sqrt(l2) - stretch[j] - shift[j]
            kite_work[j] = tensions[i, j] * stretch[j]
        d = np.empty(4)
        for j in range(4):
            d[j] = rest1[i, j] - rest0[i, j]
        winch_d = 0.5 * (d[0] + d[1])
        winch = tensions[i, 0] * d[0] + tensions[i, 1] * d[1] + (tensions[i, 2] + tensions[i, 3]) * winch_d
        depower = (tensions[i, 2] + tensions[i, 3]) * (0.5 * (d[2] + d[3]) - winch_d)
        steering = (tensions[i, 2] - tensions[i, 3]) * 0.5 * (d[2] - d[3])
        b[WINCH] += winch
        b[DEPOWER] += depower
        b[STEERING] += steering
        b[DEPOWER_SPENT] += max(0.0, -depower)
        b[STEERING_SPENT] += max(0.0, -steering)
        ground = 0.0
        for j in range(4):
            ground += tensions[i, j] * d[j]
        if elastic:
            damping = 0.0
            for j in range(4):
                damping += damper[i, j] * (stretch[j] - d[j])
            b[LINE_DAMPING] += damping
            for j in range(4):  # the spring's part: the damper's is booked whole in line_damping
                b[STEPPING] += (tensions[i, j] - damper[i, j]) * shift[j]
                b[SWEEP] += (tensions[i, j] - damper[i, j]) * sweep[j]
            b[ELASTIC] += (_elastic_energy(qpos1, i, reference, tether, anchors, rest1, stiffness)
                           - _elastic_energy(qpos0, i, reference, tether, anchors, rest0, stiffness))
            links = constraint_work
        else:
            # the limit lines' generalized force is -T u on the tether particle: their work is -kite_work
            limit = 0.0
            for j in range(4):
                limit -= kite_work[j]
            links = constraint_work - limit
            b[LIMIT_LINES] += -limit - ground
            b[LIMIT_LINES_MADE] += max(0.0, limit + ground)
        b[LINE_WORK] += kite_work[0] + kite_work[1] + kite_work[2] + kite_work[3]
        b[LINKS] -= links
        b[LINKS_MADE] += max(0.0, links)
        b[KINETIC] += kinetic
        b[POTENTIAL] += potential
        b[AERO] += aero
        b[INTEGRATOR] += total - kinetic


def finish(books: np.ndarray) -> np.ndarray:
    """books (N, len(TERMS)) with the residual column filled in (module docstring); returns it."""
    stored = books[:, KINETIC] + books[:, POTENTIAL] + books[:, ELASTIC]
    explained = (books[:, AERO] - books[:, WINCH] - books[:, DEPOWER] - books[:, STEERING]
                 - books[:, LINE_DAMPING] - books[:, LINKS] - books[:, LIMIT_LINES]
                 + books[:, STEPPING] + books[:, SWEEP])
    books[:, RESIDUAL] = stored - explained
    return books


def largest_term(books: np.ndarray) -> np.ndarray:
    """(N,) J: the largest |term| of the balance (BALANCE_TERMS)."""
    return np.max(np.abs(books[:, [TERMS.index(t) for t in BALANCE_TERMS]]), axis=1)


def ledger_dict(books: np.ndarray, seconds=None) -> dict:
    """The books (N, len(TERMS)) as {term: (N,) J}, with residual_fraction (residual over the largest
    term), net_energy (winch less the actuators' positive work) and, given seconds (N,) flown, net_power W."""
    out = {name: books[:, k].copy() for k, name in enumerate(TERMS)}
    out["largest_term"] = largest_term(books)
    out["residual_fraction"] = out["residual"] / np.maximum(out["largest_term"], 1e-300)
    out["net_energy"] = out["winch"] - out["depower_spent"] - out["steering_spent"]
    if seconds is not None:
        out["net_power"] = out["net_energy"] / np.asarray(seconds, float)
    return out


def ledger_lines(record: dict, i: int = 0) -> list[str]:
    """The energy ledger of kite i of a flight record (its ledger_<term> keys), as kite-mj analyze prints it;
    [] for a record made without it."""
    if "ledger_residual" not in record:
        return []
    kj = {t: float(np.asarray(record[f"ledger_{t}"])[i]) / 1e3 for t in TERMS if t != "snaps"}
    stored = kj["kinetic"] + kj["potential"] + kj["elastic"]
    lost = kj["line_damping"] + kj["links"] + kj["limit_lines"]
    fraction = float(np.asarray(record["ledger_residual_fraction"])[i])
    return [
        f"energy ledger       aero {kj['aero']:.2f} kJ in; winch {kj['winch']:.2f}, depower {kj['depower']:.2f}, "
        f"steering {kj['steering']:.2f} kJ out (docs/energy.md: the terms)",
        f"                    stored {stored:+.2f} kJ (kinetic {kj['kinetic']:+.2f}, potential {kj['potential']:+.2f}, "
        f"elastic {kj['elastic']:+.2f}); lost {lost:.2f} kJ (line dampers {kj['line_damping']:.2f}, links "
        f"{kj['links']:.2f}, limit lines {kj['limit_lines']:.2f})",
        f"                    numerical (semi-implicit Euler on the elastic lines) stepping {kj['stepping']:+.3f}, "
        f"sweep {kj['sweep']:+.3f} kJ",
        f"                    residual {kj['residual']:+.3f} kJ = {100 * fraction:+.2f} % of the largest term "
        f"(positive: energy the model made); rear-line snaps {int(np.asarray(record['ledger_snaps'])[i])}",
        f"                    net ground energy {float(np.asarray(record['ledger_net_energy'])[i]) / 1e3:.2f} kJ "
        f"(winch less the actuators' positive work {kj['depower_spent'] + kj['steering_spent']:.2f} kJ)",
    ]


class Ledger:
    """The books of N kites and the buffers ledger_step reads; kite_mj.sim.KiteSim(ledger=True) calls
    before() ahead of each MuJoCo step and after() behind it."""

    def __init__(self, kite, n: int):
        nv = kite.model.nv
        self.kite, self.n = kite, n
        self.elastic = bool(kite.geometry.elastic_lines)
        self.constants = tuple(LedgerConstants.of(kite))
        self.books = np.zeros((n, len(TERMS)))
        self.qpos0, self.qvel0 = np.zeros((n, nv)), np.zeros((n, nv))
        self.rest0, self.rest1 = np.zeros((n, 4)), np.zeros((n, 4))
        self.applied = np.zeros((n, nv))
        self.others = np.zeros((n, nv))  # qfrc_applied less the lines' part: aero, tether drag
        self.line_force = np.zeros((n, nv))
        self.damper = np.zeros((n, 4))
        self.flew = np.ones(n, bool)
        self.last_rear = np.zeros((n, 2))

    def start(self, tendon_range: np.ndarray) -> None:
        self.books[:] = 0.0
        self.last_rear[:] = 0.0
        self.rest0[:] = tendon_range[:, self.kite.line_tendon_ids, 1]

    def before(self, qpos, qvel, applied, line_force, flying) -> None:
        """The state and forces of the step about to be taken by the kites `flying` (N,) bool."""
        self.qpos0[:], self.qvel0[:] = qpos, qvel
        self.others[:] = applied
        if self.elastic:
            self.others -= line_force
        self.flew[:] = flying

    def after(self, qpos, qvel, constraint, tensions, damper, line_force, tendon_range) -> None:
        """Book the step just taken: constraint, qfrc_constraint of its solve; tensions (N, 4) N
        that acted, damper (N, 4) their dampers' part and line_force (N, nv) the elastic lines'
        whole force (for implicit lines known only now: their dampers act at the end velocity)."""
        self.rest1[:] = tendon_range[:, self.kite.line_tendon_ids, 1]
        if self.elastic:
            self.line_force[:] = line_force
            self.damper[:] = damper
        self.applied[:] = self.others + self.line_force
        ledger_step(self.constants, (self.qpos0, self.qvel0, self.rest0), (qpos, qvel, self.rest1),
                    (self.applied, self.line_force, constraint, tensions, self.damper), self.flew, self.books)
        rear = tensions[:, list(REAR_LINES)]
        self.books[:, SNAPS] += np.sum((self.last_rear <= 0.0) & (rear > SNAP_FORCE), axis=1) * self.flew
        self.last_rear[:] = rear
        self.rest0[:] = self.rest1

    def result(self, seconds=None) -> dict:
        return ledger_dict(finish(self.books.copy()), seconds)


def fly_with_ledger(kite, policy, winds, noise_seeds, task=None, nthread: int = 0):
    """kite_mj.rollout.fly with the energy ledger kept; returns (steps_flown (N,), crashed | diverged (N,),
    the task's summary or None, ledger_dict). winds (N, T, 3) m/s; noise_seeds (N,)."""
    from kite_mj.rollout import fly

    flight = fly(kite, policy, winds, noise_seeds, task=task, nthread=nthread, ledger=True)
    return flight.steps_flown, flight.crashed | flight.diverged, flight.task_summary, flight.ledger


# ----------------------------------------------------------------------------------------------------------
# Policies that probe the ledger (tests, scripts/measure_lines.py): each returns (N,) steering on the
# figure-eight task, (N, 2) steering and depower on the pumping task, in [-0.5, 0.5].

class ProbePolicy:
    """kind: 'random' (a new uniform command every `period` s, seeded), 'bang-bang' (the steering
    limits, switching every `period` s; depower alternating with it), 'sine' (steering 0.5 sin(2 pi t /
    period), depower in antiphase)."""

    KINDS = ("random", "bang-bang", "sine")

    def __init__(self, kind: str, outputs: int, period: float = 2.0, seed: int = 0):
        if kind not in self.KINDS:
            raise ValueError(f"probe policy must be one of {', '.join(self.KINDS)}, got {kind!r}")
        if outputs not in (1, 2):
            raise ValueError(f"outputs must be 1 (figure8) or 2 (pumping), got {outputs}")
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self.kind, self.outputs, self.period, self.seed = kind, outputs, float(period), int(seed)

    def reset(self, n):
        self.rng = np.random.default_rng(self.seed)
        self.n = n
        self.slot = -1
        self.held = np.zeros((n, 2))

    def __call__(self, time, inputs):
        slot = int(time // self.period)
        if self.kind == "sine":
            phase = 2 * math.pi * time / self.period
            out = np.tile([0.5 * math.sin(phase), 0.5 * math.cos(phase)], (self.n, 1))
        else:
            if slot != self.slot:
                self.slot = slot
                if self.kind == "random":
                    self.held = self.rng.uniform(-0.5, 0.5, (self.n, 2))
                else:
                    sign = 1.0 if slot % 2 == 0 else -1.0
                    self.held = np.tile([0.5 * sign, -0.5 * sign], (self.n, 1))
            out = self.held
        return out[:, 0].copy() if self.outputs == 1 else out.copy()


def measure(kite, task, policy, seconds: float, seeds, wind: str = "gusty") -> dict:
    """Fly `policy` on `task` (a kite_mj.tasks task) for `seconds` on the wind traces of `seeds`
    (their sensor noise too); returns the ledger (ledger_dict) plus flown (s), crashed and, for
    pumping, the energy the task itself booked (task_energy, banked_energy, cycles)."""
    from kite_mj.wind import parse_wind

    w = parse_wind(wind, 0.0)
    n_steps = int(round(seconds / kite.timestep))
    winds = np.stack([w.trace(n_steps, kite.timestep, int(s)) for s in seeds])
    flown, crashed, summary, led = fly_with_ledger(kite, policy, winds, np.asarray(seeds), task=task)
    led["flown"] = flown * kite.timestep
    led["crashed"] = crashed
    if summary and "energy" in summary:
        led["task_energy"] = summary["energy"]
        led["banked_energy"] = summary["banked_energy"]
        led["cycles"] = summary["cycles"]
    return led
