"""The pumping task's physics: winch, ground station, depower, elastic lines, tether drag."""

import math

import numpy as np
import pytest

from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.geometry import KiteGeometry, kite_geometry
from kite_mj.kite import Kite
from kite_mj.tasks.pumping import LENGTH, PHASE, POWER, SPEED, PumpingConfig, PumpingTask
from kite_mj.rollout import fly
from kite_mj.sim import KiteSim
from kite_mj.tasks import make_task
from kite_mj.tether import EXPLICIT, line_drag_forces, line_forces
from kite_mj.wind import Wind, parse_wind


@pytest.fixture(scope="module")
def pumping_kite():
    return Kite.build(kite_geometry("pumping"))


class Scripted:
    """Steering and depower as functions of (time, inputs)."""

    def __init__(self, steer=lambda t, x: 0.0, depower=lambda t, x: -0.5):
        self.steer, self.depower = steer, depower

    def reset(self, n):
        self.out = np.zeros((n, 2))

    def __call__(self, t, x):
        self.out[:, 0] = self.steer(t, x)
        self.out[:, 1] = self.depower(t, x)
        return self.out


def test_default_model_and_its_hash_are_untouched():
    # The figure-eight study and the shipped champion were evolved on this hash.
    assert Kite.build().model_hash.startswith("fdb0eb0d")
    assert not KiteGeometry().elastic_lines


def test_tether_drag_matches_a_hand_calculation():
    # One kite: tether particle of each line 30 m straight above its anchor,
    # still, in 10 m/s wind along +x: normal flow 10 m/s, drag along +x.
    reference = np.zeros((1, 3))
    qpos = np.array([[0.0, 0.0, 30.0]])
    qvel = np.zeros((1, 3))
    anchors = np.zeros((4, 3))
    tether = np.zeros(4, np.int64)
    force = np.zeros((1, 3))
    line_drag_forces(qpos, qvel, np.array([[10.0, 0.0, 0.0]]), reference, tether, anchors, 1.225, 1.0, 0.002, force)
    one_line = 0.25 * 0.5 * 1.225 * 1.0 * 0.002 * 30.0 * 10.0**2  # 0.459 N
    assert force[0] == pytest.approx([4 * one_line, 0.0, 0.0])
    # Flow along the line makes no drag; a kite moving downwind as fast as the wind none either.
    force[:] = 0
    line_drag_forces(qpos, qvel, np.array([[0.0, 0.0, 10.0]]), reference, tether, anchors, 1.225, 1.0, 0.002, force)
    assert np.allclose(force, 0)
    line_drag_forces(qpos, np.array([[10.0, 0.0, 0.0]]), np.array([[10.0, 0.0, 0.0]]), reference, tether, anchors,
                     1.225, 1.0, 0.002, force)
    assert np.allclose(force, 0)


def _explicit_lines(qpos, qvel, reference, tether, anchors, ids, rest, ea, c, force, tensions):
    line_forces(EXPLICIT, qpos, qvel, reference, tether, anchors, ids, rest, rest[:, ids, 1].copy(), ea, c, 0.004,
                force, tensions, np.zeros((1, 4)))


def test_elastic_lines_pull_only_when_stretched():
    reference = np.zeros((1, 3))
    anchors = np.zeros((4, 3))
    tether = np.zeros(4, np.int64)
    ids = np.arange(4)
    rest = np.zeros((1, 4, 2))
    rest[..., 1] = 25.0
    force, tensions = np.zeros((1, 3)), np.zeros((1, 4))
    ea, c = 150_000.0, 100.0
    # 1 cm stretched, moving outward at 0.1 m/s: EA/L * 0.01 + c/L * 0.1 per line, pulling back.
    _explicit_lines(np.array([[0.0, 0.0, 25.01]]), np.array([[0.0, 0.0, 0.1]]), reference, tether, anchors, ids,
                        rest, ea, c, force, tensions)
    expected = (ea * 0.01 + c * 0.1) / 25.0
    assert tensions[0] == pytest.approx(np.full(4, expected))
    assert force[0] == pytest.approx([0.0, 0.0, -4 * expected])
    # Slack (shorter than rest), even when moving out fast: no tension, no damping.
    _explicit_lines(np.array([[0.0, 0.0, 24.9]]), np.array([[0.0, 0.0, 5.0]]), reference, tether, anchors, ids,
                        rest, ea, c, force, tensions)
    assert np.all(tensions == 0) and np.all(force == 0)
    # Stretched but shortening fast: the damper may not push.
    _explicit_lines(np.array([[0.0, 0.0, 25.001]]), np.array([[0.0, 0.0, -50.0]]), reference, tether, anchors,
                        ids, rest, ea, c, force, tensions)
    assert np.all(tensions == 0)


