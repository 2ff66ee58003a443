"""The shipped champion flies figure-eights out of the box, on the model it was evolved on."""

import json
import pathlib

import numpy as np

from kite_mj.analysis import analyze_record
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.rollout import fly
from kite_mj.wind import parse_wind

CHAMPION = pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers" / "dtrnn_seed4.json"


def test_champion_was_evolved_on_this_model(kite):
    assert json.loads(CHAMPION.read_text())["model_hash"] == kite.model_hash, \
        "the model changed: re-evolve the shipped controller (models/controllers/README.md)"


def test_champion_flies_figure_eights_as_kite_mj_fly_does(kite):
    """`kite-mj fly --controller ...` defaults: gusty wind, seed 1, 42 s."""
    spec, genome, _ = load_controller(CHAMPION)
    steps = int(round(42.0 / kite.timestep))
    flight = fly(kite, NetworkPolicy(spec, genome[None], kite.timestep),
                 parse_wind("gusty").trace(steps, kite.timestep, 1)[None], [1], record=True)
    a = analyze_record(flight.record)
    assert not a.crashed and not a.diverged
    assert a.cycles >= 3 and a.loops == 0
    assert a.mean_line_force > 2 * 154  # more than twice the uncontrolled kite's pull
    assert np.abs(a.centre_azimuth_deg) < 30
