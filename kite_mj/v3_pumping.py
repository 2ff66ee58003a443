"""The V3 flying pumping cycles of its own: a force-controlled winch and a hand-written flight-path controller.

Where kite_mj.replay drives the V3 model with a measured cycle's winch, depower and path, here only the
measured cycle's start state and wind are taken (kite_mj.replay.start_state, kite_mj.windprofile), and
the ground station and the kite's control unit decide the rest, every 2 ms physics step (frame: x downwind, z up,
SI; the canopy's centre of mass is the kite's position, its azimuth and elevation seen from the ground
station):
  - phases on the tether's unstretched length L: traction until max_length; a transition, the powered
    kite steered up towards the retraction point on the reel-out law until its elevation passes
    transition_elevation (KiteControllers.jl's up-turn and fly-up: it depowers there); reel-in,
    depowered, until min_length; then traction again;
  - winch: in traction WinchControllers.jl's speed law on the ground force F,
    v = speed_at_high sqrt((F - force_low) / (force_high - force_low)), and below force_low its lower
    force controller, reeling in up to full speed at zero force (kite_mj.tasks.pumping.reel_out_law);
    in reel-in full reel_in_speed up to reel_in_force, falling to none at twice it (the lower force
    controller's set force, holding the kite's pull), that band optionally scaled with the wind's
    dynamic pressure (reel_in_reference_wind); the speed moves by at most acceleration dt a step;
  - steering: kite_mj.tasks.replay's path tracker (replay's gains) aimed at turn points: in traction
    (+-target_azimuth, target_elevation), the side switching when the kite passes +-switch_azimuth
    (figure-eights, as HeadingBaseline and KiteControllers.jl's planner fly them); in the transition and
    reel-in the point (0, retraction_elevation) above the ground station;
  - depower: depower_traction, depower_retraction (the flight's set values);
  - optionally a neural controller (`policy`, every control_every steps, from V3_INPUT_NAMES): 'residual'
    adds its outputs to the above (steering to the tracker's command, depower to the phase's setting:
    a network of zero outputs flies the hand-written controller exactly); 'network' steers alone (the
    tracker off) and adds to the depower as 'residual' does.
Power is the winch's, F times the reel speed. The KCU's motors draw on the kite's own battery: their work
is returned beside it (`tapes`, kite_mj.v3_energy.TapeMeter; the energy books count it as `tapes`), and an
evolution's fitness charges it (kite_mj.v3_evolution).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from kite_mj.flightdata import FlightCycle
from kite_mj.replay import TURN_SIGN, ReplayConfig, start_state
from kite_mj.sim import KiteSim
from kite_mj.tasks.pumping import reel_out_law
from kite_mj.tasks.replay import ReplayRun
from kite_mj.v3 import V3Geometry, V3Kite
from kite_mj.v3_energy import MOTOR_WINDOW, TapeMeter
from kite_mj.windprofile import WindProfile, reference_speed, resolved

TRACTION, TRANSITION, REEL_IN = 0, 1, 2

# What a V3 controller network reads, every control step: what the ground station (force, tether length and
# reel speed, the phase) and the kite's GPS (position and velocity of the canopy, seen from the ground
# station) measure. Angles in rad; the course is the tangential velocity's angle from 'up' (towards the
# zenith) about the outward radial, as the tracker's (kite_mj.tasks.replay.track_command). Each reading is
# divided by its scale (order 1 in flight).
V3_INPUT_NAMES = ("azimuth", "elevation", "course_sin", "course_cos", "tangential_speed", "ground_force",
                  "phase", "reeled_out_length", "reel_speed")
V3_INPUT_SCALE = np.array([1.0, 1.0, 1.0, 1.0, 20.0, 3000.0, 1.0, 120.0, 5.0])
CONTROLS = ("residual", "network")


def v3_readings(position: np.ndarray, velocity: np.ndarray, force: float, phase: int, reeled_out: float,
                reel_speed: float) -> np.ndarray:
    """(len(V3_INPUT_NAMES),) unscaled readings (SI, rad) from the canopy's position and velocity (world
    frame), the ground force (N), the phase (TRACTION, TRANSITION, REEL_IN read as 0, 0.5, 1), the line out
    beyond min_length (m) and the reel speed (m/s, out positive)."""
    r = float(np.linalg.norm(position))
    er = position / r
    up = np.array([0.0, 0.0, 1.0]) - er[2] * er
    up /= np.linalg.norm(up)
    side = np.cross(er, up)
    tangential = velocity - np.dot(velocity, er) * er
    course = math.atan2(np.dot(velocity, side), np.dot(velocity, up))
    return np.array([math.atan2(position[1], position[0]), math.asin(min(1.0, max(-1.0, er[2]))),
                     math.sin(course), math.cos(course), float(np.linalg.norm(tangential)), force, phase / 2.0,
                     reeled_out, reel_speed])


@dataclasses.dataclass(frozen=True)
class V3PumpingConfig:
    """The V3's ground station and flight-path settings (SI; angles in degrees), with their sources."""

    # Tether range: the flight's, 229-351 m (the 29 given cycles' shortest and longest kite distance).
    min_length: float = 230.0
    max_length: float = 350.0
    # Reel-out law: WinchControllers.jl calc_vro with KiteControllers.jl's Hydra 20 settings (20 m^2, the
    # V3's size; data/wc_settings_8000.yaml: f_low 350 N, f_high 7650 N, vf_max 2.65 m/s, v_ri_max 7.5 m/s).
    force_low: float = 350.0
    force_high: float = 7650.0
    speed_at_high: float = 2.65
    max_reel_in_speed: float = 7.5
    max_reel_out_speed: float = 8.0  # WinchModels.jl's v_ro_max
    # WinchModels.jl's max_acc, m/s^2.
    acceleration: float = 4.0
    # Reel-in: the flight held its reel-in force near 950 N (median of the 29 given cycles' reel-in phase,
    # 808-1291 N 5-95 %) at -3.4 m/s median.
    reel_in_force: float = 950.0
    reel_in_speed: float = 5.0
    # None: that band at every wind. A speed W0 (m/s, at the wind profile's reference height): the band
    # scaled by (W / W0)^2, W the wind flown in, so that it follows the dynamic pressure the depowered
    # kite pulls with (Luchsinger 2013's quasi-steady reel-in force; the paper kite's station has the same,
    # PumpingConfig.retraction_reference_wind). 6.16 m/s is the given cycles' median 6 m wind, at which the
    # flight held its 950 N; across those cycles the reel-in force correlates with the 6 m wind squared at
    # 0.65 (`python scripts/v3_pumping.py reel-in-stats FLIGHTDATA`). With the fixed band the depowered
    # kite pulls more than twice 950 N from 9 m/s at 6 m and the reel-in never ends.
    reel_in_reference_wind: float | None = None
    # Depower, fractions of the tape: the flight's set values in traction and reel-in (22 % and 30 %, every
    # given cycle).
    depower_traction: float = 0.22
    depower_retraction: float = 0.30
    # Turn points, deg: the flight's traction elevation, 0.62 rad (35 deg) median; figure-eights about
    # +-target_azimuth (KiteControllers.jl's w_fig 36 deg: turns near +-18 deg).
    target_azimuth: float = 18.0
    switch_azimuth: float = 10.0
    target_elevation: float = 30.0
    # Retraction: the point steered for, and the elevation the kite climbs to before the winch reels in
    # (KiteControllers.jl: the zenith attractor at 79 deg; depower once the elevation passes
    # 37.5 + 0.45 x the set elevation, 51 deg here).
    # Coming down from the reel-in's end: while the kite is more than descent_band above its turn points it
    # aims across the window, at +-descent_azimuth and descent_band below itself (KiteControllers.jl's
    # upper turn into the figure-eights; without it the re-powered kite fell straight down the middle of
    # the window into the ground on 3 of the first 6 cycles tried).
    descent_azimuth: float = 35.0
    descent_band: float = 10.0
    retraction_elevation: float = 70.0
    # The tracker's steering range (kite_mj.replay's is 0.6): roll steering costs the rigid V3 speed, and
    # at 0.6 a kite slowed at the top of the window hung at full deflection and fell, in 15 of the 29
    # given cycles' wind; 0.3 flew cycles 7, 13 and 61, three of those crashes (TUNED on them:
    # docs/power.md lists every variant tried).
    steering_limit: float = 0.3
    transition_elevation: float = 51.0

    def __post_init__(self):
        problems = []
        if not 0 < self.min_length < self.max_length:
            problems.append(f"need 0 < min_length < max_length, got {self.min_length}, {self.max_length}")
        if not 0 <= self.force_low < self.force_high:
            problems.append(f"need 0 <= force_low < force_high, got {self.force_low}, {self.force_high}")
        for name in ("speed_at_high", "max_reel_in_speed", "max_reel_out_speed", "acceleration", "reel_in_force",
                     "reel_in_speed"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        if self.reel_in_reference_wind is not None and not self.reel_in_reference_wind > 0:
            problems.append(f"reel_in_reference_wind must be > 0 m/s or None, got {self.reel_in_reference_wind}")
        if self.reel_in_speed > self.max_reel_in_speed:
            problems.append("reel_in_speed must not exceed max_reel_in_speed")
        for name in ("depower_traction", "depower_retraction"):
            if not 0 <= getattr(self, name) <= 1:
                problems.append(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0 < self.steering_limit <= 1:
            problems.append(f"steering_limit must be in (0, 1], got {self.steering_limit}")
        if not 0 <= self.switch_azimuth <= self.target_azimuth < 90:
            problems.append("need 0 <= switch_azimuth <= target_azimuth < 90 deg")
        for name in ("target_elevation", "retraction_elevation", "transition_elevation"):
            if not 0 < getattr(self, name) < 90:
                problems.append(f"{name} must be in (0, 90) deg, got {getattr(self, name)}")
        if problems:
            raise ValueError("invalid V3 pumping settings: " + "; ".join(problems))


def _direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def fly(cycle: FlightCycle, seconds: float, config: V3PumpingConfig = V3PumpingConfig(),
        geometry: V3Geometry = V3Geometry(), profile: WindProfile = WindProfile(source="kite"),
        wind_speed: float | None = None, record_every: float = 0.1, observer=None, policy=None,
        control: str = "residual", control_every: int = 5, depower_authority: float = 0.2,
        max_cycles: int | None = None, gusts=None, gust_seed: int = 0, motor_window: float = MOTOR_WINDOW) -> dict:
    """Fly the module docstring's pumping cycles for `seconds` from `cycle`'s start, in its wind (its mean
    reference wind, `profile` carrying it over heights) or, given `wind_speed` (m/s at the profile's
    reference height), in that wind along +x. Returns samples every `record_every` s (time, phase,
    length, reel_speed, force, and the canopy's position, velocity and steering), each phase's time,
    winch energy and mean power (phase_power: NaN for a phase not flown), the whole cycles (from the
    first return to min_length to the last: their number, time, mean power and the motors' mean power),
    crashed, diverged; `tapes`, the KCU's motors' work (J: each motor's positive work over windows of
    motor_window s, their sum `motors`, and `net`; kite_mj.v3_energy.TapeMeter), and `cycle_tapes`, the
    motors' work at each cycle start; the record's depower is the power
    tape's setting (0..1).
    `observer`: as kite_mj.replay.replay's, with the tether's unstretched length per step
    (scripts/measure_v3_energy.py).

    policy: a one-network rollout policy (kite_mj.controllers.NetworkPolicy, n_inputs len(V3_INPUT_NAMES),
    input_scale V3_INPUT_SCALE, n_outputs 2), called every control_every physics steps with the readings
    (1, n) (v3_readings); its outputs o in (-0.5, 0.5) are held in between. Steering: 2 o_0 x
    steering_limit, added to the tracker's command ('residual', the sum within the tracker's range) or
    alone ('network'). Depower: the phase's setting + 2 o_1 x depower_authority, within [0, 1] of the tape.
    max_cycles: stop at that many returns to min_length (cycle_starts).

    gusts: a kite_mj.wind.Wind of gust presets (e.g. parse_wind("gusty")), None for the steady wind: the
    wind's speed at the reference height follows that wind's trace for `gust_seed`, made at its own base
    speed and scaled to this wind (the same relative gusts and lulls at every wind: the gusty preset's
    +-2.5 m/s of 8 m/s is +-31 %), its direction wander turning this wind's direction."""
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    if control not in CONTROLS:
        raise ValueError(f"control must be one of {', '.join(CONTROLS)}, got {control!r}")
    if not (isinstance(control_every, int) and control_every >= 1):
        raise ValueError(f"control_every must be a whole number of steps >= 1, got {control_every!r}")
    if not 0 <= depower_authority <= 1:
        raise ValueError(f"depower_authority must be in [0, 1] of the tape, got {depower_authority}")
    if wind_speed is not None and not wind_speed > 0:
        raise ValueError(f"wind_speed must be > 0 m/s, got {wind_speed}")
    c = config
    profile = resolved(profile, cycle)  # a kite-profile: the cycle's own (with wind_speed, its shape at that wind)
    kite = V3Kite.build(geometry)
    dt = kite.timestep
    n_steps = int(round(seconds / dt))
    if wind_speed is None:
        horizontal = reference_speed(profile, cycle).mean(axis=0)  # (2,) m/s at the reference height
        wind = np.array([horizontal[0], horizontal[1], 0.0])
    else:
        wind = np.array([wind_speed, 0.0, 0.0])
    qpos0, qvel0, length0 = start_state(kite, cycle, wind * profile.factor(cycle.position[0, 2]),
                                        ReplayConfig().start_alpha)
    # the per-step inputs replay_step reads: the controller below writes step i's just before it
    inputs = {"wind_ref": _gusty(wind, gusts, n_steps, dt, gust_seed), "length": np.zeros(n_steps),
              "depower": np.zeros(n_steps), "steering": np.zeros(n_steps), "target": np.zeros((n_steps, 3)),
              "los": np.zeros(n_steps),  # 0: the tracker aims at the target point
              "steering_offset": np.zeros(n_steps)}
    sim = KiteSim(kite, 1, nthread=1)
    sim.start(qpos0[None])
    sim.qvel[:] = qvel0
    sim.batch.forward()
    steer = "measured" if policy is not None and control == "network" else "track"
    run = ReplayRun(sim, inputs, dataclasses.replace(ReplayConfig(), limit=c.steering_limit, steer=steer,
                                                     profile=profile),
                    TURN_SIGN, float(cycle.ground_force[0]))
    _, length_in, depower_in, steering_in, target_in, _, offset_in = run.inputs
    if policy is not None:
        policy.reset(1)
    steer_out, depower_out = 0.0, 0.0
    watch = observer(sim, run, length_in) if observer is not None else None
    tapes = TapeMeter(sim, run, motor_window)
    every = max(1, int(round(record_every / dt)))
    rec = {k: [] for k in ("time", "phase", "length", "reel_speed", "force", "position", "steering", "velocity",
                           "depower")}
    phase, side, length, speed = TRACTION, 1.0, max(length0, c.min_length), 0.0
    energy = {TRACTION: 0.0, TRANSITION: 0.0, REEL_IN: 0.0}
    time_in = {TRACTION: 0.0, TRANSITION: 0.0, REEL_IN: 0.0}
    # the steps at which traction began again, and the winch's energy and the motors' work then
    cycle_starts, cycle_energy, cycle_tapes = [], [], []
    force = float(cycle.ground_force[0])
    band = c.reel_in_force if c.reel_in_reference_wind is None else \
        c.reel_in_force * (float(np.linalg.norm(wind)) / c.reel_in_reference_wind) ** 2
    for i in range(n_steps):
        if i % int(round(1.0 / dt)) == 0:  # the tether's mass follows its length, once a second
            run.carry_tether(length)
        p, v = run.canopy()
        azimuth = math.degrees(math.atan2(p[1], p[0]))
        elevation = math.degrees(math.atan2(p[2], math.hypot(p[0], p[1])))
        if phase == TRACTION and length >= c.max_length:
            phase = TRANSITION
        elif phase == TRANSITION and elevation >= c.transition_elevation:
            phase = REEL_IN
        elif phase == REEL_IN and length <= c.min_length:
            phase = TRACTION
            side = 1.0 if azimuth >= 0.0 else -1.0  # towards the kite's own side, unless past the switch
            cycle_starts.append(i)
            cycle_energy.append(sum(energy.values()))
            cycle_tapes.append(tapes.motors)
        if policy is not None and i % control_every == 0:
            o = policy(i * dt, v3_readings(p, v, force, phase, length - c.min_length, speed)[None])
            steer_out, depower_out = float(o[0, 0]), float(o[0, 1])
        if phase == REEL_IN:
            wanted = -c.reel_in_speed * min(1.0, max(0.0, 2.0 - force / band))
            depower_in[i] = c.depower_retraction
        else:  # traction and the powered climb of the transition: the reel-out law
            wanted = reel_out_law(force, c.force_low, c.force_high, c.speed_at_high, c.max_reel_in_speed)
            depower_in[i] = c.depower_traction
        if policy is not None:
            depower_in[i] = min(1.0, max(0.0, depower_in[i] + 2.0 * depower_out * depower_authority))
            if control == "network":
                steering_in[i] = 2.0 * steer_out * c.steering_limit
            else:
                offset_in[i] = 2.0 * steer_out * c.steering_limit
        if phase == TRACTION:
            if side * azimuth > c.switch_azimuth:
                side = -side
            # from high in the window (after the reel-in) across and down, not straight down the middle
            high = elevation > c.target_elevation + c.descent_band
            target_in[i] = _direction(side * (c.descent_azimuth if high else c.target_azimuth),
                                      elevation - c.descent_band if high else c.target_elevation)
        else:
            target_in[i] = _direction(0.0, c.retraction_elevation)
        speed += min(max(wanted - speed, -c.acceleration * dt), c.acceleration * dt)
        speed = min(max(speed, -c.max_reel_in_speed), c.max_reel_out_speed)
        length += speed * dt
        length_in[i] = length
        run.step(i)
        tapes.before(i)
        if watch is not None:
            watch.before(i)
        stopped = sim.advance()
        if watch is not None:
            watch.after(i)
        tapes.after(i)
        force = run.ground_force
        energy[phase] += force * speed * dt
        time_in[phase] += dt
        if i % every == 0:
            rec["time"].append(i * dt)
            rec["phase"].append(phase)
            rec["length"].append(length)
            rec["reel_speed"].append(speed)
            rec["force"].append(force)
            rec["position"].append(p)
            rec["steering"].append(run.steering)
            rec["depower"].append(depower_in[i])
            rec["velocity"].append(run.canopy()[1])
        if stopped or (max_cycles is not None and len(cycle_starts) >= max_cycles):
            break
    out = {k: np.asarray(v) for k, v in rec.items()}
    flown = (i + 1) * dt
    whole = None
    if len(cycle_starts) >= 2:  # whole cycles: from the first return to min_length to the last
        a, b = cycle_starts[0], cycle_starts[-1]
        whole = {"cycles": len(cycle_starts) - 1, "seconds": (b - a) * dt,
                 "power": (cycle_energy[-1] - cycle_energy[0]) / ((b - a) * dt),
                 "tape_power": (cycle_tapes[-1] - cycle_tapes[0]) / ((b - a) * dt)}
    out.update(crashed=bool(sim.crashed[0]), diverged=bool(sim.diverged[0]), seconds_flown=flown,
               wind_reference=float(np.linalg.norm(wind)), model_hash=kite.model_hash,
               phase_energy={name: energy[k] for k, name in ((TRACTION, "traction"), (TRANSITION, "transition"),
                                                              (REEL_IN, "reel_in"))},
               phase_time={name: time_in[k] for k, name in ((TRACTION, "traction"), (TRANSITION, "transition"),
                                                            (REEL_IN, "reel_in"))},
               phase_power={name: energy[k] / time_in[k] if time_in[k] > 0 else math.nan
                            for k, name in ((TRACTION, "traction"), (TRANSITION, "transition"), (REEL_IN, "reel_in"))},
               cycle_starts=np.asarray(cycle_starts) * dt, cycle_energy=np.asarray(cycle_energy), whole_cycles=whole,
               cycle_tapes=np.asarray(cycle_tapes),
               tapes={"motors": tapes.motors, "depower": tapes.depower, "steering": tapes.steering,
                      "net": float(tapes.net), "window": motor_window},
               energy=sum(energy.values()), final_length=length, gusts=None if gusts is None else gusts.name)
    return out


def _gusty(wind: np.ndarray, gusts, n_steps: int, dt: float, seed: int) -> np.ndarray:
    """(n_steps, 3) reference wind: `wind` (3,) at every step, or with `gusts`' relative speed and turn (fly)."""
    if gusts is None:
        return np.tile(wind, (n_steps, 1))
    if gusts.csv_path is not None or not gusts.phases:
        raise ValueError(f"gusts must be a wind of gust presets (gusty, light, storm, phases of them), not a "
                         f"recorded trace ({gusts.name})")
    trace = gusts.trace(n_steps, dt, seed)
    base = gusts.phases[0][0].base_speed
    scale = np.hypot(trace[:, 0], trace[:, 1]) / base
    turn = np.arctan2(trace[:, 1], trace[:, 0])
    c, s = np.cos(turn), np.sin(turn)
    return np.stack([scale * (c * wind[0] - s * wind[1]), scale * (s * wind[0] + c * wind[1]), np.zeros(n_steps)],
                    axis=1)
