import json
import shutil

import numpy as np
import pytest

from kite_mj.checkpoint import CheckpointError
from kite_mj.controllers import load_controller
from kite_mj.evolve import LOG_FIELDS, Evolution, EvolutionConfig

SMALL = dict(population=4, generations=3, trial_seconds=1.0, champion_traces=2)


def run(tmp_path, name, nthread=0, **changes):
    evo = Evolution(EvolutionConfig(**{**SMALL, **changes}), tmp_path / name, nthread=nthread)
    evo.start()
    return evo, evo.run()


def test_smoke_evolution_writes_a_complete_run_directory(tmp_path):
    evo, summary = run(tmp_path, "a")
    files = {p.name for p in (tmp_path / "a").iterdir()}
    assert {"run.json", "log.csv", "checkpoint.json", "best.json", "champion.json"} <= files
    lines = (tmp_path / "a" / "log.csv").read_text().splitlines()
    assert lines[0].split(",") == list(LOG_FIELDS) and len(lines) == 4
    spec, genome, doc = load_controller(tmp_path / "a" / "champion.json")
    assert spec.kind == "dtrnn" and doc["evolved_under"]["population"] == 4
    np.testing.assert_array_equal(genome, evo.population[summary["index"]])
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["model_hash"] == evo.kite.model_hash


def test_same_seed_same_champion_whatever_the_thread_count(tmp_path):
    _, a = run(tmp_path, "a", nthread=1)
    _, b = run(tmp_path, "b", nthread=2)
    ga = load_controller(tmp_path / "a" / "champion.json")[1]
    gb = load_controller(tmp_path / "b" / "champion.json")[1]
    assert np.array_equal(ga, gb) and a == b
    _, c = run(tmp_path, "c", seed=2)
    assert not np.array_equal(ga, load_controller(tmp_path / "c" / "champion.json")[1])


def test_resume_gives_exactly_the_uninterrupted_result(tmp_path):
    whole, _ = run(tmp_path, "whole", generations=4)
    part = Evolution(EvolutionConfig(**{**SMALL, "generations": 4}), tmp_path / "part")
    part.start()
    for _ in range(2):  # stop after generation 2, as a Ctrl-C between generations would
        part.step()
        part.save()
    resumed = Evolution.resume(tmp_path / "part")
    assert resumed.generation == 2
    resumed.run()
    np.testing.assert_array_equal(resumed.population, whole.population)
    assert [r["best"] for r in resumed.log] == [r["best"] for r in whole.log]
    assert np.array_equal(load_controller(tmp_path / "part" / "champion.json")[1],
                          load_controller(tmp_path / "whole" / "champion.json")[1])


def test_rechoosing_a_finished_runs_champion_equals_a_run_made_with_those_traces(tmp_path):
    # the champion choice reads champion_traces only after the last generation: a finished run
    # resumed with more champion traces gives what a run started with them gives
    _, direct = run(tmp_path, "direct", champion_traces=5)
    run(tmp_path, "rechosen", champion_traces=2)
    summary = Evolution.resume(tmp_path / "rechosen", champion_traces=5).run()
    assert summary == direct and summary["traces"] == 5
    spec, genome, doc = load_controller(tmp_path / "rechosen" / "champion.json")
    assert np.array_equal(genome, load_controller(tmp_path / "direct" / "champion.json")[1])
    assert doc["evolved_under"]["champion_traces"] == 5


def test_each_task_sets_its_champion_traces():
    assert EvolutionConfig.for_task("figure8").champion_traces == 10
    assert EvolutionConfig.for_task("pumping").champion_traces == 30
    assert EvolutionConfig.from_dict({"task": "pumping"}).champion_traces == 30
    assert EvolutionConfig.from_dict({"task": "pumping", "champion_traces": 4}).champion_traces == 4


