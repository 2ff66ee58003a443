"""The V3 flying pumping cycles of its own (kite_mj.v3_pumping): its winch law, phases and bad input."""

import dataclasses
import math
import pathlib

import numpy as np
import pytest

from kite_mj import v3_pumping
from kite_mj.flightdata import load_cycle
from kite_mj.tasks.pumping import reel_out_law
from kite_mj.v3 import V3Geometry

DATA = pathlib.Path(__file__).parent / "data" / "v3_20191008_0019_60-75s.csv.gz"
DT = V3Geometry().timestep  # recorded at every step


@pytest.fixture(scope="module")
def flight():
    # 12 s of traction from a measured traction state (cycle 19 at 60 s, its tether near 270 m)
    return v3_pumping.fly(load_cycle(DATA), 12.0, record_every=DT)


def test_traction_reels_out_by_the_force_law(flight):
    c = v3_pumping.V3PumpingConfig()
    assert not flight["crashed"] and np.all(flight["phase"] == v3_pumping.TRACTION)
    force, speed = flight["force"], flight["reel_speed"]
    law = np.array([reel_out_law(f, c.force_low, c.force_high, c.speed_at_high, c.max_reel_in_speed)
                    for f in force])
    # by hand: no cap above force_high, speed_at_high at it, reeling in below force_low
    assert reel_out_law(2 * c.force_high, c.force_low, c.force_high, c.speed_at_high, c.max_reel_in_speed) \
        > c.speed_at_high
    assert reel_out_law(c.force_low / 2, c.force_low, c.force_high, 2.0, 6.0) == pytest.approx(-3.0)
    assert reel_out_law(c.force_high, c.force_low, c.force_high, 2.0, 6.0) == pytest.approx(2.0)
    # the winch follows the law of the last step's force, at most acceleration * dt behind
    dv = np.diff(speed)
    assert np.all(np.abs(dv) <= c.acceleration * DT + 1e-9)
    following = np.abs(dv) < c.acceleration * DT - 1e-9  # steps not at the acceleration limit
    assert following.mean() > 0.5
    assert np.allclose(speed[1:][following], law[:-1][following], atol=1e-9)
    assert np.median(force) > 1000.0 and np.median(speed) > 0.5  # it pulls and pays out
    assert np.diff(flight["length"]) == pytest.approx(speed[1:] * DT, abs=1e-12)


def test_the_power_is_force_times_reel_speed(flight):
    e = flight["phase_energy"]["traction"]
    assert e == pytest.approx(float(np.sum(flight["force"] * flight["reel_speed"]) * DT), rel=1e-9)
    assert flight["whole_cycles"] is None  # no cycle closes in 12 s


def test_the_motors_work_is_the_energy_books_tapes_term(flight):
    """fly's TapeMeter, kept on every flight, books the KCU's tapes as kite_mj.v3_energy.EnergyBooks does (the
    same trapezoid of limit forces, T_before solved again in the step's state), split by motor; each motor's
    positive work, `motors`, is at least the net, and in traction at one depower the depower motor is idle."""
    from kite_mj.v3_energy import Recorder

    recorder = Recorder()
    watched = v3_pumping.fly(load_cycle(DATA), 12.0, record_every=DT, observer=recorder)
    assert np.array_equal(watched["force"], flight["force"])  # the books do not touch the flight
    tapes, books = flight["tapes"], recorder.books.close()
    assert tapes["net"] == pytest.approx(books["tapes"], rel=1e-12)
    assert tapes["net"] > 100.0  # the tracker steers: joules of tape work in 12 s
    assert tapes["steering"] >= tapes["net"] and abs(tapes["depower"]) < 1e-6


class _TwoMeters:
    """An observer holding two TapeMeters on one flight: one counting step by step, one over 0.1 s."""

    def __call__(self, sim, run, length):
        from kite_mj.v3_energy import TapeMeter

        self.steps, self.windows = TapeMeter(sim, run, window=DT), TapeMeter(sim, run, window=0.1)
        return self

    def before(self, i):
        self.steps.before(i)
        self.windows.before(i)

    def after(self, i):
        self.steps.after(i)
        self.windows.after(i)


def test_the_motors_work_is_counted_over_windows(flight):
    """Counted over 0.1 s (fly's default) the motors' positive work is fly's own, at least the net, and well
    below the count step by step, which takes the bridle's 2 ms chatter for work."""
    two = _TwoMeters()
    v3_pumping.fly(load_cycle(DATA), 12.0, record_every=DT, observer=two)
    steps, windows, tapes = two.steps, two.windows, flight["tapes"]
    assert tapes["window"] == 0.1 and windows.motors == pytest.approx(tapes["motors"], rel=1e-12)
    assert steps.net == pytest.approx(windows.net, rel=1e-12)
    assert steps.motors > 1.2 * windows.motors and windows.motors >= windows.net
    with pytest.raises(ValueError, match="whole number of physics steps"):
        v3_pumping.fly(load_cycle(DATA), 1.0, motor_window=0.0)


