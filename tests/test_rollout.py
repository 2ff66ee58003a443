import math

import numpy as np
import pytest

from kite_mj.rollout import NoSteering, SineSteering, fly, start_positions
from kite_mj.sim import motor_gain
from kite_mj.wind import parse_wind

DT = 0.004


def winds(n, seconds, name="gusty", seed0=1):
    return parse_wind(name).traces(int(round(seconds / DT)), DT, range(seed0, seed0 + n))


def test_batch_and_callback_fly_the_same_trajectory(kite):
    w = winds(2, 5.0)
    steer = SineSteering(0.3, 3.0)
    a = fly(kite, steer, w, [5, 6], record=True, stepper="batch")
    b = fly(kite, steer, w, [5, 6], record=True, stepper="callback")
    assert np.abs(a.record["positions"] - b.record["positions"]).max() <= 1e-9
    np.testing.assert_array_equal(a.steps_flown, b.steps_flown)
    np.testing.assert_allclose(a.mean_line_force, b.mean_line_force, rtol=1e-12)


def test_batch_results_do_not_depend_on_threads_or_neighbours(kite):
    w = winds(3, 3.0)
    one = fly(kite, SineSteering(0.2, 2.0), w, [1, 2, 3], nthread=1)
    two = fly(kite, SineSteering(0.2, 2.0), w, [1, 2, 3], nthread=2)
    alone = fly(kite, SineSteering(0.2, 2.0), w[1:2], [2], nthread=1)
    np.testing.assert_array_equal(one.mean_force, two.mean_force)
    assert one.mean_force[1] == alone.mean_force[0]


def test_uncontrolled_kite_settles_downwind_and_pulls(kite):
    f = fly(kite, NoSteering(), winds(1, 30.0, "constant"), [1], record=True)
    assert not f.crashed[0] and not f.diverged[0]
    tail = f.record["positions"][-500:, 0].mean(axis=(0, 1))
    elevation = math.degrees(math.atan2(tail[2], math.hypot(tail[0], tail[1])))
    assert 50 < elevation < 85 and abs(tail[1]) < 0.5
    assert 100 < f.record["tensions"][-500:, 0].sum(axis=1).mean() < 250


def test_positive_command_turns_the_kite_to_its_right(kite):
    """A positive command shortens the right rear line; the kite goes to -y."""
    start = start_positions(kite, 0.0, math.radians(55))
    w = winds(2, 6.0, "constant")

    class Hold:
        def reset(self, n):
            pass

        def __call__(self, t, r):
            return np.array([0.15, -0.15])

    f = fly(kite, Hold(), w, [1, 1], qpos0=start, record=True)
    y = f.record["positions"][:, :, :, 1].mean(axis=2)
    steps = min(f.steps_flown)
    assert y[steps - 1, 0] < -1.0 < 1.0 < y[steps - 1, 1]
    assert f.record["motor"][steps - 1, 0] > 0


def test_motor_moves_one_percent_per_millisecond():
    assert motor_gain(0.004) == pytest.approx(1 - 0.99**4)
    assert motor_gain(0.001) == pytest.approx(0.01)


def test_crash_ends_the_trial_and_zeroes_later_fitness(kite):
    low = start_positions(kite, math.radians(60), math.radians(8))

    class Hard:
        def reset(self, n):
            pass

        def __call__(self, t, r):
            return np.full(len(r), 0.5)

    f = fly(kite, Hard(), winds(1, 20.0, "constant"), [1], qpos0=low, record=True)
    assert f.crashed[0] and not f.diverged[0]
    assert f.steps_flown[0] < f.n_steps
    assert f.crash_time[0] == pytest.approx(f.steps_flown[0] * DT)
    assert f.record["positions"][-1, 0, :, 2].min() <= 0
    # fitness counts the time after the crash as zero
    assert f.fitness("line")[0] == pytest.approx(f.record["line_force"][:, 0].sum() / f.n_steps)


def test_divergence_is_flagged_never_reset(kite):
    w = winds(2, 1.0, "constant")
    w[1, 50:] = np.nan  # a broken wind makes NaN forces in kite 1 only
    f = fly(kite, NoSteering(), w, [1, 2], record=True)
    assert not f.diverged[0] and f.steps_flown[0] == f.n_steps
    assert f.diverged[1] and not f.crashed[1]
    assert f.steps_flown[1] <= 52
    assert f.fitness("line")[1] == 0.0
    assert np.isnan(f.crash_time[0]) and f.crash_time[1] > 0


