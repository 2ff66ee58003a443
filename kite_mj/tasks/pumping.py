"""The pumping cycle: a winch that reels all four lines, depower, a ground station.

The field's working system (Loyd 1980; Fechner et al. 2015): the kite flies
crosswind while the winch reels out under high tension (the generator makes
power), then it is depowered and reeled in at low tension, again and again.

Per step, for each kite still flying (kernel `ground_station`):
  - the network's outputs, each in [-0.5, 0.5]: 0 steering, 1 depower, and
    with `outputs = 3`, 2 the traction reel-out factor. Steering and depower
    move through the paper's motor lag (kite_mj.sim.motor_gain);
  - the ground station, a two-phase state machine on the measured line length:
      traction   (phase 0): reel out at f * (wind speed at the ground station),
                 f = reel_out_factor (Loyd's optimum 1/3) or the network's,
                 scaled by the tension from 0 at traction_force to 1 at twice
                 it (a force limit as in WinchControllers.jl: the winch pays
                 out no line the kite does not pull hard for), until L_max;
      retraction (phase 1): reel in at reel_in_speed (or reel_in_wind_ratio x
                 wind speed, if that is less), scaled by the tension
                 from 0 at min_force to 1 at twice it (the lower force limit:
                 reeling in slack line would let the depowered kite overfly
                 the zenith and fall) and from 1 at retraction_force to 0 at
                 twice it (the upper force limit: reeling in raises the
                 tension), until L_min.
    The switch comes when the remaining length is the braking distance
    v^2 / (2 a) + |v| dt, so the length stays in [L_min, L_max] without
    reaching the drum's end stops (no transition phase:
    the network sees the phase and steers for it);
  - reel speed moves towards its set value by at most acceleration * dt and
    stays within [-max_reel_in_speed, max_reel_out_speed];
  - line rest lengths: front L, rear L + rear trim + depower * depower_max
    +- steering * steer_length_difference (left longer for positive steering);
  - ground mechanical power P = (sum of line tensions) * dL / dt (the winch's:
    positive reeling out, negative reeling in) less the positive power the
    steering and depower motors spend pulling rear line in under tension
    (rear tensions times their rest lengths' shortening beyond the winch's;
    a motor that lets line out under tension gains nothing); energy is its
    sum times dt. The record keeps both parts (winch_power, actuator_power).
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from kite_mj.controllers import SENSOR_SCALE, network_outputs, network_step
from kite_mj.guide import GUIDES, add_guide, guide_params, make_guide, new_guide_state
from kite_mj.sensors import SENSOR_NAMES
from kite_mj.sim import COMMAND_LIMIT, SimState, motor_gain, push, sense
from kite_mj.tether import line_drag_forces


REEL_OUT_LAWS = ("factor", "force")  # PumpingConfig.reel_out_law; index = the kernel's number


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
    # Force limits (total line tension, N), each with a ramp to full speed at
    # twice it: in traction the winch pays out no line below traction_force,
    # in retraction it reels in none below min_force (slack line). With
    # owed_force = traction_force every winch movement is a gain or a loss
    # of the kite's own making: reeling out pays (T - 200 N) dL, reeling in
    # repays (200 N - T) dL. Measured: with one 100 N limit in both phases
    # the fitness had no slope from hovering (every seed sat at 0 W: reeling
    # out a hovering kite at 180 N lost against the 200 N owed).
    traction_force: float = 200.0
    # Fitness cost of a crash or divergence, W for the unflown rest of the
    # trial; 0 would be the paper's rule (a crashed trial keeps what it made).
    # Measured before fitness counted whole cycles only: with 0 both seeds
    # tried converged in 200 generations on diving into the ground at full
    # power (100 W champions crashing on 10 of 10 fresh traces); with 1000 W
    # no trial of five seeds made more than 18-36 W in 23-54 generations (they
    # hovered: no dive that might crash ever paid). 150 W keeps a gradient
    # towards surviving longer for a population that has not yet closed a
    # cycle, while crashing is never free.
    crash_penalty: float = 150.0
    # A further cost, W, charged in full on every crashed or diverged flight
    # whenever it ends: above any power difference between two flights
    # (a few hundred W here), it makes a survivor win every tournament
    # against a crasher on the same trace, while crashers are still ranked by
    # crash_penalty's time rule. 0 (the default): crash_penalty alone, under
    # which a late crash is nearly free (at 170 s it costs 8 W plus the 10 s
    # not flown) and the five default evolutions kept champions crashing on
    # 5-20 % of unseen traces. Used by the safety stage of
    # the pumping task's second stage (further_stages below).
    crash_cost: float = 0.0
    # Line out at the end of a trial is owed: the fitness charges it at this
    # total tension (N), the traction force limit, so a kite gains in
    # traction only above it and retracting below it repays. At whole-cycle
    # ends nothing is owed. Measured: counting the unfinished cycle free,
    # evolution reeled out slowly at 90 N and never retracted (12 W);
    # counting whole cycles only, no trial of three seeds closed a cycle in
    # 16-24 generations: fitness 0 everywhere, no gradient. With this charge
    # seeds 1-2 learned one crosswind power stroke, then parked short of
    # max_length, while the retraction had its lower force limit only
    # (results/pumping/lower-limit-retraction/).
    owed_force: float = 200.0
    # Retraction: reel-in speed, m/s (half the 8 m/s wind), inside a band of
    # total tension: from 0 at min_force to full at twice it (no slack line
    # taken in), and from full at retraction_force down to 0 at twice it (the
    # upper force limit of a force-controlled winch, as WinchControllers.jl's
    # lower/upper force controllers hold the tension; without it reeling in
    # raises the apparent wind, so the tension, so the reel-in speed: a
    # runaway). Measured (the seed-2 champion of the lower-limit-only design
    # (results/pumping/lower-limit-retraction/), its stroke cut at 45 m, 6
    # gusty traces of 180 s): lower limit 100 N only: retraction tension
    # 6.7 kN median and a crash on 6 of 6; this band (30 N, 150 N): 0.8 whole
    # cycles per flight, crash on 2 of 6. Earlier: reeling in regardless
    # (4 m/s, or full speed below 150 N slowing to 0 at 300 N) pulled every
    # scripted kite over the zenith on slack lines after one cycle. inf
    # switches the upper limit off.
    reel_in_speed: float = 4.0
    min_force: float = 30.0
    retraction_force: float = 150.0
    # The ground station of real systems (issue 20), off by default (the task's first design above):
    # reel_out_law 'factor' is that design's f x wind law; 'force' is the force-controlled winch of
    # WinchControllers.jl (calc_vro, its default 'piecewise' mode), whose speed depends on the measured
    # tension alone (reel_out_law): v = speed_at_high * sqrt((F - force_low) / (force_high - force_low)),
    # up to max_reel_out_speed above force_high; below force_low its lower force controller reels in, up
    # to full speed at zero force (down to min_length). Settings: KiteControllers.jl's Hydra 10
    # (10.18 m^2, data/wc_settings.yaml: f_low 350 N, f_high 3800 N, vf_max 2.75 m/s), the forces
    # scaled by this kite's 7.35 m^2 (the quasi-steady force scales with the area; the speed of the
    # optimal law v = sqrt(F / K) / 2, K the force per squared wind, does not).
    reel_out_law: str = "factor"
    force_low: float = 250.0
    force_high: float = 2750.0
    speed_at_high: float = 2.75
    # A reel-in band that scales with the wind: retraction_force x (v / retraction_reference_wind)^2,
    # v the anemometer's wind, so the band follows the dynamic pressure the depowered kite pulls with
    # (Luchsinger 2013's reel-in force is q A C_D,i (1 + 2 f cos b + f^2); KiteControllers.jl holds a
    # fixed f_reelin). 0: the fixed band above.
    retraction_reference_wind: float = 0.0
    # A reel-in speed that follows the wind: at most reel_in_wind_ratio x the anemometer's wind (and never
    # above reel_in_speed); 0: off. Why: a depowered kite that keeps lift holds the window's downwind side
    # only while its reel-in factor v_in / v_w stays below 1 / kappa, kappa its depowered L/D
    # (kite_mj.references), so a fixed reel-in speed that is safe at 8 m/s carries it over the zenith in a
    # lull. 0.28: the paper kite's measured bound at 8 m/s, 2.25 m/s (docs/power.md, "Depower").
    reel_in_wind_ratio: float = 0.0
    # A transition phase: after the reel-out the winch holds still for transition_time s (the
    # quasi-steady model of Schelbergen & Schmehl 2020 holds zero reel speed in transitions;
    # KiteControllers.jl lets the kite climb to its reel-in elevation first) while the network or
    # baseline sees the retraction phase; 0: none.
    transition_time: float = 0.0
    # A stalled stroke ends: in traction, once the winch has paid out no line for stall_time s with line
    # out beyond min_length, the retraction begins as at max_length; 0: off (the stroke ends at
    # max_length only). A rule of ours, not a cited one: real stations end the reel-out on length (and
    # some on time). Measured without it (results/pumping-net, seed 5's champion, the first test
    # trace): the kite pulled to 45.3 m in 57 s, then flew below the 200 N traction force (median 86 N),
    # parked 4.7 m short of max_length, so no retraction and no whole cycle ever began.
    stall_time: float = 0.0
    # A guided controller (kite_mj.guide): 'heading' or 'flightpath' adds that hand-written baseline's
    # commands to the controller's, whatever the controller (a network of zero outputs then flies the
    # baseline: issue 20's condition seeded from the baseline); "": none, the controller flies alone.
    guide: str = ""
    # The hand-written baselines' target elevation, rad: their turn points' (kite_mj.baselines), for the task's
    # baselines (kite-mj fly --steer heading|flightpath) and a guide; 0 keeps each one's own, 0.8 rad (46 deg).
    # Measured: aimed at 0.5 rad on a 50-100 m stroke, the flight-path baseline reaches the ideal cycle's
    # power factor, where on 25-50 m 0.7 rad crashed all 5 tuning flights (docs/pumping.md, "Where the traction power
    # goes").
    baseline_target_elevation: float = 0.0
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
        if not self.owed_force >= 0:
            problems.append(f"owed_force must be >= 0 N, got {self.owed_force}")
        for name in ("crash_penalty", "crash_cost"):
            if not getattr(self, name) >= 0:
                problems.append(f"{name} must be >= 0 W, got {getattr(self, name)}")
        for name in ("max_reel_out_speed", "max_reel_in_speed", "acceleration", "min_force", "traction_force",
                     "reel_in_speed", "retraction_force", "max_reel_out_factor", "shear_reference_height",
                     "line_diameter", "line_drag_coefficient"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        if self.reel_out_law not in REEL_OUT_LAWS:
            problems.append(f"reel_out_law must be one of {', '.join(REEL_OUT_LAWS)}, got {self.reel_out_law!r}")
        if not 0 <= self.force_low < self.force_high:
            problems.append(f"need 0 <= force_low < force_high, got {self.force_low}, {self.force_high}")
        for name in ("speed_at_high", "retraction_reference_wind", "reel_in_wind_ratio", "transition_time",
                     "stall_time"):
            if not getattr(self, name) >= 0:
                problems.append(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0 <= self.reel_out_factor <= 1:
            problems.append(f"reel_out_factor must be in [0, 1], got {self.reel_out_factor}")
        if not 2 * self.min_force <= self.retraction_force:
            problems.append(f"the reel-in band needs 2 * min_force <= retraction_force (full speed between them), "
                            f"got {self.min_force}, {self.retraction_force}")
        if self.reel_in_speed > self.max_reel_in_speed:
            problems.append("reel_in_speed must not exceed max_reel_in_speed")
        if not 0 <= self.depower_max < self.min_length / 2:
            problems.append(f"depower_max must be in [0, min_length / 2), got {self.depower_max}")
        if not (self.baseline_target_elevation == 0 or 0.35 < self.baseline_target_elevation < math.pi / 2):
            problems.append(f"baseline_target_elevation must be 0 (the baselines' own) or in (0.35, pi/2) rad, above "
                            f"their guard elevation, got {self.baseline_target_elevation}")
        if self.guide and self.guide not in GUIDES:
            problems.append(f"guide must be one of {', '.join(GUIDES)} or empty (none), got {self.guide!r}")
        if self.guide and self.outputs != 2:
            problems.append("a guide steers and depowers: it needs outputs = 2 (the baselines set no reel-out "
                            f"factor), got {self.outputs}")
        if self.outputs not in (2, 3):
            problems.append(f"outputs must be 2 (steering, depower) or 3 (plus reel-out factor), got {self.outputs}")
        if not 0 <= self.shear < 1:
            problems.append(f"shear must be in [0, 1), got {self.shear}")
        if problems:
            raise ValueError("invalid pumping config: " + "; ".join(problems))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# Columns of a PumpingRun's state (N, len(STATE)): the ground station's and
# its bookkeeping, kept in one array so the compiled step takes one argument.
# banked_energy is the energy at the end of the last whole cycle (the last
# return to L_min): line paid out and not yet reeled back is energy owed.
# power is the ground station's net mechanical power: the winch's (winch_power) less the positive
# power its steering and depower motors spend (actuator_power; energy an actuator receives is lost in
# its brake: neither may generate, kite_mj.energy books the same), so the energies are net too.
STATE = ("steer", "depower", "length", "speed", "phase", "power", "tension", "energy", "traction_energy",
         "retraction_energy", "traction_time", "retraction_time", "cycles", "banked_energy", "winch_power",
         "actuator_power", "step_length", "step_depower", "step_steer", "cycle_closed", "transition_left",
         "stalled_time")
(STEER, DEPOWER, LENGTH, SPEED, PHASE, POWER, TENSION, ENERGY, TRACTION_ENERGY, RETRACTION_ENERGY, TRACTION_TIME,
 RETRACTION_TIME, CYCLES, BANKED_ENERGY, WINCH_POWER, ACTUATOR_POWER, STEP_LENGTH, STEP_DEPOWER, STEP_STEER,
 CYCLE_CLOSED, TRANSITION_LEFT, STALLED_TIME) = range(len(STATE))
# ground_station sets the step's controls (the step_* columns: this step's reel-out, and the depower and
# steering motors' moves) from the tensions it measured; book_step, after MuJoCo's step, books their work
# with the tensions that acted during it (implicit lines: finish_lines'; the others: the same ones).
# Order of the ground station's constants (PumpingRun.params).
PARAMS = ("dt", "gain", "throw", "depower_max", "reel_out_factor", "max_factor", "n_outputs", "min_force",
          "reel_in_speed", "max_out", "max_in", "acceleration", "min_length", "max_length", "rear_offset",
          "traction_force", "retraction_force", "reel_out_law", "force_low", "force_high", "speed_at_high",
          "retraction_reference_wind", "transition_time", "stall_time", "reel_in_wind_ratio")


@numba.njit(cache=True, nogil=True)
def _unit(x):
    """x clipped to [0, 1]: the share of full reel speed a force ramp allows."""
    return min(1.0, max(0.0, x))


@numba.njit(cache=True, nogil=True)
def reel_out_law(force, force_low, force_high, speed_at_high, max_reel_in_speed):
    """WinchControllers.jl's reel-out set speed, m/s, at the measured force `force` N (calc_vro, its
    'piecewise' mode): speed_at_high sqrt((F - force_low) / (force_high - force_low)) above force_low;
    below it the lower force controller, which holds force_low (a PI there; here its proportional part,
    full reel-in at zero force)."""
    if force >= force_low:
        return speed_at_high * math.sqrt((force - force_low) / (force_high - force_low))
    return -max_reel_in_speed * (force_low - force) / force_low


@numba.njit(cache=True, nogil=True)
def ground_station(command, flying, wind, tensions, params, front_ids, rear_ids, state, tendon_range):
    """One step of the module docstring's ground station for N kites.

    command (N, n_outputs) network outputs, clipped in place; flying (N,);
    wind (N, 3) m/s at the ground station; tensions (N, 4) N; params as
    PARAMS; state (N, len(STATE)), updated; tendon_range (N, ntendon, 2):
    the lines' rest lengths are written.
    """
    (dt, gain, throw, depower_max, reel_out_factor, max_factor, n_outputs, min_force, reel_in_speed, max_out, max_in,
     acceleration, min_length, max_length, rear_offset, traction_force, retraction_force) = (
        params[0], params[1], params[2], params[3], params[4], params[5], int(params[6]), params[7], params[8],
        params[9], params[10], params[11], params[12], params[13], params[14], params[15], params[16])
    force_law, force_low, force_high, speed_at_high, reference_wind, transition_time, stall_time, wind_ratio = (
        params[17] == 1.0, params[18], params[19], params[20], params[21], params[22], params[23], params[24])
    for i in range(command.shape[0]):
        s = state[i]
        if not flying[i]:
            continue
        for k in range(n_outputs):
            command[i, k] = min(max(command[i, k], -COMMAND_LIMIT), COMMAND_LIMIT)
        steer, depower = s[STEER], s[DEPOWER]
        s[STEER] += gain * (command[i, 0] - s[STEER])
        s[DEPOWER] += gain * (command[i, 1] + COMMAND_LIMIT - s[DEPOWER])

        factor = reel_out_factor if n_outputs < 3 else (command[i, 2] + COMMAND_LIMIT) * max_factor
        total = tensions[i, 0] + tensions[i, 1] + tensions[i, 2] + tensions[i, 3]
        wind_speed = math.sqrt(wind[i, 0] * wind[i, 0] + wind[i, 1] * wind[i, 1])  # the anemometer
        speed, length, phase = s[SPEED], s[LENGTH], s[PHASE]
        # the discrete stopping distance at acceleration a from speed v, with one step to spare
        braking = speed * speed / (2.0 * acceleration) + abs(speed) * dt
        retracting = phase == 1.0
        stalled = stall_time > 0.0 and s[STALLED_TIME] >= stall_time and length - min_length > braking + 1e-9
        if phase == 0.0 and ((speed >= 0.0 and max_length - length <= braking + 1e-9) or stalled):
            phase = 1.0
            s[TRANSITION_LEFT] = transition_time
        elif phase == 1.0 and speed <= 0.0 and length - min_length <= braking + 1e-9:
            phase = 0.0
        # force limits: no line paid out below traction_force; none taken in below min_force (slack)
        # nor above twice retraction_force (runaway)
        if phase == 0.0 and force_law:
            target = reel_out_law(total, force_low, force_high, speed_at_high, max_in)
        elif phase == 0.0:
            target = factor * wind_speed * _unit(total / traction_force - 1.0)
        elif s[TRANSITION_LEFT] > 0.0:  # the transition: the winch holds
            target = 0.0
            s[TRANSITION_LEFT] -= dt
        else:
            band = retraction_force
            if reference_wind > 0.0:
                band *= (wind_speed / reference_wind) ** 2
            cap = min(reel_in_speed, wind_ratio * wind_speed) if wind_ratio > 0.0 else reel_in_speed
            target = -cap * _unit(total / min_force - 1.0) * _unit(2.0 - total / band)
        step = acceleration * dt
        speed += min(max(target - speed, -step), step)
        speed = min(max(speed, -max_in), max_out)
        before = length
        length += speed * dt
        if length > max_length or length < min_length:  # the drum's end stops
            length = min(max(length, min_length), max_length)
            speed = 0.0
        s[SPEED], s[LENGTH], s[PHASE], s[TENSION] = speed, length, phase, total
        s[STALLED_TIME] = s[STALLED_TIME] + dt if phase == 0.0 and speed <= 0.0 else 0.0
        s[STEP_LENGTH], s[STEP_DEPOWER], s[STEP_STEER] = length - before, s[DEPOWER] - depower, s[STEER] - steer
        s[CYCLE_CLOSED] = 1.0 if phase == 0.0 and retracting else 0.0  # back at L_min: a whole cycle
        for k in range(2):
            tendon_range[i, front_ids[k], 1] = length
        rear = length + rear_offset + s[DEPOWER] * depower_max
        tendon_range[i, rear_ids[0], 1] = rear + throw * s[STEER]
        tendon_range[i, rear_ids[1], 1] = rear - throw * s[STEER]


@numba.njit(cache=True, nogil=True)
def book_step(state, tensions, flying, params):
    """After MuJoCo's step: the ground station's net power and energies for N kites from the tensions
    (N, 4) N that acted during it. The winch receives total tension x reel-out; the depower and
    steering motors moved the rear lines' rest lengths by dD +- dS beyond the winch's, which costs
    work only when they pull line in under tension (energy spent, never gained: a motor letting line
    out under tension is braked). flying (N,): the kites that flew the step."""
    dt, throw, depower_max = params[0], params[2], params[3]
    for i in range(state.shape[0]):
        s = state[i]
        if not flying[i]:
            s[POWER] = s[WINCH_POWER] = s[ACTUATOR_POWER] = 0.0
            continue
        total = tensions[i, 0] + tensions[i, 1] + tensions[i, 2] + tensions[i, 3]
        rear_sum, rear_difference = tensions[i, 2] + tensions[i, 3], tensions[i, 2] - tensions[i, 3]
        spent = (max(0.0, -rear_sum * s[STEP_DEPOWER] * depower_max)
                 + max(0.0, -rear_difference * s[STEP_STEER] * throw))
        winch = total * s[STEP_LENGTH] / dt
        power = winch - spent / dt
        s[POWER], s[WINCH_POWER], s[ACTUATOR_POWER] = power, winch, spent / dt
        s[ENERGY] += power * dt
        if s[PHASE] == 0.0:
            s[TRACTION_ENERGY] += power * dt
            s[TRACTION_TIME] += dt
            if s[CYCLE_CLOSED] == 1.0:
                s[CYCLES] += 1.0
                s[BANKED_ENERGY] = s[ENERGY]
        else:
            s[RETRACTION_ENERGY] += power * dt
            s[RETRACTION_TIME] += dt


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


# The ground station of real systems (issue 20; docs/power.md): WinchControllers.jl's force-controlled
# reel-out and a reel-in band scaled with the wind's dynamic pressure, as PumpingConfig options (on the
# command line: --task-option reel_out_law=force --task-option retraction_reference_wind=8).
FIELD_STATION = {"reel_out_law": "force", "retraction_reference_wind": 8.0}

# The first seed of the held-out test traces (wind and noise): far above any seed
# that training or the champion choice draws (kite_mj.evolve).
TEST_SEED = 4 * 10**9

# The pumping task's inputs: the paper's Table 1 readings, then what the
# ground station knows of its winch (exact: an encoder, no noise).
INPUT_NAMES = SENSOR_NAMES + ("phase", "reeled_out_length", "reel_speed")
# phase is 0 or 1; reeled-out length L - L_min is 0-25 m; reel speed a few m/s.
INPUT_SCALE = np.concatenate([SENSOR_SCALE, [1.0, 25.0, 8.0]])
# Per-step record fields (T, N) of a pumping flight, from the state columns.
RECORD_FIELDS = {"line_length": LENGTH, "reel_speed": SPEED, "phase": PHASE, "steer": STEER, "depower": DEPOWER,
                 "winch_power": WINCH_POWER, "actuator_power": ACTUATOR_POWER,
                 "winch_tension": TENSION, "power": POWER}
SUMMARY_FIELDS = ("energy", "traction_energy", "retraction_energy", "cycles", "traction_time", "retraction_time",
                  "banked_energy", "length")


@dataclasses.dataclass(frozen=True)
class PumpingTask:
    """Pumping-cycle power (module docstring), as a kite_mj.tasks task."""

    config: PumpingConfig = PumpingConfig()
    name = "pumping"
    # geometry.KITES: elastic lines on the line model that makes no energy (docs/energy.md); the
    # results and champions evolved before it flew "pumping", whose lines made energy at each snap.
    kite = "pumping-implicit"
    default_seconds = 180.0  # 10-12 cycles of 15-20 s
    # The champion has the most successful flights (champion_success) less
    # crashed ones, then the best mean fitness. Crashes are rare events: a
    # final genome that crashes on 10 % of traces shows none on 10 traces
    # with probability 0.35, on 30 with 0.04. Measured (seed 2's final
    # population, 20 fresh traces): the member chosen on the first 10 (no
    # crash there, 189 W) crashed on 2 of the 20; four members crashed on
    # none. Choosing the fewest crashes on 30 traces picked safe members that
    # close no cycle (seeds 3 and 4: 0 W of whole cycles on the test traces);
    # the most successes alone picked, for seed 1, a member with 1 success
    # and 29 crashes over safe ones with none.
    champion_traces = 30
    # Evolution after the first stage's 200 generations (kite_mj.stages): 100
    # more from its final population with a crash cost, under which a
    # survivor beats a crasher on the same trace. Measured (docs/pumping.md):
    # the two stages met the task's bar on 3 of 5 seeds, the first alone on 1.
    further_stages = ({"generations": 100, "task_options": {"crash_cost": 500.0}},)
    success_meaning = "with positive whole-cycle energy and no crash"
    fitness_kinds = ("power",)
    input_names = INPUT_NAMES
    input_scale = INPUT_SCALE

    @property
    def n_outputs(self) -> int:
        return self.config.outputs

    def fit_geometry(self, geometry):
        """The kite geometry this task flies: its lines at min_length, where the winch starts a flight (so
        --task-option min_length=50 builds a kite on 50 m lines, a model of its own hash; the 25 m kites of
        the default 25 m stroke are unchanged). The scripts that build a pumping kite do the same."""
        if geometry.line_length == self.config.min_length:
            return geometry
        return dataclasses.replace(geometry, line_length=self.config.min_length)

    @property
    def options(self) -> dict:
        """The config's fields that differ from the defaults (what a controller file records)."""
        default = PumpingConfig()
        return {k: v for k, v in self.config.to_dict().items() if getattr(default, k) != v}

    def start(self, sim: SimState) -> "PumpingRun":
        return PumpingRun(self.config, sim)

    def fitness(self, flight, kind: str = "power") -> np.ndarray:
        """(N,) W: mean net mechanical power over the trial with the line
        still out owed: (energy - owed_force * (L_end - L_min)) over the full
        trial time (at a whole cycle's end, the cycles' energy), minus
        crash_penalty times the share of the trial a crashed or diverged kite
        did not fly (L_end: where it crashed) and crash_cost."""
        if kind != "power":
            raise ValueError(f"the pumping task's fitness is 'power', got {kind!r}")
        seconds = flight.n_steps * flight.timestep
        s, c = flight.task_summary, self.config
        power = (s["energy"] - c.owed_force * (s["length"] - c.min_length)) / seconds
        failed = flight.crashed | flight.diverged
        lost = 1.0 - flight.steps_flown / flight.n_steps
        return power - np.where(failed, c.crash_penalty * lost + c.crash_cost, 0.0)

    # The held-out verdict a grid cell reports (kite_mj.grid) and what it means.
    verdict_key = "positive_without_crash"
    bar = "positive power, no crash"
    fitness_unit = "W"  # net power of whole cycles
    # The reported bar (results/pumping*/REPORT.md): whole-cycle power > 0 and no crash on each of the
    # first BAR_TRACES held-out flights.
    bar_traces = 10

    def meets_bar(self, assessment: dict) -> bool:
        """The held_out assessment's first bar_traces flights all succeeded (kite_mj.power.succeeded)."""
        from kite_mj.power import succeeded

        return all(succeeded(f) for f in assessment["flights"][:self.bar_traces])

    def held_out(self, kite, spec, genome, traces: int, seconds: float, qpos0=None) -> dict:
        """Net power on unseen gusty traces of the trial's length, seeded from TEST_SEED, from the start pose
        qpos0 (None: the zenith)."""
        from kite_mj.power import assess_pumping
        from kite_mj.wind import parse_wind

        return assess_pumping(kite, spec, genome, self, parse_wind("gusty"), traces, seconds, first_seed=TEST_SEED,
                              qpos0=qpos0)

    def assessment_lines(self, kite, spec, genome, wind, traces: int, seconds: float, progress=None,
                         qpos0=None) -> list[str]:
        """kite-mj assess: the controller on `traces` fresh traces of `wind`, its power and cycles, from the
        start pose qpos0 (None: the zenith)."""
        from kite_mj.power import assess_pumping, assessment_lines

        if spec.n_inputs != len(self.input_names):
            raise ValueError(f"a controller with {spec.n_inputs} inputs is not a pumping controller; "
                             "fly it with kite-mj fly --task pumping for the baseline")
        return assessment_lines(assess_pumping(kite, spec, genome, self, wind, traces, seconds, progress=progress,
                                               qpos0=qpos0))

    def adapt(self, policy, what: str, spec=None):
        """A figure-eight steering (5 inputs) flies as the hand-made baseline: it steers in traction,
        neutral steering and full depower in retraction (kite_mj.baselines); on a guided task its
        steering is added to the guide's (kite_mj.guide.SteeringResidual)."""
        if spec is not None and spec.n_inputs != 5:
            return policy, what
        if self.config.guide:
            from kite_mj.guide import SteeringResidual

            return SteeringResidual(policy), (f"{what}, added to the {self.config.guide} baseline's commands "
                                              "(task option guide)")
        from kite_mj.baselines import FigureEightBaseline

        return FigureEightBaseline(policy), (f"{what} in traction; neutral steering and full depower in "
                                             "retraction (the pumping baseline)")

    def baseline(self, name: str, kite):
        """The hand-written baseline `name` (kite_mj.baselines): 'heading' or 'flightpath', built as a guide
        is (kite_mj.guide.make_guide: the defaults, aimed at baseline_target_elevation if set)."""
        if self.config.guide:
            raise ValueError(f"this pumping task adds the {self.config.guide} baseline to its controller's "
                             "commands (guide); fly a baseline on a task without a guide")
        what = {"heading": "the heading baseline", "flightpath": "the flight-path baseline"}
        if name not in what:
            raise ValueError(f"the pumping task's baselines are 'heading' and 'flightpath', got {name!r}")
        c = self.config
        return (make_guide(name, kite.timestep, c.min_length, c.baseline_target_elevation),
                f"{what[name]} (kite_mj.baselines)")

    def champion_success(self, flight) -> np.ndarray:
        """(N,) bool: the flight banked positive energy in whole cycles and did
        not crash or diverge (the issue's bar, flight by flight; power.succeeded
        is the same test on one analysed flight)."""
        return ~(flight.crashed | flight.diverged) & (flight.task_summary["banked_energy"] > 0)


