"""Hand-written pumping controllers: the baselines an evolved one must beat.

Both are rollout Policies on the pumping task: they read its inputs
(kite_mj.tasks.pumping.INPUT_NAMES: the Table 1 readings, then phase, reeled-out
length, reel speed) and return (N, 2) commands, steering and depower, each
in [-0.5, 0.5] (depower -0.5 is none, +0.5 the full depower_max).

  FigureEightBaseline  a figure-eight network's steering in traction, neutral
                       steering in retraction (the first baseline; the
                       paper's controllers do not fly the pumping kite long)
  HeadingBaseline      course control from the ground readings alone
  FlightPathBaseline   the same structure as KiteControllers.jl's flight-path
                       controller simplified: steering as a set course rate
                       divided by the speed, a depower latch in retraction
"""

from __future__ import annotations

import dataclasses

import numpy as np

from kite_mj.sim import COMMAND_LIMIT

PHASE_INPUT = 5  # kite_mj.tasks.pumping.INPUT_NAMES: 1 while retracting
LENGTH_INPUT = 6  # kite_mj.tasks.pumping.INPUT_NAMES: reeled-out length L - L_min, m
AZIMUTH_INPUT, ELEVATION_INPUT = 2, 3  # rad, kite_mj.sensors.SENSOR_NAMES


class FigureEightBaseline:
    """In traction a figure-eight controller's steering (from the five Table 1
    readings) and no depower; in retraction neutral steering (the kite drifts
    up to the zenith) and a fixed depower `retraction_depower` (0..1 of
    depower_max)."""

    def __init__(self, steering, retraction_depower: float = 1.0):
        if not 0 <= retraction_depower <= 1:
            raise ValueError(f"retraction_depower must be in [0, 1], got {retraction_depower}")
        self.steering = steering
        self.retraction_depower = retraction_depower

    def reset(self, n_kites: int) -> None:
        self.steering.reset(n_kites)
        self.out = np.zeros((n_kites, 2))

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        retracting = inputs[:, PHASE_INPUT] > 0.5
        steer = self.steering(time, np.ascontiguousarray(inputs[:, :5]))
        self.out[:, 0] = np.where(retracting, 0.0, steer)
        self.out[:, 1] = np.where(retracting, self.retraction_depower, 0.0) - COMMAND_LIMIT
        return self.out


def _check(baseline, what: str, positive: tuple) -> None:
    """A turn-point baseline's settings: `positive` > 0, the steering within the command range, the side
    switch before the target; one ValueError naming every problem."""
    problems = [f"{name} must be > 0, got {getattr(baseline, name)}" for name in positive
                if not getattr(baseline, name) > 0]
    if baseline.steer_limit > COMMAND_LIMIT:
        problems.append(f"steer_limit must be <= {COMMAND_LIMIT}, got {baseline.steer_limit}")
    if not 0 <= baseline.switch_azimuth <= baseline.target_azimuth:
        problems.append("need 0 <= switch_azimuth <= target_azimuth (the kite must pass the switch before "
                        f"its target), got {baseline.switch_azimuth}, {baseline.target_azimuth}")
    if problems:
        raise ValueError(f"invalid {what}: " + "; ".join(problems))


def wrap_angle(a):
    """a in (-pi, pi]."""
    return np.pi - (np.pi - a) % (2 * np.pi)


def course_angle(azimuth, elevation, azimuth_rate, elevation_rate):
    """The kite's course on the wind window, rad: 0 straight up (rising
    elevation), +pi/2 towards +azimuth, +-pi down. Rates in rad/s."""
    return np.arctan2(np.cos(elevation) * azimuth_rate, elevation_rate)


