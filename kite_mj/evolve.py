"""Evolve neurocontrollers on batched trials (section 2.3): ask, fly, tell.

The optimiser (kite_mj.optimizers: the paper's microbial GA, or CMA-ES)
proposes groups of genomes; each group flies on its own fresh wind traces,
all groups of an ask at once; the fitnesses go back to it. For the GA a
generation is P/2 tournaments. In `batch` mode the population is split into
P/2 disjoint pairs, each pair flies on its own freshly generated wind trace
(and identical sensor noise), and all P kites fly at once in one
mujoco.batch.Batch. `sequential` mode is the faithful reference: one
tournament at a time, each on its own trace, the next drawn only after the
last was settled. Every trial starts at zenith (the paper) unless `start` says otherwise.

A run directory holds
  run.json         the resolved config, the model's hash, the package version
  log.csv          one row per generation (LOG_FIELDS)
  checkpoint.json  written atomically after every generation (kite_mj.checkpoint)
  best.json        the best single trial's controller so far
  champion.json    the final champion (see choose_champion)
The same seed and config give the same champion bit for bit, whatever the
thread count (the Batch is bit-identical to a loop of single simulations).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import pathlib
import time
import tomllib

import numpy as np

from kite_mj import __version__, rundir
from kite_mj.checkpoint import CheckpointError, atomic_write_text, read_checkpoint, write_checkpoint
from kite_mj.controllers import NetworkPolicy, NetworkSpec, save_controller
from kite_mj.ga import GAParams
from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.optimizers import CMA_PROTOCOLS, CMA_SIGMA0, CMAES, MicrobialGA
from kite_mj.rollout import fly, parse_start, start_positions
from kite_mj.rundir import BEST, CHAMPION, CHECKPOINT, INIT_POPULATION, LOG, RUN
from kite_mj.sim import steps
from kite_mj.tasks import Figure8Task, make_task
from kite_mj.wind import parse_wind

RANDOM_START_AZIMUTH = (-45.0, 45.0)  # degrees
RANDOM_START_ELEVATION = (30.0, 80.0)




def read_population(path: pathlib.Path) -> tuple[np.ndarray, dict]:
    """(P, G) genomes to start from, and where they came from: a run
    directory's checkpoint (its population at its last generation) or a
    population file ({"population": [[...], ...]}, as INIT_POPULATION)."""
    file = path / CHECKPOINT if path.is_dir() else path
    try:
        payload = read_checkpoint(file) if path.is_dir() else json.loads(file.read_text(encoding="utf-8"))
        population = np.array(payload.get("optimizer", payload)["population"], dtype=float)  # or the GA's old layout
    except (FileNotFoundError, CheckpointError) as err:
        raise ValueError(f"init_from {path}: no population file or readable run checkpoint there ({err})") from None
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"init_from {path}: {file} holds no population ({err})") from None
    if population.ndim != 2 or not np.all(np.abs(population) <= 1.0):
        raise ValueError(f"init_from {path}: the population must be (members, genes) with genes in [-1, 1]")
    source = {"from": str(path), "generation": payload.get("generation"), "model_hash": payload.get("model_hash")}
    return population, source


FIXED_TRACES_STREAM = 7  # EvolutionConfig.fixed_traces: the traces' generator is seeded with (seed, this)
LOG_FIELDS = ("generation", "best", "mean", "median", "worst", "trials", "crashes", "diverged", "wall_seconds")


@dataclasses.dataclass(frozen=True)
class EvolutionConfig:
    """An evolution run. Defaults are the paper's unless marked."""

    controller: str = "dtrnn"  # paper: the DTRNN found the best solutions
    # 'figure8' (the paper's) or 'pumping' (kite_mj.tasks); task_options
    # override the pumping task's PumpingConfig fields.
    task: str = "figure8"
    task_options: dict = dataclasses.field(default_factory=dict)
    # figure8: 'line' (aero force along the lines) or 'total' (its magnitude);
    # pumping: 'power' (mean net mechanical power). for_task sets it.
    fitness: str = "line"
    wind: str = "gusty"  # kite_mj.wind.parse_wind form
    seed: int = 1
    population: int = 20
    generations: int = 200
    trial_seconds: float = Figure8Task.default_seconds
    # Not given in the paper ("a small mutation"); 0.05 of the gene range
    # freed runs that 0.02 left parked at the side of the window.
    mutation: float = 0.05
    recombination: float = 1.0  # paper: the loser is overwritten by the winner
    deme: int = 0
    mode: str = "batch"  # or 'sequential'
    trials_per_tournament: int = 1  # traces each tournament is judged on (mean fitness)
    # Fresh traces the final population is re-flown on (for_task sets the
    # task's: figure8 10, 5 % of the budget; pumping 30, 15 %).
    champion_traces: int = 10
    centre_crossing: bool = False  # CTRNN only: start at the centre-crossing condition
    # Where trials start: 'zenith' (the paper), 'AZ,EL' in degrees, or 'random':
    # each tournament from its own azimuth U(-45, 45) and elevation U(30, 80)
    # degrees (the paper's suggested remedy for evolution's side-parking bias).
    start: str = "zenith"
    kite: str = "default"  # a kite_mj.geometry.KITES variant
    # 'ga': the paper's microbial GA; 'cmaes': CMA-ES (pycma), `population`
    # candidates a generation sharing one trace; mutation, recombination and
    # deme then do not apply (kite_mj.optimizers).
    optimizer: str = "ga"
    cma_sigma: float = CMA_SIGMA0
    # 'shared' (the first study's CMA-ES: one trace a generation, the champion
    # among the last samples; absent from its run.json files, hence the
    # default) or 'fair' (pairs on their own traces as the GA's, the
    # distribution mean a champion candidate): kite_mj.optimizers.
    cma_protocol: str = "shared"
    # Not the paper's: start from another run's population instead of a
    # random one (incremental evolution: the same genomes under a changed
    # task, e.g. a crash cost). A run directory (its checkpoint's population)
    # or a population file as the started run writes it (init_population.json).
    init_from: str = ""
    # Not the paper's: the first genomes' genes are uniform in +-init_spread (1: the whole range, the
    # paper's random start). Small with a guided task (PumpingConfig.guide): the first population is then
    # near-copies of the hand-written baseline, whose network outputs are all near zero (kite_mj.guide).
    # Unused where init_from gives the first population (a staged run's later stages).
    init_spread: float = 1.0
    # Not the paper's: every generation flies the same trials_per_tournament traces (wind and noise seeds
    # drawn once from the seed), common random numbers across generations as well as within one; the
    # held-out test traces stay apart. False: fresh traces every tournament (the paper's).
    fixed_traces: bool = False

    def __post_init__(self):
        problems = []
        if self.controller not in ("dtrnn", "ctrnn"):
            problems.append(f"controller must be dtrnn or ctrnn, got {self.controller!r}")
        try:
            task = make_task(self.task, self.task_options)
        except (ValueError, TypeError) as err:
            problems.append(str(err))
        else:
            if self.fitness not in task.fitness_kinds:
                problems.append(f"the {self.task} task's fitness must be {' or '.join(task.fitness_kinds)}, "
                                f"got {self.fitness!r}")
        if self.mode not in ("batch", "sequential"):
            problems.append(f"mode must be batch or sequential, got {self.mode!r}")
        if self.generations < 0:
            problems.append(f"generations must be >= 0, got {self.generations}")
        if not (self.trial_seconds > 0 and math.isfinite(self.trial_seconds)):
            problems.append(f"trial_seconds must be > 0, got {self.trial_seconds}")
        if self.trials_per_tournament < 1 or self.champion_traces < 1:
            problems.append("trials_per_tournament and champion_traces must be >= 1")
        if self.optimizer not in ("ga", "cmaes"):
            problems.append(f"optimizer must be ga or cmaes, got {self.optimizer!r}")
        if self.optimizer == "cmaes" and self.mode != "batch":
            problems.append("the cmaes optimizer flies each generation as one batch: mode must be batch")
        if self.cma_protocol not in CMA_PROTOCOLS:
            problems.append(f"cma_protocol must be {' or '.join(CMA_PROTOCOLS)}, got {self.cma_protocol!r}")
        elif self.cma_protocol == "fair" and self.optimizer == "cmaes" and self.population % 2:
            problems.append(f"the fair CMA-ES flies candidates in pairs: population must be even, "
                            f"got {self.population}")
        if not self.cma_sigma > 0:
            problems.append(f"cma_sigma must be > 0, got {self.cma_sigma}")
        if self.init_from and self.optimizer != "ga":
            problems.append("init_from starts the GA's population: optimizer must be ga")
        if not 0 < self.init_spread <= 1:
            problems.append(f"init_spread must be in (0, 1] (of the gene range), got {self.init_spread}")
        if self.centre_crossing and self.controller != "ctrnn":
            problems.append("centre_crossing applies to the ctrnn controller only")
        if problems:
            raise ValueError("invalid evolution config: " + "; ".join(problems))
        GAParams(self.population, self.mutation, self.recombination, self.deme)  # validates those
        parse_start(self.start)  # validates the start
        parse_wind(self.wind)  # validates the wind
        kite_geometry(self.kite)  # validates the kite

    @classmethod
    def for_task(cls, name: str, **settings) -> "EvolutionConfig":
        """The defaults of a task (its kite, fitness, trial length and champion traces), then `settings`."""
        task = make_task(name, settings.get("task_options"))
        base = {"task": name, "kite": task.kite, "fitness": task.fitness_kinds[0],
                "trial_seconds": task.default_seconds, "champion_traces": task.champion_traces}
        return cls(**{**base, **settings})

    @property
    def task_model(self):
        return make_task(self.task, self.task_options)

    @property
    def ga(self) -> GAParams:
        return GAParams(self.population, self.mutation, self.recombination, self.deme)

    @property
    def spec(self) -> NetworkSpec:
        task = self.task_model
        return NetworkSpec(kind=self.controller, n_inputs=len(task.input_names), n_outputs=task.n_outputs)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict, source: str = "config") -> "EvolutionConfig":
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(fields))
        if unknown:
            raise ValueError(f"{source}: unknown setting(s) {', '.join(unknown)}; allowed: {', '.join(fields)}")
        task = d.get("task", "figure8")
        if not isinstance(task, str):
            raise ValueError(f"{source}: task must be str, got {task!r}")
        try:  # the task's defaults (kite, fitness, trial length, champion traces) under what d says
            defaults = cls.for_task(task).to_dict()
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from None
        typed = {}
        for name, value in {**defaults, **d}.items():
            kind = type(getattr(cls(), name))
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise ValueError(f"{source}: {name} must be {kind.__name__}, got {value!r}")
            typed[name] = value
        return cls(**typed)

    @classmethod
    def from_toml(cls, path: pathlib.Path) -> "EvolutionConfig":
        try:
            data = tomllib.loads(pathlib.Path(path).read_text(encoding="utf-8"))
        except OSError as err:
            raise ValueError(f"cannot read config {path}: {err.strerror}") from None
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"config {path} is not valid TOML: {err}") from None
        return cls.from_dict(data, source=str(path))