def test_a_window_sums_the_steps_work_before_counting_its_positive_part():
    """TapeMeter's count by hand: three steering steps of +3, -2, +1 J (limit forces 1, 2, 1 N on the left
    rear line, none on the right; the two moved apart by -3, +1, -1 m: steering, no depower move): step by step the motor spends 4 J, over a window of three
    steps 2 J; the window under way counts as it stands (2 steps: 1 J), and a new window starts after it."""
    from types import SimpleNamespace

    from kite_mj.v3_energy import TapeMeter, positive_work

    def meter(steps):
        m = object.__new__(TapeMeter)
        m.sensors, m.rear = np.array([0, 1]), np.array([True, True])
        m.left_one, m.right_one, m.window_steps = 0, 1, steps
        m.net, m._closed, m._open, m._steps = 0.0, np.zeros(2), np.zeros(2), 0
        m.last_limits, m.tension_before = np.zeros(2), None
        return m

    def step(m, force, move):
        m.sim = SimpleNamespace(sensordata=np.array([[force, 0.0]]))
        m.limits = m.last_limits + np.array([move, -move])
        return m.after(0)

    by_step, by_window = meter(1), meter(3)
    readings, log = [], []
    for force, move in ((1.0, -3.0), (2.0, 1.0), (1.0, -1.0), (1.0, 5.0)):
        assert step(by_step, force, move) == step(by_window, force, move) == -force * move
        readings.append(by_window.motors)
        log.append(by_step.last_step)
    # scripts/measure_v3_energy.py's count from the steps' log is the meter's
    assert positive_work(np.array(log), 3) == pytest.approx([by_window.depower, by_window.steering])
    assert positive_work(np.array(log), 1) == pytest.approx([by_step.depower, by_step.steering])
    assert by_step.steering == pytest.approx(4.0) and by_step.depower == pytest.approx(0.0)
    assert readings[:3] == pytest.approx([3.0, 1.0, 2.0])  # the open window as it stands, then closed at 2 J
    assert by_window.motors == pytest.approx(2.0) and by_window.net == pytest.approx(-3.0)  # the 4th step pays out


class _DepowerOnly:
    """A policy that never steers and swings the depower (a V3 policy's interface: reset, then outputs
    (1, 2) in (-0.5, 0.5) from the time and the readings)."""

    def reset(self, n):
        pass

    def __call__(self, t, readings):
        return np.array([[0.0, 0.4 * math.sin(2.0 * math.pi * t / 1.5)]])


def test_the_depower_motor_does_the_work_when_only_the_depower_moves():
    """With the steering held at zero ('network' control, a policy that does not steer) every move of a bridle
    limit is the depower's: both rear groups by the same length. Then all the tape work is the depower
    motor's (the steering motor's is zero to rounding), its positive work is more than the net (the motor
    pays for reeling in under load and gets nothing back paying out), and the net is the books'."""
    from kite_mj.v3_energy import Recorder

    recorder = Recorder()
    out = v3_pumping.fly(load_cycle(DATA), 4.0, record_every=DT, observer=recorder, policy=_DepowerOnly(),
                         control="network", depower_authority=0.2)
    tapes, books = out["tapes"], recorder.books.close()
    assert np.ptp(out["depower"]) > 0.1 and np.all(out["steering"] == 0.0)
    assert tapes["net"] == pytest.approx(books["tapes"], rel=1e-12)
    assert tapes["depower"] > 100.0  # J: the power tape reels in against a loaded rear bridle
    assert abs(tapes["steering"]) < 1e-9 * tapes["depower"]
    assert tapes["depower"] > tapes["net"]


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="min_length < max_length"):
        v3_pumping.V3PumpingConfig(min_length=400.0)
    with pytest.raises(ValueError, match="depower_traction"):
        v3_pumping.V3PumpingConfig(depower_traction=1.5)
    with pytest.raises(ValueError, match="seconds"):
        v3_pumping.fly(load_cycle(DATA), 0.0)
    with pytest.raises(ValueError, match="wind_speed"):
        v3_pumping.fly(load_cycle(DATA), 1.0, wind_speed=-1.0)


