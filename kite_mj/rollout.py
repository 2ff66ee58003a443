"""Fly N kites for one trial each: the closed loop of the paper's Fig. 1.

Each physics step, through kite_mj.sim.KiteSim (the one simulator) and the
task's run (kite_mj.tasks): the readings are taken (sim.sense), the policy
maps time and the task's inputs to commands, the task actuates (the
figure-eight's steering motor, the pumping ground station), the aero and
task forces are applied (sim.push, run.add_forces) and MuJoCo steps
(sim.advance: crashes and divergence booked, never reset). A network policy
flies all of it but MuJoCo's step in one compiled call (run.compile).

`stepper='callback'` flies the parity oracle instead (kite_mj.sim.CallbackSim:
one MjData per kite, the aero from MuJoCo's passive callback); tests hold the
two to the same trajectories.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Protocol

import numpy as np

from kite_mj.kite import Kite
from kite_mj.sim import COMMAND_LIMIT, CallbackSim, KiteSim, sensor_noise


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


class FixedCommands:
    """Open loop: the same commands every step, `commands` (command units, in [-0.5, 0.5]) for every kite,
    e.g. the pumping task's (steering, depower) = (0, 0.5): no steering, full depower."""

    def __init__(self, *commands: float):
        if not all(abs(c) <= COMMAND_LIMIT for c in commands):
            raise ValueError(f"commands must be in [-{COMMAND_LIMIT}, {COMMAND_LIMIT}], got {commands}")
        self.commands = np.array(commands, dtype=float)

    def reset(self, n_kites):
        self.out = np.tile(self.commands, (n_kites, 1))

    def __call__(self, time, readings):
        return self.out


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
    ledger: dict[str, np.ndarray] | None = None  # (N,) J per term: the energy ledger (kite_mj.energy), if kept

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


def start_pose(kite: Kite, text: str):
    """The start pose (start_positions) of a fixed start 'AZ,EL'; None for 'zenith' (the kite's own pose)
    and 'random' (each tournament draws its own: no one pose)."""
    start = parse_start(text)
    if isinstance(start, str):
        return None
    return start_positions(kite, math.radians(start[0]), math.radians(start[1]))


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
    ledger: bool | None = None,
) -> Flight:
    """Fly N kites, one trial each, for winds.shape[1] steps.

    winds: (N, T, 3) m/s world-frame wind per kite and step (kite_mj.wind).
    noise_seeds: (N,) ints seeding each kite's sensor noise.
    qpos0: (nq,) or (N, nq) start; default zenith.
    stepper: 'batch' (KiteSim) or 'callback' (the parity oracle); nthread:
    batch threads, 0 for all cores.
    progress: called as progress(steps_done, T) every 250 steps.
    task: a kite_mj.tasks task; None is the paper's figure8.
    ledger: keep the energy ledger (kite_mj.energy; about 1.2x the step's cost): flight.ledger, and
    in the record as ledger_<term> (N,); None keeps it with the record (batch stepper only).
    """
    from kite_mj.tasks import Figure8Task

    winds = np.asarray(winds, dtype=float)
    if winds.ndim != 3 or winds.shape[2] != 3 or winds.shape[1] < 1:
        raise ValueError(f"winds must be (N, T >= 1, 3), got shape {winds.shape}")
    n, n_steps = winds.shape[0], winds.shape[1]
    noise_seeds = np.asarray(noise_seeds)
    if noise_seeds.shape != (n,):
        raise ValueError(f"noise_seeds must be ({n},), got shape {noise_seeds.shape}")
    if stepper not in ("batch", "callback"):
        raise ValueError(f"stepper must be 'batch' or 'callback', got {stepper!r}")
    task = Figure8Task() if task is None else task
    if stepper == "callback" and (task.name != "figure8" or kite.geometry.elastic_lines):
        raise ValueError("the callback stepper flies the figure-eight task on inextensible lines only; use batch")
    ledger = (record and stepper == "batch") if ledger is None else ledger
    if ledger and stepper != "batch":
        raise ValueError("the energy ledger is kept by the batch stepper (KiteSim) only")
    sim = KiteSim(kite, n, nthread, ledger=ledger) if stepper == "batch" else CallbackSim(kite, n)
    sim.start(np.broadcast_to(kite.zenith_key if qpos0 is None else np.asarray(qpos0, float), (n, kite.model.nq)))
    dt = kite.timestep
    winds = np.ascontiguousarray(winds.transpose(1, 0, 2))  # (T, N, 3): one contiguous row per step
    noise = np.stack([sensor_noise(s, n_steps) for s in noise_seeds], axis=1)
    policy.reset(n)
    run = task.start(sim)
    rec = _Recorder(kite, n, n_steps) if record else None
    if rec is not None:
        rec.data.update(run.record_arrays(n_steps))
    loop = ClosedLoop(sim, run, policy, noise, winds, compiled=stepper == "batch")
    for step in range(n_steps):
        command = loop.step(step)
        if rec is not None:
            rec.data["flying"][step] = sim.flying  # the kites that fly this step
        stopped = sim.advance()
        if rec is not None:
            rec.write(step, step * dt + dt, sim, run, winds[step], command)
        if progress is not None and (step + 1) % 250 == 0:
            progress(step + 1, n_steps)
        if stopped and not sim.flying.any():
            break
    if progress is not None:
        progress(n_steps, n_steps)
    flight = Flight(dt, n_steps, sim.steps_flown, sim.crashed, sim.diverged, sim.sums[:, 0] / n_steps,
                    sim.sums[:, 1] / n_steps, task_summary=run.summary())
    if ledger:
        flight.ledger = sim.ledger.result(sim.steps_flown * dt)
    if rec is not None:
        flight.record = rec.finish(int(sim.steps_flown.max()), sim.crashed, sim.diverged, flight.crash_time)
        flight.record["steps_asked"] = np.array(n_steps)
        if ledger:
            flight.record.update({f"ledger_{term}": value for term, value in flight.ledger.items()})
    return flight


