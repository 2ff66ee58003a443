"""The report's statistics and the return-to-trajectory measure, on data with known answers."""

import math

import numpy as np
import pytest

from kite_mj.assess import return_to_trajectory
from kite_mj.stats import (bootstrap_median_difference, fisher_exact, holm, mann_whitney, mcnemar_exact,
                            wilcoxon_signed_rank, wilson_interval)


def test_wilson_interval_known_values():
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.7225, abs=1e-4)


def test_fisher_exact_known_values():
    assert fisher_exact(3, 1, 1, 3) == pytest.approx(0.4857, abs=1e-4)  # Fisher's tea-tasting table
    assert fisher_exact(8, 2, 1, 5) == pytest.approx(0.03497, abs=1e-5)
    assert fisher_exact(10, 0, 0, 10) == pytest.approx(2 / math.comb(20, 10))
    assert fisher_exact(5, 5, 5, 5) == pytest.approx(1.0)


def test_mann_whitney_exact_and_approximate():
    assert mann_whitney([1, 2, 3], [4, 5, 6]) == (0.0, pytest.approx(0.1))  # 2 of C(6, 3) orderings
    assert mann_whitney(range(1, 6), range(6, 11))[1] == pytest.approx(2 / math.comb(10, 5))
    assert mann_whitney([4, 5, 6], [1, 2, 3])[0] == 9.0
    assert mann_whitney([1, 1, 1], [2, 2, 2])[1] == pytest.approx(0.1)  # ties: the exact permutation p
    u, p = mann_whitney([0.3], [0.0] * 10)  # one run against ten can never be significant
    assert u == 10.0 and p == pytest.approx(1 / 11)
    u, p = mann_whitney([1, 1, 2, 3], [2, 3, 4, 4])
    assert u == 2.0 and p == pytest.approx(10 / 70)  # ties: 10 of the C(8, 4) = 70 splits are as extreme
    assert mann_whitney([0.0] * 10, [0.3])[1] == pytest.approx(1 / 11)  # the lone run on the other side
    assert math.isnan(mann_whitney([], [1, 2])[1])
    assert mann_whitney([1, 2, 3], [1, 2, 3])[1] == pytest.approx(1.0)


def test_paired_tests_known_values():
    # six pairs all one way: 2 of the 2^6 sign flips are as extreme
    assert wilcoxon_signed_rank([1, 2, 3, 4, 5, 6], [0] * 6)[1] == pytest.approx(2 / 64)
    w, p, left = wilcoxon_signed_rank([5, 5, 1, 2], [5, 5, 0, 0])  # identical pairs are dropped
    assert left == 2 and p == pytest.approx(0.5)
    assert math.isnan(wilcoxon_signed_rank([1, 2], [1, 2])[1])  # all pairs identical: no test
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64) and mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(7, 0) == pytest.approx(2 / 128)


def test_bootstrap_interval_covers_the_shift():
    rng = np.random.default_rng(0)
    x, y = rng.normal(10, 1, 30), rng.normal(7, 1, 30)
    effect, lo, hi = bootstrap_median_difference(x, y, np.random.default_rng(1))
    assert lo < effect < hi and lo < 3 < hi and lo > 1.5
    paired = bootstrap_median_difference(x, x - 3 + rng.normal(0, 0.1, 30), np.random.default_rng(1), paired=True)
    assert paired[1] < 3 < paired[2] and paired[2] - paired[1] < hi - lo  # pairing removes the spread


def circle(centre_az, centre_el, radius, phase=0.0, n=400):
    t = np.linspace(0, 2 * np.pi, n) + phase
    return np.radians(centre_az + radius * np.cos(t)), np.radians(centre_el + radius * np.sin(t))


def test_return_to_trajectory_on_made_up_paths():
    a = circle(0, 30, 20)
    assert return_to_trajectory(*a, *a) == pytest.approx(0.0, abs=1e-6)
    assert return_to_trajectory(*a, *circle(0, 30, 20, phase=1.3)) < 0.2  # same pattern, other phase
    shifted = circle(0, 40, 20)  # 10 deg higher: the nearest points are up to 10 deg away
    assert 3 < return_to_trajectory(*a, *shifted) < 10.5
    moved = circle(60, 30, 5)
    assert return_to_trajectory(*a, *moved) > 30
    assert math.isnan(return_to_trajectory([], [], *a))


def test_holm_adjustment_known_values():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> kept rising: 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped
    assert holm([0.02]) == [0.02] and holm([]) == []


def test_a_sampled_permutation_p_is_the_same_each_time(monkeypatch):
    """Past EXACT_SPLITS scipy samples the sign flips; the seed fixes them, so a table printed twice agrees
    (2,000 samples here for speed; 27 pairs have 2^27 sign flips)."""
    import kite_mj.stats

    monkeypatch.setattr(kite_mj.stats, "EXACT_SPLITS", 2000)
    x = np.random.default_rng(3).normal(1.0, 0.3, 27)
    y = x - np.random.default_rng(4).normal(0.05, 0.2, 27)
    first, second = wilcoxon_signed_rank(x, y), wilcoxon_signed_rank(x, y)
    assert first == second and 0 < first[1] < 1 and first[2] == 27
