"""How much of a pumping controller's crash rate is chaos: the guided task's zero network (HeadingBaseline)
and five copies of it perturbed by 1e-6 in every gene, each on the same 20 held-out gusty traces.

  python scripts/measure_crash_chaos.py

Prints each one's crash rate and whole-cycle power, then each trace's crash count over the six.
"""
import argparse

import numpy as np

from kite_mj.controllers import NetworkSpec
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.power import assess_pumping
from kite_mj.tasks import make_task
from kite_mj.tasks.pumping import FIELD_STATION, INPUT_NAMES, TEST_SEED
from kite_mj.wind import parse_wind


def main() -> int:
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    kite = Kite.build(kite_geometry("pumping-implicit"))
    task = make_task("pumping", {**FIELD_STATION, "guide": "heading"})
    spec = NetworkSpec(n_inputs=len(INPUT_NAMES), n_outputs=2)
    rng = np.random.default_rng(7)
    crashes = []
    for k in range(6):
        g = np.zeros(spec.genome_size) if k == 0 else rng.normal(0, 1e-6, spec.genome_size)
        a = assess_pumping(kite, spec, g, task, parse_wind("gusty"), 20, 180.0, first_seed=TEST_SEED)
        c = np.array([f["crashed"] for f in a["flights"]])
        crashes.append(c)
        print(k, "crash rate %.2f, whole cycles %.0f W" % (a["crash_rate"], a["cycle_power_mean"]), flush=True)
    c = np.array(crashes)
    print("per trace crash count over 6 near-identical controllers:", c.sum(0).tolist())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
