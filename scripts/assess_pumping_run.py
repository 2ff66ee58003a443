"""Assess one pumping run's champion on pumping_report.py's test traces: DIR/assessment.json.

For a run directory outside the report's seed tables (e.g. a control run):
the same 20 unseen gusty traces of 180 s, the same bar (first 10), under the
run's own task settings.

    .venv/bin/python scripts/assess_pumping_run.py DIR
"""

import argparse
import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from pumping_report import assess_run, meets_bar  # noqa: E402  (the report's test set and bar)

from kite_mj.evolve import EvolutionConfig  # noqa: E402
from kite_mj.geometry import kite_geometry  # noqa: E402
from kite_mj.kite import Kite  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=pathlib.Path, help="a finished pumping run directory")
    args = parser.parse_args()
    if not (args.dir / "champion.json").exists():
        raise SystemExit(f"{args.dir} has no champion.json: not a finished run directory")
    config = EvolutionConfig.from_dict(json.loads((args.dir / "run.json").read_text())["config"])
    if config.task != "pumping":
        raise SystemExit(f"{args.dir} is a {config.task} run; this assesses pumping runs")
    result = assess_run(args.dir, Kite.build(kite_geometry(config.kite)))
    crashes = [(i, round(f["seconds_flown"])) for i, f in enumerate(result["flights"]) if f["crashed"] or f["diverged"]]
    print(f"{args.dir}: whole cycles {result['cycle_power_mean']:.0f} W, net {result['net_power_mean']:.0f} W, "
          f"crash {result['crash_rate']:.2f} (trace, seconds: {crashes}), "
          f"bar {'met' if meets_bar(result['flights']) else 'not met'}")


if __name__ == "__main__":
    main()
