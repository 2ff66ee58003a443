"""Optimisers behind one ask/tell seam, so evolution runs share one loop.

An optimiser proposes genomes in groups; every member of a group flies on
the same wind traces (and sensor noise), each group on its own; the loop
returns each member's fitness (mean over the group's traces) to `tell`.

- `MicrobialGA` (the paper, section 2.3; operators in kite_mj.ga): a group
  is a tournament pair; `batch` mode asks all P/2 disjoint pairs at once,
  `sequential` one pair per ask, P/2 asks a generation.
- `CMAES` (Hansen's CMA-ES through pycma, the field's standard baseline),
  under one of two protocols (CMA_PROTOCOLS): 'shared', the first study's
  (issue 7): one group of `population` candidates per generation sharing one
  trace, the champion chosen among the last samples; 'fair' (issue 21):
  the candidates fly in pairs, each pair on its own fresh trace, as many
  traces a generation as the GA's batch mode, and the distribution mean is
  one of the champion's candidates.

Randomness comes only from the generator handed to ask and tell (the run's
own); each optimiser's state is a JSON-able dict for checkpoints.
"""

from __future__ import annotations

import numpy as np

from kite_mj.ga import GAParams, disjoint_pairs, draw_pair, settle

# pycma's initial step size, in gene units (genes live in [-1, 1]): a quarter
# of the range, as pycma's documentation advises for a box of known width.
CMA_SIGMA0 = 0.5

# How CMA-ES meets the task. 'shared' keeps the first study's runs
# reproducible (a run.json without the key means it); 'fair' matches the GA:
# its P/2 tournaments fly P/2 traces a generation (kite_mj.evolve.step), so
# pairs of candidates fly P/2 traces here too, and the final choice
# (Evolution.choose_champion, same P re-flights as the GA's) is among the
# distribution mean and the P - 1 best of the last generation.
CMA_PROTOCOLS = ("shared", "fair")


class MicrobialGA:
    """The paper's microbial GA as ask/tell."""

    def __init__(self, params: GAParams, population: np.ndarray, sequential: bool):
        self.params = params
        self.population = population  # (P, G), settled in place
        self.asks_per_generation = params.population // 2 if sequential else 1
        self.sequential = sequential
        self._pairs = None

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """(groups, 2, G): the pairs to fly."""
        ga = self.params
        self._pairs = np.array([draw_pair(rng, ga)]) if self.sequential else disjoint_pairs(rng, ga)
        return self.population[self._pairs]

    def tell(self, rng: np.random.Generator, fitness: np.ndarray) -> None:
        """fitness (groups, 2): the losers become infected copies of the winners."""
        settle(rng, self.population, self._pairs, fitness, self.params)

    def champion_pool(self) -> tuple[np.ndarray, list[str]]:
        """(P, G) the genomes the champion is chosen among, and what each is: the final population."""
        return self.population, ["member"] * len(self.population)

    def state(self) -> dict:
        return {"population": self.population.tolist()}

    def load(self, state: dict) -> None:
        population = np.array(state["population"], dtype=float)
        if population.shape != self.population.shape:
            raise ValueError(f"population has shape {population.shape}, expected {self.population.shape}")
        self.population = population


class CMAES:
    """CMA-ES (pycma) as ask/tell, maximising fitness in the box [-1, 1]^G.

    x0: the first genome of the run's random initial population; sigma0:
    `sigma`; popsize: `population` (the paper's budget then holds: P trials a
    generation); no stopping rule (the run's generations set the budget).
    pycma draws from NumPy's global generator, so each ask seeds it from the
    run's generator first. The state kept is that history of seeds and
    fitnesses: loading replays it into a fresh pycma instance, which
    reproduces the run exactly (a pickled instance does not: measured, its
    next ask differs after a round trip).
    """

    def __init__(self, population: np.ndarray, sigma: float = CMA_SIGMA0, protocol: str = "shared"):
        if protocol not in CMA_PROTOCOLS:
            raise ValueError(f"cma_protocol must be {' or '.join(CMA_PROTOCOLS)}, got {protocol!r}")
        if protocol == "fair" and population.shape[0] % 2:
            raise ValueError(f"the fair CMA-ES flies candidates in pairs: population must be even, "
                             f"got {population.shape[0]}")
        self.x0 = np.array(population[0], dtype=float)
        self.sigma = float(sigma)
        self.protocol = protocol
        self.members = 2 if protocol == "fair" else population.shape[0]  # candidates sharing a trace
        self.size = population.shape[0]
        self.population = np.array(population, dtype=float)
        self.asks_per_generation = 1
        self.history: list[list] = []  # [seed, fitness of each candidate] per generation
        self._fresh()

    def _fresh(self) -> None:
        import cma  # an optional dependency until used

        self.es = cma.CMAEvolutionStrategy(self.x0, self.sigma, {
            "popsize": self.size, "bounds": [-1.0, 1.0], "verbose": -9, "seed": 1,
            "tolfun": 0, "tolfunhist": 0, "tolflatfitness": 10**9, "tolstagnation": 10**9, "tolx": 0,
        })
        self._asked, self._seed = None, None

    def _ask(self, seed: int) -> np.ndarray:
        np.random.seed(seed)
        self._asked, self._seed = self.es.ask(), seed
        self.population = np.clip(np.array(self._asked), -1.0, 1.0)
        return self.population

    def _tell(self, fitness: list[float]) -> None:
        self.es.tell(self._asked, [-f for f in fitness])  # pycma minimises
        self.history.append([self._seed, fitness])

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """(groups, members, G): 'shared' one group of P candidates, 'fair' P/2 pairs."""
        candidates = self._ask(int(rng.integers(2**32)))
        return candidates.reshape(self.size // self.members, self.members, -1)

    def tell(self, rng: np.random.Generator, fitness: np.ndarray) -> None:
        self._tell([float(f) for f in np.asarray(fitness).reshape(-1)])

    def champion_pool(self) -> tuple[np.ndarray, list[str]]:
        """(P, G) the genomes the champion is chosen among, and what each is.
        'shared': the last samples. 'fair': the distribution mean (pycma's
        xfavorite, in the box), then the last generation's P - 1 best samples
        by their training fitness (P in all: the GA's selection budget)."""
        if self.protocol == "shared" or not self.history:
            return self.population, ["sample"] * self.size
        mean = np.clip(np.asarray(self.es.result.xfavorite, dtype=float), -1.0, 1.0)
        best = np.argsort(-np.asarray(self.history[-1][1]), kind="stable")[: self.size - 1]
        return np.vstack([mean, self.population[best]]), ["mean"] + ["sample"] * (self.size - 1)

    def state(self) -> dict:
        return {"population": self.population.tolist(), "history": self.history}

    def load(self, state: dict) -> None:
        self._fresh()
        self.history = []
        for seed, fitness in state["history"]:
            self._ask(int(seed))
            self._tell([float(f) for f in fitness])
        if not self.history:
            self.population = np.array(state["population"], dtype=float)