def _station(config, tension, wind_speed=8.0, steps=20_000, dt=0.004, depower=0.0, retraction_tension=None):
    """Run the ground station alone with a fixed total tension (retraction_tension in retraction, if given),
    or tension(length, phase) N if it is a function; returns per-step length, speed, phase, power."""
    kite = Kite.build(kite_geometry("pumping"))
    sim = KiteSim(kite, 1, nthread=1)
    run = PumpingTask(config).start(sim)
    tendon_range = sim.tendon_range
    out = np.zeros((steps, 4))
    for k in range(steps):
        if callable(tension):
            total = tension(run.state[0, LENGTH], run.state[0, PHASE])
        else:
            total = tension if retraction_tension is None or run.state[0, PHASE] == 0 else retraction_tension
        sim.tensions[:] = total / 4
        run.actuate(np.array([[0.0, depower]]), np.array([[wind_speed, 0.0, 0.0]]))
        run.book()  # as after MuJoCo's step, the same tensions
        out[k] = run.state[0, [LENGTH, SPEED, PHASE, POWER]]
    return out, tendon_range[:, kite.line_tendon_ids]


def test_ground_station_cycles_within_its_limits():
    c = PumpingConfig()
    out, tendon_range = _station(c, tension=1000.0, retraction_tension=100.0)
    length, speed, phase, power = out.T
    dt = 0.004
    assert length.min() >= c.min_length - 1e-12 and length.max() <= c.max_length + 1e-12
    assert speed.max() <= c.max_reel_out_speed and -speed.min() <= c.max_reel_in_speed
    assert np.abs(np.diff(speed)).max() <= c.acceleration * dt + 1e-12
    # Traction at f * wind (tension above twice traction_force), retraction at the set speed (inside its band).
    assert np.max(speed) == pytest.approx(8.0 / 3.0)
    assert np.min(speed) == pytest.approx(-c.reel_in_speed)
    # The phase switches where the braking distance says, and back: whole cycles.
    switches = np.flatnonzero(np.diff(phase) != 0)
    assert len(switches) >= 4
    assert np.all(length[switches[phase[switches] == 0]] >= c.max_length - 1.0)
    assert length[np.argmax(length)] == pytest.approx(c.max_length, abs=0.02)
    assert length[switches[-1]:].min() >= c.min_length - 1e-12
    # Power is the tension (chosen by the phase before the step) times the reel speed.
    tension = np.where(np.concatenate([[0.0], phase[:-1]]) == 0, 1000.0, 100.0)
    moving = np.abs(speed) > 1
    assert power[moving] == pytest.approx(tension[moving] * speed[moving], rel=1e-6)
    # Front lines follow the winch.
    assert tendon_range[0, 0, 1] == tendon_range[0, 1, 1] == length[-1]


def test_winch_pays_out_nothing_below_the_force_limit():
    c = PumpingConfig()
    out, _ = _station(c, tension=c.traction_force * 0.9, steps=2000)
    assert np.all(out[:, 0] == c.min_length) and np.all(out[:, 3] == 0)
    half, _ = _station(c, tension=c.traction_force * 1.5, steps=2000)  # halfway up the ramp: half speed
    assert half[-1, 1] == pytest.approx(0.5 * 8.0 / 3.0)