class ClosedLoop:
    """A policy flying a task's run on a sim, one step at a time, up to MuJoCo's step
    (fly() and kite-mj view). noise (T, N, 5) and winds (T, N, 3), one row per step."""

    def __init__(self, sim, run, policy: Policy, noise: np.ndarray, winds: np.ndarray, compiled: bool = True):
        self.sim, self.run, self.policy, self.noise, self.winds = sim, run, policy, noise, winds
        self.compiled = run.compile(policy) if compiled else None
        self.timestep = sim.kite.timestep

    def step(self, step: int) -> np.ndarray:
        """Sense, decide, actuate and apply the forces of step `step`; returns the commands."""
        sim, run, wind = self.sim, self.run, self.winds[step]
        if self.compiled is not None:
            return self.compiled(self.noise[step], wind)
        inputs = run.inputs(sim.sense(self.noise[step]))
        command = np.asarray(self.policy(step * self.timestep, inputs), dtype=float)
        if command.shape != run.command_shape or not np.all(np.isfinite(command)):
            raise ValueError(f"the policy must return {run.command_shape} finite commands, got {command!r}")
        run.actuate(command, wind)
        here = run.wind(wind)
        sim.push(here)
        run.add_forces(here)
        return command


class _Recorder:
    """Per-step arrays of a flight (the NPZ keys documented in docs/model.md)."""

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

    def write(self, step, time, sim, run, wind, command):
        """Step `step`'s state after MuJoCo's step, its forces, and what the policy and task did."""
        d, k = self.data, self.kite
        d["time"][step] = time
        d["positions"][step] = k.reference_positions + sim.qpos.reshape(self.n, -1, 3)
        d["velocities"][step] = sim.qvel.reshape(self.n, -1, 3)
        d["alpha"][step] = sim.alpha
        d["slice_force"][step] = sim.slice_force
        d["tensions"][step] = sim.line_tensions()
        d["wind"][step] = wind
        d["command"][step] = command if command.ndim == 1 else command[:, 0]
        d["motor"][step] = run.motor_position
        d["readings"][step] = sim.readings
        d["aero_force"][step] = sim.step_force[:, :3]
        d["line_force"][step] = sim.step_force[:, 3]
        run.write_record(d, step)

    def finish(self, steps, crashed, diverged, crash_time):
        out = {key: value[:steps] for key, value in self.data.items()}
        out.update(crashed=crashed, diverged=diverged, crash_time=crash_time,
                   timestep=np.array(self.kite.timestep), model_hash=np.array(self.kite.model_hash))
        return out
