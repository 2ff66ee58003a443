"""The microbial genetic algorithm (Harvey 2001, 2009): pure operators.

A tournament: two individuals are flown on the same wind; the loser's genome
is overwritten, each gene with probability `recombination` (1.0: a whole
copy, as in the paper), by the winner's, then every gene of the result gets
Gaussian noise of standard deviation `mutation`, reflected back into [-1, 1].
The winner is untouched. With a deme size D, the second individual is drawn
from the first's ring neighbourhood (population indices within D of it).

All randomness comes from the numpy Generator passed in.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class GAParams:
    population: int = 20  # paper: "a population size of 20"
    mutation: float = 0.05  # std of the per-gene Gaussian mutation (genes in [-1, 1])
    recombination: float = 1.0  # P(a loser gene is copied from the winner)
    deme: int = 0  # ring neighbourhood half-width; 0: the whole population

    def __post_init__(self):
        if self.population < 2 or self.population % 2:
            raise ValueError(f"population must be an even number >= 2, got {self.population}")
        if not 0 <= self.mutation <= 1:
            raise ValueError(f"mutation must be in [0, 1], got {self.mutation}")
        if not 0 <= self.recombination <= 1:
            raise ValueError(f"recombination must be in [0, 1], got {self.recombination}")
        if not 0 <= self.deme < self.population:
            raise ValueError(f"deme must be in [0, population), got {self.deme}")


def reflect(genes: np.ndarray) -> np.ndarray:
    """Fold values back into [-1, 1] as a mirror would (period 4)."""
    x = np.mod(genes + 1.0, 4.0)
    return np.where(x > 2.0, 4.0 - x, x) - 1.0


def mutate(rng: np.random.Generator, genome: np.ndarray, std: float) -> np.ndarray:
    return reflect(genome + rng.normal(0.0, std, genome.shape))


def infect(rng: np.random.Generator, winner: np.ndarray, loser: np.ndarray, params: GAParams) -> np.ndarray:
    """The loser's new genome: recombined towards the winner, then mutated."""
    take = rng.random(loser.shape) < params.recombination
    return mutate(rng, np.where(take, winner, loser), params.mutation)


def draw_pair(rng: np.random.Generator, params: GAParams) -> tuple[int, int]:
    """Two distinct individuals at random (within a deme if one is set)."""
    p = params.population
    a = int(rng.integers(p))
    if params.deme:
        offset = int(rng.integers(1, params.deme + 1)) * (1 if rng.random() < 0.5 else -1)
        return a, (a + offset) % p
    b = int(rng.integers(p - 1))
    return a, b + (b >= a)


def disjoint_pairs(rng: np.random.Generator, params: GAParams) -> np.ndarray:
    """(P/2, 2) pairs covering the population once, for one batched generation.

    Without a deme, a random perfect matching. With one, individuals are taken
    in random order and each is paired with a random unpaired member of its
    ring neighbourhood, or, if all of those are taken, the nearest unpaired one.
    """
    p = params.population
    if not params.deme:
        return rng.permutation(p).reshape(-1, 2)
    free = np.ones(p, bool)
    pairs = []
    for a in rng.permutation(p):
        if not free[a]:
            continue
        free[a] = False
        ring = [(a + d) % p for d in range(-params.deme, params.deme + 1) if d]
        near = [b for b in ring if free[b]]
        if not near:
            order = sorted(np.flatnonzero(free), key=lambda b: min((b - a) % p, (a - b) % p))
            near = order[:1]
        b = near[int(rng.integers(len(near)))]
        free[b] = False
        pairs.append((a, b))
    return np.array(pairs)


def settle(rng: np.random.Generator, population: np.ndarray, pairs: np.ndarray, fitness: np.ndarray,
           params: GAParams) -> np.ndarray:
    """Apply the tournaments of pairs (K, 2) whose fitness (K, 2) was measured.

    Returns the (K,) indices of the winners. Ties go to the first of the pair.
    Updates population in place.
    """
    winners = np.empty(len(pairs), dtype=int)
    for k, ((a, b), (fa, fb)) in enumerate(zip(pairs, fitness)):
        win, lose = (a, b) if fa >= fb else (b, a)
        population[lose] = infect(rng, population[win], population[lose], params)
        winners[k] = win
    return winners
