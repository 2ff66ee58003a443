"""A network flying the V3's pumping cycles (kite_mj.v3_pumping's policy) and its evolution (kite_mj.v3_evolution)."""

import math
import csv
import dataclasses
import json
import pathlib

import numpy as np
import pytest

from kite_mj import v3_pumping
from kite_mj.controllers import NetworkPolicy, NetworkSpec, save_controller
from kite_mj.flightdata import load_cycle
from kite_mj.v3 import V3Geometry
from kite_mj.v3_evolution import TIMESTEP, V3Evolution, V3EvolutionConfig, controller_flight, trial_fitness

DATA = pathlib.Path(__file__).parent / "data" / "v3_20191008_0019_60-75s.csv.gz"
SPEC = NetworkSpec("dtrnn", n_inputs=len(v3_pumping.V3_INPUT_NAMES), n_outputs=2)


def _policy(genome):
    return NetworkPolicy(SPEC, np.asarray(genome, dtype=float)[None], TIMESTEP, v3_pumping.V3_INPUT_SCALE)


def test_the_zero_network_as_residual_flies_the_hand_written_controller_exactly():
    cycle = load_cycle(DATA)
    alone = v3_pumping.fly(cycle, 3.0, record_every=TIMESTEP)
    zero = v3_pumping.fly(cycle, 3.0, record_every=TIMESTEP, policy=_policy(np.zeros(SPEC.genome_size)))
    assert np.array_equal(alone["force"], zero["force"]) and np.array_equal(alone["steering"], zero["steering"])
    # a network that is not zero changes the flight: its steering reaches the tether
    genome = np.random.default_rng(3).uniform(-1, 1, SPEC.genome_size)
    other = v3_pumping.fly(cycle, 3.0, record_every=TIMESTEP, policy=_policy(genome))
    assert not np.array_equal(alone["steering"], other["steering"])
    assert np.abs(other["steering"]).max() <= v3_pumping.V3PumpingConfig().steering_limit + 1e-12


def test_the_network_alone_steers_within_the_limit_and_the_readings_are_in_si():
    cycle = load_cycle(DATA)
    genome = np.random.default_rng(4).uniform(-1, 1, SPEC.genome_size)
    out = v3_pumping.fly(cycle, 2.0, record_every=TIMESTEP, policy=_policy(genome), control="network")
    assert np.abs(out["steering"]).max() <= v3_pumping.V3PumpingConfig().steering_limit + 1e-12
    # readings by hand: a kite at 30 deg elevation, 10 deg azimuth, moving straight up the window at 5 m/s
    az, el = np.radians(10.0), np.radians(30.0)
    p = 300.0 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    up = np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
    r = v3_pumping.v3_readings(p, 5.0 * up + 0.1 * p / 300.0, 2500.0, v3_pumping.REEL_IN, 40.0, -3.0)
    assert r == pytest.approx([az, el, 0.0, 1.0, 5.0, 2500.0, 1.0, 40.0, -3.0], abs=1e-12)


def test_bad_controls_are_named():
    with pytest.raises(ValueError, match="control must be one of"):
        v3_pumping.fly(load_cycle(DATA), 1.0, control="autopilot")
    with pytest.raises(ValueError, match="control_every"):
        v3_pumping.fly(load_cycle(DATA), 1.0, control_every=0)
    with pytest.raises(ValueError, match="population"):
        V3EvolutionConfig(population=1)
    with pytest.raises(ValueError, match="control must be one of"):
        V3EvolutionConfig(control="x")


