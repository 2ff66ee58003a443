"""scripts/tune_inboard_baseline.py: GlidePath's additions to FlightPathBaseline, and the script's input errors."""

import importlib.util
import pathlib
import re
import sys

import numpy as np
import pytest

from kite_mj.baselines import FlightPathBaseline
from test_baselines import fly_inputs  # (pytest puts tests/ on the path)

SCRIPT = pathlib.Path(__file__).parent.parent / "scripts" / "tune_inboard_baseline.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("tune_inboard_baseline", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def test_glide_path_with_its_defaults_is_the_flight_path_baseline(script):
    glide, plain = script.GlidePath(0.004, 25.0), FlightPathBaseline(0.004, 25.0)
    rng = np.random.default_rng(3)
    azimuth, elevation = rng.uniform(-0.6, 0.6, 4), rng.uniform(0.3, 1.3, 4)
    for policy in (glide, plain):
        policy.reset(4)
    for phase in ([0, 1, 0, 1], [1, 1, 0, 0], [0, 0, 1, 1]):  # through retractions and back
        a = fly_inputs(glide, 50, [lambda k, x=x: x + 0.001 * k for x in azimuth],
                       [lambda k, x=x: x for x in elevation], phase)
        b = fly_inputs(plain, 50, [lambda k, x=x: x + 0.001 * k for x in azimuth],
                       [lambda k, x=x: x for x in elevation], phase)
        assert np.array_equal(a, b)


def test_glide_path_limits_the_depower_rate_and_keeps_it_high_up(script):
    policy = script.GlidePath(0.004, 25.0, retraction_depower=0.6, depower_rate=0.5, repower_elevation=1.0)
    policy.reset(1)
    # depowered high up in retraction: 0.5 of the throw a second, so 0.2 after 0.4 s, then 0.6 and no more
    out = fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 1.2], [1])
    assert out[0, 1] + 0.5 == pytest.approx(0.2)
    out = fly_inputs(policy, 500, [lambda k: 0.0], [lambda k: 1.2], [1])
    assert out[0, 1] + 0.5 == pytest.approx(0.6)
    # traction above repower_elevation: the depower is kept; below it, it falls at the same rate
    out = fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 1.2], [0])
    assert out[0, 1] + 0.5 == pytest.approx(0.6)
    out = fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 0.8], [0])
    # 100 steps at 0.002 a step would be 0.4; the filtered elevation (smoothing 0.1 s) crosses after 10-30
    assert 0.4 + 10 * 0.002 <= out[0, 1] + 0.5 <= 0.4 + 30 * 0.002


def test_glide_path_keeps_the_depower_only_until_it_first_sinks_below_the_repower_elevation(script):
    policy = script.GlidePath(0.004, 25.0, retraction_depower=0.6, repower_elevation=1.0)
    policy.reset(1)
    fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 1.2], [1])
    assert fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 0.8], [0])[0, 1] == -0.5  # below: full power
    assert fly_inputs(policy, 100, [lambda k: 0.0], [lambda k: 1.2], [0])[0, 1] == -0.5  # and it stays so


def test_glide_path_steering_limits(script):
    # traction, a kite rising straight up turns towards its target: within the slow limit while slow (0.5 rad/s
    # on 25 m, below slow_speed), within steer_limit when fast (1.2 rad/s, 30 m/s)
    for rate, limit in ((0.0002, 0.05), (0.0048, 0.25)):
        policy = script.GlidePath(0.004, 25.0, slow_steer_limit=0.05, slow_speed=14.0)
        policy.reset(1)
        out = fly_inputs(policy, 100, [lambda k: 0.0], [lambda k, r=rate: 0.5 + r * k], [0])
        assert out[0, 0] == pytest.approx(-limit)
    # the powered climb of a retraction (low, rising straight up) is not traction: no slow limit there, and
    # FlightPathBaseline leaves it unsteered
    policy.reset(1)
    out = fly_inputs(policy, 100, [lambda k: 0.2], [lambda k: 0.3 + 0.0002 * k], [1])
    assert out[0, 1] == -0.5 and abs(out[0, 0]) < 1e-6
    # the depowered hold far off the centre: its PD command within hold_steer_limit, wider than steer_limit
    for hold_limit, limit in ((0.0, 0.25), (0.45, 0.45)):
        policy = script.GlidePath(0.004, 25.0, hold_steer_limit=hold_limit)
        policy.reset(1)
        out = fly_inputs(policy, 100, [lambda k: 0.5], [lambda k: 1.2], [1])
        assert out[0, 0] == pytest.approx(limit)


@pytest.mark.parametrize("settings, message", [
    ({"retraction_depower": 1.5}, "retraction_depower must be in [0, 1]"),
    ({"depower_rate": -1.0}, "depower_rate must be in [0, inf]"),
    ({"hold_steer_limit": 0.6}, "hold_steer_limit must be in [0, 0.5]"),
])
def test_bad_glide_path_settings_are_named(script, settings, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        script.GlidePath(0.004, 25.0, **settings)


@pytest.mark.parametrize("argv, message", [
    (["--start-elevation", "100", "[{}]"], "--start-elevation must be in (0, 90] deg"),
    (["--base", "flightpath", '[{"depower_rat": 0.5}]'], "depower_rat"),
    (["[{"], "Expecting property name"),
])
def test_bad_input_is_named_before_any_flight(script, argv, message, capsys):
    assert script.main(argv) == 2
    assert message in capsys.readouterr().err
