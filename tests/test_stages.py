import csv
import dataclasses
import json
import pathlib

import numpy as np
import pytest

from kite_mj.cli import main
from kite_mj.controllers import load_controller
from kite_mj.evolve import Evolution, EvolutionConfig
from kite_mj.plots import _fitness_unit
from kite_mj.tasks.pumping import PumpingTask
from kite_mj.stages import StagedRun, stage_configs

ROOT = pathlib.Path(__file__).resolve().parent.parent
TINY = dict(population=4, generations=2, trial_seconds=1.0, champion_traces=1)


@pytest.fixture
def short_stages(monkeypatch):
    """The pumping task's second stage, 2 generations long instead of 100."""
    monkeypatch.setattr(PumpingTask, "further_stages", ({"generations": 2, "task_options": {"crash_cost": 500.0}},))


def test_the_pumping_default_second_stage_is_the_committed_results_stage_but_for_the_lines():
    # results/pumping-safe/seed<S> were made with --init-from results/pumping/seed<S> (scripts/pumping_seeds.sh
    # at a0dc235, results/README.md): the default staged run's second stage is that run, on the kite with the
    # line model that makes no energy instead of the one it was made on
    for seed in (1, 5):
        info = json.loads((ROOT / "results" / "pumping-safe" / f"seed{seed}" / "run.json").read_text())
        committed = EvolutionConfig.from_dict({**info["config"], "init_from": ""})
        first, second = stage_configs(EvolutionConfig.for_task("pumping", seed=seed))
        assert first == EvolutionConfig.for_task("pumping", seed=seed)
        assert committed.kite == "pumping" and second.kite == "pumping-implicit"
        assert second == dataclasses.replace(committed, kite="pumping-implicit")
    assert stage_configs(EvolutionConfig()) == [EvolutionConfig()]  # figure8: one stage


def test_a_staged_run_equals_its_stages_run_one_by_one(tmp_path, short_stages):
    config = EvolutionConfig.for_task("pumping", **TINY)
    staged = StagedRun.create(config, tmp_path / "staged", nthread=1)
    summary = staged.run()
    one = Evolution(config, tmp_path / "one")
    one.start()
    one.run()
    second = dataclasses.replace(stage_configs(config)[1], init_from=str(tmp_path / "one"))
    two = Evolution(second, tmp_path / "two")
    two.start()
    alone = two.run()
    assert summary == alone
    genome = load_controller(tmp_path / "staged" / "champion.json")[1]
    np.testing.assert_array_equal(genome, load_controller(tmp_path / "two" / "champion.json")[1])
    np.testing.assert_array_equal(load_controller(tmp_path / "staged" / "stage1" / "champion.json")[1],
                                  load_controller(tmp_path / "one" / "champion.json")[1])
    assert json.loads((tmp_path / "staged" / "stage2" / "run.json").read_text())["task_config"]["crash_cost"] == 500
    rows = list(csv.DictReader((tmp_path / "staged" / "log.csv").open()))
    assert [(r["stage"], r["generation"]) for r in rows] == [("1", "1"), ("1", "2"), ("2", "3"), ("2", "4")]


def test_a_staged_run_cut_short_resumes_to_the_same_champion(tmp_path, short_stages):
    config = EvolutionConfig.for_task("pumping", **TINY)
    StagedRun.create(config, tmp_path / "whole").run()
    part = StagedRun.create(config, tmp_path / "part")
    part.evolution(1).run()
    evo = part.evolution(2)
    evo.step()
    evo.save()  # killed after stage 2's first generation
    again = StagedRun.open(tmp_path / "part")
    assert again.current() == 2
    again.run()
    def result(run):  # the champion (its record names its run's own path) and the log but wall times
        _, genome, doc = load_controller(tmp_path / run / "champion.json")
        log = [r[:-1] for r in csv.reader((tmp_path / run / "log.csv").read_text().splitlines())]
        return genome.tolist(), doc["champion"], log

    assert result("part") == result("whole")
    # a stage killed before its first checkpoint starts again
    cut = StagedRun.create(config, tmp_path / "cut")
    cut.evolution(1).run()
    (tmp_path / "cut" / "stage2").mkdir()
    (tmp_path / "cut" / "stage2" / "run.json").write_text("{}")
    StagedRun.open(tmp_path / "cut").run()
    assert result("cut") == result("whole")


def test_evolve_runs_the_pumping_stages_and_resumes_them(tmp_path, capsys, short_stages):
    out = tmp_path / "pump"
    argv = ["evolve", "--task", "pumping", "--out", str(out), "--population", "4", "--generations", "1",
            "--trial-seconds", "1", "--champion-traces", "1", "--threads", "1"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "2 stages" in text and "stage 2: 2 generations from stage 1's final population" in text
    assert "crash_cost': 500.0" in text
    assert (out / "champion.json").read_text() == (out / "stage2" / "champion.json").read_text()
    assert main(["plot", str(out)]) == 0 and (out / "fitness.png").stat().st_size > 10_000
    assert _fitness_unit(out) == "W" and _fitness_unit(out / "stage1") == "W"
    capsys.readouterr()
    assert main(argv) == 0 and "holds this run" in capsys.readouterr().out  # the same command carries it on
    assert main(argv + ["--single-stage"]) == 2 and "staged otherwise" in capsys.readouterr().err
    assert main(["evolve", "--resume", str(out)]) == 0  # finished: nothing left but the summary
    assert "all 2 stages have finished" in capsys.readouterr().out
    assert main(["evolve", "--resume", str(out), "--generations", "5"]) == 2
    assert "staged run" in capsys.readouterr().err
    single = tmp_path / "single"
    assert main(argv[:4] + [str(single)] + argv[5:] + ["--single-stage"]) == 0
    assert (single / "run.json").exists() and not (single / "stage1").exists()


def test_a_cmaes_pumping_run_is_one_stage(tmp_path):
    # a later stage starts from the stage before's population; CMA-ES starts from one genome, so a
    # CMA-ES run of the pumping task (which asks for a second stage) is one ordinary run
    from kite_mj import rundir

    config = EvolutionConfig.for_task("pumping", optimizer="cmaes", **TINY)
    assert stage_configs(config) == [config]
    run = rundir.create(config, tmp_path / "cma", nthread=1)
    assert isinstance(run, Evolution) and not rundir.is_staged(tmp_path / "cma")
    assert len(stage_configs(EvolutionConfig.for_task("pumping", **TINY))) == 2