def test_reel_in_keeps_to_its_force_band():
    c = PumpingConfig(max_length=35.0)  # a stroke long enough to reach full reel-in speed
    speeds = []
    for tension in (0.5 * c.min_force, 1.5 * c.min_force, c.retraction_force, 1.5 * c.retraction_force,
                    2.0 * c.retraction_force):
        out, _ = _station(c, tension=1000.0, retraction_tension=tension, steps=2500)
        retracting = out[:, 2] == 1
        speeds.append(out[retracting, 1].min())  # the fastest reel-in (negative)
    # slack: none; halfway up the lower ramp: half speed; full inside the band; half and none up the upper ramp
    assert speeds == pytest.approx([0.0, -0.5 * c.reel_in_speed, -c.reel_in_speed,
                                                   -0.5 * c.reel_in_speed, 0.0], abs=1e-9)


@pytest.mark.parametrize("tension", [200.0, 1000.0, 2750.0, 6000.0])
def test_the_force_law_reels_out_by_the_tension_alone(tension):
    # WinchControllers.jl's speed law: v = vf sqrt((F - f_low) / (f_high - f_low)), reeling in below f_low
    c = PumpingConfig(reel_out_law="force", max_length=200.0)
    for wind in (4.0, 12.0):
        out, _ = _station(c, tension=tension, wind_speed=wind, steps=3000)
        expected = min(c.max_reel_out_speed, c.speed_at_high * np.sqrt(max(0.0, tension - c.force_low)
                                                                         / (c.force_high - c.force_low)))
        if tension < c.force_low:  # it would reel in, but the flight starts at the drum's end stop
            assert np.all(out[:, 0] == c.min_length) and np.all(out[:, 1] == 0.0)
        else:
            assert out[-1, 1] == pytest.approx(expected, abs=1e-9)


def test_the_reel_in_band_scales_with_the_dynamic_pressure():
    c = PumpingConfig(max_length=35.0, retraction_reference_wind=8.0)
    fastest = {}
    for wind in (4.0, 8.0, 16.0):
        # 1.5 x the band at 8 m/s: half speed there, none at 4 m/s (band / 4), full at 16 m/s (band x 4)
        out, _ = _station(c, tension=1000.0, retraction_tension=1.5 * c.retraction_force, wind_speed=wind,
                          steps=6000)
        fastest[wind] = out[out[:, 2] == 1, 1].min()
    assert fastest[4.0] == pytest.approx(0.0, abs=1e-9)
    assert fastest[8.0] == pytest.approx(-0.5 * c.reel_in_speed, abs=1e-9)
    assert fastest[16.0] == pytest.approx(-c.reel_in_speed, abs=1e-9)


def test_the_reel_in_speed_follows_the_wind_with_reel_in_wind_ratio():
    # at most ratio x wind (a lull slows the reel-in), never above reel_in_speed (a gust does not speed it)
    for ratio, wind, expected in ((0.28, 5.0, 1.4), (0.28, 8.0, 2.24), (0.28, 16.0, 2.25), (0.0, 5.0, 2.25)):
        c = PumpingConfig(max_length=35.0, reel_in_speed=2.25, reel_in_wind_ratio=ratio)
        out, _ = _station(c, tension=1000.0, retraction_tension=100.0, wind_speed=wind, steps=6000)
        assert out[out[:, 2] == 1, 1].min() == pytest.approx(-expected, abs=1e-9)


def test_the_transition_holds_the_winch_before_the_reel_in():
    c = PumpingConfig(transition_time=2.0)
    out, _ = _station(c, tension=1000.0, retraction_tension=100.0, steps=8000)
    length, speed, phase = out[:, 0], out[:, 1], out[:, 2]
    start = int(np.flatnonzero(np.diff(phase) > 0)[0]) + 1
    held = np.flatnonzero(speed[start:] < -1e-9)[0]  # steps until the reel-in starts
    # the winch brakes to a stop, holds, then reels in: about 2 s after the switch, at the top of the stroke
    assert held * 0.004 == pytest.approx(2.0, abs=0.05)
    assert length[start + held] == pytest.approx(c.max_length, abs=0.05)


