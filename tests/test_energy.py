"""The energy ledger (kite_mj.energy): record measures, the per-step kernel, closure across policies."""

import dataclasses
import pathlib

import numpy as np
import pytest

from kite_mj import energy
from kite_mj.baselines import HeadingBaseline
from kite_mj.controllers import NetworkPolicy, load_controller
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.rollout import NoSteering
from kite_mj.tasks import make_task

CHECKOUT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def pumping_kite():
    return Kite.build(kite_geometry("pumping"))


def _one_line_record(tensions, lengths):
    """A record of one kite whose four lines all run straight up (+z) from the origin, lengths (T,) m."""
    t = len(lengths)
    positions = np.zeros((t, 1, 1, 3))
    positions[:, 0, 0, 2] = lengths
    return {"positions": positions, "tensions": np.repeat(np.asarray(tensions, float)[:, None, None], 4, axis=2)}


def test_line_work_samples_the_tension_at_start_end_and_mid_step():
    # A line let out 1 cm a step while its tension rises 10 N a step.
    n = 50
    lengths = 25.0 + 0.01 * np.arange(n)
    tensions = 100.0 + 10.0 * np.arange(n)
    work = energy.line_work(_one_line_record(tensions, lengths), [0, 0, 0, 0], np.zeros((4, 3)))
    # intervals k-1 -> k, k = 1 .. n-2: start tension tensions[k], end tensions[k + 1]
    k = np.arange(1, n - 1)
    assert work["start"][0] == pytest.approx(4 * np.sum(tensions[k] * 0.01))
    assert work["end"][0] == pytest.approx(4 * np.sum(tensions[k + 1] * 0.01))
    assert work["mid"][0] == pytest.approx(4 * np.sum(0.5 * (tensions[k] + tensions[k + 1]) * 0.01))
    assert work["generous"][0] == work["end"][0]  # rising tension on a paying-out line: the end is largest


def test_snaps_count_slack_to_taut_jumps_above_the_threshold():
    t = np.zeros((6, 1, 4))
    t[:, 0, 2] = [0, 150, 0, 50, 0, 101]  # rear left: two snaps (150, 101), one soft take-up (50)
    t[:, 0, 3] = [0, 0, 0, 0, 0, 0]
    t[:, 0, 0] = [0, 500, 0, 500, 0, 500]  # a front line is not a rear line
    assert energy.count_snaps(t)[0] == 2
    assert energy.slack_fraction(t)[0] == pytest.approx((3 + 6) / 12)


def test_ground_energy_needs_a_pumping_record_and_the_bar_holds_the_net():
    with pytest.raises(ValueError, match="winch power"):
        energy.ground_energy({"tensions": np.zeros((2, 1, 4))})
    g = energy.ground_energy({"power": np.full((250, 1), 100.0), "winch_power": np.full((250, 1), 120.0),
                              "timestep": np.array(0.004)})
    assert g["net"][0] == pytest.approx(100.0) and g["winch"][0] == pytest.approx(120.0)
    assert list(energy.within_line_work([1149.0, 1151.0, 99.0, 101.0], [1000.0, 1000.0, 0.0, 0.0])) == \
        [True, False, True, False]


def test_the_ledger_needs_a_diagonal_constant_mass(kite):
    c = energy.LedgerConstants.of(kite)
    assert c.mass.shape == (kite.model.nv,) and np.all(c.mass > 0)
    assert c.gravity == pytest.approx(9.81) and not c.elastic


def test_default_kite_ledger_closes_and_the_kinetic_identity_is_exact(kite):
    # The bar: within 1 % of the largest term; the integrator identity to rounding.
    led = energy.measure(kite, make_task("figure8"), energy.ProbePolicy("bang-bang", 1, period=1.0), 4.0, [1, 2])
    assert np.all(np.abs(led["integrator"]) < 1e-9 * led["largest_term"])
    assert np.all(np.abs(led["residual_fraction"]) < 0.01)
    assert np.all(led["steering_spent"] >= 0) and np.all(led["steering_spent"] >= -led["steering"] - 1e-9)
    # the constraints are named terms, and dissipate on balance
    assert np.all(led["links"] > 0) and np.all(led["links_made"] > 0)
    led = energy.measure(kite, make_task("figure8"), NoSteering(), 3.0, [3])
    assert abs(led["residual_fraction"][0]) < 0.01 and led["steering"][0] == 0.0


@pytest.mark.parametrize("kind", energy.ProbePolicy.KINDS + ("champion",))
def test_default_kite_ledger_closes_for_every_policy(kite, kind):
    # The bar on the default kite (inextensible limit lines): within 1 % of the largest term.
    if kind == "champion":
        spec, genome, _ = load_controller(CHECKOUT / "models/controllers/dtrnn_seed2.json")
        policy = NetworkPolicy.copies(spec, genome, 2, kite.timestep)
    else:
        policy = energy.ProbePolicy(kind, 1, period=1.0)
    led = energy.measure(kite, make_task("figure8"), policy, 6.0, [11, 12])
    assert np.all(np.abs(led["residual_fraction"]) < 0.01)
    assert np.all(np.abs(led["integrator"]) < 1e-9 * led["largest_term"])
    assert np.all(led["limit_lines"] >= -1e-6 * led["largest_term"])  # the limit lines dissipate on balance


