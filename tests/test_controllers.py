import math

import numpy as np
import pytest

from kite_mj.controllers import (SENSOR_SCALE, NetworkPolicy, NetworkSpec, ctrnn_step, dtrnn_step,
                                 load_controller, save_controller)


def sig(x):
    return 1 / (1 + math.exp(-x))


def test_dtrnn_step_matches_hand_computation():
    rng = np.random.default_rng(0)
    n = 3
    x = rng.normal(size=(1, 5))
    w_in, w, theta = rng.normal(size=(1, n, 5)), rng.normal(size=(1, n, n)), rng.normal(size=(1, n))
    state = rng.normal(size=(1, n))
    prev = state.copy()
    out = np.zeros(1)
    dtrnn_step(x, w_in, w, theta, state, np.zeros((1, n)), out)
    for j in range(n):
        net = sum(w_in[0, j, k] * x[0, k] for k in range(5)) + sum(w[0, j, i] * prev[0, i] for i in range(n))
        assert state[0, j] == pytest.approx(sig(net) - theta[0, j], abs=1e-14)
        if j == 0:
            assert out[0] == pytest.approx(sig(net) - 0.5, abs=1e-14)


def test_ctrnn_euler_step_matches_hand_computation():
    rng = np.random.default_rng(1)
    n, dt = 3, 0.004
    x = rng.normal(size=(1, 5))
    w_in, w, theta = rng.normal(size=(1, n, 5)), rng.normal(size=(1, n, n)), rng.normal(size=(1, n))
    tau = np.array([[0.05, 0.5, 2.0]])
    y = rng.normal(size=(1, n))
    prev = y.copy()
    out = np.zeros(1)
    ctrnn_step(x, w_in, w, theta, tau, dt, y, np.zeros((1, n)), out)
    for j in range(n):
        drive = -prev[0, j] + sum(w_in[0, j, k] * x[0, k] for k in range(5)) + sum(
            w[0, j, i] * sig(prev[0, i] - theta[0, i]) for i in range(n))
        assert y[0, j] == pytest.approx(prev[0, j] + dt / tau[0, j] * drive, abs=1e-14)
    assert out[0] == pytest.approx(sig(y[0, 0] - theta[0, 0]) - 0.5, abs=1e-14)


def test_genome_mapping_covers_the_documented_ranges():
    for kind in ("dtrnn", "ctrnn"):
        spec = NetworkSpec(kind)
        assert spec.genome_size == 7 * 5 + 49 + 7 + (7 if kind == "ctrnn" else 0)
        lo, hi = spec.decode(-np.ones(spec.genome_size)), spec.decode(np.ones(spec.genome_size))
        assert lo["weights"].min() == -5 and hi["weights"].max() == 5
        assert hi["thresholds"].max() == (1 if kind == "dtrnn" else 10)
        if kind == "ctrnn":
            np.testing.assert_allclose(lo["time_constants"], 0.05)
            np.testing.assert_allclose(hi["time_constants"], 2.0)
            mid = spec.decode(np.zeros(spec.genome_size))["time_constants"]
            np.testing.assert_allclose(mid, math.sqrt(0.05 * 2.0))
    g = np.arange(NetworkSpec().genome_size) / 1000
    p = NetworkSpec().decode(g)
    assert p["input_weights"][0, 1, 2] == pytest.approx(5 * g[1 * 5 + 2])  # neuron 1, input 2
    assert p["weights"][0, 2, 3] == pytest.approx(5 * g[35 + 2 * 7 + 3])  # to neuron 2, from neuron 3


def test_centre_crossing_sets_thresholds_from_incoming_weights():
    spec = NetworkSpec("ctrnn")
    g = spec.random_genomes(np.random.default_rng(2), 50, centre_crossing=True)
    p = spec.decode(g)
    expected = np.clip(p["weights"].sum(axis=2) / 2, -10, 10)
    np.testing.assert_allclose(p["thresholds"], expected, atol=1e-12)
    with pytest.raises(ValueError, match="ctrnn"):
        NetworkSpec("dtrnn").random_genomes(np.random.default_rng(0), 2, centre_crossing=True)


def test_policy_scales_inputs_and_steers_each_kite_with_its_own_network():
    spec = NetworkSpec()
    genomes = np.zeros((2, spec.genome_size))
    genomes[1, 2] = 0.2  # neuron 0 listens to the azimuth in network 1 only
    pol = NetworkPolicy(spec, genomes, 0.004)
    pol.reset(2)
    readings = np.tile(SENSOR_SCALE, (2, 1)) * [0, 0, 1.0, 0, 0]
    u = pol(0.0, readings)
    assert u[0] == pytest.approx(0.0)
    assert u[1] == pytest.approx(sig(1.0) - 0.5)
    with pytest.raises(ValueError, match="cannot steer"):
        pol.reset(3)


def test_controller_files_round_trip_and_bad_ones_are_refused(tmp_path):
    spec = NetworkSpec("ctrnn")
    genome = np.linspace(-1, 1, spec.genome_size)
    save_controller(tmp_path / "c.json", spec, genome, note="x")
    spec2, genome2, doc = load_controller(tmp_path / "c.json")
    assert spec2 == spec and np.array_equal(genome2, genome) and doc["note"] == "x"
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a kite_mj controller"):
        load_controller(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="cannot read controller"):
        load_controller(tmp_path / "missing.json")
    (tmp_path / "flight.npz").write_bytes(b"PK\x03\x04\xc3\x28")  # a zip's start, not UTF-8: a flight record
    with pytest.raises(ValueError, match="it is binary, not JSON"):
        load_controller(tmp_path / "flight.npz")
    with pytest.raises(ValueError, match="controller must be one of"):
        NetworkSpec("lstm")