def _stalling_stroke(config):
    """The ground station alone, its kite pulling 1000 N up to 40 m of line and 150 N (below the 200 N
    traction force) beyond, 100 N in retraction; returns per-step length, speed, phase, power."""
    return _station(config, lambda length, phase: 100.0 if phase == 1 else 1000.0 if length < 40.0 else 150.0,
                    steps=10_000)[0]


def test_a_stalled_stroke_ends_after_stall_time():
    """Without the rule the kite parks short of max_length and no retraction ever begins (the trap seed 5
    of results/pumping-net fell into); with stall_time 5 s the reel-in starts 5 s after the winch stopped
    paying out, and the kite is back at min_length: a whole cycle."""
    parked = _stalling_stroke(PumpingConfig())
    assert np.all(parked[:, 2] == 0) and 40.0 < parked[-1, 0] < PumpingConfig().max_length
    out = _stalling_stroke(PumpingConfig(stall_time=5.0))
    length, speed, phase, _ = out.T
    stopped = int(np.flatnonzero((phase == 0) & (length > 40.0) & (speed <= 0.0))[0])
    switch = int(np.flatnonzero(np.diff(phase) > 0)[0]) + 1
    assert (switch - stopped) * 0.004 == pytest.approx(5.0, abs=0.01)
    assert length[switch] < PumpingConfig().max_length - 1.0  # ended by the stall, not by the drum
    back = np.flatnonzero(np.diff(phase) < 0)  # where the braking distance says, then the drum stops
    assert len(back) and length[back[0]:back[0] + 500].min() == pytest.approx(PumpingConfig().min_length, abs=0.05)


@pytest.mark.parametrize("options, message", [
    ({"reel_out_law": "torque"}, "reel_out_law"),
    ({"force_low": 3000.0}, "force_low < force_high"),
    ({"transition_time": -1.0}, "transition_time"),
    ({"stall_time": -1.0}, "stall_time"),
    ({"retraction_reference_wind": -8.0}, "retraction_reference_wind"),
    ({"reel_in_wind_ratio": -0.1}, "reel_in_wind_ratio"),
])
def test_bad_station_settings_are_named(options, message):
    with pytest.raises(ValueError, match=message):
        PumpingConfig(**options)


def test_depower_lengthens_the_rear_lines():
    c = PumpingConfig()
    _, full = _station(c, tension=0.0, steps=2000, depower=0.5)
    _, none = _station(c, tension=0.0, steps=2000, depower=-0.5)
    assert full[0, 2, 1] - none[0, 2, 1] == pytest.approx(c.depower_max, rel=1e-3)
    assert full[0, 0, 1] == none[0, 0, 1]


