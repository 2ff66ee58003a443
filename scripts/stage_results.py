"""Stage a grid's finished runs for commit: their compact files only.

For every cell of DIR/GRID.toml whose champion.json exists: run.json,
log.csv, champion.json and assessment.json (when written; and a staged
run's stages.json and its stages' own) are `git add -f`-ed
(run directories are ignored otherwise, so that no checkpoint, best-so-far or
run in progress is committed by accident), and DIR's GRID.toml, REPORT.md and
figures.

    python scripts/stage_results.py results/paper-claims
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys

from kite_mj.grid import GRID_FILE, Grid
from kite_mj.rundir import CHAMPION, COMPACT


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", type=pathlib.Path, help="a grid's folder (its GRID.toml)")
    root = p.parse_args().dir
    grid = Grid.load(root / GRID_FILE)
    paths = [root / GRID_FILE] + [root / name for name in ("REPORT.md",) if (root / name).exists()]
    paths += sorted(root.glob("*.png"))
    finished = 0
    for cell in grid.cells():
        d = cell.directory(root)
        if (d / CHAMPION).exists():
            finished += 1
            for run in [d, *sorted(d.glob("stage[0-9]*"))]:  # a staged run's stages (kite_mj.stages)
                paths += [run / name for name in COMPACT if (run / name).exists()]
    subprocess.run(["git", "add", "-f", "--", *map(str, paths)], check=True)
    print(f"staged {finished} finished runs of {len(grid.cells())} ({len(paths)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