class PumpingRun:
    """One flight's ground stations (N kites) on a SimState: the task's per-step hooks."""

    def __init__(self, config: PumpingConfig, sim: SimState):
        c, kite, n = config, sim.kite, sim.n
        g = kite.geometry
        if not c.min_length <= g.line_length <= c.max_length:
            raise ValueError(f"the kite's line_length {g.line_length} m must lie in the winch's range "
                             f"[{c.min_length}, {c.max_length}] m")
        self.config, self.kite, self.sim = c, kite, sim
        self.command_shape = (n, c.outputs)
        ids, rest = kite.line_tendon_ids, kite.line_rest_lengths
        values = {"dt": kite.timestep, "gain": motor_gain(kite.timestep), "throw": g.steer_length_difference,
                  "depower_max": c.depower_max, "reel_out_factor": c.reel_out_factor,
                  "max_factor": c.max_reel_out_factor, "n_outputs": c.outputs, "min_force": c.min_force,
                  "reel_in_speed": c.reel_in_speed, "max_out": c.max_reel_out_speed, "max_in": c.max_reel_in_speed,
                  "acceleration": c.acceleration, "min_length": c.min_length, "max_length": c.max_length,
                  "rear_offset": rest[2] - rest[0], "traction_force": c.traction_force,
                  "retraction_force": c.retraction_force, "reel_out_law": REEL_OUT_LAWS.index(c.reel_out_law),
                  "force_low": c.force_low, "force_high": c.force_high, "speed_at_high": c.speed_at_high,
                  "retraction_reference_wind": c.retraction_reference_wind, "transition_time": c.transition_time,
                  "stall_time": c.stall_time, "reel_in_wind_ratio": c.reel_in_wind_ratio}
        self.params = np.array([float(values[name]) for name in PARAMS])
        self.front_ids, self.rear_ids = ids[:2].copy(), ids[2:].copy()
        self.state = np.zeros((n, len(STATE)))
        self.x = np.zeros((n, len(INPUT_NAMES)))
        self.sheared = np.zeros((n, 3))
        # the guide (kite_mj.guide): the baseline's filters and constants
        self.guide_state = new_guide_state(n)
        guide = make_guide(c.guide, kite.timestep, c.min_length, c.baseline_target_elevation) if c.guide else None
        self.guide_params = guide_params(guide) if guide else np.zeros(0)
        self.reset(np.arange(n))
        sim.after_step_hook = self.book  # the step's work, booked with the tensions that acted
        # the kernels' groups: the ground station, the wind shear, the tethers' drag
        self.station = (self.params, self.front_ids, self.rear_ids, self.state, c.min_length, self.x)
        self.shear = (c.shear, c.shear_reference_height, self.sheared)
        self.drag = (c.tether_drag, float(g.air_density), c.line_drag_coefficient, c.line_diameter)
        self.guide = (bool(c.guide), self.guide_state, self.guide_params, np.zeros((n, 2)))

    def book(self) -> None:
        """After MuJoCo's step (kite_mj.sim: SimState.after_step): book_step for this run's kites."""
        book_step(self.state, self.sim.tensions, self.sim.flying, self.params)

    def reset(self, ids: np.ndarray) -> None:
        """Ground stations `ids` back at the start: line at the kite's length, nothing banked."""
        self.state[ids] = 0.0
        self.state[ids, LENGTH] = self.kite.geometry.line_length
        self.guide_state[ids] = new_guide_state(len(ids))

    @property
    def motor_position(self) -> np.ndarray:
        return self.state[:, STEER]  # the steering motor is the ground station's here

    @property
    def step_reward(self) -> np.ndarray:
        """(N,) W: the ground mechanical power of the last step."""
        return self.state[:, POWER]

    def inputs(self, readings: np.ndarray) -> np.ndarray:
        _inputs(readings, self.state, self.config.min_length, self.x)
        return self.x

    def actuate(self, command: np.ndarray, wind: np.ndarray) -> None:
        sim = self.sim
        if self.config.guide:  # the baseline's commands from this step's inputs, plus the controller's
            _, state, params, scratch = self.guide
            add_guide(self.x, state, params, sim.flying, scratch, command)
        ground_station(command, sim.flying, wind, sim.tensions, self.params, self.front_ids, self.rear_ids,
                       self.state, sim.tendon_range)

    def wind(self, wind: np.ndarray) -> np.ndarray:
        if self.config.shear == 0.0:
            return wind
        sheared_wind(self.sim.qpos, self.kite.reference_positions, wind, *self.shear)
        return self.sheared

    def add_forces(self, wind: np.ndarray) -> None:
        _tether_drag(self.sim.state, self.sim.lines, self.drag, wind)

    def record_arrays(self, n_steps: int) -> dict:
        return {name: np.zeros((n_steps, len(self.state))) for name in RECORD_FIELDS}

    def write_record(self, data: dict, step: int) -> None:
        for name, column in RECORD_FIELDS.items():
            data[name][step] = self.state[:, column]

    def compile(self, policy):
        """A step function for networks (NetworkPolicy.compiled_step): the hooks inputs .. add_forces in
        one compiled call (the same arithmetic); returns step(noise, wind) -> the outputs. None for
        other policies."""
        if not hasattr(policy, "compiled_step"):
            return None
        sim = self.sim
        groups = (sim.state, sim.lines, sim.aero, policy.compiled_step(), policy.outputs, self.station, self.shear,
                  self.drag, self.guide, sim.readings, sim.flying)
        outputs = policy.outputs

        def step(noise, wind):
            _closed_loop(*groups, noise, wind)
            return outputs

        return step

    def summary(self) -> dict:
        out = {name: self.state[:, STATE.index(name)].copy() for name in SUMMARY_FIELDS}
        out["cycles"] = out["cycles"].astype(np.int64)
        return out


