"""Bit-for-bit guards: every door's flights, and short evolutions, digested.

The digests were taken on main at a0dc235, before the per-step loop moved
into kite_mj.sim.KiteSim (issue 17). A change that alters any float of these
flights (an order of operations, a constant) fails here; if the change is
meant to alter the physics, take new digests and say why in the commit.
"""

import csv
import hashlib
import json
import pathlib

import numpy as np
import pytest

from kite_mj.baselines import FigureEightBaseline, HeadingBaseline
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.evolve import Evolution, EvolutionConfig
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.rollout import SineSteering, fly
from kite_mj.tasks import make_task
from kite_mj.wind import parse_wind

ROOT = pathlib.Path(__file__).resolve().parent.parent
CONTROLLERS = ROOT / "models" / "controllers"


def digest(arrays: dict) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:16]


def _flight(task_name, kite_name, policy_of, seconds, seed=7, n=1):
    task = make_task(task_name)
    kite = Kite.build(kite_geometry(kite_name))
    n_steps = int(round(seconds / kite.timestep))
    winds = np.stack([parse_wind("gusty").trace(n_steps, kite.timestep, seed + i) for i in range(n)])
    flight = fly(kite, policy_of(kite, n), winds, np.arange(seed, seed + n), record=True,
                 task=None if task_name == "figure8" else task)
    summary = {f: getattr(flight, f) for f in ("steps_flown", "crashed", "diverged", "mean_force", "mean_line_force")}
    summary.update({f"task_{k}": v for k, v in (flight.task_summary or {}).items()})
    # the flight itself: not the model hash, nor the energy ledger (added after the digests were taken)
    record = {k: v for k, v in flight.record.items() if k != "model_hash" and not k.startswith("ledger_")}
    return digest(record), digest(summary)


def _network(name):
    spec, genome, _ = load_controller(CONTROLLERS / name)

    def make(kite, n):
        scale = None if spec.n_inputs == 5 else make_task("pumping").input_scale
        return NetworkPolicy(spec, np.repeat(genome[None, :], n, axis=0), kite.timestep, scale)

    return make


FLIGHTS = {
    # the shipped figure-eight champion, batched and compiled (3 kites: the batch axis matters)
    "figure8 champion": ("figure8", "default", _network("dtrnn_seed2.json"), 42.0, 3),
    # a Python policy on the default kite
    "figure8 sine": ("figure8", "default", lambda k, n: SineSteering(0.3, 6.0), 20.0, 1),
    # the shipped pumping champion on its task (compiled ground station)
    "pumping champion": ("pumping", "pumping", _network("pumping_dtrnn_seed5.json"), 180.0, 2),
    # the hand-written pumping baselines (the Python hook path)
    "pumping heading": ("pumping", "pumping", lambda k, n: HeadingBaseline(k.timestep), 60.0, 1),
    "pumping figure-eight": ("pumping", "pumping",
                             lambda k, n: FigureEightBaseline(_network("dtrnn_seed2.json")(k, n)), 30.0, 1),
    # the pumping champion on the line model that makes no energy (the pumping task's kite since issue 18)
    "pumping champion, implicit lines": ("pumping", "pumping-implicit", _network("pumping_dtrnn_seed5.json"), 60.0, 2),
    # a figure-eight network on the elastic-lined kite, no task (rollout's elastic path)
    "figure8 on elastic lines": ("figure8", "pumping", _network("dtrnn_seed2.json"), 20.0, 1),
}

EXPECTED = {  # (record, summary) digests: main at a0dc235, but for the pumping task's books (below)
    "figure8 champion": ("08f512e3c5c8ea2f", "8020ed8c22379325"),
    "figure8 on elastic lines": ("a03cbed975ba117d", "84e4fe52ebeef276"),
    "figure8 sine": ("0fca545cb5a87c09", "65b2608cc97213bd"),
    # Retaken when the ground station began to charge its motors' positive work (issue 18): the flights'
    # positions, tensions and line lengths are bit for bit a0dc235's and its power is the record's
    # winch_power now, bit for bit (checked once against a0dc235); power and the energies are net.
    "pumping champion": ("69d75191569abe62", "a8e6a3ad6882496a"),
    # on implicit lines the step is booked after MuJoCo's, with the tensions that acted (retaken then)
    "pumping champion, implicit lines": ("41b64af6bac0515f", "d5f7ab2e49260110"),
    "pumping figure-eight": ("7906d55ca812c2fc", "08ecc55ff466f2eb"),
    "pumping heading": ("424ca4841c2673b6", "1262185f45a79925"),
}
# Records that differ between machines in a key the flight does not feed back: on the seventh session's
# machine (numpy 2.4.6, no AVX-512) the heading baseline's record digested to fdabc4d11fabbba1 where the
# machines before gave 424ca4841c2673b6, with its summary (steps flown, crash, mean forces, the task's
# energies, to the last bit) the same, and at the commit these digests were taken too; so the flight is
# the same and a recorded quantity's last bits follow the CPU (the Python policy path's numpy). Either
# record digest is accepted with that summary; the summary stays exact.
OTHER_MACHINES = {"pumping heading": {"fdabc4d11fabbba1"}}


@pytest.mark.parametrize("name", sorted(FLIGHTS))
def test_flights_are_bit_identical_to_the_digests(name):
    task, kite, policy, seconds, n = FLIGHTS[name]
    record, summary = _flight(task, kite, policy, seconds, n=n)
    assert summary == EXPECTED[name][1]
    assert record in {EXPECTED[name][0], *OTHER_MACHINES.get(name, ())}


def _evolution(task, tmp_path):
    config = EvolutionConfig.for_task(task, population=4, generations=2, trial_seconds=2.0, champion_traces=2,
                                      seed=3)
    evo = Evolution(config, tmp_path / task)
    evo.start()
    evo.run()
    _, genome, doc = load_controller(tmp_path / task / "champion.json")
    log = [row[:-1] for row in csv.reader((tmp_path / task / "log.csv").read_text().splitlines())]  # no wall time
    return digest({"genome": genome, "log": np.array(json.dumps(log)), "champion": np.array(json.dumps(doc["champion"]))})


# figure8: main at a0dc235; pumping: retaken for its net power and its kite's implicit lines (issue 18)
EXPECTED_EVOLUTIONS = {"figure8": "65021ae607dcebca", "pumping": "4600434f234d4b80"}


@pytest.mark.parametrize("task", ["figure8", "pumping"])
def test_short_evolutions_are_bit_identical_to_the_digests(task, tmp_path):
    assert _evolution(task, tmp_path) == EXPECTED_EVOLUTIONS[task]
