"""The report's comparisons on made-up runs: the verdict's direction, pairing, and the wall time."""

import numpy as np

from kite_mj.report import compare, unique_wall_seconds

GA = {"controller": "dtrnn", "population": 20, "seed": 1}


def runs(values, metric="crash_rate", config=None, genomes=None):
    out = []
    for k, v in enumerate(values):
        log = [{"crashes": 3.0, "diverged": 0.0}] * 4 + [{"crashes": float(k + len(config or {})), "diverged": 0.0}]  # apart from here
        out.append({"seed": k + 1, "source": None, "log": log, "run": {"config": {**GA, **(config or {}), "seed": k + 1}},
                    "champion": {"genome": (genomes or [[float(k)]] * len(values))[k], "champion": {}},
                    "assessment": {"gusty": {"crash_rate": float(v)}, "robust_figure_eights": bool(v > 0)}})
    return out


def test_tied_medians_with_a_significant_test_take_the_direction_from_the_test():
    # medians tie at 0, yet every nonzero A lies above every nonzero B: Mann-Whitney p = 0.01.
    # The old verdict read the sign of the median difference (0) and said "the opposite holds".
    a = runs([0] * 6 + [5, 6, 7, 8], config={"wind": "constant"})
    b = runs([-8, -7, -6, -5] + [0] * 6)
    assert np.median([0] * 6 + [5, 6, 7, 8]) == np.median([-8, -7, -6, -5] + [0] * 6)
    c = compare(a, b, "gusty.crash_rate", "A", np.random.default_rng(0))
    assert c["test"] == "Mann-Whitney U" and c["p"] < 0.05 and c["effect"] == 0
    assert c["verdict"] == "supported"
    c = compare(a, b, "gusty.crash_rate", "B", np.random.default_rng(0))
    assert c["verdict"] == "not supported (the opposite holds)"


def test_runs_that_fly_the_same_first_generation_are_tested_as_pairs():
    a = runs([3, 4, 5, 6, 7, 8], genomes=[[1.0], [2.0], [3.0], [4.0], [5.0], [6.0]])
    b = runs([2, 3, 4, 5, 6, 7], config={"fitness": "total"},
             genomes=[[1.0], [9.0], [3.0], [9.0], [9.0], [9.0]])
    c = compare(a, b, "gusty.crash_rate", "A", np.random.default_rng(0))
    # six pairs all one way by 1: the exact signed-rank p is 2 / 2^6; unpaired it would not be significant
    assert c["test"].startswith("Wilcoxon signed-rank") and c["p"] == 2 / 64
    assert "6 seed pairs, 2 with identical champions, crash counts alike for a median 4 generations" in c["described"]
    other_wind = compare(a, runs([2, 3, 4, 5, 6, 7], config={"wind": "constant"}), "gusty.crash_rate", "A",
                         np.random.default_rng(0))
    assert other_wind["test"] == "Mann-Whitney U" and "seed-paired reading: Wilcoxon" in other_wind["described"]
    robust = compare(runs([1, 1, 1, 1, 1, 0]), runs([0, 0, 0, 0, 0, 0], config={"fitness": "total"}), "robust",
                     "A", np.random.default_rng(0))
    assert robust["test"] == "McNemar exact (5 vs 0 discordant)" and robust["p"] == 2 / 32


def test_wall_time_counts_a_continuations_copied_generations_once():
    source = {"seed": 1, "source": None, "log": [{"wall_seconds": 10.0}] * 3}
    longer = {"seed": 1, "source": "base", "log": [{"wall_seconds": 10.0}] * 3 + [{"wall_seconds": 1.0}] * 2}
    assert unique_wall_seconds({"base": [source], "longer": [longer]}) == 32.0


def test_a_task_option_that_changes_the_flight_breaks_the_pairing_and_a_scoring_one_does_not():
    pumping = {"task": "pumping"}
    a = runs([3, 4, 5, 6, 7, 8], config=pumping, genomes=[[1.0], [2.0], [3.0], [4.0], [5.0], [6.0]])
    scored = runs([2, 3, 4, 5, 6, 7], config={**pumping, "task_options": {"crash_cost": 500.0}},
                  genomes=[[1.0], [9.0], [3.0], [9.0], [9.0], [9.0]])
    guided = runs([2, 3, 4, 5, 6, 7], config={**pumping, "task_options": {"guide": "heading"}})
    assert compare(a, scored, "gusty.crash_rate", "A", np.random.default_rng(0))["test"].startswith("Wilcoxon")
    assert compare(a, guided, "gusty.crash_rate", "A", np.random.default_rng(0))["test"] == "Mann-Whitney U"
