"""Experiment grids: named conditions x seeds, each cell one ordinary run directory.

GRID.toml:

    seeds = [1, 2, 3]                 # every condition runs every seed
    test_traces = 20                  # optional: traces per wind of the test set (fig5: a quarter)
    [base]                            # kite-mj evolve --config keys
    generations = 200
    [conditions.dtrnn-line-gusty]     # each condition: a few overriding keys
    [conditions.ctrnn-line-gusty]
    controller = "ctrnn"
    [continuations.plateau]           # optional: runs carried on further
    from = "dtrnn-line-gusty"
    seeds = [1, 2, 3]
    generations = 1000

Cell (condition, seed) is the run directory DIR/<condition>/seed<S>/, which
`kite-mj evolve --resume` also accepts. A continuation starts from a copy of
its source's finished checkpoint (DIR/<name>/seed<S>/) and runs on to more
generations, so the source keeps its own champion; since the champion's
choice draws from its own generator, the continued run is exactly the run
that would have gone straight to the larger number.

A cell is the run `kite-mj evolve` makes of its config: where the task
evolves in stages (the pumping task), a staged run directory (kite_mj.stages).
A continuation carries on a single-stage source only.

Each finished run is judged on the held-out test set (kite_mj.assess.battery)
into assessment.json beside it. Re-running a grid skips finished cells,
resumes unfinished ones from their checkpoints (a killed grid loses at most
the generation in flight of each run) and refuses a DIR whose GRID.toml
differs.

Runs go out as Ray tasks of one CPU each: by default a local Ray instance on
this machine, listening on 127.0.0.1 only, with as many workers as cores, so
that each core evolves one run (the runs are independent; a one-thread batch
is the most efficient use of a core). `address` reaches an existing cluster
instead; `use_ray=False` runs the cells one after another in this process
with all cores. `workers` sets the local instance's count instead of the
cores': fewer leaves a core free; more runs more cells at once, each slower,
so that the last cells of a grid finish together rather than one after
another on a single busy core. The results are the same bit for bit either way.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import re
import shutil
import socket
import time
import tomllib

from kite_mj import rundir
from kite_mj.checkpoint import CheckpointError, atomic_write_text

GRID_FILE = "GRID.toml"
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")  # a condition's name is one folder of DIR, never a path
CONNECT_TIMEOUT = 10.0  # s: --address is refused if nothing answers by then (Ray itself retries for minutes)


@dataclasses.dataclass(frozen=True)
class Cell:
    name: str  # condition or continuation
    seed: int
    config: dict  # EvolutionConfig keys
    source: str | None = None  # continuation: the condition it carries on
    test_traces: int = 20  # traces per wind of the held-out test set

    def directory(self, root: pathlib.Path) -> pathlib.Path:
        return pathlib.Path(root) / self.name / f"seed{self.seed}"


@dataclasses.dataclass(frozen=True)
class Grid:
    text: str  # GRID.toml as given
    data: dict

    @classmethod
    def load(cls, path: pathlib.Path) -> "Grid":
        try:
            text = pathlib.Path(path).read_text(encoding="utf-8")
        except OSError as err:
            raise ValueError(f"cannot read grid {path}: {err.strerror}") from None
        return cls.parse(text, str(path))

    @classmethod
    def parse(cls, text: str, source: str = "grid") -> "Grid":
        from kite_mj.evolve import EvolutionConfig
        from kite_mj.stages import stage_configs

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{source} is not valid TOML: {err}") from None
        unknown = sorted(set(data) - {"seeds", "test_traces", "base", "conditions", "continuations"})
        if unknown:
            raise ValueError(f"{source}: unknown section(s) {', '.join(unknown)}; "
                             "allowed: seeds, test_traces, base, conditions, continuations")
        traces = data.get("test_traces", 20)
        if not isinstance(traces, int) or isinstance(traces, bool) or traces < 1:
            raise ValueError(f"{source}: test_traces must be an integer >= 1, got {traces!r}")
        seeds = data.get("seeds")
        if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool)
                                                          for s in seeds)):
            raise ValueError(f"{source}: seeds must be a non-empty list of integers, got {seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"{source}: seeds repeat: {seeds}")
        conditions = data.get("conditions")
        if not isinstance(conditions, dict) or not conditions:
            raise ValueError(f"{source}: give at least one [conditions.NAME] table")
        base = data.get("base", {})
        if "seed" in base or any("seed" in c for c in conditions.values() if isinstance(c, dict)):
            raise ValueError(f"{source}: seeds come from the top-level seeds list, not from 'seed' keys")
        continuations = data.get("continuations", {})
        for name in [*conditions, *(continuations if isinstance(continuations, dict) else ())]:
            if not NAME.fullmatch(name):
                raise ValueError(f"{source}: name {name!r} must be letters, digits, '.', '_' and '-' (not starting "
                                 "with '.' or '-'): it is a folder of the grid's directory")
        grid = cls(text, data)
        for cell in grid.cells():  # validates every key of every cell
            EvolutionConfig.from_dict(cell.config, source=f"{source}, {cell.name}")
        for name, cont in data.get("continuations", {}).items():
            if not isinstance(cont, dict) or cont.get("from") not in conditions:
                raise ValueError(f"{source}: continuation {name} needs from = one of the conditions")
            if name in conditions:
                raise ValueError(f"{source}: continuation {name} has a condition's name")
            extra = sorted(set(cont) - {"from", "seeds", "generations"})
            if extra:
                raise ValueError(f"{source}: continuation {name}: unknown key(s) {', '.join(extra)}; "
                                 "allowed: from, seeds, generations")
            missing = set(cont.get("seeds", [])) - set(seeds)
            if missing:
                raise ValueError(f"{source}: continuation {name} names seeds not in the grid: {sorted(missing)}")
            source_config = EvolutionConfig.from_dict({**grid.config(cont["from"]), "seed": 1})
            if len(stage_configs(source_config)) > 1:
                raise ValueError(f"{source}: continuation {name}: its source's task ({source_config.task}) evolves "
                                 "in stages; a continuation carries on a single-stage run only")
            source_generations = source_config.generations
            if not isinstance(cont.get("generations"), int) or cont["generations"] <= source_generations:
                raise ValueError(f"{source}: continuation {name} needs generations above its source's")
        return grid

    def config(self, condition: str) -> dict:
        return {**self.data.get("base", {}), **self.data["conditions"][condition]}

    def cells(self) -> list[Cell]:
        """Every run: the conditions' cells, condition by condition, then the continuations'."""
        traces = self.data.get("test_traces", 20)
        out = [Cell(name, seed, {**self.config(name), "seed": seed}, test_traces=traces)
               for name in self.data["conditions"] for seed in self.data["seeds"]]
        for name, cont in self.data.get("continuations", {}).items():
            for seed in cont.get("seeds", []):
                cfg = {**self.config(cont["from"]), "seed": seed, "generations": cont["generations"]}
                out.append(Cell(name, seed, cfg, source=cont["from"], test_traces=traces))
        return out

    def same_as(self, other: "Grid") -> bool:
        return self.data == other.data


def prepare(grid: Grid, root: pathlib.Path) -> None:
    """Start DIR with its GRID.toml, or check that it was started with this one."""
    root = pathlib.Path(root)
    recorded = root / GRID_FILE
    if recorded.exists():
        if not grid.same_as(Grid.parse(recorded.read_text(encoding="utf-8"), str(recorded))):
            raise ValueError(f"{root} was started with another grid ({recorded} differs from this one); "
                             "results would mix. Use another --out, or the original GRID.toml")
    else:
        root.mkdir(parents=True, exist_ok=True)
        atomic_write_text(recorded, grid.text)


def cell_status(cell: Cell, root: pathlib.Path) -> str:
    return rundir.status(cell.directory(root))


def status_lines(grid: Grid, root: pathlib.Path) -> list[str]:
    """Per condition: how many cells are done, need only their assessment, are part-run or new."""
    root = pathlib.Path(root)
    recorded = root / GRID_FILE
    if recorded.exists() and not grid.same_as(Grid.parse(recorded.read_text(encoding="utf-8"), str(recorded))):
        raise ValueError(f"{root} was started with another grid ({recorded} differs from this one)")
    names = list(grid.data["conditions"]) + list(grid.data.get("continuations", {}))
    lines = []
    for name in names:
        cells = [c for c in grid.cells() if c.name == name]
        states = [cell_status(c, root) for c in cells]
        generations = [len((c.directory(root) / rundir.LOG).read_text().splitlines()) - 1
                       for c, st in zip(cells, states) if st == "resume" and (c.directory(root) / rundir.LOG).exists()]
        part = f", part-run at generation {', '.join(map(str, generations))}" if generations else ""
        lines.append(f"{name}: {states.count('done')} done, {states.count('assess')} to assess, "
                     f"{states.count('resume')} to resume{part}, {states.count('new')} new (of {len(cells)})")
    return lines


def run_cell(cell: Cell, root: str, nthread: int = 1) -> dict:
    """Evolve (or resume) one cell, then assess it; returns its summary line's fields."""
    from kite_mj.evolve import EvolutionConfig

    start = time.perf_counter()
    root = pathlib.Path(root)
    d = cell.directory(root)
    config = EvolutionConfig.from_dict(cell.config, source=f"{cell.name}/seed{cell.seed}")
    status = rundir.status(d)
    if status in ("resume", "assess"):
        recorded = rundir.recorded_config(d)
        if dataclasses.replace(recorded, generations=config.generations) != config:
            raise CheckpointError(f"{d} holds a run of another config than its grid cell; left as it is")
    if status == "new" and cell.source is not None:
        src = Cell(cell.source, cell.seed, {}).directory(root)
        if not (src / rundir.CHAMPION).exists():
            raise CheckpointError(f"{d}: its source run {src} has not finished")
        if d.exists():
            shutil.rmtree(d)  # a copy cut short; the source is intact
        tmp = d.with_name(d.name + ".copying")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        for name in (rundir.RUN, rundir.CHECKPOINT, rundir.LOG, rundir.BEST):
            if (src / name).exists():
                shutil.copy2(src / name, tmp / name)
        tmp.rename(d)
        status = "resume"
    if status == "new":
        rundir.clear_unstarted(d)
        rundir.create(config, d, nthread).run()
    elif status == "resume":
        staged = rundir.is_staged(d)
        rundir.open_run(d, nthread, None if staged else config.generations).run()
    if status != "done":
        rundir.assess(d, cell.test_traces)
    doc = json.loads((d / rundir.CHAMPION).read_text(encoding="utf-8"))
    assessment = json.loads((d / rundir.ASSESSMENT).read_text(encoding="utf-8"))
    robust = assessment[config.task_model.verdict_key]
    return {"name": cell.name, "seed": cell.seed, "fitness": doc["champion"]["mean_fitness"],
            "robust": robust, "seconds": time.perf_counter() - start, "was": status,
            "bar": config.task_model.bar, "unit": config.task_model.fitness_unit}