class CourseEstimate:
    """The course estimate both course-control baselines use (their `smoothing`, `timestep`, and the
    `angles` and `rates` their reset() clears): azimuth and elevation low-passed with time constant
    smoothing, their rates from the filtered values, filtered again."""

    def estimate(self, inputs: np.ndarray):
        """Update the filters with this step's readings; (N,) filtered azimuth, elevation (rad) and course."""
        share = min(1.0, self.timestep / self.smoothing)
        measured = inputs[:, [AZIMUTH_INPUT, ELEVATION_INPUT]]
        if self.angles is None:
            self.angles = measured.copy()
        before = self.angles.copy()
        self.angles += share * (measured - self.angles)
        self.rates += share * ((self.angles - before) / self.timestep - self.rates)
        azimuth, elevation = self.angles[:, 0], self.angles[:, 1]
        return azimuth, elevation, course_angle(azimuth, elevation, self.rates[:, 0], self.rates[:, 1])


@dataclasses.dataclass
class HeadingBaseline(CourseEstimate):
    """Course control from ground-measurable readings, the standard structure
    of hand-made crosswind controllers (a course estimate, a target, a
    proportional law), with hand-picked gains.

    Course: azimuth and elevation low-passed (time constant `smoothing`, the
    readings' 0.02 rad noise), their rates from the filtered values, filtered
    again; course_angle of those.
    Traction, no depower: fly towards the target (+-target_azimuth,
    target_elevation) on the current side, switching sides when the kite
    passes +-switch_azimuth (figure-eights, crosswind); below
    guard_elevation the target course is straight up. Steering
    = -gain * (target course - course), within +-steer_limit.
    Retraction: first, while the kite is below climb_elevation, no depower
    and the target course straight up (the switch at max_length finds it low
    and crosswind; depowered there it fell: 4 of 11 test-trace crashes before
    this climb); then full depower and a hold over the centre of the window,
    steering = hold_azimuth * azimuth + hold_rate * azimuth rate (a PD law on
    azimuth), within +-steer_limit; the kite sits at high elevation at low
    tension while the winch reels in.

    Signs, measured (tests/test_baselines.py): positive steering (left rear
    line longer) turns the course towards smaller course angles; from the
    zenith it carries the kite towards -azimuth. Hence the minus in the
    traction law and the plus in the hold law.

    Tuned on 5 gusty traces of 180 s (seeds 5e9.., apart from every test
    set), over gain 0.3/0.5, steer_limit 0.25/0.35, target_elevation
    0.8/1.0 and four hold gain pairs: steer_limit 0.35 crashed every flight
    within 10 s (the turn from the zenith), retraction by target point
    (the zenith as a target) looped at 250-1,200 N, above the winch's
    reel-in band, and closed no cycle in 180 s. The climb, on 8 tuning
    traces: none 5 crashes (286 W of whole cycles), climb_elevation 0.45 rad
    2 (314 W), 0.6 rad 1 (333 W), 0.8 rad 3, 1.0 rad 4 (guard_elevation 0.5
    instead of 0.35: no fewer crashes at any); keeping the hold law for the
    first 2 s of each traction crashed all 8, with or without the climb.
    """

    timestep: float
    gain: float = 0.5
    steer_limit: float = 0.25
    target_azimuth: float = 0.6  # rad, 34 deg
    target_elevation: float = 0.8  # rad, 46 deg
    switch_azimuth: float = 0.4  # rad
    guard_elevation: float = 0.35  # rad, 20 deg
    hold_azimuth: float = 1.5  # per rad
    hold_rate: float = 1.0  # per rad/s
    climb_elevation: float = 0.6  # rad, 34 deg
    smoothing: float = 0.1  # s

    def __post_init__(self):
        _check(self, "heading baseline", ("timestep", "gain", "steer_limit", "smoothing"))

    def reset(self, n_kites: int) -> None:
        self.angles = None  # filtered (azimuth, elevation), from the first reading
        self.rates = np.zeros((n_kites, 2))
        self.side = np.ones(n_kites)  # +1: the target is at +target_azimuth
        self.out = np.zeros((n_kites, 2))

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        azimuth, elevation, course = self.estimate(inputs)

        self.side = np.where(self.side * azimuth > self.switch_azimuth, -self.side, self.side)
        wanted = course_angle(azimuth, elevation, self.side * self.target_azimuth - azimuth,
                              self.target_elevation - elevation)
        retracting = inputs[:, PHASE_INPUT] > 0.5
        climbing = retracting & (elevation < self.climb_elevation)
        wanted = np.where((elevation < self.guard_elevation) | climbing, 0.0, wanted)
        traction = -self.gain * wrap_angle(wanted - course)
        hold = self.hold_azimuth * azimuth + self.hold_rate * self.rates[:, 0]

        holding = retracting & ~climbing
        steer = np.where(holding, hold, traction)
        limit = self.steering_limit(inputs, climbing)
        self.out[:, 0] = np.clip(steer, -limit, limit)
        self.out[:, 1] = np.where(holding, self.hold_depower(elevation), 0.0) - COMMAND_LIMIT
        return self.out

    def steering_limit(self, inputs: np.ndarray, climbing: np.ndarray):
        """The steering's bound this step: steer_limit (a variant may schedule it, scripts/tune_inboard_baseline.py)."""
        return self.steer_limit

    def hold_depower(self, elevation: np.ndarray):
        """The depower (0..1 of the throw) in the hold: full (a variant may hold the elevation with it)."""
        return 1.0