@pytest.mark.parametrize("kind", ("heading", "figure8-baseline", "random", "sine", "bang-bang", "champion"))
def test_implicit_lines_never_make_energy(kind):
    # Pumping task on the implicit lines: the ledger closes within 1 % for every policy, with
    # semi-implicit Euler's share on the lines named (stepping, a loss; sweep, docs/energy.md).
    from kite_mj.baselines import FigureEightBaseline

    k = Kite.build(kite_geometry("pumping-implicit"))
    task = make_task("pumping")
    if kind == "heading":
        policy = HeadingBaseline(k.timestep)
    elif kind == "figure8-baseline":
        spec, genome, _ = load_controller(CHECKOUT / "models/controllers/dtrnn_seed2.json")
        policy = FigureEightBaseline(NetworkPolicy.copies(spec, genome, 2, k.timestep))
    elif kind == "champion":
        policy = _champion(k, task, 2)
    else:  # the periods of docs/energy.md's table; a 1 s sine lost 8-16 % (measured, 8 s flights)
        policy = energy.ProbePolicy(kind, 2, period=4.0 if kind == "sine" else 2.0)
    led = energy.measure(k, task, policy, 8.0, [21, 22])
    assert np.all(np.abs(led["residual_fraction"]) < 0.01)
    assert np.all(np.abs(led["integrator"]) < 1e-9 * led["largest_term"])
    assert np.all(led["stepping"] <= 0.0)
    ground = led["winch"] + led["depower"] + led["steering"]
    assert np.all(energy.within_line_work(ground, led["line_work"]))  # the bar, actuators counted
    assert np.all(energy.within_line_work(led["net_energy"], led["line_work"]))


def test_pumping_ledger_books_the_winch_as_the_task_does_and_closes_for_the_heading_baseline(pumping_kite):
    k = pumping_kite
    led = energy.measure(k, make_task("pumping"), HeadingBaseline(k.timestep), 20.0, [4242, 3131])
    # the task books the winch less the actuators' positive work (the ground station's net), as the ledger
    assert led["net_energy"] == pytest.approx(led["task_energy"], rel=1e-9, abs=1e-6)
    assert np.all(np.abs(led["integrator"]) < 1e-9 * led["largest_term"])
    assert np.all(np.abs(led["residual_fraction"]) < 0.01)
    assert np.all(led["line_damping"] > 0)


def _champion(kite, task, n):
    spec, genome, _ = load_controller(CHECKOUT / "models/controllers/pumping_dtrnn_seed5.json")
    return NetworkPolicy.copies(spec, genome, n, kite.timestep, task.input_scale)


def test_the_ledger_catches_the_explicit_lines_making_energy(pumping_kite):
    # The shipped champion's snapping rear lines on the explicit model: the ledger must not close
    # (measured at 180 s: residual +54 % and +65 % of the largest term, seeds 4242 and 3131).
    task = make_task("pumping")
    led = energy.measure(pumping_kite, task, _champion(pumping_kite, task, 1), 30.0, [4242])
    assert led["residual_fraction"][0] > 0.05
    assert led["winch"][0] > led["line_work"][0]  # the ground receives more than the kite gives its lines
    assert led["snaps"][0] > 10


def test_implicit_lines_make_no_energy_and_pass_the_ledger_for_the_baseline():
    k = Kite.build(dataclasses.replace(kite_geometry("pumping"), line_model="implicit"))
    task = make_task("pumping")
    led = energy.measure(k, task, _champion(k, task, 1), 30.0, [4242])
    assert abs(led["residual_fraction"][0]) < 0.01
    assert led["stepping"][0] + led["sweep"][0] < 0.0  # the numerical share dissipates on balance
    assert energy.within_line_work(led["net_energy"], led["line_work"])[0]  # the bar
    assert np.all(np.abs(led["integrator"]) < 1e-3 * led["largest_term"])
    led = energy.measure(k, task, HeadingBaseline(k.timestep), 20.0, [4242, 3131])
    assert np.all(np.abs(led["residual_fraction"]) < 0.01)


def test_the_ledger_only_watches(pumping_kite):
    # KiteSim(ledger=True) flies the same flight as rollout.fly: same steps, same winch energy.
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    k, task = pumping_kite, make_task("pumping")
    winds = parse_wind("gusty").traces(2500, k.timestep, np.array([7, 8]))
    flight = fly(k, _champion(k, task, 2), winds, [7, 8], task=task)
    flown, crashed, summary, led = energy.fly_with_ledger(k, _champion(k, task, 2), winds, [7, 8], task=task)
    assert np.array_equal(flown, flight.steps_flown)
    assert np.array_equal(summary["energy"], flight.task_summary["energy"])
    assert led["net_energy"] == pytest.approx(summary["energy"], rel=1e-9)


def test_probe_policies_reject_bad_input():
    with pytest.raises(ValueError, match="probe policy"):
        energy.ProbePolicy("chaos", 1)
    with pytest.raises(ValueError, match="outputs"):
        energy.ProbePolicy("sine", 3)
    p = energy.ProbePolicy("bang-bang", 2, period=1.0)
    p.reset(2)
    assert np.array_equal(p(0.5, None), [[0.5, -0.5]] * 2) and np.array_equal(p(1.5, None), [[-0.5, 0.5]] * 2)


def test_on_implicit_lines_the_task_books_what_the_ledger_does():
    # the ground station books its step after MuJoCo's, with the tensions that acted (finish_lines):
    # a fitness booked with the last step's tensions let the shipped champion's 'net power' read +63 W
    # where the ledger gave -4 W (20 test traces)
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    k, task = Kite.build(kite_geometry("pumping-implicit")), make_task("pumping")
    winds = parse_wind("gusty").traces(5000, k.timestep, np.array([7, 8]))
    flight = fly(k, _champion(k, task, 2), winds, [7, 8], task=task, ledger=True)
    assert np.abs(flight.task_summary["energy"]).max() > 100  # the winch did work
    assert flight.ledger["net_energy"] == pytest.approx(flight.task_summary["energy"], rel=1e-9, abs=1e-6)
