"""Ship a pumping evolution's champion as models/controllers/pumping_dtrnn_seed<S>.json.

The shipped file is the run's champion.json with its task settings pinned:
evolved_under.task_options becomes the run's whole resolved task_config
(run.json), so that `kite-mj fly --controller` flies it on the ground station
it was evolved with even if the defaults change. Its log is copied beside it,
and its flight on `kite-mj fly`'s defaults (gusty, wind seed 1, 180 s) is
plotted: <name>_flight.png (the figure-eight view) and <name>_cycle.png (the
pumping view). tests/test_shipped_controller.py then checks that it still
makes net power.

    .venv/bin/python scripts/ship_pumping_champion.py SEED [--dir results/pumping]
"""

import argparse
import json
import pathlib
import shutil
import tempfile

from kite_mj.checkpoint import atomic_write_text
from kite_mj.cli import main as kite_mj
from kite_mj.rundir import CHAMPION, LOG, RUN

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", type=int)
    parser.add_argument("--dir", default="results/pumping")
    args = parser.parse_args()
    run = ROOT / args.dir / f"seed{args.seed}"
    if not (run / CHAMPION).exists():
        raise SystemExit(f"{run} has no {CHAMPION}: the run is not finished")
    champion = json.loads((run / CHAMPION).read_text())
    task_config = json.loads((run / RUN).read_text())["task_config"]
    champion["evolved_under"]["task_options"] = task_config
    name = f"pumping_dtrnn_seed{args.seed}"
    out = ROOT / "models" / "controllers"
    atomic_write_text(out / f"{name}.json", json.dumps(champion, indent=1) + "\n")
    shutil.copyfile(run / LOG, out / f"{name}_log.csv")
    with tempfile.TemporaryDirectory() as tmp:
        record = pathlib.Path(tmp) / "flight.npz"
        if kite_mj(["fly", "--controller", str(out / f"{name}.json"), "--out", str(record)]) or kite_mj(
                ["plot", str(record)]):
            raise SystemExit("kite-mj fly or plot failed")
        shutil.copyfile(pathlib.Path(tmp) / "flight.png", out / f"{name}_flight.png")
        shutil.copyfile(pathlib.Path(tmp) / "flight_pumping.png", out / f"{name}_cycle.png")
    print(f"shipped {out / name}.json (+ _log.csv, _flight.png, _cycle.png)")


if __name__ == "__main__":
    main()
