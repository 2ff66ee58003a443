import numpy as np
import pytest

from kite_mj.ga import GAParams, disjoint_pairs, draw_pair, infect, reflect, settle


def test_reflect_folds_into_range_like_a_mirror():
    np.testing.assert_allclose(reflect(np.array([0.5, 1.2, -1.3, 3.5, -1.0, 1.0])), [0.5, 0.8, -0.7, -0.5, -1.0, 1.0])
    x = np.random.default_rng(0).normal(0, 5, 1000)
    assert np.all(np.abs(reflect(x)) <= 1)


def test_tournament_overwrites_the_loser_only():
    rng = np.random.default_rng(0)
    pop = rng.uniform(-1, 1, (6, 10))
    before = pop.copy()
    pairs = np.array([[0, 1], [2, 3], [4, 5]])
    fitness = np.array([[1.0, 2.0], [5.0, 5.0], [3.0, -1.0]])
    winners = settle(np.random.default_rng(1), pop, pairs, fitness, GAParams(population=6, mutation=0.0))
    assert list(winners) == [1, 2, 4]  # a tie goes to the first of the pair
    for w, l in ((1, 0), (2, 3), (4, 5)):
        np.testing.assert_array_equal(pop[w], before[w])
        np.testing.assert_array_equal(pop[l], before[w])  # no mutation: a copy


def test_mutation_has_its_size_and_recombination_its_rate():
    rng = np.random.default_rng(3)
    winner, loser = np.zeros(20000), np.full(20000, 0.5)
    child = infect(rng, winner, loser, GAParams(population=2, mutation=0.01, recombination=0.3))
    from_winner = np.abs(child) < 0.25
    assert from_winner.mean() == pytest.approx(0.3, abs=0.02)
    assert np.std(child[from_winner]) == pytest.approx(0.01, rel=0.05)


def test_pairs_cover_the_population_and_respect_the_deme():
    rng = np.random.default_rng(4)
    for deme in (0, 1, 3):
        params = GAParams(population=20, deme=deme)
        for _ in range(20):
            pairs = disjoint_pairs(rng, params)
            assert sorted(pairs.ravel()) == list(range(20))
            a, b = draw_pair(rng, params)
            assert a != b
            if deme:
                assert min((a - b) % 20, (b - a) % 20) <= deme


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="population"):
        GAParams(population=7)
    with pytest.raises(ValueError, match="deme"):
        GAParams(population=10, deme=10)