def generations_left(cell: Cell, root: pathlib.Path) -> int:
    """Generations the cell has still to run (every stage's; a new
    continuation: those beyond its source's)."""
    from kite_mj.evolve import EvolutionConfig
    from kite_mj.stages import stage_configs

    total = sum(c.generations for c in stage_configs(EvolutionConfig.from_dict(cell.config)))
    d = cell.directory(root)
    if cell.source is not None and cell_status(cell, root) == "new":
        d = Cell(cell.source, cell.seed, {}).directory(root)
    logs = sorted(d.glob(f"stage*/{rundir.LOG}")) if rundir.is_staged(d) else [d / rundir.LOG]
    run = sum(len(p.read_text(encoding="utf-8").splitlines()) - 1 for p in logs if p.exists())
    return max(0, total - run)


def _line(result: dict, done: int, total: int, started: float, work_done: int, work_left: int) -> str:
    """A finished cell's line; the ETA scales the time so far by the generations left over those run."""
    elapsed = time.perf_counter() - started
    eta = elapsed / work_done * work_left if work_done else float("nan")
    eta_text = "--" if eta != eta else f"{eta / 60:.0f} min"
    return (f"[{done}/{total}] {result['name']} seed {result['seed']}: champion {result['fitness']:.0f} {result.get('unit', 'N')}, "
            f"{result['bar']} {'yes' if result['robust'] else 'no'}, {result['seconds']:.0f} s "
            f"({result['was']}); grid eta {eta_text}")


