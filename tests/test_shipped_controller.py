"""Every shipped champion does its task out of the box, on the model it was evolved on: the figure-eight
champions fly figure-eights, the pumping champions make net power in whole cycles, the V3 champions beat the
hand-written V3 controller and the flight."""

import functools
import json
import pathlib

import numpy as np
import pytest

from kite_mj.analysis import analyze_record
from kite_mj.controllers import V3_TASK, NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import analyze_power
from kite_mj.references import PowerReference
from kite_mj.rollout import NoSteering, fly
from kite_mj.tasks import make_task
from kite_mj.wind import parse_wind

ALL = sorted((pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers").glob("*.json"))
V3 = [p for p in ALL if json.loads(p.read_text()).get("task") == V3_TASK]  # scripts/evolve_v3.py's
SHIPPED = [p for p in ALL if p not in V3]  # the four-line kites'
STRETCH = pathlib.Path(__file__).resolve().parent / "data" / "v3_20191008_0019_60-75s.csv.gz"


def evolved_under(path):
    return json.loads(path.read_text())["evolved_under"]


def own_kite(path):
    """The kite a shipped controller was evolved on: its task's (a pumping stroke's lines, task.fit_geometry)."""
    under = evolved_under(path)
    geometry = kite_geometry(under.get("kite", "default"))
    if under.get("task") == "pumping":
        geometry = make_task("pumping", under.get("task_options", {})).fit_geometry(geometry)
    return Kite.build(geometry)


FIGURE8 = [p for p in SHIPPED if evolved_under(p).get("task", "figure8") == "figure8"]
PUMPING = [p for p in SHIPPED if evolved_under(p).get("task") == "pumping"]


def test_a_champion_is_shipped_for_the_default_kite_and_for_pumping():
    kites = [evolved_under(p).get("kite", "default") for p in FIGURE8]
    assert "default" in kites and "flat-plate" in kites
    assert PUMPING


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_champion_was_evolved_on_its_model(path):
    assert json.loads(path.read_text())["model_hash"] == own_kite(path).model_hash, \
        "the model changed: re-evolve the shipped controller (models/controllers/README.md)"


@pytest.mark.parametrize("path", FIGURE8, ids=lambda p: p.stem)
def test_champion_flies_figure_eights_as_kite_mj_fly_does(path):
    """`kite-mj fly --controller ...` defaults: gusty wind, seed 1, 42 s, the controller's kite."""
    kite = own_kite(path)
    spec, genome, _ = load_controller(path)
    steps = int(round(42.0 / kite.timestep))
    flight = fly(kite, NetworkPolicy(spec, genome[None], kite.timestep),
                 parse_wind("gusty").trace(steps, kite.timestep, 1)[None], [1], record=True)
    a = analyze_record(flight.record)
    uncontrolled = analyze_record(fly(kite, NoSteering(), parse_wind("constant").trace(steps, kite.timestep, 1)[None],
                                      [1], record=True).record)
    assert not a.crashed and not a.diverged
    assert a.cycles >= 3 and a.loops == 0
    assert np.abs(a.centre_azimuth_deg) < 30
    assert a.mean_line_force > 1.5 * uncontrolled.mean_line_force


@pytest.mark.parametrize("path", PUMPING, ids=lambda p: p.stem)
def test_pumping_champion_makes_net_power_as_kite_mj_fly_does(path):
    """`kite-mj fly --controller ...` defaults: its own task settings (in the file) and kite, gusty, seed 1, 180 s."""
    task = make_task("pumping", evolved_under(path)["task_options"])
    kite = own_kite(path)
    spec, genome, _ = load_controller(path)
    steps = int(round(task.default_seconds / kite.timestep))
    flight = fly(kite, NetworkPolicy(spec, genome[None], kite.timestep, task.input_scale),
                 parse_wind("gusty").trace(steps, kite.timestep, 1)[None], [1], record=True, task=task)
    a = analyze_power(flight.record, 0, PowerReference.of(kite, task.config))
    assert not a.crashed and not a.diverged
    assert a.cycles >= 2 and a.cycle_power > 0  # whole cycles: no line left out counted as made


def test_a_v3_champion_is_shipped():
    assert V3


@pytest.mark.parametrize("path", V3, ids=lambda p: p.stem)
def test_v3_champion_was_evolved_on_its_model(path):
    from kite_mj.v3 import V3Geometry, V3Kite

    assert json.loads(path.read_text())["model_hash"] == V3Kite.build(V3Geometry()).model_hash, \
        "the V3 model changed: re-evolve the shipped controller with its made_by command (models/controllers/README.md)"


@pytest.mark.parametrize("path", V3, ids=lambda p: p.stem)
def test_v3_champion_beats_the_hand_written_controller_and_the_flight(path):
    """From the committed stretch's start (cycle 19 at 60 s, mid-traction, a start it was not trained on), to
    its second return to the shortest tether (scripts/ship_v3_champion.py's figure): no crash, a whole
    cycle, more power over it than the hand-written controller makes on the same start, and more than the
    flight's 0.11 kW a cycle and 3.04 kW in reel-out (at the drum; docs/power.md), and more than the
    hand-written controller net of the KCU's motors too. Measured for v3_steering_seed1 at commit time: 1.57 kW
    against the hand-written 1.48 kW, reel-out 4.31 kW; net of the motors (counted over 0.1 s, eleventh
    session) 1.50 against 1.39 kW (their motors 72 and 85 W; counted step by step, 1.46 against 1.34 kW). For
    v3_steering_net_seed1 (evolved net of the motors): 1.54 kW, reel-out 4.29 kW; net 1.49 kW (motors 54 W)."""
    import concurrent.futures
    import multiprocessing

    from kite_mj.flightdata import load_cycle
    from kite_mj.v3_evolution import CHECK_CYCLES, CHECK_SECONDS, fly_controller

    cycle = load_cycle(STRETCH)
    # the two flights side by side (a V3 flight is one kite in a Python loop): half the test's wall time
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        champion, hand_written = pool.map(functools.partial(fly_controller, cycle, CHECK_SECONDS,
                                                            max_cycles=CHECK_CYCLES, record_every=10.0),
                                          (path, None))
    for flight in (champion, hand_written):
        assert not flight["crashed"] and not flight["diverged"]
        assert flight["whole_cycles"] is not None and flight["whole_cycles"]["cycles"] == 1
    assert champion["whole_cycles"]["power"] > hand_written["whole_cycles"]["power"]
    net = lambda flight: flight["whole_cycles"]["power"] - flight["whole_cycles"]["tape_power"]
    assert net(champion) > net(hand_written)  # and net of the KCU's motors' work (kite_mj.v3_energy.TapeMeter)
    assert champion["whole_cycles"]["power"] > 110.0  # the flight's cycle at the drum (implied by the above today)
    assert champion["phase_power"]["traction"] > 3040.0


@pytest.mark.parametrize("path", V3, ids=lambda p: p.stem)
def test_v3_champion_flight_passes_the_energy_ledger(path):
    """kite_mj.v3_energy's books over the champion's first 100 s from the committed stretch (traction, the
    transition and the start of the reel-in, which v3_steering_net_seed1 begins at about 82 s): they close, the
    constraints dissipate, the explicit springs make less than 1 % of the winch's energy and the control unit's
    tapes (its motors, not charged to the winch) less than 10 %. Measured for v3_steering_seed1 over 245 s at
    commit time: residual 0, links -1.03 %, bridle limits -0.77 %, spring stepping +0.11 %, tapes +3.91 % of the
    winch's 310 kJ."""
    from kite_mj.flightdata import load_cycle
    from kite_mj.v3_energy import Recorder
    from kite_mj.v3_evolution import fly_controller

    recorder = Recorder()
    flight = fly_controller(load_cycle(STRETCH), 100.0, path, record_every=100.0, observer=recorder)
    assert flight["phase_time"]["reel_in"] > 0 and not flight["crashed"]
    b = recorder.books.close()
    winch = b["ground_winch"]
    assert winch > 1e5
    assert abs(b["residual"]) < 1e-6 * max(abs(v) for k, v in b.items() if k != "residual")
    assert b["links"] < 0 and b["bridle_limits"] < 0, b
    assert abs(b["spring_stepping"]) < 0.01 * winch, b
    assert 0 <= b["tapes"] < 0.10 * winch, b
