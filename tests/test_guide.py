"""The guided controller (kite_mj.guide): the compiled baselines, and a zero network flying the baseline."""

import numpy as np
import pytest

from kite_mj.baselines import FlightPathBaseline, HeadingBaseline
from kite_mj.controllers import NetworkPolicy, NetworkSpec
from kite_mj.evolve import EvolutionConfig
from kite_mj.geometry import kite_geometry
from kite_mj.guide import guide_commands, guide_params, new_guide_state
from kite_mj.kite import Kite
from kite_mj.rollout import fly
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import FIELD_STATION, INPUT_NAMES
from kite_mj.wind import parse_wind

DT = 0.004


def made_up_inputs(steps, n, rng):
    """(steps, n, k) inputs that wander over the window, through both phases and both guards."""
    t = np.arange(steps)[:, None] * DT
    phase0 = rng.uniform(0, 6, n)
    x = np.zeros((steps, n, len(INPUT_NAMES)))
    x[..., 2] = 0.7 * np.sin(0.9 * t + phase0) + rng.normal(0, 0.02, (steps, n))
    x[..., 3] = 0.8 + 0.6 * np.sin(0.5 * t + 2 * phase0) + rng.normal(0, 0.02, (steps, n))
    x[..., 5] = (np.sin(0.3 * t + phase0) > 0.3).astype(float)
    x[..., 6] = 12.5 + 12.5 * np.sin(0.2 * t + phase0)
    return x


@pytest.mark.parametrize("baseline", [HeadingBaseline(DT), FlightPathBaseline(DT, 25.0)],
                         ids=["heading", "flightpath"])
def test_the_compiled_guide_is_the_baseline(baseline):
    steps, n = 3000, 6
    x = made_up_inputs(steps, n, np.random.default_rng(3))
    baseline.reset(n)
    state, params, out = new_guide_state(n), guide_params(baseline), np.zeros((n, 2))
    flying = np.ones(n, bool)
    differences, holding, phases = [], 0, set()
    for k in range(steps):
        want = baseline(k * DT, x[k])
        guide_commands(x[k], state, params, flying, out)
        differences.append(np.abs(out - want).max())
        holding += int((want[:, 1] > 0).sum())
        phases |= set(np.sign(want[:, 0]).tolist())
    assert max(differences) < 1e-9
    # the made-up inputs went through the retraction's hold and both steering directions
    assert 0 < holding < steps * n and {-1.0, 1.0} <= phases


def test_a_crashed_kite_keeps_its_guide_state():
    baseline = HeadingBaseline(DT)
    x = made_up_inputs(2, 2, np.random.default_rng(0))
    state, out = new_guide_state(2), np.zeros((2, 2))
    guide_commands(x[0], state, guide_params(baseline), np.array([True, False]), out)
    assert state[0, 6] == 1.0 and np.all(state[1] == new_guide_state(1)[0]) and np.all(out[1] == 0.0)


