"""Experiment grids: Ray, in-process and lone runs agree bit for bit; a killed grid
resumes to the same result; a changed grid is refused; the report holds the claims."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from kite_mj.cli import main
from kite_mj.evolve import EvolutionConfig
from kite_mj.grid import Grid, run_grid

BASE = """
[base]
generations = 3
trial_seconds = 2.0
population = 4
champion_traces = 2
"""
TINY = f"""seeds = [1, 2]
test_traces = 1
{BASE}
[conditions.dtrnn-line-gusty]
[conditions.ctrnn-line-gusty]
controller = "ctrnn"
"""


def genome(path):
    return json.loads(pathlib.Path(path).read_text())["genome"]


@pytest.fixture(scope="module")
def no_ray_grid(tmp_path_factory):
    root = tmp_path_factory.mktemp("grid") / "no-ray"
    toml = root.parent / "tiny.toml"
    toml.write_text(TINY)
    assert main(["grid", str(toml), "--out", str(root), "--no-ray"]) == 0
    return toml, root


def test_grid_cells_are_ordinary_run_directories(no_ray_grid, tmp_path):
    toml, root = no_ray_grid
    cells = Grid.load(toml).cells()
    assert [(c.name, c.seed) for c in cells] == [("dtrnn-line-gusty", 1), ("dtrnn-line-gusty", 2),
                                                 ("ctrnn-line-gusty", 1), ("ctrnn-line-gusty", 2)]
    for c in cells:
        d = root / c.name / f"seed{c.seed}"
        assessment = json.loads((d / "assessment.json").read_text())
        assert set(assessment) >= {"gusty", "light", "storm", "fig5", "robust_figure_eights"}
        assert 0 <= assessment["gusty"]["crash_rate"] <= 1 and "return_deg" in assessment["fig5"]
    # a lone `kite-mj evolve` of a cell's config gives the cell's champion
    config = tmp_path / "ctrnn.toml"
    config.write_text(BASE.replace("[base]", "") + 'controller = "ctrnn"\nseed = 2\n')
    assert main(["evolve", "--config", str(config), "--out", str(tmp_path / "lone")]) == 0
    assert genome(tmp_path / "lone" / "champion.json") == genome(root / "ctrnn-line-gusty" / "seed2" / "champion.json")
    # and `kite-mj evolve --resume` accepts a cell (to more generations)
    assert main(["evolve", "--resume", str(root / "dtrnn-line-gusty" / "seed1"), "--generations", "3"]) == 0


def test_ray_grid_matches_the_in_process_grid_on_loopback_only(no_ray_grid, tmp_path):
    ray = pytest.importorskip("ray")
    psutil = pytest.importorskip("psutil")
    toml, root = no_ray_grid
    before = {(c.laddr.ip, c.laddr.port) for c in psutil.net_connections("inet") if c.status == psutil.CONN_LISTEN}
    try:
        results = run_grid(Grid.load(toml), tmp_path / "ray", use_ray=True, echo=lambda line: None)
        opened = {c.laddr.ip for c in psutil.net_connections("inet")
                  if c.status == psutil.CONN_LISTEN and (c.laddr.ip, c.laddr.port) not in before}
    finally:
        ray.shutdown()
    assert opened and opened <= {"127.0.0.1", "::ffff:127.0.0.1"}, f"Ray listened beyond loopback: {opened}"
    assert len(results) == 4
    for r in results:
        name, seed = r["name"], r["seed"]
        for f in ("champion.json", "assessment.json"):
            a = json.loads((tmp_path / "ray" / name / f"seed{seed}" / f).read_text())
            b = json.loads((root / name / f"seed{seed}" / f).read_text())
            assert a == b, f"{name} seed {seed}: {f} differs between Ray and --no-ray"


def test_status_says_how_far_each_condition_is(no_ray_grid, tmp_path, capsys):
    toml, root = no_ray_grid
    assert main(["grid", str(toml), "--out", str(root), "--status"]) == 0
    out = capsys.readouterr().out
    assert "dtrnn-line-gusty: 2 done, 0 to assess, 0 to resume, 0 new (of 2)" in out
    assert main(["grid", str(toml), "--out", str(tmp_path / "empty"), "--status"]) == 0
    assert "ctrnn-line-gusty: 0 done, 0 to assess, 0 to resume, 2 new (of 2)" in capsys.readouterr().out
    assert not (tmp_path / "empty").exists()  # --status runs and writes nothing
    assert main(["grid", str(toml), "--out", str(root), "--status", "--workers", "2"]) == 2
    assert "--status runs nothing; --workers would be ignored" in capsys.readouterr().err


def test_a_changed_grid_is_refused(no_ray_grid, tmp_path, capsys):
    toml, root = no_ray_grid
    changed = tmp_path / "changed.toml"
    changed.write_text(TINY.replace("generations = 3", "generations = 4"))
    assert main(["grid", str(changed), "--out", str(root), "--no-ray"]) == 2
    assert "was started with another grid" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace('controller = "ctrnn"', 'controller = "lstm"'))
    assert main(["grid", str(bad), "--out", str(tmp_path / "x"), "--no-ray"]) == 2
    assert "controller must be dtrnn or ctrnn" in capsys.readouterr().err


def test_report_holds_the_claim_table(no_ray_grid):
    _, root = no_ray_grid
    assert main(["report", str(root)]) == 0
    report = (root / "REPORT.md").read_text()
    assert "| claim |" in report and "dtrnn-line-gusty vs ctrnn-line-gusty" in report and "| Holm p |" in report
    assert "Wilson" in report and (root / "fitness_curves.png").exists()
    assert all((root / f).exists() for f in ("fig3_polar.png", "fig4_flight.png", "fig5_flight.png"))


def test_a_killed_grid_resumes_to_the_same_result(tmp_path):
    slow = TINY.replace("generations = 3", "generations = 12").replace("trial_seconds = 2.0", "trial_seconds = 3.0")
    slow = slow.replace("seeds = [1, 2]", "seeds = [1]")
    toml = tmp_path / "slow.toml"
    toml.write_text(slow)
    cmd = [sys.executable, "-m", "kite_mj.cli", "grid", str(toml), "--no-ray"]
    assert subprocess.run(cmd + ["--out", str(tmp_path / "whole")], capture_output=True).returncode == 0
    proc = subprocess.Popen(cmd + ["--out", str(tmp_path / "killed")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    cell = tmp_path / "killed" / "dtrnn-line-gusty" / "seed1"
    deadline = time.time() + 120
    while time.time() < deadline:  # kill it mid-run: a few generations checkpointed, no champion yet
        log = cell / "log.csv"
        if log.exists() and len(log.read_text().splitlines()) > 3:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (cell / "champion.json").exists(), "the grid finished before it could be killed"
    out = subprocess.run(cmd + ["--out", str(tmp_path / "killed")], capture_output=True, text=True)
    assert out.returncode == 0 and "(resume)" in out.stdout
    for name in ("dtrnn-line-gusty", "ctrnn-line-gusty"):
        for f in ("champion.json", "assessment.json"):
            a = json.loads((tmp_path / "whole" / name / "seed1" / f).read_text())
            b = json.loads((tmp_path / "killed" / name / "seed1" / f).read_text())
            assert a == b
        la = (tmp_path / "whole" / name / "seed1" / "log.csv").read_text().splitlines()
        lb = (tmp_path / "killed" / name / "seed1" / "log.csv").read_text().splitlines()
        strip = lambda rows: [r.rsplit(",", 1)[0] for r in rows]  # noqa: E731  (wall seconds differ)
        assert strip(la) == strip(lb)


def test_continuation_carries_a_run_on_without_touching_it(tmp_path):
    toml = tmp_path / "cont.toml"
    toml.write_text(TINY.replace("seeds = [1, 2]", "seeds = [1]").replace(
        '[conditions.ctrnn-line-gusty]\ncontroller = "ctrnn"\n',
        '[continuations.longer]\nfrom = "dtrnn-line-gusty"\nseeds = [1]\ngenerations = 5\n'))
    assert main(["grid", str(toml), "--out", str(tmp_path / "g"), "--no-ray"]) == 0
    src = tmp_path / "g" / "dtrnn-line-gusty" / "seed1"
    cont = tmp_path / "g" / "longer" / "seed1"
    assert len((src / "log.csv").read_text().splitlines()) == 1 + 3
    assert len((cont / "log.csv").read_text().splitlines()) == 1 + 5
    straight = tmp_path / "straight.toml"
    straight.write_text(BASE.replace("[base]", "").replace("generations = 3", "generations = 5") + "seed = 1\n")
    assert main(["evolve", "--config", str(straight), "--out", str(tmp_path / "five")]) == 0
    assert genome(cont / "champion.json") == genome(tmp_path / "five" / "champion.json")
    assert main(["report", str(tmp_path / "g"), "--no-figures"]) == 0
    report = (tmp_path / "g" / "REPORT.md").read_text()
    assert "fitness \"keeps rising\" after 3 generations" in report
    assert "the champion keeps improving after 3 generations | longer vs dtrnn-line-gusty" in report


def test_a_failing_cell_does_not_stop_the_others(tmp_path):
    ray = pytest.importorskip("ray")
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY)
    root = tmp_path / "g"
    bad = root / "ctrnn-line-gusty" / "seed1"
    bad.mkdir(parents=True)
    (bad / "run.json").write_text(json.dumps({"config": {"controller": "dtrnn", "seed": 1}}))  # another run's
    (bad / "checkpoint.json").write_text("{}")
    try:
        with pytest.raises(ValueError, match=r"1 run\(s\) failed.*ctrnn-line-gusty seed 1"):
            run_grid(Grid.load(toml), root, use_ray=True, echo=lambda line: None)
    finally:
        ray.shutdown()
    for name, seed in (("dtrnn-line-gusty", 1), ("dtrnn-line-gusty", 2), ("ctrnn-line-gusty", 2)):
        assert (root / name / f"seed{seed}" / "assessment.json").exists()
    assert not (bad / "champion.json").exists()  # left as it was


def test_a_pumping_grid_runs_its_stages_and_is_judged_on_power(tmp_path, capsys, monkeypatch):
    from kite_mj.tasks.pumping import PumpingTask
    from kite_mj.stages import StagedRun

    monkeypatch.setattr(PumpingTask, "further_stages", ({"generations": 1, "task_options": {"crash_cost": 500.0}},))
    text = ('seeds = [1]\ntest_traces = 2\n[base]\ntask = "pumping"\ngenerations = 1\ntrial_seconds = 2.0\n'
            'population = 4\nchampion_traces = 1\n[conditions.pumping]\n')
    toml = tmp_path / "pump.toml"
    toml.write_text(text)
    root = tmp_path / "grid"
    assert main(["grid", str(toml), "--out", str(root), "--no-ray"]) == 0
    assert "positive power, no crash" in capsys.readouterr().out
    cell = root / "pumping" / "seed1"  # the staged run kite-mj evolve makes
    assert json.loads((cell / "stage1" / "run.json").read_text())["config"]["kite"] == "pumping-implicit"  # task defaults
    assert (cell / "champion.json").read_text() == (cell / "stage2" / "champion.json").read_text()
    assessment = json.loads((cell / "assessment.json").read_text())
    assert assessment["traces"] == 2 and assessment["seconds"] == 2.0 and "positive_without_crash" in assessment
    assert main(["report", str(root), "--no-figures"]) == 2
    assert "pumping_report.py" in capsys.readouterr().err
    # a cell cut short in its second stage resumes to the same champion
    part = root.with_name("part")
    part.mkdir()
    (part / "GRID.toml").write_text(text)
    run = StagedRun.create(EvolutionConfig.from_dict(Grid.parse(text).cells()[0].config), part / "pumping" / "seed1")
    run.evolution(1, nthread=1).run()
    assert main(["grid", str(toml), "--out", str(part), "--no-ray"]) == 0
    assert (part / "pumping" / "seed1" / "champion.json").read_text().replace(str(part), str(root)) == \
        (cell / "champion.json").read_text()
    toml.write_text(text + '[continuations.more]\nfrom = "pumping"\nseeds = [1]\ngenerations = 3\n')
    assert main(["grid", str(toml), "--out", str(tmp_path / "c"), "--no-ray"]) == 2
    assert "evolves in stages; a continuation carries on a single-stage run only" in capsys.readouterr().err


def test_generations_left_count_what_each_cell_has_still_to_run(tmp_path):
    from kite_mj.grid import generations_left

    toml = tmp_path / "cont.toml"
    toml.write_text(TINY.replace("seeds = [1, 2]", "seeds = [1]") +
                    '[continuations.longer]\nfrom = "dtrnn-line-gusty"\nseeds = [1]\ngenerations = 5\n')
    grid, root = Grid.load(toml), tmp_path / "g"
    cells = {c.name: c for c in grid.cells()}
    assert generations_left(cells["dtrnn-line-gusty"], root) == 3 and generations_left(cells["longer"], root) == 5
    assert main(["grid", str(toml), "--out", str(root), "--no-ray"]) == 0
    assert all(generations_left(c, root) == 0 for c in grid.cells())
    import shutil

    shutil.rmtree(root / "longer" / "seed1")  # not started: it will carry its finished source on
    assert generations_left(cells["longer"], root) == 2


def test_an_address_without_a_cluster_is_one_clear_error_not_a_wait(monkeypatch):
    """--address auto with no cluster (Ray raises ConnectionError) and an address nothing listens at
    (Ray would retry for minutes) are refused at once, naming the address."""
    import ray

    from kite_mj import grid as grid_module

    def no_cluster(*args, **kwargs):
        raise ConnectionError("Could not find any running Ray instance. Please specify the one to connect to.")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", no_cluster)
    with pytest.raises(ValueError, match="no Ray cluster at --address auto"):
        grid_module._ray("auto")
    # refused before Ray is asked (Ray itself would retry the address for minutes)
    monkeypatch.setattr(ray, "init", lambda *a, **k: pytest.fail("ray.init reached with a dead --address"))
    with pytest.raises(ValueError, match="nothing answers at --address 127.0.0.1:1"):
        grid_module._ray("127.0.0.1:1")


def test_workers_sizes_the_local_instance_and_bad_counts_are_refused(monkeypatch, tmp_path):
    """--workers N gives the local Ray instance N CPUs (one run each); a count below 1, or with an
    --address or --no-ray, is one clear error before anything runs."""
    ray = pytest.importorskip("ray")

    from kite_mj import grid as grid_module

    seen = {}
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", lambda **kwargs: seen.update(kwargs))
    grid_module._ray(None, 3)
    assert seen["num_cpus"] == 3
    grid_module._ray(None)
    assert seen["num_cpus"] == os.cpu_count()
    grid = Grid.parse("seeds = [1]\n[conditions.a]\n")
    for kwargs, message in (({"workers": 0}, "workers must be a whole number >= 1, got 0"),
                            ({"workers": 2, "address": "auto"}, "cannot go with an --address or --no-ray"),
                            ({"workers": 2, "use_ray": False}, "cannot go with an --address or --no-ray")):
        with pytest.raises(ValueError, match=message):
            run_grid(grid, tmp_path / "g", **kwargs)
    assert not (tmp_path / "g").exists()
