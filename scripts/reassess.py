"""Re-judge a grid's finished champions on the held-out test set with the current assessment.

For every cell of DIR/GRID.toml whose assessment.json exists but predates
the crash-aware force (no gusty.trial_line_force), the champion flies the
parts of the test set whose measures changed again (kite_mj.assess.battery,
REFLOWN: the gusty traces, for the force over the trial, and the fig5 wind,
for the return without parked kites; no evolution), and those parts of
assessment.json are rewritten; the light and storm entries are kept as they
were (nothing of theirs changed but the new trial_line_force, which the
report does not read for them; flying them too would double the CPU). The
flight is deterministic, so every field the old file held must come out
the same, except the Fig. 5 return, whose median now leaves out parked
kites: a field that differs otherwise stops the script (the model or the
code changed under the study). Cells still running (no
assessment.json yet) are left to the grid. Rerunning skips cells already done.

    python scripts/reassess.py results/paper-claims [CONDITION ...]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

from kite_mj.assess import battery
from kite_mj.checkpoint import atomic_write_text
from kite_mj.controllers import load_controller
from kite_mj.evolve import EvolutionConfig
from kite_mj.geometry import kite_geometry
from kite_mj.grid import GRID_FILE, Grid
from kite_mj.kite import Kite

CHANGED_ON_PURPOSE = {("fig5", "return_deg")}  # parked kites now left out of its median
REFLOWN = ("gusty", "fig5")


def same(old, new) -> bool:
    if isinstance(old, float) or isinstance(new, float):
        return (math.isnan(old) and math.isnan(new)) or math.isclose(old, new, rel_tol=1e-9, abs_tol=1e-9)
    return old == new


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", type=pathlib.Path, help="a grid's folder (its GRID.toml)")
    p.add_argument("cells", nargs="*", help="only these cells (default: all)")
    args = p.parse_args()
    root, only = args.dir, set(args.cells)
    grid = Grid.load(root / GRID_FILE)
    kites: dict[str, Kite] = {}
    for cell in grid.cells():
        if only and cell.name not in only:
            continue
        d = cell.directory(root)
        path = d / "assessment.json"
        if not path.exists():
            continue
        old = json.loads(path.read_text(encoding="utf-8"))
        if "trial_line_force" in old.get("gusty", {}):
            continue
        config = EvolutionConfig.from_dict(cell.config)
        kite = kites.setdefault(config.kite, Kite.build(kite_geometry(config.kite)))
        spec, genome, _ = load_controller(d / "champion.json")
        start = time.perf_counter()
        new = {**old, **battery(kite, spec, genome, cell.test_traces, only=REFLOWN)}
        new["reflown"] = list(REFLOWN)  # the parts judged by the current assessment; the others as before
        for wind, entry in old.items():
            if isinstance(entry, dict):
                for key, value in entry.items():
                    if (wind, key) not in CHANGED_ON_PURPOSE and not same(value, new[wind][key]):
                        raise SystemExit(f"{path}: {wind}.{key} was {value}, now {new[wind][key]}: the flight "
                                         "changed; left as it was")
            elif not same(entry, new[wind]) and wind != "test_set":
                raise SystemExit(f"{path}: {wind} was {entry}, now {new[wind]}; left as it was")
        atomic_write_text(path, json.dumps(new, indent=1) + "\n")
        g, f = new["gusty"], new["fig5"]
        print(f"{cell.name} seed {cell.seed}: line force {g['line_force']:.0f} N flown -> {g['trial_line_force']:.0f} N "
              f"over the trial (crash rate {g['crash_rate']:.2f}); fig5 return {old['fig5']['return_deg']:.2f} -> "
              f"{f['return_deg']:.2f} deg (n = {f['return_n']}, parked {f['parked']}); "
              f"{time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
