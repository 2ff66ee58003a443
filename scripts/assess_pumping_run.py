"""Assess one pumping run's champion on the pumping report's test traces: DIR/assessment.json.

For a run directory outside the report's seed tables (e.g. a control run):
the same 20 unseen gusty traces of the run's trial length (kite_mj.rundir.assess,
the task's held-out traces), the same bar (PumpingTask.meets_bar), under the
run's own task settings.

    .venv/bin/python scripts/assess_pumping_run.py DIR
"""

import argparse
import pathlib

from kite_mj import rundir


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=pathlib.Path, help="a finished pumping run directory")
    args = parser.parse_args()
    task = rundir.recorded_config(args.dir).task_model if (args.dir / rundir.RUN).exists() else None
    if task is None or task.name != "pumping":
        raise SystemExit(f"{args.dir} is not a finished pumping run directory")
    result = rundir.assess(args.dir, 20)
    crashes = [(i, round(f["seconds_flown"])) for i, f in enumerate(result["flights"]) if f["crashed"] or f["diverged"]]
    print(f"{args.dir}: whole cycles {result['cycle_power_mean']:.0f} W, net {result['net_power_mean']:.0f} W, "
          f"crash {result['crash_rate']:.2f} (trace, seconds: {crashes}), "
          f"bar {'met' if task.meets_bar(result) else 'not met'}")


if __name__ == "__main__":
    main()