def run_grid(grid: Grid, root: pathlib.Path, use_ray: bool = True, address: str | None = None,
             echo=print, workers: int | None = None) -> list[dict]:
    """Run every unfinished cell of the grid; returns the cells' summaries in grid order."""
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if workers is not None and (address is not None or not use_ray):
        raise ValueError("workers sets the local Ray instance's size; it cannot go with an --address or --no-ray")
    root = pathlib.Path(root)
    prepare(grid, root)
    cells = grid.cells()
    results: dict[tuple[str, int], dict] = {}
    # seed-major: a grid cut short has as many seeds of every condition as it could
    order = {seed: k for k, seed in enumerate(grid.data["seeds"])}
    todo = sorted((c for c in cells if cell_status(c, root) != "done"),
                  key=lambda c: (c.source is not None, order[c.seed]))
    echo(f"grid {root}: {len(cells)} runs, {len(cells) - len(todo)} done, {len(todo)} to run")
    for c in cells:
        if c not in todo:
            results[(c.name, c.seed)] = run_cell(c, str(root))  # reads the finished run's files
    started, finished = time.perf_counter(), 0
    work = {(c.name, c.seed): generations_left(c, root) for c in todo}
    work_done = 0

    def line(c, r):
        nonlocal work_done
        work_done += work.pop((c.name, c.seed))
        return _line(r, finished, len(todo), started, work_done, sum(work.values()))

    if not use_ray:
        for c in todo:
            r = results[(c.name, c.seed)] = run_cell(c, str(root), nthread=0)
            finished += 1
            echo(line(c, r))
        return [results[(c.name, c.seed)] for c in cells]

    ray = _ray(address, workers)
    # A worker lost to the system (killed, out of memory, a node gone) is retried: a
    # retried cell resumes from its last checkpoint, so the result is the same.
    remote = ray.remote(num_cpus=1, max_retries=3)(run_cell)
    failed = []
    waiting = [c for c in todo if c.source is not None]  # continuations wait for their sources
    pending = {}

    def release():
        for c in list(waiting):
            src_done = (c.source, c.seed) in results or cell_status(Cell(c.source, c.seed, {}), root) == "done"
            if src_done:
                waiting.remove(c)
                pending[remote.remote(c, str(root))] = c

    # Continuations ready now go first: they are the longest runs, and a long run
    # started last would leave the other cores idle at the end.
    release()
    for c in todo:
        if c.source is None:
            pending[remote.remote(c, str(root))] = c
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        c = pending.pop(ready[0])
        finished += 1
        try:
            r = results[(c.name, c.seed)] = ray.get(ready[0])
        except ray.exceptions.RayError as err:  # one cell's failure does not stop the others
            cause = getattr(err, "cause", None) or err
            failed.append(f"{c.name} seed {c.seed}: {type(cause).__name__}: {str(cause).splitlines()[0][:300]}")
            work.pop((c.name, c.seed))
            echo(f"[{finished}/{len(todo)}] {c.name} seed {c.seed}: FAILED ({failed[-1].split(': ', 1)[1]})")
            continue
        echo(line(c, r))
        release()
    if failed:
        raise CheckpointError(f"{len(failed)} run(s) failed; the others are done. Rerun the same command to retry "
                              "them (each resumes from its checkpoint): " + "; ".join(failed))
    return [results[(c.name, c.seed)] for c in cells]