class Evolution:
    """One run's state; `run()` advances it generation by generation."""

    def __init__(self, config: EvolutionConfig, directory: pathlib.Path, kite: Kite | None = None,
                 nthread: int = 0):
        self.config = config
        self.recorded_config = config.to_dict()  # as run.json holds it (resume may extend generations)
        self.dir = pathlib.Path(directory)
        self.task = config.task_model
        self.kite = kite or Kite.build(self.task.fit_geometry(kite_geometry(config.kite)))
        self.nthread = nthread
        self.spec = config.spec
        self.wind = parse_wind(config.wind)
        self.n_steps = steps(config.trial_seconds, self.kite.timestep)
        self.rng = np.random.default_rng(config.seed)
        initial = self.spec.random_genomes(self.rng, config.population, config.centre_crossing, config.init_spread)
        if config.optimizer == "cmaes":
            self.optimizer = CMAES(initial, config.cma_sigma, config.cma_protocol)
        else:
            self.optimizer = self._ga(initial)
        self.generation = 0
        self.log: list[dict] = []
        self.best = {"fitness": -math.inf, "genome": None, "generation": None}

    def _ga(self, population: np.ndarray) -> MicrobialGA:
        return MicrobialGA(self.config.ga, population, sequential=self.config.mode == "sequential")

    # ---- run directory -------------------------------------------------
    def run_info(self) -> dict:
        info = {"config": self.config.to_dict(), "model_hash": self.kite.model_hash, "kite_mj": __version__}
        if hasattr(self.task, "config"):  # the task's resolved settings: a changed default must not pass unseen
            info["task_config"] = self.task.config.to_dict()
        return info

    def start(self) -> None:
        """Create the run directory; refuse one that already holds a run."""
        if rundir.holds_run(self.dir):
            raise ValueError(f"{self.dir} already holds a run: resume it with --resume {self.dir}, or choose another --out")
        if self.config.init_from:
            population, source = read_population(pathlib.Path(self.config.init_from))
            if population.shape != self.population.shape:
                raise ValueError(f"init_from {self.config.init_from}: population of shape {population.shape}, "
                                 f"this run's genomes need {self.population.shape} (population, genes)")
            self.optimizer = self._ga(population)
        self.dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.dir / RUN, json.dumps(self.run_info(), indent=1) + "\n")
        if self.config.init_from:  # the run's own copy: it reruns without the source's checkpoint
            atomic_write_text(self.dir / INIT_POPULATION, json.dumps(
                {**source, "population": self.population.tolist()}) + "\n")
        self.save()

    @classmethod
    def resume(cls, directory: pathlib.Path, generations: int | None = None, nthread: int = 0,
               champion_traces: int | None = None) -> "Evolution":
        """Load a run directory's checkpoint; refuse one that does not match.
        generations: run on to more; champion_traces: choose the champion on
        that many traces instead (the evolution itself never reads it)."""
        directory = pathlib.Path(directory)
        try:
            info = json.loads((directory / RUN).read_text(encoding="utf-8"))
            config = EvolutionConfig.from_dict(info["config"], source=str(directory / RUN))
        except FileNotFoundError:
            raise CheckpointError(f"{directory} is not a run directory (no {RUN})") from None
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
            raise CheckpointError(f"{directory}/{RUN} is unreadable ({err})") from None
        payload = read_checkpoint(directory / CHECKPOINT)
        if payload.get("config") != info["config"]:
            raise CheckpointError(f"{directory}: checkpoint.json belongs to another config than run.json; left as it is")
        evo = cls(config, directory, nthread=nthread)
        evo.recorded_config = info["config"]
        if info.get("model_hash") != evo.kite.model_hash or payload.get("model_hash") != evo.kite.model_hash:
            raise CheckpointError(f"{directory} was evolved on another kite model (model hash differs); "
                                  "resuming would mix models")
        try:
            evo.optimizer.load(payload.get("optimizer", payload))
            evo.generation = int(payload["generation"])
            evo.rng.bit_generator.state = payload["rng"]
            evo.log = list(payload["log"])
            best = payload["best"]
            evo.best = {"fitness": float(best["fitness"]), "generation": best["generation"],
                        "genome": None if best["genome"] is None else np.array(best["genome"])}
        except (KeyError, TypeError, ValueError) as err:
            raise CheckpointError(f"{directory}/checkpoint.json lacks a field or is malformed ({err}); "
                                  "left as it is") from None
        recorded = info.get("task_config")
        if recorded is not None:  # a setting added since defaults to the old behaviour: absent means default
            recorded = {**type(evo.task.config)().to_dict(), **recorded}
        if recorded != evo.run_info().get("task_config"):
            raise CheckpointError(f"{directory} was evolved under other {config.task} task settings "
                                  f"({info.get('task_config')}); resuming would mix them")
        if generations is not None and generations < evo.generation:
            raise ValueError(f"--generations {generations} is below the {evo.generation} already run")
        if generations is None:  # the last target: a run extended with --generations goes on to it
            generations = max(config.generations, int(payload.get("generations", config.generations)))
        evo.config = dataclasses.replace(config, generations=generations)
        if champion_traces is not None:
            evo.config = dataclasses.replace(evo.config, champion_traces=champion_traces)
        return evo

    def save(self) -> None:
        """Checkpoint, log and best-so-far, each written atomically."""
        payload = {
            "config": self.recorded_config,
            "model_hash": self.kite.model_hash,
            "generation": self.generation,
            "generations": self.config.generations,  # the target, which --generations may have extended
            "rng": self.rng.bit_generator.state,
            "log": self.log,
            "best": {"fitness": self.best["fitness"], "generation": self.best["generation"],
                     "genome": None if self.best["genome"] is None else self.best["genome"].tolist()},
            "optimizer": self.optimizer.state(),  # resume also reads the GA's older top-level layout
        }
        write_checkpoint(self.dir / CHECKPOINT, payload)
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=LOG_FIELDS)
        writer.writeheader()
        writer.writerows(self.log)
        atomic_write_text(self.dir / LOG, out.getvalue())
        if self.best["genome"] is not None:
            save_controller(self.dir / BEST, self.spec, self.best["genome"],
                            fitness=self.best["fitness"], generation=self.best["generation"],
                            evolved_under=self.config.to_dict(), model_hash=self.kite.model_hash)

    # ---- evolution -----------------------------------------------------
    def _fly(self, genomes: np.ndarray, trace_seeds: np.ndarray, noise_seeds: np.ndarray,
             starts: np.ndarray | None = None):
        winds = self.wind.traces(self.n_steps, self.kite.timestep, trace_seeds)
        policy = NetworkPolicy(self.spec, genomes, self.kite.timestep, self.task.input_scale)
        return fly(self.kite, policy, winds, noise_seeds, qpos0=starts, nthread=self.nthread, task=self.task)

    def _starts(self, count: int, rng: np.random.Generator) -> np.ndarray | None:
        """(count, nq) start states for `count` trials (None: zenith for all)."""
        start = parse_start(self.config.start)
        if start == "zenith":
            return None
        if start == "random":
            az = rng.uniform(*RANDOM_START_AZIMUTH, size=count)
            el = rng.uniform(*RANDOM_START_ELEVATION, size=count)
        else:
            az, el = np.full(count, start[0]), np.full(count, start[1])
        return np.stack([start_positions(self.kite, np.radians(a), np.radians(e)) for a, e in zip(az, el)])

    @property
    def population(self) -> np.ndarray:
        """(P, G) the optimiser's current genomes (the GA's population, CMA-ES's last candidates)."""
        return self.optimizer.population

    def step(self) -> dict:
        """Run one generation (the optimiser's asks, each flown as one batch); returns its log row."""
        start = time.perf_counter()
        cfg = self.config
        k = cfg.trials_per_tournament
        fitness_all, crashes, diverged = [], 0, 0
        for _ in range(self.optimizer.asks_per_generation):
            groups = self.optimizer.ask(self.rng)  # (G, M, genes): members of a group share traces
            n_groups, members = groups.shape[:2]
            seeds = self.rng.integers(0, 2**62, size=(n_groups, k, 2))  # (wind, noise) per group and trace
            if cfg.fixed_traces:  # the run's own k traces, the same every generation
                seeds[:] = np.random.default_rng([cfg.seed, FIXED_TRACES_STREAM]).integers(0, 2**62, size=(k, 2))
            # kites ordered group, trace, member
            genomes = np.repeat(groups[:, None], k, axis=1).reshape(-1, groups.shape[2])
            trace_seeds = np.repeat(seeds[..., 0].reshape(-1), members)
            noise_seeds = np.repeat(seeds[..., 1].reshape(-1), members)
            starts = self._starts(n_groups * k, self.rng)
            if starts is not None:
                starts = np.repeat(starts, members, axis=0)  # a group's members start alike
            flight = self._fly(genomes, trace_seeds, noise_seeds, starts)
            fit = self.task.fitness(flight, cfg.fitness).reshape(n_groups, k, members)
            crashes += int(flight.crashed.sum())
            diverged += int(flight.diverged.sum())
            fitness_all.append(fit.reshape(-1))
            mean_fit = fit.mean(axis=1)  # (groups, members)
            top = np.unravel_index(np.argmax(mean_fit), mean_fit.shape)
            if mean_fit[top] > self.best["fitness"]:
                self.best = {"fitness": float(mean_fit[top]), "generation": self.generation + 1,
                             "genome": groups[top].copy()}
            self.optimizer.tell(self.rng, mean_fit)
        fits = np.concatenate(fitness_all)
        self.generation += 1
        row = {"generation": self.generation, "best": float(fits.max()), "mean": float(fits.mean()),
               "median": float(np.median(fits)), "worst": float(fits.min()), "trials": int(fits.size),
               "crashes": crashes, "diverged": diverged, "wall_seconds": round(time.perf_counter() - start, 3)}
        self.log.append(row)
        return row

    def run(self, progress=None) -> dict:
        """Run to config.generations with a checkpoint after each; then choose
        and write the champion. Ctrl-C leaves the last checkpoint intact."""
        while self.generation < self.config.generations:
            row = self.step()
            self.save()
            if progress is not None:
                progress(row, self.config.generations)
        return self.choose_champion()

    def choose_champion(self) -> dict:
        """Re-fly every final genome on `champion_traces` fresh traces (all on
        the same traces); the champion crashes least (or, where the task says
        what a successful flight is, has the most successful flights less
        crashed ones), then has the best mean fitness. Writes champion.json
        and returns its summary."""
        cfg = self.config
        m = cfg.champion_traces
        rng = np.random.default_rng([cfg.seed, self.generation, 7])  # apart from the GA's stream
        seeds = rng.integers(0, 2**62, size=(m, 2))
        pool, kinds = self.optimizer.champion_pool()  # (P, G): the GA's population; CMA-ES's, kite_mj.optimizers
        genomes = np.tile(pool, (m, 1))  # (m * P, G): trace-major
        starts = self._starts(m, rng)
        if starts is not None:
            starts = np.repeat(starts, cfg.population, axis=0)
        flight = self._fly(genomes, np.repeat(seeds[:, 0], cfg.population), np.repeat(seeds[:, 1], cfg.population),
                           starts)
        fit = self.task.fitness(flight, cfg.fitness).reshape(m, cfg.population)
        failed = (flight.crashed | flight.diverged).reshape(m, cfg.population).sum(axis=0)
        mean = fit.mean(axis=0)
        success = self.task.champion_success(flight)
        if success is None:
            order, rule = np.lexsort((-mean, failed)), "fewest crashes"
        else:
            successes = success.reshape(m, cfg.population).sum(axis=0)
            order = np.lexsort((-mean, failed - successes))
            rule = f"most traces {self.task.success_meaning} less traces crashed"
        i = int(order[0])
        summary = {"index": i, "mean_fitness": float(mean[i]), "crashes": int(failed[i]), "traces": m,
                   "generation": self.generation, "chosen_by": f"{rule}, then best mean fitness, "
                   f"over {m} fresh traces shared by the final population"}
        if set(kinds) != {"member"}:  # CMA-ES: a sample, or (the fair protocol) the distribution mean
            summary["candidate"] = kinds[i]
        if success is not None:  # and every member's, so that another rule needs no re-flight
            summary["successes"] = int(successes[i])
            summary["members"] = {"successes": successes.tolist(), "crashes": failed.tolist(),
                                  "mean_fitness": mean.tolist()}
        save_controller(self.dir / CHAMPION, self.spec, pool[i], champion=summary,
                        evolved_under=cfg.to_dict(), model_hash=self.kite.model_hash)
        return summary