def test_corrupt_or_mismatched_checkpoint_is_refused_and_kept(tmp_path):
    run(tmp_path, "a")
    path = tmp_path / "a" / "checkpoint.json"
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(CheckpointError, match="corrupt"):
        Evolution.resume(tmp_path / "a")
    assert path.read_text() == text[: len(text) // 2]  # never overwritten
    doc = json.loads(text)
    doc["payload"]["generation"] = 1  # edited without its checksum
    path.write_text(json.dumps(doc))
    with pytest.raises(CheckpointError, match="checksum"):
        Evolution.resume(tmp_path / "a")
    path.write_text(text)
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    info["model_hash"] = "0" * 64
    (tmp_path / "a" / "run.json").write_text(json.dumps(info))
    with pytest.raises(CheckpointError, match="another kite model"):
        Evolution.resume(tmp_path / "a")
    with pytest.raises(CheckpointError, match="not a run directory"):
        Evolution.resume(tmp_path / "nothing")


def test_an_existing_run_is_not_overwritten(tmp_path):
    run(tmp_path, "a")
    with pytest.raises(ValueError, match="already holds a run"):
        Evolution(EvolutionConfig(**SMALL), tmp_path / "a").start()


def test_sequential_mode_and_two_trials_per_tournament_run(tmp_path):
    evo, _ = run(tmp_path, "s", mode="sequential", generations=1)
    assert evo.log[0]["trials"] == 4
    evo, _ = run(tmp_path, "t", trials_per_tournament=2, generations=1)
    assert evo.log[0]["trials"] == 8


def test_config_from_toml_and_bad_settings_named(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('controller = "ctrnn"\npopulation = 6\nmutation = 0.1\n')
    cfg = EvolutionConfig.from_toml(path)
    assert (cfg.controller, cfg.population, cfg.mutation) == ("ctrnn", 6, 0.1)
    path.write_text("popsize = 6\n")
    with pytest.raises(ValueError, match="unknown setting"):
        EvolutionConfig.from_toml(path)
    path.write_text('population = "many"\n')
    with pytest.raises(ValueError, match="population must be int"):
        EvolutionConfig.from_toml(path)
    with pytest.raises(ValueError, match="fitness must be"):
        EvolutionConfig(fitness="power")
    with pytest.raises(ValueError, match="unknown wind"):
        EvolutionConfig(wind="hurricane")


def test_trials_can_start_away_from_zenith(tmp_path):
    evo, _ = run(tmp_path, "r", start="random", generations=1)
    assert evo.log[0]["trials"] == 4
    starts = evo._starts(3, np.random.default_rng(0))
    assert starts.shape == (3, evo.kite.model.nq) and np.any(starts != 0)
    assert not np.array_equal(evo._starts(3, np.random.default_rng(1)), starts)  # each trial its own start
    with pytest.raises(ValueError, match="start must be zenith, random"):
        EvolutionConfig(start="sideways")


def test_run_files_have_a_plain_files_mode(tmp_path):
    import os
    import stat

    from kite_mj.checkpoint import _umask

    run(tmp_path, "a", generations=1)
    for name in ("champion.json", "checkpoint.json", "log.csv"):
        assert stat.S_IMODE(os.stat(tmp_path / "a" / name).st_mode) == 0o666 & ~_umask()


def test_cmaes_runs_the_same_loop_and_resumes_exactly(tmp_path):
    whole, _ = run(tmp_path, "whole", optimizer="cmaes", generations=4)
    assert whole.log[-1]["trials"] == SMALL["population"]  # one group of candidates a generation
    part = Evolution(EvolutionConfig(**{**SMALL, "optimizer": "cmaes", "generations": 4}), tmp_path / "part")
    part.start()
    for _ in range(2):
        part.step()
        part.save()
    resumed = Evolution.resume(tmp_path / "part")
    resumed.run()
    assert [r["best"] for r in resumed.log] == [r["best"] for r in whole.log]
    np.testing.assert_array_equal(resumed.population, whole.population)
    assert np.all(np.abs(whole.population) <= 1.0)
    with pytest.raises(ValueError, match="mode must be batch"):
        EvolutionConfig(optimizer="cmaes", mode="sequential")
    with pytest.raises(ValueError, match="optimizer must be ga or cmaes"):
        EvolutionConfig(optimizer="pso")


def test_a_warm_start_begins_from_the_source_population_and_resumes_without_it(tmp_path):
    source, _ = run(tmp_path, "source")
    start = Evolution(EvolutionConfig(**SMALL, init_from=str(tmp_path / "source")), tmp_path / "warm")
    start.start()
    np.testing.assert_array_equal(start.population, source.population)
    record = json.loads((tmp_path / "warm" / "init_population.json").read_text())
    assert record["generation"] == 3 and np.array_equal(record["population"], source.population)
    whole = Evolution(EvolutionConfig(**SMALL, init_from=str(tmp_path / "warm" / "init_population.json")),
                      tmp_path / "from-file")
    whole.start()
    whole.run()  # a population file starts the same run as the directory it was read from
    start.step()
    start.save()
    shutil.rmtree(tmp_path / "source")  # resuming reads the run's own checkpoint, not the source
    resumed = Evolution.resume(tmp_path / "warm")
    resumed.run()
    np.testing.assert_array_equal(resumed.population, whole.population)
    assert not np.array_equal(resumed.population, source.population)


def test_a_warm_start_that_does_not_fit_is_refused_clearly(tmp_path):
    run(tmp_path, "source")
    with pytest.raises(ValueError, match=r"population of shape \(4, \d+\), this run's genomes need \(6, \d+\)"):
        Evolution(EvolutionConfig(**{**SMALL, "population": 6}, init_from=str(tmp_path / "source")),
                  tmp_path / "b").start()
    with pytest.raises(ValueError, match="no population file or readable run checkpoint"):
        Evolution(EvolutionConfig(**SMALL, init_from=str(tmp_path / "nowhere")), tmp_path / "c").start()
    with pytest.raises(ValueError, match="optimizer must be ga"):
        EvolutionConfig(**SMALL, optimizer="cmaes", init_from=str(tmp_path / "source"))
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()


def test_a_run_recorded_before_a_task_setting_existed_resumes_only_at_its_default(tmp_path):
    cfg = EvolutionConfig.for_task("pumping", population=4, generations=2, trial_seconds=1.0, champion_traces=1)
    evo = Evolution(cfg, tmp_path / "p")
    evo.start()
    evo.step()
    evo.save()
    path = tmp_path / "p" / "run.json"
    info = json.loads(path.read_text())
    del info["task_config"]["crash_cost"]  # as a run made before the setting was added records it
    path.write_text(json.dumps(info))
    assert Evolution.resume(tmp_path / "p").generation == 1
    info["task_config"]["crash_penalty"] = 10.0  # a setting that differs is refused
    path.write_text(json.dumps(info))
    with pytest.raises(CheckpointError, match="other pumping task settings"):
        Evolution.resume(tmp_path / "p")


def test_a_run_extended_with_more_generations_resumes_to_them_without_being_told_again(tmp_path):
    whole, _ = run(tmp_path, "whole", generations=5)
    run(tmp_path, "part")  # 3 generations, finished
    extended = Evolution.resume(tmp_path / "part", generations=5)
    extended.step()
    extended.save()  # stopped at generation 4 of the extended 5
    resumed = Evolution.resume(tmp_path / "part")
    assert (resumed.generation, resumed.config.generations) == (4, 5)
    resumed.run()
    np.testing.assert_array_equal(resumed.population, whole.population)
    with pytest.raises(ValueError, match="below the 5 already run"):
        Evolution.resume(tmp_path / "part", generations=3)


def test_fair_cmaes_flies_pairs_on_their_own_traces_and_offers_the_mean_as_champion(tmp_path, monkeypatch):
    seen = []
    real_fly = Evolution._fly

    def spy(self, genomes, trace_seeds, noise_seeds, starts=None):
        seen.append(np.asarray(trace_seeds).copy())
        return real_fly(self, genomes, trace_seeds, noise_seeds, starts)

    monkeypatch.setattr(Evolution, "_fly", spy)
    fair, summary = run(tmp_path, "fair", optimizer="cmaes", cma_protocol="fair", population=6, generations=2)
    # a generation: 6 candidates, 3 pairs, each pair on its own trace (the GA's batch mode: P/2 traces)
    for traces in seen[:2]:
        assert traces.size == 6 and len(set(traces.tolist())) == 3
        assert np.all(traces[0::2] == traces[1::2])
    _, shared_summary = run(tmp_path, "shared", optimizer="cmaes", population=6, generations=2)
    assert len(set(seen[3].tolist())) == 1  # the first study's protocol: one trace for all
    pool, kinds = fair.optimizer.champion_pool()
    assert pool.shape == fair.population.shape and kinds == ["mean"] + ["sample"] * 5
    np.testing.assert_allclose(pool[0], np.clip(fair.optimizer.es.result.xfavorite, -1, 1))
    last = np.asarray(fair.optimizer.history[-1][1])
    np.testing.assert_array_equal(pool[1:], fair.population[np.argsort(-last, kind="stable")[:5]])
    assert summary["candidate"] == kinds[summary["index"]] and shared_summary["candidate"] == "sample"
    np.testing.assert_array_equal(load_controller(tmp_path / "fair" / "champion.json")[1], pool[summary["index"]])
    # resuming replays the history: the same pool, mean included
    part = Evolution(EvolutionConfig(**{**SMALL, "optimizer": "cmaes", "cma_protocol": "fair", "population": 6,
                                        "generations": 2}), tmp_path / "part")
    part.start()
    part.step()
    part.save()
    resumed = Evolution.resume(tmp_path / "part")
    resumed.run()
    np.testing.assert_array_equal(resumed.optimizer.champion_pool()[0], pool)
    with pytest.raises(ValueError, match="population must be even"):
        EvolutionConfig(optimizer="cmaes", cma_protocol="fair", population=5)
    with pytest.raises(ValueError, match="cma_protocol must be shared or fair"):
        EvolutionConfig(cma_protocol="paired")


def test_fixed_traces_fly_the_same_traces_every_generation(tmp_path, monkeypatch):
    from kite_mj.evolve import Evolution, EvolutionConfig

    seen = []
    for fixed in (True, False):
        config = EvolutionConfig(population=4, generations=2, trial_seconds=0.2, trials_per_tournament=2,
                                 fixed_traces=fixed)
        evo = Evolution(config, tmp_path / str(fixed))
        flown = []
        real = evo._fly
        monkeypatch.setattr(evo, "_fly", lambda g, t, n, s=None: flown.append((t.copy(), n.copy())) or real(g, t, n, s))
        evo.start()
        evo.run()
        seen.append(flown)
    (t1, n1), (t2, n2) = seen[0][0], seen[0][1]
    assert np.array_equal(t1, t2) and np.array_equal(n1, n2) and len(set(t1.tolist())) == 2
    assert not np.array_equal(seen[1][0][0], seen[1][1][0])
