"""Evolving a V3 controller: CMA-ES over a network that flies the V3's own pumping cycles (kite_mj.v3_pumping).

A trial flies one measured cycle's start state in that cycle's wind (kite_mj.v3_pumping.fly) with the
candidate network, until the kite is back at the tether's shortest length (one whole cycle from the start),
a crash, or `seconds`. Its energy is the winch's (force x reel speed) less, with tape_cost 'motors' (the
default), the KCU's motors' work (kite_mj.v3_energy.TapeMeter: each motor's positive work over windows of
motor_window s, nothing credited for a line pulling a motor back; the runs that charged it before the
eleventh session counted it step by step and read as motor_window = one step): issue 20 asks for net power
with the actuators' work included, and a network that steered harder could otherwise buy winch energy with
tape work. tape_cost 'none' is the winch alone (every run before the tenth session). Its fitness, W:
  - back at min_length: that energy over the first cycle / its time;
  - not back by `seconds`: (energy - owed) / seconds, owed the reel-in force x the line still out (what
    taking it in would cost at least), so parking with line out does not pay;
  - crashed or diverged: the energy / `seconds` (the time asked, not the time flown: a short dive at full
    power must not pay), less crash_cost.
Every generation's candidates fly the same training cycles (common random numbers across candidates and
generations); the champion is the CMA-ES distribution mean at the end, which `assess` flies on other
cycles' starts and winds beside the hand-written controller (the zero network on 'residual').

Conditions (`control`, kite_mj.v3_pumping.fly): 'residual', the network's outputs added to the
hand-written controller's, from the zero genome (issue 20's labelled condition seeded from a baseline);
'network', the network steers alone from a random genome (the condition from random).

A run directory holds run.json (the config, model hash), log.csv (one row a generation), checkpoint.json
(atomic, after every generation; rerunning the same command resumes it exactly), champion.json.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import math
import pathlib
import time

import numpy as np

from kite_mj.checkpoint import CheckpointError, atomic_write_text, read_checkpoint, write_checkpoint
from kite_mj.controllers import V3_TASK, NetworkPolicy, NetworkSpec, load_controller, save_controller
from kite_mj.flightdata import cycle_file, load_cycle
from kite_mj.optimizers import CMAES
from kite_mj.v3 import V3Geometry
from kite_mj.v3_energy import MOTOR_WINDOW, window_steps
from kite_mj.v3_pumping import CONTROLS, V3_INPUT_NAMES, V3_INPUT_SCALE, V3PumpingConfig, fly

TAPE_COSTS = ("motors", "none")
LOG_FIELDS = ("generation", "best", "mean", "median", "worst", "crashes", "returned", "wall_seconds")
TIMESTEP = V3Geometry().timestep  # the network steps with the physics (held over control_every steps)


@dataclasses.dataclass(frozen=True)
class V3EvolutionConfig:
    """One V3 evolution (SI)."""

    control: str = "residual"
    # cycle files (names in the flight-data folder, without .csv.gz) whose start states and winds train
    train_cycles: tuple[str, ...] = ("20191008_0013", "20191008_0043")
    population: int = 8
    generations: int = 20
    # CMA-ES step size in gene units ([-1, 1]); residual: small, around the hand-written controller
    sigma: float = 0.05
    seed: int = 1
    seconds: float = 200.0  # a trial's longest flight
    crash_cost: float = 5000.0  # W, above any power difference between two surviving trials
    n_neurons: int = 7  # the paper's
    depower_authority: float = 0.2  # the network's depower range, +- this fraction of the tape
    tape_cost: str = "motors"  # the KCU's motors' work charged to the fitness (module docstring)
    motor_window: float = MOTOR_WINDOW  # s, the window the motors' positive work is counted over

    def __post_init__(self):
        problems = []
        if self.tape_cost not in TAPE_COSTS:
            problems.append(f"tape_cost must be one of {', '.join(TAPE_COSTS)}, got {self.tape_cost!r}")
        if self.control not in CONTROLS:
            problems.append(f"control must be one of {', '.join(CONTROLS)}, got {self.control!r}")
        if not self.train_cycles:
            problems.append("train_cycles must name at least one cycle")
        for name in ("population", "n_neurons"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 2):
                problems.append(f"{name} must be a whole number >= 2, got {getattr(self, name)!r}")
        if not (isinstance(self.generations, int) and self.generations >= 1):
            problems.append(f"generations must be a whole number >= 1, got {self.generations!r}")
        for name in ("sigma", "seconds"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.crash_cost >= 0:
            problems.append(f"crash_cost must be >= 0 W, got {self.crash_cost}")
        if not 0 <= self.depower_authority <= 1:
            problems.append(f"depower_authority must be in [0, 1], got {self.depower_authority}")
        try:
            window_steps(self.motor_window, TIMESTEP)
        except ValueError as err:
            problems.append(str(err))
        if problems:
            raise ValueError("invalid V3 evolution: " + "; ".join(problems))

    @property
    def spec(self) -> NetworkSpec:
        return NetworkSpec("dtrnn", n_neurons=self.n_neurons, n_inputs=len(V3_INPUT_NAMES), n_outputs=2)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["train_cycles"] = list(self.train_cycles)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "V3EvolutionConfig":
        return cls(**{**held_config(d), "train_cycles": tuple(d["train_cycles"])})


def held_config(d: dict) -> dict:
    """A recorded config (run.json's, a checkpoint's) with what runs before a field had: a run recorded
    before tape_cost charged nothing; one recorded before motor_window that charged the motors counted them
    step by step (one that charged none is assessed with today's window: its fitness never read one)."""
    d = {"tape_cost": "none", **d}
    if "motor_window" not in d:
        d["motor_window"] = TIMESTEP if d["tape_cost"] == "motors" else MOTOR_WINDOW
    return d


def _policy(genome, n_neurons: int) -> NetworkPolicy:
    """One V3 controller network (V3EvolutionConfig.spec's shape) of `genome`, reading V3_INPUT_SCALE."""
    spec = NetworkSpec("dtrnn", n_neurons=n_neurons, n_inputs=len(V3_INPUT_NAMES), n_outputs=2)
    return NetworkPolicy(spec, np.asarray(genome, dtype=float)[None], TIMESTEP, V3_INPUT_SCALE)


@functools.lru_cache(maxsize=64)
def _cycle(path: str):
    return load_cycle(path)


def trial(genome, cycle_path: str, control: str, seconds: float, crash_cost: float, depower_authority: float,
          n_neurons: int = 7, tape_cost: str = "motors", motor_window: float = MOTOR_WINDOW) -> dict:
    """One trial (module docstring): its fitness (W) and what it did."""
    station = V3PumpingConfig()
    out = fly(_cycle(cycle_path), seconds, policy=_policy(genome, n_neurons), control=control, depower_authority=depower_authority,
              max_cycles=1, record_every=seconds, motor_window=motor_window)
    crashed = out["crashed"] or out["diverged"]
    reel_out = out["phase_power"]["traction"]
    return {"fitness": trial_fitness(out, seconds, crash_cost, station, tape_cost), "crashed": bool(crashed),
            "returned": len(out["cycle_starts"]) > 0 and not crashed, "seconds": out["seconds_flown"],
            "reel_out_power": reel_out if math.isfinite(reel_out) else 0.0}


def trial_fitness(out: dict, seconds: float, crash_cost: float, station: V3PumpingConfig,
                  tape_cost: str = "motors") -> float:
    """The module docstring's fitness (W) of a flight `out` (kite_mj.v3_pumping.fly's, max_cycles=1) asked to
    fly `seconds`."""
    charged = tape_cost == "motors"
    energy = out["energy"] - (out["tapes"]["motors"] if charged else 0.0)
    if out["crashed"] or out["diverged"]:
        return energy / seconds - crash_cost
    if len(out["cycle_starts"]):
        first = out["cycle_energy"][0] - (out["cycle_tapes"][0] if charged else 0.0)
        return float(first / out["cycle_starts"][0])
    owed = station.reel_in_force * (out["final_length"] - station.min_length)
    return (energy - owed) / out["seconds_flown"]


def _ignore_interrupts() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _trial_job(job):
    return trial(*job)


class V3Evolution:
    """A run directory's evolution (module docstring): start or resume, run, choose the champion."""

    def __init__(self, config: V3EvolutionConfig, directory: pathlib.Path, flightdata: pathlib.Path,
                 processes: int = 2):
        self.config, self.directory, self.processes = config, pathlib.Path(directory), processes
        self.paths = []
        for name in config.train_cycles:
            try:
                self.paths.append(str(cycle_file(flightdata, name)))
            except ValueError as err:
                raise ValueError(f"training {err}") from None
        spec = config.spec
        rng = np.random.default_rng(config.seed)
        x0 = np.zeros(spec.genome_size) if config.control == "residual" else spec.random_genomes(rng, 1)[0]
        self.cma = CMAES(np.tile(x0, (config.population, 1)), sigma=config.sigma, protocol="shared")
        self.rng = rng
        self.generation, self.log = 0, []
        checkpoint = self.directory / "checkpoint.json"
        if checkpoint.exists():
            self._load(checkpoint)
        else:
            self.directory.mkdir(parents=True, exist_ok=True)
            info = {"config": config.to_dict(), "inputs": list(V3_INPUT_NAMES),
                    "input_scale": V3_INPUT_SCALE.tolist(), "model_hash": default_model_hash()}
            atomic_write_text(self.directory / "run.json", json.dumps(info, indent=1) + "\n")

    def _load(self, path: pathlib.Path) -> None:
        payload = read_checkpoint(path)
        held, asked = held_config(payload["config"]), self.config.to_dict()
        differs = [f"{k} {held.get(k)!r} (asked: {asked.get(k)!r})" for k in sorted(set(held) | set(asked))
                   if k != "generations" and held.get(k) != asked.get(k)]  # a run may be extended
        if differs:
            hint = (" (a run started before the fitness charged the KCU's motors resumes with --tape-cost none)"
                    if held["tape_cost"] == "none" != asked["tape_cost"] else
                    f" (a run that charged the motors before their window existed resumes with --motor-window "
                    f"{TIMESTEP:g})" if held["motor_window"] == TIMESTEP != asked["motor_window"] else "")
            raise CheckpointError(f"{self.directory} holds a V3 evolution with other settings: {'; '.join(differs)}; "
                                  f"rerun with those{hint}, or choose another --out")
        if payload["generation"] > self.config.generations:
            raise CheckpointError(f"{self.directory} has run {payload['generation']} generations, more than "
                                  f"the {self.config.generations} asked")
        self.cma.load(payload["cma"])
        self.rng.bit_generator.state = payload["rng"]
        self.generation, self.log = payload["generation"], payload["log"]

    def _save(self) -> None:
        write_checkpoint(self.directory / "checkpoint.json",
                         {"config": self.config.to_dict(), "cma": self.cma.state(), "rng": self.rng.bit_generator.state,
                          "generation": self.generation, "log": self.log})
        text = io.StringIO()
        w = csv.DictWriter(text, LOG_FIELDS)
        w.writeheader()
        w.writerows(self.log)
        atomic_write_text(self.directory / "log.csv", text.getvalue())

    def step(self, pool=None) -> dict:
        c = self.config
        t0 = time.perf_counter()
        genomes = self.cma.ask(self.rng).reshape(c.population, -1)
        jobs = [(g.tolist(), path, c.control, c.seconds, c.crash_cost, c.depower_authority, c.n_neurons, c.tape_cost,
                 c.motor_window) for g in genomes for path in self.paths]
        results = pool.map(_trial_job, jobs, chunksize=1) if pool is not None else [_trial_job(j) for j in jobs]
        fitness = np.array([r["fitness"] for r in results]).reshape(c.population, len(self.paths)).mean(axis=1)
        self.cma.tell(self.rng, fitness)
        self.generation += 1
        row = {"generation": self.generation, "best": float(fitness.max()), "mean": float(fitness.mean()),
               "median": float(np.median(fitness)), "worst": float(fitness.min()),
               "crashes": sum(r["crashed"] for r in results), "returned": sum(r["returned"] for r in results),
               "wall_seconds": round(time.perf_counter() - t0, 1)}
        self.log.append(row)
        self._save()
        return row

    def mean_genome(self) -> np.ndarray:
        return np.clip(np.asarray(self.cma.es.result.xfavorite, dtype=float), -1.0, 1.0)

    def run(self, progress=print) -> pathlib.Path:
        """Run to config.generations (checkpointing after each), then write champion.json (the mean)."""
        pool = None
        if self.processes > 1:
            import multiprocessing

            # the workers leave Ctrl-C to this process, which stops them (the last checkpoint stands)
            pool = multiprocessing.get_context("spawn").Pool(self.processes, initializer=_ignore_interrupts)
        try:
            while self.generation < self.config.generations:
                row = self.step(pool)
                progress(f"generation {row['generation']}/{self.config.generations}: best {row['best']:.0f} W, "
                         f"mean {row['mean']:.0f} W, {row['crashes']} crashes, {row['returned']} back at "
                         f"min_length, {row['wall_seconds']:.0f} s")
        except BaseException:
            if pool is not None:
                pool.terminate()
            raise
        finally:
            if pool is not None:
                pool.close()
                pool.join()
        champion = self.directory / "champion.json"
        save_controller(champion, self.config.spec, self.mean_genome(), task=V3_TASK,
                        control=self.config.control, depower_authority=self.config.depower_authority,
                        inputs=list(V3_INPUT_NAMES), input_scale=V3_INPUT_SCALE.tolist(),
                        chosen="the CMA-ES distribution mean after the last generation",
                        v3_evolution=self.config.to_dict(), model_hash=default_model_hash())
        return champion


def default_model_hash() -> str:
    """The default V3 model's hash (kite_mj.v3.V3Kite), which runs and assessments record."""
    from kite_mj.v3 import V3Kite

    return V3Kite.build(V3Geometry()).model_hash


def assess(genome, config: V3EvolutionConfig, cycle_paths: list[str], seconds: float, processes: int = 2,
           motor_window: float | None = None, hand_written: dict | None = None) -> list[dict]:
    """Per cycle start: the genome's and the hand-written controller's (zero network, 'residual') flights of
    `seconds`: whole-cycle power (first return to min_length to the last), the first cycle's power, each
    also net of the KCU's motors' work (`..._net_power`, tape_cost 'motors', counted over motor_window s:
    None, the run's own), reel-out power, crashed. The champion flies as it was evolved (its control).

    `hand_written`: cycle name -> the hand-written controller's row of an earlier assessment with the same
    seconds and window, on the same model and code (the flight is deterministic, so it is the same on every
    run's assessment). Those flights are reused, not flown, but the first and the last start's are flown
    again, before the champion's, and must equal their stored rows to the last bit (ValueError if not)."""
    zero = np.zeros(config.spec.genome_size)
    window = config.motor_window if motor_window is None else motor_window
    names = [pathlib.Path(path).name.split(".")[0] for path in cycle_paths]
    if hand_written is not None:
        missing = [n for n in names if n not in hand_written]
        if missing:
            raise ValueError(f"the earlier assessment has no hand-written flight from {', '.join(missing)}")
    checked = sorted({0, len(names) - 1}) if hand_written is not None else list(range(len(names)))

    def job(path, genome, control):
        return genome, path, control, seconds, config.depower_authority, config.n_neurons, window

    if processes > 1:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(processes)
    else:
        pool = None

    def run(jobs):
        return pool.map(_assess_job, jobs, chunksize=1) if pool else [_assess_job(j) for j in jobs]

    try:
        flown = dict(zip(checked, run([job(cycle_paths[k], zero.tolist(), "residual") for k in checked])))
        if hand_written is not None:  # before the champion's flights: a stale file fails at once
            for k, flight in flown.items():
                if json.dumps(flight) != json.dumps(hand_written[names[k]]):
                    raise ValueError(f"the hand-written controller's flight from {names[k]} no longer reproduces "
                                     "the earlier assessment's: assess without reusing it")
        champion = run([job(path, list(map(float, genome)), config.control) for path in cycle_paths])
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    hand = [flown[k] if hand_written is None else hand_written[n] for k, n in enumerate(names)]
    return [{"cycle": n, "champion": c, "hand_written": h} for n, c, h in zip(names, champion, hand)]


def _assess_job(job):
    genome, path, control, seconds, authority, n_neurons, window = job
    out = fly(_cycle(path), seconds, policy=_policy(genome, n_neurons), control=control, depower_authority=authority,
              record_every=seconds, motor_window=window)
    whole = out["whole_cycles"]
    closed = len(out["cycle_starts"]) and not (out["crashed"] or out["diverged"])
    first = float(out["cycle_energy"][0] / out["cycle_starts"][0]) if closed else math.nan
    first_net = float((out["cycle_energy"][0] - out["cycle_tapes"][0]) / out["cycle_starts"][0]) if closed else math.nan
    return {"whole_cycle_power": whole["power"] if whole else math.nan, "whole_cycles": whole["cycles"] if whole else 0,
            "whole_cycle_net_power": whole["power"] - whole["tape_power"] if whole else math.nan,
            "first_cycle_power": first, "first_cycle_net_power": first_net,
            "crashed": bool(out["crashed"] or out["diverged"]),
            "reel_out_power": out["phase_power"]["traction"], "reel_in_power": out["phase_power"]["reel_in"]}


def controller_flight(path) -> dict:
    """kite_mj.v3_pumping.fly's keyword arguments that fly a V3 controller file (a run's champion.json) as it
    was evolved: policy, control, depower_authority."""
    spec, genome, doc = load_controller(path)
    if doc.get("task") != V3_TASK:
        raise ValueError(f"{path} is not a V3 controller (its task is {doc.get('task')!r}, not {V3_TASK!r}): "
                         "give a champion.json of scripts/evolve_v3.py")
    policy = NetworkPolicy(spec, genome[None], TIMESTEP, np.asarray(doc["input_scale"], dtype=float))
    return {"policy": policy, "control": doc["control"], "depower_authority": float(doc["depower_authority"])}


# The shipped V3 controller's check flight (scripts/ship_v3_champion.py's figure, tests/test_shipped_controller.py):
# from the committed stretch's mid-traction start (cycle 19 at 60 s) to its second return to the shortest tether.
CHECK_SECONDS, CHECK_CYCLES = 300.0, 2


def fly_controller(cycle, seconds: float, path=None, **kwargs) -> dict:
    """kite_mj.v3_pumping.fly from `cycle`'s start with a V3 controller file as it was evolved, or (path None)
    the hand-written controller; kwargs go to fly."""
    return fly(cycle, seconds, **(controller_flight(path) if path is not None else {}), **kwargs)