def test_energy_equals_the_work_of_the_recorded_tensions(pumping_kite):
    kite, task = pumping_kite, make_task("pumping", {"max_length": 28.0, "retraction_force": 1000.0})  # short strokes,
    # a wide reel-in band: whole cycles in 40 s
    steps = int(40 / kite.timestep)
    winds = parse_wind("gusty").traces(steps, kite.timestep, [3, 4])
    policy = Scripted(steer=lambda t, x: 0.2 * math.sin(2 * math.pi * t / 7),
                      depower=lambda t, x: np.where(x[:, 5] > 0.5, 0.5, -0.5))
    flight = fly(kite, policy, winds, [1, 2], task=task, record=True)
    r = flight.record
    length = np.concatenate([np.full((1, 2), kite.geometry.line_length), r["line_length"]])
    work = (r["tensions"].sum(axis=2) * np.diff(length, axis=0)).sum(axis=0)
    assert np.abs(r["line_length"] - kite.geometry.line_length).max() > 1.0  # the winch did move
    assert np.array_equal(r["motor"], r["steer"]) and np.abs(r["steer"]).max() > 0.1  # the steering motor recorded
    assert (r["winch_power"].sum(axis=0) * kite.timestep) == pytest.approx(work, rel=1e-9)
    # the task's energy is the winch's less the motors' positive work, which is never negative
    assert r["actuator_power"].min() >= 0 and r["actuator_power"].max() > 0
    net = ((r["winch_power"] - r["actuator_power"]).sum(axis=0) * kite.timestep)
    assert flight.task_summary["energy"] == pytest.approx(net, rel=1e-9)
    s = flight.task_summary
    assert s["energy"] == pytest.approx(s["traction_energy"] + s["retraction_energy"])
    seconds = steps * kite.timestep
    fit = task.fitness(flight)
    for i in range(2):
        # banked energy: the energy at the last return to L_min (the end of the last whole cycle)
        phase = r["phase"][:, i]
        ends = np.flatnonzero((phase[1:] == 0) & (phase[:-1] == 1)) + 1
        banked = (r["power"][:ends[-1] + 1, i].sum() * kite.timestep) if len(ends) else 0.0
        assert s["banked_energy"][i] == pytest.approx(banked, rel=1e-9, abs=1e-9)
        assert s["cycles"][i] == len(ends)
        lost = 1 - flight.steps_flown[i] / steps if flight.crashed[i] else 0.0
        owed = task.config.owed_force * (r["line_length"][flight.steps_flown[i] - 1, i] - 25.0)
        assert fit[i] == pytest.approx((s["energy"][i] - owed) / seconds - task.config.crash_penalty * lost)
    assert (s["cycles"] > 0).any()  # the test exercises a whole cycle


def test_crash_cost_is_charged_in_full_on_crashed_and_diverged_flights_only():
    from types import SimpleNamespace

    flight = SimpleNamespace(n_steps=1000, timestep=0.01, steps_flown=np.array([1000, 900, 100]),
                             crashed=np.array([False, True, False]), diverged=np.array([False, False, True]),
                             task_summary={"energy": np.full(3, 1000.0), "length": np.full(3, 25.0)})
    plain = make_task("pumping").fitness(flight)  # 1000 J over 10 s, nothing owed at L_min
    np.testing.assert_allclose(plain, [100.0, 100.0 - 150.0 * 0.1, 100.0 - 150.0 * 0.9])
    costly = make_task("pumping", {"crash_cost": 500.0}).fitness(flight)
    np.testing.assert_allclose(costly - plain, [0.0, -500.0, -500.0])
    with pytest.raises(ValueError, match="crash_cost must be >= 0 W"):
        PumpingConfig(crash_cost=-1.0)


