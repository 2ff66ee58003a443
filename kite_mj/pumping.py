"""The pumping cycle: a winch that reels all four lines, depower, a ground station.

The field's working system (Loyd 1980; Fechner et al. 2015): the kite flies
crosswind while the winch reels out under high tension (the generator makes
power), then it is depowered and reeled in at low tension, again and again.

Per step, for each kite still flying (kernel `ground_station`):
  - the network's outputs, each in [-0.5, 0.5]: 0 steering, 1 depower, and
    with `outputs = 3`, 2 the traction reel-out factor. Steering and depower
    move through the paper's motor lag (kite_mj.rollout.motor_gain);
  - the ground station, a two-phase state machine on the measured line length:
      traction   (phase 0): reel out at f * (wind speed at the ground station),
                 f = reel_out_factor (Loyd's optimum 1/3) or the network's,
                 scaled by the tension from 0 at min_force to 1 at 2 * min_force
                 (the lower force limit of WinchControllers.jl: the winch does
                 not pay out line the kite cannot keep taut), until L_max;
      retraction (phase 1): reel in at reel_in_speed until L_min.
    The switch comes when the remaining length is the braking distance
    v^2 / (2 a) + |v| dt, so the length stays in [L_min, L_max] without
    reaching the drum's end stops (no transition phase:
    the network sees the phase and steers for it);
  - reel speed moves towards its set value by at most acceleration * dt and
    stays within [-max_reel_in_speed, max_reel_out_speed];
  - line rest lengths: front L, rear L + rear trim + depower * depower_max
    +- steering * steer_length_difference (left longer for positive steering);
  - ground mechanical power P = (sum of line tensions) * dL / dt: positive
    reeling out, negative reeling in; energy is its sum times dt.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from kite_mj.controllers import SENSOR_SCALE
from kite_mj.rollout import COMMAND_LIMIT, motor_gain
from kite_mj.sensors import SENSOR_NAMES
from kite_mj.tether import line_drag_forces

PHASES = ("traction", "retraction")


@dataclasses.dataclass(frozen=True)
class PumpingConfig:
    """The ground station, winch and depower of the pumping task (SI units)."""

    # Line length range: 25 m is the paper's line; doubling it is a reel-out
    # stroke of the size small pumping demonstrators use (10-50 m strokes).
    min_length: float = 25.0
    max_length: float = 50.0
    # Reel speed limits: WinchControllers.jl's wc_settings (v_sat 8 m/s,
    # v_ri_max 8 m/s) for the 20 m^2 ground station of Fechner et al. (2015).
    max_reel_out_speed: float = 8.0
    max_reel_in_speed: float = 8.0
    # Reel acceleration limit, m/s^2: an assumed value for a drum and motor of
    # this kite's size (0.4 g); with it a stop from 4 m/s takes 2 m of line.
    acceleration: float = 4.0
    # Traction: Loyd's optimal reel-out factor (reel speed / wind speed) is 1/3.
    reel_out_factor: float = 1.0 / 3.0
    max_reel_out_factor: float = 0.6  # the network's range with outputs = 3
    # Below this total line tension the winch pays out nothing (N); full
    # speed from twice it. The uncontrolled kite at zenith pulls ~250 N.
    min_force: float = 300.0
    # Retraction: reel-in speed, m/s (half the 8 m/s wind).
    reel_in_speed: float = 4.0
    # Depower: the most the rear lines lengthen relative to the front (m);
    # models/README.md has the measured mean angle of attack against it.
    depower_max: float = 0.3
    # Network outputs: 2 (steering, depower; the winch follows the reel-out
    # law) or 3 (plus the reel-out factor in [0, max_reel_out_factor]).
    outputs: int = 2
    # The tethers' lumped air drag (kite_mj.tether): on for 25-50 m lines.
    tether_drag: bool = True
    # The pumping kite's 2 mm lines (geometry.KITES['pumping']), four of them.
    line_diameter: float = 0.002
    # Normal-flow drag coefficient of a line: a smooth cylinder at Re 300-2000
    # (2 mm, 3-15 m/s) has CD ~ 1.0-1.2 (Hoerner, Fluid-Dynamic Drag, 1965,
    # ch. 3); KiteModels.jl uses cd_tether = 0.958.
    line_drag_coefficient: float = 1.0
    # Wind shear: speed at height z is the trace's speed * (z / 10 m)^shear,
    # taken at the kite's mean height (1/7 = 0.143 is the classic neutral
    # onshore power law, Hellmann; 0: uniform wind, the paper's).
    shear: float = 0.0
    shear_reference_height: float = 10.0

    def __post_init__(self):
        problems = []
        if not 0 < self.min_length < self.max_length:
            problems.append(f"need 0 < min_length < max_length, got {self.min_length}, {self.max_length}")
        for name in ("max_reel_out_speed", "max_reel_in_speed", "acceleration", "min_force",
                     "reel_in_speed", "max_reel_out_factor", "shear_reference_height", "line_diameter",
                     "line_drag_coefficient"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.reel_out_factor <= 1:
            problems.append(f"reel_out_factor must be in [0, 1], got {self.reel_out_factor}")
        if self.reel_in_speed > self.max_reel_in_speed:
            problems.append("reel_in_speed must not exceed max_reel_in_speed")
        if not 0 <= self.depower_max < self.min_length / 2:
            problems.append(f"depower_max must be in [0, min_length / 2), got {self.depower_max}")
        if self.outputs not in (2, 3):
            problems.append(f"outputs must be 2 (steering, depower) or 3 (plus reel-out factor), got {self.outputs}")
        if not 0 <= self.shear < 1:
            problems.append(f"shear must be in [0, 1), got {self.shear}")
        if problems:
            raise ValueError("invalid pumping config: " + "; ".join(problems))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@numba.njit(cache=True, nogil=True)
def ground_station(command, flying, wind_speed, tensions, dt, gain, throw, depower_max, reel_out_factor,
                   max_factor, n_outputs, min_force, reel_in_speed, max_out, max_in, acceleration, min_length,
                   max_length, front_ids, rear_ids, rear_offset, steer, depower, length, speed, phase, power,
                   tendon_range):
    """One step of the module docstring's ground station for N kites.

    command (N, n_outputs) network outputs, clipped in place; flying (N,);
    wind_speed (N,) m/s at the ground station; tensions (N, 4) N.
    State (N,), updated: steer, depower (0..1 of depower_max), length (m),
    speed (m/s), phase (0 traction, 1 retraction); power (N,) W, overwritten.
    tendon_range (N, ntendon, 2): the lines' rest lengths are written.
    """
    for i in range(command.shape[0]):
        if not flying[i]:
            power[i] = 0.0
            continue
        for k in range(n_outputs):
            command[i, k] = min(max(command[i, k], -COMMAND_LIMIT), COMMAND_LIMIT)
        steer[i] += gain * (command[i, 0] - steer[i])
        depower[i] += gain * (command[i, 1] + COMMAND_LIMIT - depower[i])
        factor = reel_out_factor if n_outputs < 3 else (command[i, 2] + COMMAND_LIMIT) * max_factor
        total = tensions[i, 0] + tensions[i, 1] + tensions[i, 2] + tensions[i, 3]
        # the discrete stopping distance at acceleration a from speed v, with one step to spare
        braking = speed[i] * speed[i] / (2.0 * acceleration) + abs(speed[i]) * dt
        if phase[i] == 0.0 and speed[i] >= 0.0 and max_length - length[i] <= braking + 1e-9:
            phase[i] = 1.0
        elif phase[i] == 1.0 and speed[i] <= 0.0 and length[i] - min_length <= braking + 1e-9:
            phase[i] = 0.0
        if phase[i] == 0.0:
            target = factor * wind_speed[i] * min(1.0, max(0.0, total / min_force - 1.0))
        else:
            target = -reel_in_speed
        step = acceleration * dt
        speed[i] += min(max(target - speed[i], -step), step)
        speed[i] = min(max(speed[i], -max_in), max_out)
        before = length[i]
        length[i] += speed[i] * dt
        if length[i] > max_length or length[i] < min_length:
            length[i] = min(max(length[i], min_length), max_length)
            speed[i] = 0.0
        power[i] = total * (length[i] - before) / dt
        for k in range(2):
            tendon_range[i, front_ids[k], 1] = length[i]
        rear = length[i] + rear_offset + depower[i] * depower_max
        tendon_range[i, rear_ids[0], 1] = rear + throw * steer[i]
        tendon_range[i, rear_ids[1], 1] = rear - throw * steer[i]


@numba.njit(cache=True, nogil=True)
def sheared_wind(qpos, reference, wind, exponent, reference_height, out):
    """out (N, 3) = wind (N, 3) scaled by (mean particle height / reference height)^exponent."""
    n_particles = reference.shape[0]
    for i in range(qpos.shape[0]):
        z = 0.0
        for p in range(n_particles):
            z += reference[p, 2] + qpos[i, 3 * p + 2]
        z = max(z / n_particles, 0.1)
        scale = (z / reference_height) ** exponent
        for k in range(3):
            out[i, k] = wind[i, k] * scale


def loyd_power(polar, area: float, wind_speed: float, air_density: float) -> dict:
    """Loyd's (1980) crosswind limit for a kite of this polar and area.

    P = (4/27) * 0.5 rho A v^3 * CL * (CL / CD)^2 at the angle of attack
    maximising CL^3 / CD^2 (the simple crosswind form, tether and gravity
    neglected, lift coefficient not the resultant), reached at the optimal
    reel-out factor f = 1/3. Also: the traction force at f = 1/3 and the
    kite's best L/D point.
    """
    alpha = np.radians(np.linspace(-10, 40, 501))
    cl, cd = polar.coefficients(alpha)
    merit = np.where(cl > 0, cl**3 / cd**2, 0.0)
    i = int(np.argmax(merit))
    q = 0.5 * air_density * area * wind_speed**3
    power = 4.0 / 27.0 * q * merit[i]
    return {"power_W": float(power), "alpha_deg": float(np.degrees(alpha[i])), "CL": float(cl[i]),
            "CD": float(cd[i]), "reel_out_factor": 1.0 / 3.0,
            "traction_force_N": float(power / (wind_speed / 3.0)), "wind_speed": wind_speed}


# The pumping task's inputs: the paper's Table 1 readings, then what the
# ground station knows of its winch (exact: an encoder, no noise).
INPUT_NAMES = SENSOR_NAMES + ("phase", "reeled_out_length", "reel_speed")
# phase is 0 or 1; reeled-out length L - L_min is 0-25 m; reel speed a few m/s.
INPUT_SCALE = np.concatenate([SENSOR_SCALE, [1.0, 25.0, 8.0]])
RECORD_FIELDS = ("line_length", "reel_speed", "phase", "steer", "depower", "winch_tension", "power")


@dataclasses.dataclass(frozen=True)
class PumpingTask:
    """Pumping-cycle power (module docstring), as a kite_mj.tasks task."""

    config: PumpingConfig = PumpingConfig()
    name = "pumping"
    kite = "pumping"  # geometry.KITES: elastic lines
    default_seconds = 180.0  # 10-12 cycles of 15-20 s
    fitness_kinds = ("power",)
    input_names = INPUT_NAMES
    input_scale = INPUT_SCALE

    @property
    def n_outputs(self) -> int:
        return self.config.outputs

    def start(self, kite, n: int, tendon_range: np.ndarray) -> "PumpingRun":
        return PumpingRun(self.config, kite, n, tendon_range)

    def fitness(self, flight, kind: str = "power") -> np.ndarray:
        """(N,) W: mean net mechanical power over the whole trial. A trial that
        crashed or diverged keeps a loss whole but a gain only in proportion
        to the time it flew, so surviving always pays."""
        if kind != "power":
            raise ValueError(f"the pumping task's fitness is 'power', got {kind!r}")
        seconds = flight.n_steps * flight.timestep
        power = flight.task_summary["energy"] / seconds
        failed = flight.crashed | flight.diverged
        flown = flight.steps_flown / flight.n_steps
        return np.where(failed & (power > 0), power * flown, power)


class PumpingRun:
    """One flight's ground stations (N kites): state, hooks for kite_mj.rollout.fly."""

    def __init__(self, config: PumpingConfig, kite, n: int, tendon_range: np.ndarray):
        c, g = config, kite.geometry
        if not c.min_length <= g.line_length <= c.max_length:
            raise ValueError(f"the kite's line_length {g.line_length} m must lie in the winch's range "
                             f"[{c.min_length}, {c.max_length}] m")
        self.config, self.kite, self.dt = c, kite, kite.timestep
        self.command_shape = (n, c.outputs)
        ids = kite.line_tendon_ids
        rest = kite.line_rest_lengths
        self.constants = (kite.timestep, motor_gain(kite.timestep), float(g.steer_length_difference),
                          c.depower_max, c.reel_out_factor, c.max_reel_out_factor, c.outputs, c.min_force,
                          c.reel_in_speed, c.max_reel_out_speed, c.max_reel_in_speed, c.acceleration,
                          c.min_length, c.max_length, ids[:2].copy(), ids[2:].copy(), float(rest[2] - rest[0]))
        self.steer, self.depower = np.zeros(n), np.zeros(n)
        self.length = np.full(n, float(g.line_length))
        self.speed, self.phase, self.power = np.zeros(n), np.zeros(n), np.zeros(n)
        self.energy = np.zeros(n)
        self.traction_energy, self.retraction_energy = np.zeros(n), np.zeros(n)
        self.traction_time, self.retraction_time = np.zeros(n), np.zeros(n)
        self.cycles = np.zeros(n, np.int64)
        self.tension_total = np.zeros(n)
        self.x = np.zeros((n, len(INPUT_NAMES)))
        self.sheared = np.zeros((n, 3))
        self.drag_constants = (kite.reference_positions, kite.line_tether_particles, kite.line_anchor_positions,
                               float(g.air_density), c.line_drag_coefficient, c.line_diameter)

    def inputs(self, readings: np.ndarray) -> np.ndarray:
        self.x[:, :5] = readings
        self.x[:, 5] = self.phase
        self.x[:, 6] = self.length - self.config.min_length
        self.x[:, 7] = self.speed
        return self.x

    def actuate(self, command, flying, wind, tensions, tendon_range) -> None:
        speed = np.hypot(wind[:, 0], wind[:, 1])  # the ground station's anemometer (uniform wind)
        was_retracting = self.phase == 1.0
        ground_station(command, flying, speed, tensions, *self.constants, self.steer, self.depower, self.length,
                       self.speed, self.phase, self.power, tendon_range)
        self.tension_total = tensions.sum(axis=1)
        work = self.power * self.dt
        self.energy += work
        traction = self.phase == 0.0
        self.traction_energy += np.where(traction, work, 0.0)
        self.retraction_energy += np.where(traction, 0.0, work)
        self.traction_time += np.where(traction & flying, self.dt, 0.0)
        self.retraction_time += np.where(~traction & flying, self.dt, 0.0)
        self.cycles += was_retracting & traction & flying

    def wind(self, qpos, wind):
        if self.config.shear == 0.0:
            return wind
        sheared_wind(qpos, self.kite.reference_positions, wind, self.config.shear,
                     self.config.shear_reference_height, self.sheared)
        return self.sheared

    def add_forces(self, qpos, qvel, wind, applied) -> None:
        if self.config.tether_drag:
            line_drag_forces(qpos, qvel, wind, *self.drag_constants, applied)

    def record_arrays(self, n_steps: int) -> dict:
        return {name: np.zeros((n_steps, len(self.length))) for name in RECORD_FIELDS}

    def write_record(self, data: dict, step: int) -> None:
        for name, value in zip(RECORD_FIELDS, (self.length, self.speed, self.phase, self.steer, self.depower,
                                               self.tension_total, self.power)):
            data[name][step] = value

    def summary(self) -> dict:
        return {"energy": self.energy.copy(), "traction_energy": self.traction_energy.copy(),
                "retraction_energy": self.retraction_energy.copy(), "cycles": self.cycles.copy(),
                "traction_time": self.traction_time.copy(), "retraction_time": self.retraction_time.copy()}


class FigureEightBaseline:
    """The hand-made pumping controller to beat: a figure-eight controller's
    steering (from the five Table 1 readings) and fixed depower, none in
    traction and `retraction_depower` (0..1 of depower_max) in retraction."""

    def __init__(self, steering, retraction_depower: float = 1.0):
        if not 0 <= retraction_depower <= 1:
            raise ValueError(f"retraction_depower must be in [0, 1], got {retraction_depower}")
        self.steering = steering
        self.retraction_depower = retraction_depower

    def reset(self, n_kites: int) -> None:
        self.steering.reset(n_kites)
        self.out = np.zeros((n_kites, 2))

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        self.out[:, 0] = self.steering(time, np.ascontiguousarray(inputs[:, :5]))
        self.out[:, 1] = np.where(inputs[:, 5] > 0.5, self.retraction_depower, 0.0) - COMMAND_LIMIT
        return self.out
