"""Run directories: the files `kite-mj evolve` and the grid write, named once,
and the one decision of what to do with a directory (new, staged, resume).

An ordinary run (kite_mj.evolve) holds
  run.json         its config, model hash and task settings
  checkpoint.json  the last generation's full state (atomic, checksummed)
  log.csv          one row per generation
  best.json        the best genome so far
  champion.json    the champion, once the run has finished
  init_population.json  a warm start's first population (init_from)
and, once judged on the held-out traces (kite_mj.grid), assessment.json.
A staged run (kite_mj.stages) holds stages.json, stage1/, stage2/, ...
(each an ordinary run), and its champion.json and log.csv.
COMPACT are the files a finished run's results are committed as.
"""

from __future__ import annotations

import pathlib
import shutil

RUN = "run.json"
CHECKPOINT = "checkpoint.json"
LOG = "log.csv"
BEST = "best.json"
CHAMPION = "champion.json"
INIT_POPULATION = "init_population.json"
ASSESSMENT = "assessment.json"
STAGES = "stages.json"
COMPACT = (RUN, LOG, CHAMPION, ASSESSMENT, STAGES)


def holds_run(directory: pathlib.Path) -> bool:
    """A run (or a staged run) was started in `directory`."""
    d = pathlib.Path(directory)
    return (d / RUN).exists() or (d / STAGES).exists()


def check_new(directory: pathlib.Path, force: bool = False) -> None:
    """Refuse a directory for a new run that is a file, or a folder holding files but no kite-mj run
    (a run writes log.csv, run.json, checkpoint.json, ... into it), unless force."""
    d = pathlib.Path(directory)
    if d.exists() and not d.is_dir():
        raise ValueError(f"--out {d} is a file; a run needs a directory (a new or an empty one)")
    if d.is_dir() and not force and not holds_run(d):
        held = sorted(p.name for p in d.iterdir())
        if held:
            raise ValueError(f"--out {d} already holds files ({', '.join(held[:4])}{', ...' if len(held) > 4 else ''})"
                             f" and no kite-mj run: choose a new or empty directory, or add --force to write into it")


def is_staged(directory: pathlib.Path) -> bool:
    return (pathlib.Path(directory) / STAGES).exists()


def status(directory: pathlib.Path) -> str:
    """'done' (assessed), 'assess' (champion, no assessment), 'resume' (a checkpoint or stages) or 'new'."""
    d = pathlib.Path(directory)
    if (d / ASSESSMENT).exists():
        return "done"
    if (d / CHAMPION).exists():
        return "assess"
    if (d / CHECKPOINT).exists() or is_staged(d):
        return "resume"
    return "new"


def clear_unstarted(directory: pathlib.Path) -> None:
    """Remove a run directory killed before its first checkpoint: nothing in it can be resumed or lost."""
    d = pathlib.Path(directory)
    if d.exists() and not (d / CHECKPOINT).exists() and not is_staged(d):
        shutil.rmtree(d)


def create(config, directory: pathlib.Path, nthread: int = 0, single_stage: bool = False):
    """A new run of `config` in `directory`: staged (kite_mj.stages.StagedRun) where its task evolves
    in stages, unless single_stage; else a started kite_mj.evolve.Evolution. Refuses a directory
    that holds a run."""
    from kite_mj.evolve import Evolution
    from kite_mj.stages import StagedRun, stage_configs

    if len(stage_configs(config)) > 1 and not single_stage:
        return StagedRun.create(config, directory, nthread)
    evo = Evolution(config, directory, nthread=nthread)
    evo.start()
    return evo


def open_run(directory: pathlib.Path, nthread: int = 0, generations: int | None = None,
             champion_traces: int | None = None):
    """The run in `directory`, to go on with: a StagedRun (which takes neither override: its
    stages.json decides), or an Evolution resumed from its checkpoint (kite_mj.checkpoint.CheckpointError
    if it cannot be)."""
    from kite_mj.evolve import Evolution
    from kite_mj.stages import StagedRun

    d = pathlib.Path(directory)
    if is_staged(d):
        if generations is not None or champion_traces is not None:
            raise ValueError(f"{d} is a staged run: it resumes as its {STAGES} says; to change --generations or "
                             f"--champion-traces, resume one stage's directory ({d}/stageK)")
        return StagedRun.open(d, nthread)
    return Evolution.resume(d, generations, nthread=nthread, champion_traces=champion_traces)


def assess(directory: pathlib.Path, traces: int) -> dict:
    """Judge a finished run's champion on its task's held-out traces (Task.held_out, under the run's
    own task settings, trial length and fixed start, if it had one); written to assessment.json and
    returned."""
    import json

    from kite_mj.checkpoint import atomic_write_text
    from kite_mj.controllers import load_controller
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.rollout import start_pose

    d = pathlib.Path(directory)
    if not (d / CHAMPION).exists():
        raise ValueError(f"{d} has no {CHAMPION}: not a finished run directory")
    config = recorded_config(d)
    kite = Kite.build(config.task_model.fit_geometry(kite_geometry(config.kite)))
    spec, genome, doc = load_controller(d / CHAMPION)
    if doc.get("model_hash") != kite.model_hash:
        raise ValueError(f"{d / CHAMPION} was evolved on another kite model (model hash differs)")
    result = config.task_model.held_out(kite, spec, genome, traces, config.trial_seconds,
                                        qpos0=start_pose(kite, config.start))
    atomic_write_text(d / ASSESSMENT, json.dumps(result, indent=1) + "\n")
    return result


def recorded_config(directory: pathlib.Path):
    """The config a run directory was started with (a staged run's first stage)."""
    import json

    from kite_mj.evolve import EvolutionConfig
    from kite_mj.stages import StagedRun

    d = pathlib.Path(directory)
    if is_staged(d):
        return StagedRun.open(d).configs[0]
    info = json.loads((d / RUN).read_text(encoding="utf-8"))
    return EvolutionConfig.from_dict(info["config"], source=str(d / RUN))