@numba.njit(cache=True, nogil=True)
def _inputs(readings, state, min_length, out):
    """The network's inputs (INPUT_NAMES, SI units) from the readings and the winch state."""
    for i in range(readings.shape[0]):
        for k in range(readings.shape[1]):
            out[i, k] = readings[i, k]
        out[i, 5] = state[i, PHASE]
        out[i, 6] = state[i, LENGTH] - min_length
        out[i, 7] = state[i, SPEED]


@numba.njit(cache=True, nogil=True)
def _tether_drag(state, lines, drag, wind):
    """Add the tethers' lumped drag (kite_mj.tether) to qfrc_applied, if on."""
    on, air_density, drag_coefficient, diameter = drag
    if on:
        line_drag_forces(state[0], state[1], wind, lines[0], lines[1], lines[2], air_density, drag_coefficient,
                         diameter, state[2])


@numba.njit(cache=True, nogil=True)
def _closed_loop(state, lines, aero, network, outputs, station, shear, drag, guide, readings, flying, noise, wind):
    """The run's hooks for networks on the pumping task, as one compiled call."""
    sense(state, lines, noise, readings)
    params, front_ids, rear_ids, ground, min_length, x = station
    _inputs(readings, ground, min_length, x)
    scale, xs, ctrnn, w_in, w, theta, tau, dt, net_state, scratch, command = network
    network_step(x, scale, xs, ctrnn, w_in, w, theta, tau, dt, net_state, scratch, command)
    network_outputs(ctrnn, net_state, scratch, theta, command, outputs)
    guided, guide_state, guide_params, guide_scratch = guide
    if guided:
        add_guide(x, guide_state, guide_params, flying, guide_scratch, outputs)
    ground_station(outputs, flying, wind, state[5], params, front_ids, rear_ids, ground, state[4])
    here = wind
    exponent, height, sheared = shear
    if exponent != 0.0:
        sheared_wind(state[0], lines[0], wind, exponent, height, sheared)
        here = sheared
    push(state, lines, aero, here)
    _tether_drag(state, lines, drag, here)
