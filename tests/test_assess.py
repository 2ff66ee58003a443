"""The held-out test set: a part flown alone is the same as in the whole; the force a crash costs."""

import json

import numpy as np

from kite_mj.assess import battery
from kite_mj.controllers import NetworkSpec
from kite_mj.kite import Kite


def test_a_part_of_the_test_set_flown_alone_equals_it_in_the_whole():
    kite = Kite.build()
    spec = NetworkSpec(kind="dtrnn")
    genome = spec.random_genomes(np.random.default_rng(5), 1)[0]
    whole = battery(kite, spec, genome, traces=1)
    part = battery(kite, spec, genome, traces=1, only=("gusty", "fig5"))
    assert set(part) >= {"gusty", "fig5"} and "light" not in part and "storm" not in part
    for name in ("gusty", "fig5"):  # as JSON: NaN (no pattern) equals NaN there
        assert json.dumps(part[name]) == json.dumps(whole[name])
    assert part["robust_figure_eights"] == whole["robust_figure_eights"]
    g = whole["gusty"]
    # the force over the whole trial is the flown mean scaled by the time flown: never more
    assert g["trial_line_force"] <= g["line_force"] + 1e-9
    assert g["crash_rate"] == 0 or g["trial_line_force"] < g["line_force"]
    f = whole["fig5"]
    assert f["return_n"] + f["parked"] <= f["traces"]
