"""A guided controller: a hand-written baseline's commands plus a network's.

The pumping task's option `guide` ('heading' or 'flightpath', kite_mj.baselines)
makes the ground station fly, each step,

    command = baseline(inputs) + network(inputs)     (then clipped to +-0.5)

so that a network whose outputs are all zero flies the baseline (to rounding:
the compiled arithmetic's last bits differ from numpy's, and a gusty flight
grows them), and evolution searches for corrections to it. This is issue 20's second, labelled
condition, "seeded from the baseline"; a residual policy in the sense of
Silver et al. ("Residual policy learning", 2018) and Johannink et al.
("Residual reinforcement learning for robot control", ICRA 2019). A DTRNN
whose genes are all 0 outputs exactly 0 (its command is sigmoid(0) - 0.5), so
an evolution started with small genes (EvolutionConfig.init_spread) starts
from a population of near-copies of the baseline.

`guide_commands` is the baselines' arithmetic compiled, so that the guided
network still flies in the task's one compiled step; tests/test_guide.py holds
it to the numpy classes, which stay the readable definition.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kite_mj.baselines import (AZIMUTH_INPUT, ELEVATION_INPUT, LENGTH_INPUT, PHASE_INPUT, FlightPathBaseline,
                               HeadingBaseline, course_angle, wrap_angle)
from kite_mj.sim import COMMAND_LIMIT

GUIDES = ("heading", "flightpath")  # PumpingConfig.guide's values besides "" (none)
# Per-kite filter state of a guide (N, len(GUIDE_STATE)): CourseEstimate's angles and rates, the side
# of the figure-eight, the flight-path baseline's depower latch, and whether the filters have started.
GUIDE_STATE = ("azimuth", "elevation", "azimuth_rate", "elevation_rate", "side", "depowered", "started")
AZ, EL, AZ_RATE, EL_RATE, SIDE, DEPOWERED, STARTED = range(len(GUIDE_STATE))
# The constants of guide_commands, in order.
GUIDE_PARAMS = ("flightpath", "timestep", "smoothing", "target_azimuth", "target_elevation", "switch_azimuth",
                "guard_elevation", "gain", "course_gain", "turn_per_steer", "min_speed", "min_length", "steer_limit",
                "climb_elevation", "hold_azimuth", "hold_rate", "hold_guard")


def make_guide(name: str, timestep: float, min_length: float, target_elevation: float = 0.0):
    """The baseline `name` (GUIDES) with its defaults, as the numpy class; target_elevation (rad) > 0 aims
    its turn points there instead (PumpingConfig.baseline_target_elevation)."""
    aim = {"target_elevation": target_elevation} if target_elevation else {}
    if name == "heading":
        return HeadingBaseline(timestep, **aim)
    if name == "flightpath":
        return FlightPathBaseline(timestep, min_length, **aim)
    raise ValueError(f"guide must be one of {', '.join(GUIDES)} (or empty: none), got {name!r}")


# The flight-path baseline's own constants, and the heading baseline's: each unused (0) by the other's law.
_FLIGHTPATH_ONLY = ("course_gain", "turn_per_steer", "min_speed", "min_length", "hold_guard")
_HEADING_ONLY = ("gain",)


def guide_params(baseline) -> np.ndarray:
    """GUIDE_PARAMS of a HeadingBaseline or FlightPathBaseline."""
    flightpath = isinstance(baseline, FlightPathBaseline)
    unused = _HEADING_ONLY if flightpath else _FLIGHTPATH_ONLY
    values = {"flightpath": float(flightpath), **{name: 0.0 for name in unused}}
    return np.array([values[name] if name in values else float(getattr(baseline, name)) for name in GUIDE_PARAMS])


def new_guide_state(n: int) -> np.ndarray:
    """(n, len(GUIDE_STATE)) a guide's state before its first reading (the baselines' reset())."""
    state = np.zeros((n, len(GUIDE_STATE)))
    state[:, SIDE] = 1.0  # the first target is at +target_azimuth
    return state


# the baselines' own angle helpers, compiled for scalars
_wrap = numba.njit(cache=True, nogil=True)(wrap_angle)
_course = numba.njit(cache=True, nogil=True)(course_angle)


@numba.njit(cache=True, nogil=True)
def guide_commands(x, state, params, flying, out):
    """The baseline's commands (N, 2) into out, from the task's inputs x (N, k) in SI units, for the
    kites still flying; state (N, len(GUIDE_STATE)) updated. The arithmetic of
    HeadingBaseline.__call__ (params[0] == 0) or FlightPathBaseline.__call__ (1), kite by kite."""
    flightpath = params[0] == 1.0
    dt, smoothing, target_azimuth, target_elevation, switch_azimuth, guard_elevation = (
        params[1], params[2], params[3], params[4], params[5], params[6])
    gain, course_gain, turn_per_steer, min_speed, min_length, steer_limit = (
        params[7], params[8], params[9], params[10], params[11], params[12])
    climb_elevation, hold_azimuth, hold_rate, hold_guard = params[13], params[14], params[15], params[16]
    share = min(1.0, dt / smoothing)
    for i in range(x.shape[0]):
        if not flying[i]:
            continue
        s = state[i]
        if s[STARTED] == 0.0:  # the filters start at the first reading
            s[AZ], s[EL], s[STARTED] = x[i, AZIMUTH_INPUT], x[i, ELEVATION_INPUT], 1.0
        before_az, before_el = s[AZ], s[EL]
        s[AZ] += share * (x[i, AZIMUTH_INPUT] - s[AZ])
        s[EL] += share * (x[i, ELEVATION_INPUT] - s[EL])
        s[AZ_RATE] += share * ((s[AZ] - before_az) / dt - s[AZ_RATE])
        s[EL_RATE] += share * ((s[EL] - before_el) / dt - s[EL_RATE])
        azimuth, elevation = s[AZ], s[EL]
        course = _course(azimuth, elevation, s[AZ_RATE], s[EL_RATE])

        if s[SIDE] * azimuth > switch_azimuth:
            s[SIDE] = -s[SIDE]
        wanted = _course(azimuth, elevation, s[SIDE] * target_azimuth - azimuth, target_elevation - elevation)
        retracting = x[i, PHASE_INPUT] > 0.5
        climbing = retracting and elevation < climb_elevation and not (flightpath and s[DEPOWERED] == 1.0)
        sinking = flightpath and retracting and s[DEPOWERED] == 1.0 and elevation < hold_guard
        if elevation < guard_elevation or climbing or sinking:
            wanted = 0.0
        if flightpath:
            length = min_length + x[i, LENGTH_INPUT]
            speed = length * math.hypot(s[AZ_RATE] * math.cos(elevation), s[EL_RATE])
            per_steer = -turn_per_steer * max(speed, min_speed)
            control = course_gain * _wrap(wanted - course) / per_steer
        else:
            control = -gain * _wrap(wanted - course)
        hold = hold_azimuth * azimuth + hold_rate * s[AZ_RATE]
        holding = retracting and not climbing
        s[DEPOWERED] = 1.0 if holding else 0.0
        steer = hold if holding and not sinking else control
        out[i, 0] = min(max(steer, -steer_limit), steer_limit)
        out[i, 1] = (1.0 if holding else 0.0) - COMMAND_LIMIT


@numba.njit(cache=True, nogil=True)
def add_guide(x, state, params, flying, scratch, command):
    """command (N, >= 2) += the guide's commands (steering, depower) for the kites still flying."""
    guide_commands(x, state, params, flying, scratch)
    for i in range(command.shape[0]):
        if flying[i]:
            command[i, 0] += scratch[i, 0]
            command[i, 1] += scratch[i, 1]


class SteeringResidual:
    """A figure-eight policy (the five Table 1 readings, one steering output) as a guided task's
    controller: its steering added to the guide's in both phases, nothing added to the depower. With
    no steering (`kite-mj fly --steer none`) the guided task flies its baseline alone."""

    def __init__(self, steering):
        self.steering = steering

    def reset(self, n_kites: int) -> None:
        self.steering.reset(n_kites)
        self.out = np.zeros((n_kites, 2))

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        self.out[:, 0] = self.steering(time, np.ascontiguousarray(inputs[:, :5]))
        return self.out
