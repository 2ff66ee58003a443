"""Staged evolution: a chain of ordinary runs, each started from the final
population of the one before (incremental evolution).

A task may ask for stages after the first (Task.further_stages: each a few
EvolutionConfig keys that differ). The pumping task does: 200 generations for
power, then 100 more with a crash cost. A staged run's directory holds

  stages.json    every stage's resolved config, in order
  stage1/, ...   one ordinary run directory per stage (kite_mj.evolve), which
                 `kite-mj evolve --resume` also accepts on its own
  champion.json  the last stage's champion, once it has landed
  log.csv        every stage's log rows, the generations numbered on, with
                 the stage in a first column

Stage k > 1 is exactly the run `kite-mj evolve --init-from <stage k-1>` makes:
the same seed, its own stream from the start, its own champion choice.
Rerunning (StagedRun.open(...).run()) skips finished stages and resumes the
one cut short from its checkpoint.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import pathlib

from kite_mj import rundir
from kite_mj.checkpoint import CheckpointError, atomic_write_text
from kite_mj.evolve import LOG_FIELDS, Evolution, EvolutionConfig
from kite_mj.rundir import CHAMPION, CHECKPOINT, LOG, STAGES


def stage_configs(config: EvolutionConfig) -> list[EvolutionConfig]:
    """`config`, then each further stage its task asks for: `config` with that
    stage's keys (task_options merged into config's). A later stage's
    init_from is left empty here: it is the stage before, set when it starts. A CMA-ES run has one
    stage: a later stage starts from the population before it, and CMA-ES starts from one genome."""
    configs = [config]
    if config.optimizer != "ga":
        return configs
    for overrides in config.task_model.further_stages:
        options = {**config.task_options, **overrides.get("task_options", {})}
        configs.append(dataclasses.replace(config, **{**overrides, "task_options": options}, init_from=""))
    return configs


def describe(configs: list[EvolutionConfig]) -> str:
    """One line per stage: what it runs and what differs from the first."""
    first = configs[0].to_dict()
    lines = []
    for k, c in enumerate(configs, 1):
        changed = {key: v for key, v in c.to_dict().items()
                   if key not in ("generations", "init_from") and v != first[key]}
        start = f"from stage {k - 1}'s final population" if k > 1 else (
            f"from {c.init_from}" if c.init_from else "from random")
        extra = "".join(f", {key} {v}" for key, v in changed.items())
        lines.append(f"stage {k}: {c.generations} generations {start}{extra}")
    return "\n".join(lines)


class StagedRun:
    """The stages of one run directory; `run()` runs what is left of them."""

    def __init__(self, directory: pathlib.Path, configs: list[EvolutionConfig], nthread: int = 0):
        self.dir = pathlib.Path(directory)
        self.configs = configs
        self.nthread = nthread  # batch threads of each stage's flights, 0 for all cores

    def stage_dir(self, k: int) -> pathlib.Path:
        return self.dir / f"stage{k}"

    @classmethod
    def create(cls, config: EvolutionConfig, directory: pathlib.Path, nthread: int = 0) -> "StagedRun":
        """A new staged run of `config` and its task's further stages; refuses a directory holding a run."""
        directory = pathlib.Path(directory)
        if rundir.holds_run(directory):
            raise ValueError(f"{directory} already holds a run: resume it with --resume {directory}, "
                             "or choose another --out")
        run = cls(directory, stage_configs(config), nthread)
        directory.mkdir(parents=True, exist_ok=True)
        atomic_write_text(directory / STAGES, json.dumps(
            {"stages": [c.to_dict() for c in run.configs]}, indent=1) + "\n")
        return run

    @classmethod
    def open(cls, directory: pathlib.Path, nthread: int = 0) -> "StagedRun":
        directory = pathlib.Path(directory)
        path = directory / STAGES
        try:
            stages = json.loads(path.read_text(encoding="utf-8"))["stages"]
            configs = [EvolutionConfig.from_dict(s, source=f"{path} stage {k}") for k, s in enumerate(stages, 1)]
        except FileNotFoundError:
            raise CheckpointError(f"{directory} is not a staged run (no {STAGES})") from None
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
            raise CheckpointError(f"{path} is unreadable ({err}); left as it is") from None
        return cls(directory, configs, nthread)

    def current(self) -> int:
        """The first stage without a champion (len + 1 when all have one)."""
        k = 1
        while k <= len(self.configs) and (self.stage_dir(k) / CHAMPION).exists():
            k += 1
        return k

    def evolution(self, k: int, nthread: int = 0) -> Evolution:
        """Stage k's Evolution: resumed from its checkpoint, or started."""
        d = self.stage_dir(k)
        if (d / CHECKPOINT).exists():
            evo = Evolution.resume(d, nthread=nthread)
            if dataclasses.replace(evo.config, init_from="") != dataclasses.replace(self.configs[k - 1], init_from=""):
                raise CheckpointError(f"{d} holds a run of another config than {self.dir / STAGES} "
                                      f"gives stage {k}; left as it is")
            return evo
        rundir.clear_unstarted(d)
        config = self.configs[k - 1]
        if k > 1:
            config = dataclasses.replace(config, init_from=str(self.stage_dir(k - 1)))
        evo = Evolution(config, d, nthread=nthread)
        evo.start()
        return evo

    def run(self, progress=None, announce=None) -> dict:
        """Run every stage left (announce(k, evo) before each, progress as
        Evolution.run's); then write the run's champion.json and log.csv.
        Returns the last stage's champion summary."""
        summary = None
        for k in range(self.current(), len(self.configs) + 1):
            evo = self.evolution(k, self.nthread)
            if announce is not None:
                announce(k, evo)
            summary = evo.run(progress)
            self.write_log()
        last = self.stage_dir(len(self.configs)) / CHAMPION
        if summary is None:
            summary = json.loads(last.read_text(encoding="utf-8"))["champion"]
        atomic_write_text(self.dir / CHAMPION, last.read_text(encoding="utf-8"))
        self.write_log()
        return summary

    def write_log(self) -> None:
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=("stage",) + LOG_FIELDS)
        writer.writeheader()
        offset = 0
        for k in range(1, len(self.configs) + 1):
            path = self.stage_dir(k) / LOG
            rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8")))) if path.exists() else []
            for row in rows:
                writer.writerow({**row, "stage": k, "generation": offset + int(row["generation"])})
            offset += len(rows)
        atomic_write_text(self.dir / LOG, out.getvalue())
