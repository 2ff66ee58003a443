"""scripts/traction_geometry.py on a made-up record whose answers are known, and scripts/compare_baselines.py's
baseline settings."""

import importlib.util
import math
import pathlib
import sys

import numpy as np
import pytest

SCRIPTS = pathlib.Path(__file__).parent.parent / "scripts"


def _script(name):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_a_kite_parked_downwind_at_30_deg():
    # 20 s at 30 deg elevation straight downwind, not moving, 8 m/s wind along +x, 1 kN, reel-out 1.6 m/s
    # (f = 0.2); the first 5 s retracting, left out
    steps, dt = 5000, 0.004
    place = 40.0 * np.array([math.cos(math.radians(30)), 0.0, math.sin(math.radians(30))])
    # it flies crosswind at 6 m/s along +y (tangential: perpendicular to its direction), so its airspeed is
    # |(8, -6, 0)| = 10 m/s; the tension is 1000 N but on 3 steps of 10 kN, which move the mean and not the
    # median
    tension = np.full(steps, 1000.0)
    tension[[2000, 3001, 4000]] = 10000.0
    record = {"timestep": np.array(dt), "flying": np.ones((steps, 1), bool),
              "phase": np.r_[np.ones(1250), np.zeros(steps - 1250)][:, None],
              "positions": np.broadcast_to(place, (steps, 1, 10, 3)),
              "velocities": np.broadcast_to([0.0, 6.0, 0.0], (steps, 1, 10, 3)),
              "wind": np.broadcast_to([8.0, 0.0, 0.0], (steps, 1, 3)), "winch_tension": tension[:, None],
              "reel_speed": np.full((steps, 1), 1.6)}
    g = _script("traction_geometry").traction_geometry(record, 0, after=0.0, glide_ratio=4.0)
    assert g["seconds"] == pytest.approx(15.0)
    assert g["cos_beta"] == pytest.approx(math.cos(math.radians(30)))
    assert g["elevation_deg"] == pytest.approx(30.0)
    assert g["reel_out_factor"] == pytest.approx(0.2) and g["airspeed"] == pytest.approx(10.0)
    assert g["tangential_speed"] == pytest.approx(6.0)
    assert g["force_area_m2"] == pytest.approx(1000.0 / (0.5 * 1.225 * 100.0))  # the median tension
    assert g["power_factor"] == pytest.approx((math.cos(math.radians(30)) - 0.2) ** 2 * 0.2)
    assert g["quasi_steady_airspeed"] == pytest.approx(8.0 * (math.cos(math.radians(30)) - 0.2) * math.sqrt(17.0))
    traction = tension[1250:]
    assert g["traction_power_W"] == pytest.approx(traction.mean() * 1.6) and traction.mean() > 1002  # the mean
    # too little traction after the launch: no row
    assert _script("traction_geometry").traction_geometry(record, 0, after=17.0, glide_ratio=4.0) is None


def test_the_pumping_task_builds_its_kite_at_min_length_and_leaves_the_default_alone():
    from kite_mj.geometry import kite_geometry
    from kite_mj.tasks import make_task

    geometry = kite_geometry("pumping-implicit")
    assert make_task("pumping").fit_geometry(geometry) is geometry  # 25 m lines, the default stroke's start
    assert make_task("pumping", {"min_length": 50.0, "max_length": 100.0}).fit_geometry(geometry).line_length == 50
    assert make_task("figure8").fit_geometry(geometry) is geometry


def test_compare_baselines_settings_go_to_the_baselines_that_have_them():
    compare = _script("compare_baselines")
    settings = compare._settings(["target_elevation=0.5", "min_speed=10"])
    from kite_mj.baselines import FlightPathBaseline, HeadingBaseline

    assert compare._own(HeadingBaseline, settings) == {"target_elevation": 0.5}
    assert compare._own(FlightPathBaseline, settings) == {"target_elevation": 0.5, "min_speed": 10.0}
    for bad, message in ((["target_elevatio=0.5"], "not a field of either baseline"),
                         (["target_elevation"], "must be KEY=NUMBER"), (["steer_limit=0.9"], "steer_limit must be")):
        with pytest.raises(ValueError, match=message):
            compare._settings(bad)