def test_constraints_hold_under_flight_loads(kite):
    """Link drift and line overshoot stay small in a hard sine-steered flight."""
    f = fly(kite, SineSteering(0.3, 4.0), winds(1, 15.0, "storm"), [3], record=True)
    pos = f.record["positions"][:, 0]
    drift = []
    for (ra, ca), (rb, cb) in kite.geometry.links():
        a, b = kite.geometry.particle_index(ra, ca), kite.geometry.particle_index(rb, cb)
        rest = np.linalg.norm(kite.reference_positions[a] - kite.reference_positions[b])
        drift.append(np.abs(np.linalg.norm(pos[:, a] - pos[:, b], axis=1) - rest).max())
    assert max(drift) < 0.02
    lengths = np.linalg.norm(pos[:, kite.line_tether_particles] - kite.line_anchor_positions, axis=2)
    overshoot = lengths[:, :2] - kite.line_rest_lengths[:2]
    assert overshoot.max() < 0.05


@pytest.mark.parametrize("kwargs, message", [
    ({"winds": np.zeros((2, 3))}, "winds must be"),
    ({"noise_seeds": [1, 2, 3]}, "noise_seeds must be"),
    ({"stepper": "gpu"}, "stepper must be"),
])
def test_bad_arguments_are_named(kite, kwargs, message):
    args = {"winds": winds(1, 0.1), "noise_seeds": [1], **kwargs}
    with pytest.raises(ValueError, match=message):
        fly(kite, NoSteering(), **args)


def test_bad_sine_is_refused():
    with pytest.raises(ValueError, match="amplitude"):
        SineSteering(0.8, 5)


def test_a_policy_returning_garbage_is_refused(kite):
    class Broken:
        def reset(self, n):
            pass

        def __call__(self, t, r):
            return np.full(len(r), np.nan)

    with pytest.raises(ValueError, match="finite commands"):
        fly(kite, Broken(), winds(1, 0.1), [1])


@pytest.mark.parametrize("kind", ["dtrnn", "ctrnn"])
def test_compiled_closed_loop_equals_the_python_loop(kite, kind):
    """Networks on the batch take one compiled call a step; a policy without it the Python path."""
    from kite_mj.controllers import NetworkPolicy, NetworkSpec

    spec = NetworkSpec(kind=kind)
    genomes = spec.random_genomes(np.random.default_rng(3), 12)

    class Opaque:  # the same networks, seen as any policy
        def __init__(self):
            self.inner = NetworkPolicy(spec, genomes, kite.timestep)

        def reset(self, n):
            self.inner.reset(n)

        def __call__(self, time, readings):
            return self.inner(time, readings)

    w = winds(12, 8.0, "gusty")
    a = fly(kite, NetworkPolicy(spec, genomes, kite.timestep), w, np.arange(12), record=True)
    b = fly(kite, Opaque(), w, np.arange(12), record=True)
    assert a.crashed.any()  # random networks: some crash, so stopping kites is covered too
    for key in ("positions", "command", "motor", "readings", "slice_force", "tensions", "flying"):
        np.testing.assert_array_equal(a.record[key], b.record[key], err_msg=key)
    np.testing.assert_array_equal(a.mean_line_force, b.mean_line_force)


def test_divergence_is_flagged_on_the_compiled_path(kite):
    """Networks steering (one compiled call a step): a NaN wind still ends only that trial, flagged."""
    from kite_mj.controllers import NetworkPolicy, NetworkSpec

    spec = NetworkSpec(kind="dtrnn")
    genomes = np.zeros((2, spec.genome_size))  # all-zero networks: a constant small command
    w = winds(2, 1.0, "constant")
    w[1, 50:] = np.nan
    f = fly(kite, NetworkPolicy(spec, genomes, kite.timestep), w, [1, 2], record=True)
    assert not f.diverged[0] and f.steps_flown[0] == f.n_steps
    assert f.diverged[1] and not f.crashed[1] and f.steps_flown[1] <= 52
    assert f.fitness("line")[1] == 0.0


def test_fixed_commands_send_the_same_commands_to_every_kite():
    from kite_mj.rollout import FixedCommands

    policy = FixedCommands(0.1, 0.5)
    policy.reset(3)
    assert policy(0.0, np.zeros((3, 8))).tolist() == [[0.1, 0.5]] * 3
    with pytest.raises(ValueError, match="commands must be in"):
        FixedCommands(0.0, 0.6)


def test_start_pose_is_a_pose_only_for_a_fixed_start(kite):
    from kite_mj.rollout import start_pose

    assert start_pose(kite, "zenith") is None and start_pose(kite, "random") is None
    assert np.array_equal(start_pose(kite, "10,45"), start_positions(kite, math.radians(10), math.radians(45)))
    with pytest.raises(ValueError, match="start must be zenith, random or AZIMUTH,ELEVATION"):
        start_pose(kite, "45")