def test_depower_lowers_the_angle_of_attack_monotonically(pumping_kite):
    kite = pumping_kite
    task = make_task("pumping", {"reel_out_factor": 0.0})  # hold the lines at 25 m
    levels = np.linspace(0.0, 1.0, 6)
    steps = int(20 / kite.timestep)
    winds = parse_wind("constant").traces(steps, kite.timestep, range(len(levels)))
    policy = Scripted(depower=lambda t, x: levels - 0.5)
    flight = fly(kite, policy, winds, np.arange(len(levels)), task=task, record=True)
    assert not (flight.crashed | flight.diverged).any()
    alpha = np.degrees(flight.record["alpha"][steps // 2:]).mean(axis=(0, 2))
    assert np.all(np.diff(alpha) < 0), alpha
    assert alpha[0] - alpha[-1] > 4.0


def test_inboard_front_lines_depower_below_the_wingtip_kites_floor_with_the_rear_lines_taut():
    """Past about 0.3 m of depower the wingtip-bridled kite's rear lines go slack and its pull stops
    falling (the floor: hung from the front lines alone, its crown's drag pitches it up); with the front
    lines inboard (pumping-inboard) the rear lines stay taut and the pull keeps falling
    (scripts/measure_pumping.py --depower-only). Constant 14 m/s, held at 25 m, 0.4 and 0.8 m."""
    levels = np.array([0.5, 1.0])  # of depower_max 0.8 m
    task = make_task("pumping", {"reel_out_factor": 0.0, "depower_max": 0.8})
    pulls = {}
    for name in ("pumping-implicit", "pumping-inboard"):
        kite = Kite.build(kite_geometry(name))
        steps = int(12 / kite.timestep)
        wind = Wind.constant(14.0)
        flight = fly(kite, Scripted(depower=lambda t, x: levels - 0.5), wind.traces(steps, kite.timestep, [0, 1]),
                     np.arange(2), task=task, record=True)
        assert not (flight.crashed | flight.diverged).any()
        tensions = flight.record["tensions"][steps // 2:]  # (T, 2, 4)
        pulls[name] = tensions.sum(axis=2).mean(axis=0)
        rear = tensions[:, :, 2:].sum(axis=2).mean(axis=0)
        if name == "pumping-implicit":
            assert rear[1] < 1.0  # slack at 0.8 m
            assert pulls[name][1] == pytest.approx(pulls[name][0], rel=0.05)  # the floor
        else:
            assert np.all(rear > 10.0)  # taut
            assert pulls[name][1] < 0.8 * pulls[name][0]  # still falling
    assert pulls["pumping-inboard"][1] < 0.7 * pulls["pumping-implicit"][1]


def test_elastic_lines_stretch_a_little_and_do_not_chatter(pumping_kite):
    kite = pumping_kite
    task = make_task("pumping", {"reel_out_factor": 0.0})
    steps = int(20 / kite.timestep)
    winds = parse_wind("gusty").traces(steps, kite.timestep, [5])
    flight = fly(kite, Scripted(steer=lambda t, x: 0.3 * math.sin(2 * math.pi * t / 6)), winds, [5], task=task,
                 record=True)
    r = flight.record
    pos = r["positions"][:, 0][:, kite.line_tether_particles]
    length = np.linalg.norm(pos - kite.line_anchor_positions, axis=2)
    strain = length.max() / 25.0 - 1
    assert 0 < strain < 0.02
    tension = r["tensions"][:, 0]
    assert tension.max() > 100
    # no slack/taut bounce: a line's tension rarely jumps by more than half its flight's peak in one step
    jumps = np.abs(np.diff(tension, axis=0)) > 0.5 * tension.max(axis=0)
    assert jumps.mean() < 0.001


def test_pumping_networks_have_task_inputs_and_two_outputs():
    spec = NetworkSpec(n_inputs=8, n_outputs=2)
    assert spec.blocks["input_weights"] == 7 * 8
    assert NetworkSpec.from_dict(spec.to_dict()) == spec
    assert "n_inputs" not in NetworkSpec().to_dict()  # figure-eight controller files unchanged
    rng = np.random.default_rng(0)
    for kind in ("dtrnn", "ctrnn"):
        two = NetworkSpec(kind=kind, n_inputs=8, n_outputs=2)
        genomes = two.random_genomes(rng, 3)
        policy = NetworkPolicy(two, genomes, 0.004, input_scale=PumpingTask().input_scale)
        policy.reset(3)
        x = rng.normal(size=(3, 8))
        out = policy(0.0, x).copy()
        assert out.shape == (3, 2) and np.all(np.abs(out) < 0.5)
        # each output is its own neuron: a network whose neuron 1 differs from neuron 0 gives a different depower
        assert not np.allclose(out[:, 0], out[:, 1])
    with pytest.raises(ValueError, match="input_scale"):
        NetworkPolicy(spec, spec.random_genomes(rng, 1), 0.004)


@pytest.mark.parametrize("options, message", [
    ({"min_length": 30.0}, "line_length"),
    ({"outputs": 4}, "outputs must be 2"),
    ({"reel_in_speed": 9.0}, "reel_in_speed"),
    ({"min_force": 100.0}, "reel-in band"),
    ({"warp": 1}, "unknown pumping option"),
])
def test_bad_pumping_settings_are_named(pumping_kite, options, message):
    with pytest.raises(ValueError, match=message):
        task = make_task("pumping", options)
        task.start(KiteSim(pumping_kite, 1, nthread=1))


class _Uncompiled:
    """A policy without compiled_step: rollout takes the task's hook-by-hook loop."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self, n):
        self.policy.reset(n)

    def __call__(self, t, x):
        return self.policy(t, x)


@pytest.mark.parametrize("kind, options, kite_name", [
    ("dtrnn", {}, "pumping"),
    ("ctrnn", {"shear": 0.143, "outputs": 3}, "pumping"),
    ("dtrnn", {"tether_drag": False}, "default"),  # inextensible lines: MuJoCo's limit forces
])
def test_compiled_pumping_loop_equals_the_hook_loop(kind, options, kite_name):
    kite = Kite.build(kite_geometry(kite_name))
    task = make_task("pumping", options)
    spec = NetworkSpec(kind=kind, n_inputs=8, n_outputs=task.n_outputs)
    genomes = spec.random_genomes(np.random.default_rng(4), 6)
    steps = 3000
    winds = parse_wind("gusty").traces(steps, kite.timestep, range(6))
    flights = [fly(kite, wrap(NetworkPolicy(spec, genomes, kite.timestep, task.input_scale)), winds, np.arange(6),
                   task=task, record=True) for wrap in (lambda p: p, _Uncompiled)]
    a, b = (f.record for f in flights)
    for key in ("positions", "tensions", "line_length", "power", "depower", "readings"):
        assert np.array_equal(a[key], b[key]), key
    assert np.array_equal(flights[0].task_summary["energy"], flights[1].task_summary["energy"])
    assert np.array_equal(flights[0].crashed, flights[1].crashed)


def test_a_successful_pumping_flight_banks_whole_cycles_and_does_not_crash():
    from types import SimpleNamespace

    flight = SimpleNamespace(crashed=np.array([False, True, False, False]),
                             diverged=np.array([False, False, True, False]),
                             task_summary={"banked_energy": np.array([5.0, 5.0, 5.0, 0.0])})
    assert PumpingTask().champion_success(flight).tolist() == [True, False, False, False]
    assert make_task("figure8").champion_success(flight) is None  # figure8: fewest crashes


def test_pumping_champion_is_chosen_by_successful_flights(tmp_path):
    from kite_mj.evolve import Evolution, EvolutionConfig

    config = EvolutionConfig.for_task("pumping", population=4, generations=1, trial_seconds=1.0, champion_traces=2)
    evo = Evolution(config, tmp_path / "run")
    evo.start()
    summary = evo.run()
    assert summary["chosen_by"].startswith("most traces with positive whole-cycle energy and no crash less "
                                           "traces crashed")
    assert summary["successes"] == 0 and summary["traces"] == 2  # no cycle closes in 1 s
    members = summary["members"]
    assert len(members["successes"]) == len(members["crashes"]) == len(members["mean_fitness"]) == 4
    assert members["crashes"][summary["index"]] == min(members["crashes"])  # no success: the least crashed


def test_a_flight_succeeds_with_positive_whole_cycle_power_and_no_crash():
    from kite_mj.power import succeeded

    good = {"cycle_power": 12.0, "crashed": False, "diverged": False}
    assert succeeded(good)
    assert not succeeded({**good, "cycle_power": 0.0})  # no whole cycle
    assert not succeeded({**good, "crashed": True}) and not succeeded({**good, "diverged": True})


@pytest.mark.parametrize("options, message", [
    ({"crash_cost": "high"}, "crash_cost must be a float, got 'high'"),
    ({"outputs": 3.0}, "outputs must be a int"),
    ({"tether_drag": 1}, "tether_drag must be a bool"),
])
def test_a_pumping_option_of_the_wrong_type_is_named(options, message):
    with pytest.raises(ValueError, match=message):
        make_task("pumping", options)