def test_a_results_folder_of_another_model_is_refused(tmp_path):
    """scripts/v3_pumping.py resumes from the JSONs in --out only if they were flown on this model for as long
    (and, for a curve, from the same cycle's start):
    the first rerun after a model change read the old model's files back as the new model's results."""
    import json
    import subprocess
    import sys

    curve = tmp_path / "curve"
    curve.mkdir()
    (curve / "wind5.json").write_text(json.dumps({"wind_at_6m": 5, "model_hash": "an older model"}))
    script = pathlib.Path(__file__).parent.parent / "scripts" / "v3_pumping.py"
    run = subprocess.run([sys.executable, str(script), "curve", str(DATA), "--out", str(tmp_path), "--speeds", "5"],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert "wind5.json was flown with {'model_hash': 'an older model', 'seconds_asked': None, 'start_cycle': None}" in run.stderr
    assert not (curve / "curve.csv").exists()


def test_a_results_folder_of_this_model_is_resumed(tmp_path):
    """A JSON flown on this model for as long is read back, not flown again (the marker comes through)."""
    import json
    import subprocess
    import sys

    from kite_mj.v3 import V3Kite

    curve = tmp_path / "curve"
    curve.mkdir()
    row = {"wind_at_6m": 5, "reel_in_reference_wind": None, "seconds_asked": 450.0,
           "start_cycle": DATA.name.split(".")[0], "cycle_power_W": -123.25, "model_hash": V3Kite.build().model_hash}
    (curve / "wind5.json").write_text(json.dumps(row))
    script = pathlib.Path(__file__).parent.parent / "scripts" / "v3_pumping.py"
    run = subprocess.run([sys.executable, str(script), "curve", str(DATA), "--out", str(tmp_path), "--speeds", "5"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "-123.25" in (curve / "curve.csv").read_text() and "wind5:" not in run.stdout  # nothing flown


def test_gusts_scale_the_cycles_wind_and_none_is_the_steady_flight():
    """fly(gusts=...): the constant preset flies the steady wind to the last bit; the gusty preset's relative
    speed and direction carry over to the cycle's wind (its speed ratio to the mean is the trace's to its
    8 m/s base); a recorded trace is refused."""
    from kite_mj.wind import parse_wind

    cycle = load_cycle(DATA)
    steady = v3_pumping.fly(cycle, 3.0, record_every=DT)
    same = v3_pumping.fly(cycle, 3.0, record_every=DT, gusts=parse_wind("constant"))
    np.testing.assert_array_equal(same["force"], steady["force"])
    wind = np.array([6.0, 2.0, 0.0])
    gusty = parse_wind("gusty", wander_deg=10.0)
    trace = gusty.trace(20000, 0.002, 3)
    made = v3_pumping._gusty(wind, gusty, 20000, 0.002, 3)
    np.testing.assert_allclose(np.linalg.norm(made, axis=1), np.linalg.norm(trace, axis=1) / 8.0 * np.hypot(6.0, 2.0))
    turn = np.arctan2(made[:, 1], made[:, 0]) - math.atan2(2.0, 6.0)
    np.testing.assert_allclose(turn, np.arctan2(trace[:, 1], trace[:, 0]), atol=1e-12)
    assert np.ptp(np.linalg.norm(made, axis=1)) > 1.0 and np.all(made[:, 2] == 0)
    flown = v3_pumping.fly(cycle, 3.0, record_every=DT, gusts=gusty, gust_seed=3)
    assert flown["gusts"] == gusty.name and not np.array_equal(flown["force"], steady["force"])
    with pytest.raises(ValueError, match="not a recorded trace"):
        v3_pumping._gusty(wind, dataclasses.replace(gusty, phases=(), csv_path="w.csv"), 10, 0.002, 0)


def test_the_kites_measured_wind_flies_and_is_kept_apart(tmp_path):
    """fly(profile=kite-profile) flies the cycle's own profile: its force differs from the default's one wind
    with the log law; scripts/v3_pumping.py cycles --wind kite-profile records it, and a folder of the default
    wind refuses it (one folder, one wind)."""
    import json
    import subprocess
    import sys

    from kite_mj.windprofile import WindProfile

    cycle = load_cycle(DATA)
    default = v3_pumping.fly(cycle, 2.0, record_every=DT)
    measured = v3_pumping.fly(cycle, 2.0, record_every=DT, profile=WindProfile(source="kite-profile"))
    assert not measured["crashed"] and np.max(np.abs(measured["force"] - default["force"])) > 10.0  # N
    script = pathlib.Path(__file__).parent.parent / "scripts" / "v3_pumping.py"
    fly = lambda out, *extra: subprocess.run([sys.executable, str(script), "cycles", str(DATA), "--out", str(out),
                                              "--seconds", "1", "--processes", "1", *extra],
                                             capture_output=True, text=True)
    run = fly(tmp_path / "a", "--wind", "kite-profile")
    assert run.returncode == 0, run.stderr
    row = json.loads(next((tmp_path / "a" / "cycles").glob("*.json")).read_text())
    assert row["wind"] == "kite-profile"
    refused = fly(tmp_path / "a")
    assert refused.returncode == 2 and "'wind': 'kite-profile'" in refused.stderr