@dataclasses.dataclass
class FlightPathBaseline(CourseEstimate):
    """A flight-path controller in the style of KiteControllers.jl (Fechner's
    FlightPathController: course control towards attractor points, a turn-rate
    law inverted for the steering, a depowered retraction towards high
    elevation), simplified to what helped on this kite, from the pumping
    task's inputs alone (the Table 1 readings, phase, reeled-out length).

    Estimates: azimuth and elevation low-passed (time constant `smoothing`),
    their rates from the filtered values, filtered again; course =
    course_angle of those; line length L = min_length + reeled-out length;
    speed across the window v = L * sqrt(el_rate^2 + (az_rate cos el)^2).
    Traction, no depower: the target point (+-target_azimuth,
    target_elevation) on the current side, switching sides when the kite
    passes +-switch_azimuth (figure-eights); below guard_elevation the
    target course is straight up. The set course rate is course_gain times
    the course error, and the steering is that rate over the turn-rate law
    (course rate = -turn_per_steer * v * steering, KiteControllers.jl's
    c1 v_a u_s; turn_per_steer fitted below), v floored at min_speed:
    steering = -course_gain * error / (turn_per_steer * max(v, min_speed)),
    within +-steer_limit. Dividing by v makes the course loop's gain the
    same at any speed above min_speed (HeadingBaseline's fixed steering per
    rad of error turns a fast kite faster); the line length enters through
    v = L omega, which the angular rates alone understate on longer lines.
    Retraction: a powered climb on a straight-up course while below
    climb_elevation; then full depower and HeadingBaseline's PD hold on
    azimuth over the centre of the window (the kite parks high, as
    KiteControllers.jl's retraction steers for the zenith). Once depowered
    the kite stays depowered until the next traction (a latch: on longer
    strokes the parked kite sinks below climb_elevation, and powering up
    again there pulled 1.5-3 kN and crashed), and below hold_guard it is
    steered on a straight-up course instead of the hold (a depowered kite
    entering the hold low and fast looped under it and dived into the
    ground at 37 m/s).

    turn_per_steer: a least-squares fit of the course rate against -v_a *
    steering motor position, plus a gravity term and a constant, over the
    8 s of fast traction (angular speed above 0.4 rad/s) in 60 s of a
    HeadingBaseline flight (gusty 8 m/s, wind seed 5e9 + 7, 25-50 m): 0.46
    rad/m with no lag, 0.44 with a 0.1 s lag, R^2 0.62-0.66
    (scripts/fit_turn_law.py). Signs as HeadingBaseline's
    (tests/test_baselines.py).

    Tuning (docs/pumping.md, "The flight-path baseline", lists every variant
    and its result): 32 variants on the tuning traces (gusty 8 m/s, 180 s,
    seeds from 5e9; 5 traces each, the later ones 10-15), about 30 minutes,
    on the default and the field station. What did not help and is not
    here: KiteControllers.jl's great-circle course (from the zenith it aims
    the kite sideways, not down into the window: 4 of 5 flights crashed at
    launch), a heading estimate from the rear lines' elevation difference at
    low speed, feed-forward or forced-upward turns at the switch, an
    elevation look-ahead on the guard, a lower steering limit at low speed,
    and several retraction holds. On the 20 test traces it is no better than
    HeadingBaseline on 25-50 m strokes and better, but still crashing, on
    25-75 m (docs/pumping.md has the table).
    """

    timestep: float
    min_length: float  # m: the winch's shortest line (PumpingConfig.min_length)
    target_azimuth: float = 0.6  # rad, 34 deg: HeadingBaseline's
    target_elevation: float = 0.8  # rad, 46 deg
    switch_azimuth: float = 0.4  # rad
    guard_elevation: float = 0.35  # rad, 20 deg
    # 1/s: set course rate per rad of error; 2.64 = HeadingBaseline's 0.5 per rad at min_speed
    course_gain: float = 2.64
    turn_per_steer: float = 0.44  # rad/m (the fit above)
    min_speed: float = 12.0  # m/s
    steer_limit: float = 0.25  # HeadingBaseline's: 0.35 crashed every flight turning from the zenith
    climb_elevation: float = 0.6  # rad, 34 deg
    hold_azimuth: float = 1.5  # per rad
    hold_rate: float = 1.0  # per rad/s
    # rad, 29 deg: below it the depowered kite is steered on a straight-up course instead of the hold
    hold_guard: float = 0.5
    smoothing: float = 0.1  # s

    def __post_init__(self):
        _check(self, "flight-path baseline", ("timestep", "min_length", "course_gain", "turn_per_steer",
                                              "min_speed", "steer_limit", "smoothing"))

    def reset(self, n_kites: int) -> None:
        self.angles = None  # filtered (azimuth, elevation), from the first reading
        self.rates = np.zeros((n_kites, 2))
        self.side = np.ones(n_kites)  # +1: the target is at +target_azimuth
        self.depowered = np.zeros(n_kites, bool)  # the retraction's latch
        self.out = np.zeros((n_kites, 2))

    def speed(self, inputs: np.ndarray) -> np.ndarray:
        """(N,) m/s: the kite's speed across the window from the filtered rates and the line length."""
        elevation = self.angles[:, 1]
        length = self.min_length + inputs[:, LENGTH_INPUT]
        return length * np.hypot(self.rates[:, 0] * np.cos(elevation), self.rates[:, 1])

    def __call__(self, time: float, inputs: np.ndarray) -> np.ndarray:
        azimuth, elevation, course = self.estimate(inputs)
        per_steer = -self.turn_per_steer * np.maximum(self.speed(inputs), self.min_speed)  # course rate per steering

        self.side = np.where(self.side * azimuth > self.switch_azimuth, -self.side, self.side)
        wanted = course_angle(azimuth, elevation, self.side * self.target_azimuth - azimuth,
                              self.target_elevation - elevation)
        retracting = inputs[:, PHASE_INPUT] > 0.5
        climbing = retracting & (elevation < self.climb_elevation) & ~self.depowered
        sinking = retracting & self.depowered & (elevation < self.hold_guard)
        wanted = np.where((elevation < self.guard_elevation) | climbing | sinking, 0.0, wanted)
        course_control = self.course_gain * wrap_angle(wanted - course) / per_steer
        hold = self.hold_azimuth * azimuth + self.hold_rate * self.rates[:, 0]

        holding = retracting & ~climbing
        self.depowered = holding  # stays set through the retraction, cleared in traction
        steer = np.where(holding & ~sinking, hold, course_control)
        self.out[:, 0] = np.clip(steer, -self.steer_limit, self.steer_limit)
        self.out[:, 1] = np.where(holding, 1.0, 0.0) - COMMAND_LIMIT
        return self.out