def test_an_evolution_resumes_exactly_and_refuses_other_settings(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (data / "c19.csv.gz").write_bytes(DATA.read_bytes())
    config = V3EvolutionConfig(train_cycles=("c19",), population=2, generations=2, seconds=0.5)
    straight = V3Evolution(config, tmp_path / "straight", data, processes=1)
    straight.run(progress=lambda line: None)
    V3Evolution(V3EvolutionConfig(**{**config.to_dict(), "train_cycles": ("c19",), "generations": 1}),
                tmp_path / "stopped", data, processes=1).run(progress=lambda line: None)
    resumed = V3Evolution(config, tmp_path / "stopped", data, processes=1)
    assert resumed.generation == 1
    resumed.run(progress=lambda line: None)
    rows = lambda d: [{k: v for k, v in r.items() if k != "wall_seconds"} for r in csv.DictReader(open(d / "log.csv"))]
    assert rows(tmp_path / "straight") == rows(tmp_path / "stopped") and len(rows(tmp_path / "straight")) == 2
    assert np.array_equal(straight.mean_genome(), resumed.mean_genome())
    with pytest.raises(ValueError, match="other settings"):
        V3Evolution(V3EvolutionConfig(train_cycles=("c19",), population=4, generations=2, seconds=0.5),
                    tmp_path / "stopped", data, processes=1)
    with pytest.raises(ValueError, match="no file"):
        V3Evolution(V3EvolutionConfig(train_cycles=("missing",)), tmp_path / "x", data, processes=1)
    # the champion file flies as it was evolved: the distribution mean, residual
    kwargs = controller_flight(tmp_path / "stopped" / "champion.json")
    assert kwargs["control"] == "residual" and kwargs["depower_authority"] == config.depower_authority
    by_file = v3_pumping.fly(load_cycle(DATA), 1.0, record_every=TIMESTEP, **kwargs)
    by_genome = v3_pumping.fly(load_cycle(DATA), 1.0, record_every=TIMESTEP, policy=_policy(resumed.mean_genome()))
    assert np.array_equal(by_file["force"], by_genome["force"])
    figure_eight = tmp_path / "f8.json"
    save_controller(figure_eight, NetworkSpec("dtrnn"), np.zeros(NetworkSpec("dtrnn").genome_size))
    with pytest.raises(ValueError, match="not a V3 controller"):
        controller_flight(figure_eight)


def test_the_fitness_rules():
    station = v3_pumping.V3PumpingConfig()
    free = {"motors": 0.0, "net": 0.0}
    back = {"crashed": False, "diverged": False, "cycle_starts": np.array([120.0]), "cycle_energy": np.array([240e3]),
            "cycle_tapes": np.array([0.0]), "tapes": free, "energy": 240e3, "seconds_flown": 120.0,
            "final_length": station.min_length}
    assert trial_fitness(back, 200.0, 5000.0, station) == pytest.approx(2000.0)  # the first cycle's power
    # a 10 s dive at 30 kW into the ground: its energy over the time asked, less the cost, far below any survivor
    dive = {**back, "crashed": True, "cycle_starts": np.array([]), "energy": 300e3, "seconds_flown": 10.0}
    assert trial_fitness(dive, 200.0, 5000.0, station) == pytest.approx(1500.0 - 5000.0)
    # parked with 50 m out after 200 s: what reeling it in would cost at least is owed
    parked = {**back, "cycle_starts": np.array([]), "energy": 300e3, "seconds_flown": 200.0,
              "final_length": station.min_length + 50.0}
    assert trial_fitness(parked, 200.0, 5000.0, station) == pytest.approx((300e3 - station.reel_in_force * 50.0) / 200.0)
    # the KCU's motors' work is charged (by default) up to the first cycle's end, or over the whole flight
    worked = {**back, "cycle_tapes": np.array([12e3]), "tapes": {"motors": 20e3, "net": 9e3}}
    assert trial_fitness(worked, 200.0, 5000.0, station) == pytest.approx((240e3 - 12e3) / 120.0)
    assert trial_fitness(worked, 200.0, 5000.0, station, "none") == pytest.approx(2000.0)
    worked_dive = {**dive, "tapes": {"motors": 20e3, "net": 9e3}}
    assert trial_fitness(worked_dive, 200.0, 5000.0, station) == pytest.approx((300e3 - 20e3) / 200.0 - 5000.0)
    worked_parked = {**parked, "tapes": {"motors": 20e3, "net": 9e3}}
    assert trial_fitness(worked_parked, 200.0, 5000.0, station) == pytest.approx(
        (300e3 - 20e3 - station.reel_in_force * 50.0) / 200.0)


def test_a_run_recorded_before_the_tape_cost_resumes_as_it_was_evolved(tmp_path):
    """Checkpoints and run.json files written before tape_cost existed charged no tape work: they read as
    tape_cost 'none', and resuming one with today's default (motors) is refused with the setting named."""
    from kite_mj.v3_evolution import held_config

    old = {k: v for k, v in V3EvolutionConfig(tape_cost="none").to_dict().items() if k != "tape_cost"}
    assert V3EvolutionConfig.from_dict(old).tape_cost == "none"
    assert held_config(old)["tape_cost"] == "none"
    assert V3EvolutionConfig.from_dict(V3EvolutionConfig().to_dict()).tape_cost == "motors"
    with pytest.raises(ValueError, match="tape_cost must be one of motors, none"):
        V3EvolutionConfig(tape_cost="battery")
    # a checkpoint as the runs before wrote it (no tape_cost in its config)
    from kite_mj.checkpoint import read_checkpoint, write_checkpoint

    data = tmp_path / "data"
    data.mkdir()
    (data / "c19.csv.gz").write_bytes(DATA.read_bytes())
    config = V3EvolutionConfig(train_cycles=("c19",), population=2, generations=1, seconds=0.5, tape_cost="none")
    V3Evolution(config, tmp_path / "old", data, processes=1).run(progress=lambda line: None)
    payload = read_checkpoint(tmp_path / "old" / "checkpoint.json")
    del payload["config"]["tape_cost"], payload["config"]["motor_window"]
    write_checkpoint(tmp_path / "old" / "checkpoint.json", payload)
    extended = dataclasses.replace(config, generations=2)
    assert V3Evolution(extended, tmp_path / "old", data, processes=1).generation == 1  # no motors: no window
    with pytest.raises(ValueError, match="tape_cost 'none' \\(asked: 'motors'\\).*--tape-cost none"):
        V3Evolution(dataclasses.replace(extended, tape_cost="motors"), tmp_path / "old", data, processes=1)


def test_a_run_recorded_before_the_motors_window_counted_them_step_by_step(tmp_path):
    """A run charged the motors before motor_window existed counted them step by step: it reads as one
    physics step, and resuming it with today's 0.1 s is refused naming --motor-window 0.002."""
    from kite_mj.checkpoint import read_checkpoint, write_checkpoint
    from kite_mj.v3_evolution import TIMESTEP

    old = {k: v for k, v in V3EvolutionConfig().to_dict().items() if k != "motor_window"}
    assert V3EvolutionConfig.from_dict(old).motor_window == TIMESTEP == 0.002
    assert V3EvolutionConfig().motor_window == 0.1
    for bad in (0.001, 0.005, math.inf):
        with pytest.raises(ValueError, match="whole number of physics steps"):
            V3EvolutionConfig(motor_window=bad)
    data = tmp_path / "data"
    data.mkdir()
    (data / "c19.csv.gz").write_bytes(DATA.read_bytes())
    config = V3EvolutionConfig(train_cycles=("c19",), population=2, generations=1, seconds=0.5,
                               motor_window=TIMESTEP)
    V3Evolution(config, tmp_path / "old", data, processes=1).run(progress=lambda line: None)
    payload = read_checkpoint(tmp_path / "old" / "checkpoint.json")
    del payload["config"]["motor_window"]
    write_checkpoint(tmp_path / "old" / "checkpoint.json", payload)
    extended = dataclasses.replace(config, generations=2)
    assert V3Evolution(extended, tmp_path / "old", data, processes=1).generation == 1
    with pytest.raises(ValueError, match="motor_window 0.002 \\(asked: 0.1\\).*--motor-window 0.002"):
        V3Evolution(dataclasses.replace(extended, motor_window=0.1), tmp_path / "old", data, processes=1)


def test_the_seeds_table_pairs_each_start_and_gives_the_interval(tmp_path, capsys):
    """scripts/evolve_v3.py table: per run the starts beaten and the median ratio of the first cycles, paired
    by start, a crash scoring 0 W; over the runs the mean median ratio with its t-interval."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("evolve_v3", pathlib.Path(__file__).parent.parent / "scripts" / "evolve_v3.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for seed, gain in ((1, 1.1), (2, 1.3)):
        run = tmp_path / f"seed{seed}"
        run.mkdir()
        (run / "run.json").write_text(json.dumps({"config": {"seed": seed}}))
        rows = [{"champion": {"first_cycle_power": gain * w}, "hand_written": {"first_cycle_power": w}}
                for w in (1000.0, 1500.0, 2000.0)]
        rows[0]["champion"]["first_cycle_power"] = 900.0  # one start lost
        summary = {who: {"first_cycle_power": 1.0, "crashes": 0} for who in ("champion", "hand_written")}
        (run / "assessment.json").write_text(json.dumps({"rows": rows, "summary": summary}))
    assert script.main(["table", str(tmp_path / "seed1"), str(tmp_path / "seed2")]) == 0
    out = capsys.readouterr().out
    assert "| 2 of 3 | 1.100 | 0.900 |" in out and "| 2 of 3 | 1.300 | 0.900 |" in out
    assert "mean 1.200, 95 % t-interval -0.071-2.471" in out  # 1.2 +- 12.706 x 0.1
    report = json.loads((tmp_path / "seed2" / "assessment.json").read_text())
    report["rows"][2]["champion"]["first_cycle_power"] = float("nan")  # crashed before its first cycle ended
    (tmp_path / "seed2" / "assessment.json").write_text(json.dumps(report))
    assert script.main(["table", str(tmp_path / "seed2")]) == 0
    assert "| 1 of 3 | 0.900 | 0.000 |" in capsys.readouterr().out  # the crash is a loss, not a start left out
    assert script.main(["table", str(tmp_path / "nowhere")]) == 2
    # --net compares the first cycles less the motors' work; an assessment made before it has none
    assert script.main(["table", "--net", str(tmp_path / "seed1")]) == 2
    assert "has no first_cycle_net_power" in capsys.readouterr().err
    report = json.loads((tmp_path / "seed1" / "assessment.json").read_text())
    for row, motors in zip(report["rows"], (50.0, 100.0, 600.0)):  # W; the champion's third start loses
        for who in ("champion", "hand_written"):
            row[who]["first_cycle_net_power"] = row[who]["first_cycle_power"] - (motors if who == "champion" else 0.0)
    (tmp_path / "seed1" / "assessment.json").write_text(json.dumps(report))
    assert script.main(["table", "--net", str(tmp_path / "seed1")]) == 0
    assert "| 1 of 3 | 0.850 | 0.800 |" in capsys.readouterr().out  # 850/1000, 1550/1500, 1600/2000
    # net powers counted over different motor windows are not paired in one table
    (tmp_path / "seed3").mkdir()
    (tmp_path / "seed3" / "run.json").write_text(json.dumps({"config": {"seed": 3}}))
    (tmp_path / "seed3" / "assessment.json").write_text(json.dumps({**report, "motor_window": 0.1}))
    assert script.main(["table", "--net", str(tmp_path / "seed1"), str(tmp_path / "seed3")]) == 2
    assert "different windows" in capsys.readouterr().err
    assert script.main(["table", str(tmp_path / "seed1"), str(tmp_path / "seed3")]) == 0  # the winch's: no window


def test_an_assessment_reuses_an_earlier_ones_hand_written_flights_after_flying_two_again(tmp_path):
    import shutil

    from kite_mj.v3_evolution import assess

    config = V3EvolutionConfig(control="residual", depower_authority=0.0)
    genome = np.random.default_rng(5).uniform(-0.3, 0.3, config.spec.genome_size)
    paths = []
    for name in ("20191008_0019", "20191008_0020", "20191008_0021"):  # three starts named apart (the same file)
        shutil.copy(DATA, tmp_path / f"{name}.csv.gz")
        paths.append(str(tmp_path / f"{name}.csv.gz"))
    flown = assess(genome, config, paths, 1.0, processes=1)
    earlier = {r["cycle"]: r["hand_written"] for r in reversed(flown)}  # rows found by name, not by place
    reused = assess(genome, config, paths, 1.0, processes=1, hand_written=earlier)
    assert json.dumps(reused) == json.dumps(flown)
    for name in ("20191008_0019", "20191008_0021"):  # the first and the last start are flown again
        changed = {**earlier, name: {**earlier[name], "reel_out_power": earlier[name]["reel_out_power"] + 1e-9}}
        with pytest.raises(ValueError, match=f"from {name} no longer reproduces"):
            assess(genome, config, paths, 1.0, processes=1, hand_written=changed)
    # the middle one is not: it is taken as stored
    marked = {**earlier, "20191008_0020": {**earlier["20191008_0020"], "reel_out_power": -1.0}}
    rows = assess(genome, config, paths, 1.0, processes=1, hand_written=marked)
    assert rows[1]["hand_written"]["reel_out_power"] == -1.0
    with pytest.raises(ValueError, match="no hand-written flight from 20191008_0020"):
        without = {k: v for k, v in earlier.items() if k != "20191008_0020"}
        assess(genome, config, paths, 1.0, processes=1, hand_written=without)


def test_the_script_refuses_to_reuse_flights_of_other_settings_model_or_code(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("evolve_v3", pathlib.Path(__file__).parent.parent / "scripts" / "evolve_v3.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    from kite_mj.v3_evolution import default_model_hash

    earlier = tmp_path / "assessment.json"
    rows = [{"cycle": "20191008_0001", "hand_written": {"first_cycle_power": 1500.0}}]
    today = {"seconds": 300.0, "motor_window": 0.1, "rows": rows, "model_hash": default_model_hash(),
             "code_digest": script.code_digest()}
    earlier.write_text(json.dumps(today))
    assert script._earlier_hand_written(earlier, 300.0, 0.1) == {"20191008_0001": {"first_cycle_power": 1500.0}}
    with pytest.raises(ValueError, match="seconds 300.0, this one with 200.0"):
        script._earlier_hand_written(earlier, 200.0, 0.1)
    with pytest.raises(ValueError, match="motor_window 0.1, this one with 0.002"):
        script._earlier_hand_written(earlier, 300.0, 0.002)
    for key, match in (("model_hash", "another model hash"), ("code_digest", "another code digest")):
        earlier.write_text(json.dumps({**today, key: "0" * 16}))
        with pytest.raises(ValueError, match=match):
            script._earlier_hand_written(earlier, 300.0, 0.1)
        earlier.write_text(json.dumps({k: v for k, v in today.items() if k != key}))
        with pytest.raises(ValueError, match=f"records no {key}"):
            script._earlier_hand_written(earlier, 300.0, 0.1)
    with pytest.raises(ValueError, match="no such file"):
        script._earlier_hand_written(tmp_path / "none.json", 300.0, 0.1)