class Uncompiled:
    """A policy without compiled_step: the task's hooks one by one (ClosedLoop's Python path)."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self, n):
        self.policy.reset(n)

    def __call__(self, t, x):
        return self.policy(t, x).copy()


@pytest.fixture(scope="module")
def guided_flights():
    kite = Kite.build(kite_geometry("pumping-implicit"))
    options = FIELD_STATION
    plain, guided = make_task("pumping", options), make_task("pumping", {**options, "guide": "heading"})
    steps = int(12.0 / kite.timestep)
    winds = parse_wind("gusty").traces(steps, kite.timestep, np.array([11, 12]))
    spec = NetworkSpec(n_inputs=len(INPUT_NAMES), n_outputs=2)

    def network(n, genome):
        return NetworkPolicy.copies(spec, genome, n, kite.timestep, guided.input_scale)

    zero = np.zeros(spec.genome_size)
    nudged = zero.copy()
    nudged[6] = 0.1  # the reeled-out length into the steering neuron: a small bias as line goes out
    out = {"baseline": fly(kite, HeadingBaseline(kite.timestep), winds, [1, 2], task=plain, nthread=1, record=True),
           "zero network, guided": fly(kite, network(2, zero), winds, [1, 2], task=guided, nthread=1, record=True),
           "nudged, compiled": fly(kite, network(2, nudged), winds, [1, 2], task=guided, nthread=1, record=True),
           "nudged, uncompiled": fly(kite, Uncompiled(network(2, nudged)), winds, [1, 2], task=guided, nthread=1,
                                     record=True)}
    return out


def test_a_zero_network_on_the_guided_task_flies_the_baseline(guided_flights):
    baseline, zero = guided_flights["baseline"], guided_flights["zero network, guided"]
    a, b = baseline.record["winch_tension"], zero.record["winch_tension"]
    # numpy's and numba's last bits differ (1e-16), and a gusty flight grows that over 12 s: measured
    # 0.02 N of 1.7 kN at most
    assert np.abs(a - b).max() < 1e-4 * np.abs(a).max()
    assert np.array_equal(baseline.record["phase"], zero.record["phase"])
    # and the flight did something: it launched, pulled and steered both ways
    assert a.max() > 300 and zero.record["steer"].min() < -0.05 < 0.05 < zero.record["steer"].max()


def test_the_guided_task_adds_the_network_to_the_baseline(guided_flights):
    zero, compiled, python = (guided_flights[k] for k in ("zero network, guided", "nudged, compiled",
                                                           "nudged, uncompiled"))
    # a network that is not zero changes the flight, the same way in the compiled and the Python step
    assert np.abs(compiled.record["steer"] - zero.record["steer"]).max() > 1e-3
    assert np.abs(compiled.record["winch_tension"] - python.record["winch_tension"]).max() < 1e-4 * np.abs(
        compiled.record["winch_tension"]).max()


def test_a_guided_task_refuses_a_baseline_and_a_bad_guide():
    kite = Kite.build(kite_geometry("pumping-implicit"))
    with pytest.raises(ValueError, match="adds the heading baseline"):
        make_task("pumping", {"guide": "heading"}).baseline("heading", kite)
    with pytest.raises(ValueError, match="guide must be one of heading, flightpath"):
        make_task("pumping", {"guide": "course"})


def test_init_spread_narrows_the_first_genomes_and_is_checked():
    spec = NetworkSpec(n_inputs=len(INPUT_NAMES), n_outputs=2)
    wide = spec.random_genomes(np.random.default_rng(5), 4)
    narrow = spec.random_genomes(np.random.default_rng(5), 4, spread=0.05)
    assert np.allclose(narrow, 0.05 * wide) and np.abs(wide).max() > 0.5
    with pytest.raises(ValueError, match=r"init_spread must be in \(0, 1\]"):
        EvolutionConfig(init_spread=0.0)


def test_a_reset_kite_starts_its_guide_again_and_the_others_keep_theirs():
    from kite_mj.sim import KiteSim

    kite = Kite.build(kite_geometry("pumping-implicit"))
    run = make_task("pumping", {"guide": "heading"}).start(KiteSim(kite, 2, nthread=1))
    run.guide_state[:] = 5.0
    run.reset(np.array([1]))
    assert np.all(run.guide_state[0] == 5.0) and np.array_equal(run.guide_state[1], new_guide_state(1)[0])
    with pytest.raises(ValueError, match="a guide steers and depowers: it needs outputs = 2"):
        make_task("pumping", {"guide": "heading", "outputs": 3})


def test_a_figure_eight_policy_on_a_guided_task_adds_its_steering_and_no_depower():
    from kite_mj.guide import SteeringResidual

    class Steer:
        def reset(self, n):
            pass

        def __call__(self, t, x):
            assert x.shape[1] == 5  # the Table 1 readings only
            return np.full(len(x), 0.1)

    policy, what = make_task("pumping", {"guide": "heading"}).adapt(Steer(), "a steering")
    assert isinstance(policy, SteeringResidual) and "added to the heading baseline" in what
    policy.reset(3)
    x = np.zeros((3, len(INPUT_NAMES)))
    x[:, 5] = [0.0, 1.0, 1.0]  # traction and retraction alike
    assert np.array_equal(policy(0.0, x), np.array([[0.1, 0.0]] * 3))


def test_the_baselines_target_elevation_reaches_the_task_baselines_and_the_guide():
    kite = Kite.build(kite_geometry("pumping-implicit"))
    aimed = make_task("pumping", {"baseline_target_elevation": 0.5})
    for name in ("heading", "flightpath"):
        assert aimed.baseline(name, kite)[0].target_elevation == 0.5
        assert make_task("pumping").baseline(name, kite)[0].target_elevation == 0.8  # the baselines' own
    # a guided run's compiled guide carries it (its GUIDE_PARAMS), and a zero network then flies the aimed
    # baseline's commands
    from kite_mj.guide import GUIDE_PARAMS
    from kite_mj.sim import KiteSim

    sim = KiteSim(kite, 1, nthread=1)
    run = make_task("pumping", {"guide": "flightpath", "baseline_target_elevation": 0.5}).start(sim)
    assert run.guide_params[GUIDE_PARAMS.index("target_elevation")] == 0.5
    x = made_up_inputs(2000, 3, np.random.default_rng(4))
    baseline = FlightPathBaseline(DT, 25.0, target_elevation=0.5)
    baseline.reset(3)
    state, out = new_guide_state(3), np.zeros((3, 2))
    worst = 0.0
    for k in range(2000):
        want = baseline(k * DT, x[k])
        guide_commands(x[k], state, run.guide_params, np.ones(3, bool), out)
        worst = max(worst, float(np.abs(out - want).max()))
    assert worst < 1e-9
    for bad in (2.0, 0.3):
        with pytest.raises(ValueError, match=r"baseline_target_elevation must be 0 \(the baselines' own\) or in"):
            make_task("pumping", {"baseline_target_elevation": bad})