def _ray(address: str | None, workers: int | None = None):
    """Ray, connected: to `address`, or to a new local instance on loopback with `workers` CPUs
    (default: the cores)."""
    if address is None:
        # Before Ray starts: every Ray process of a local instance then
        # listens on 127.0.0.1 only (measured with ray 2.61).
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    try:
        import ray
    except ImportError:
        raise ValueError(f"kite-mj grid runs on Ray: {_pip_install_ray()}, or give --no-ray") from None
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        else:
            _check_address(address)
            try:
                ray.init(address=address, log_to_driver=False)
            except ConnectionError as err:
                raise ValueError(f"no Ray cluster at --address {address} ({str(err).splitlines()[0][:200]}); start "
                                 "one with `ray start --head`, or leave --address out for a local instance") from None
    return ray


def _pip_install_ray() -> str:
    """The command that installs the grid extra's Ray into this Python, as it can be typed."""
    import shlex
    import sys

    return f"{shlex.quote(sys.executable)} -m pip install 'ray[client]>=2.40'"


def _check_address(address: str) -> None:
    """Refuse within CONNECT_TIMEOUT an --address that is malformed, needs a missing Ray Client, or at
    which nothing listens ('auto' is left to Ray, which raises ConnectionError at once without a cluster)."""
    if address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not (sep and host and port.isdigit()):
        raise ValueError(f"--address must be auto, HOST:PORT or ray://HOST:PORT, got {address!r}")
    if address.startswith("ray://"):
        try:
            import grpc  # noqa: F401  Ray Client's transport: the ray[client] extra
        except ImportError:
            raise ValueError(f"--address {address} needs Ray Client: {_pip_install_ray()}") from None
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as err:
        raise ValueError(f"nothing answers at --address {address} within {CONNECT_TIMEOUT:g} s "
                         f"({err.strerror or err}); is the cluster up?") from None
