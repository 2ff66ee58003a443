"""Small-sample statistics for comparing conditions (n = 10 runs or so).

Pure functions of plain arrays, no SciPy: the Wilson score interval for a
rate, exact Fisher and Mann-Whitney tests (exact distributions at these
sizes; a normal approximation with tie correction when ties or large samples
make the exact one unavailable), a percentile bootstrap for a
difference of medians, and Holm's correction for a family of tests.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate (E. B. Wilson, 1927)."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def fisher_exact(a: int, b: int, c: int, d: int) -> float:
    """Two-sided p of Fisher's exact test on [[a, b], [c, d]]: the sum of the
    probabilities of all tables with the same margins no more likely than
    the one observed."""
    row1, row2, col1 = a + b, c + d, a + c
    n = row1 + row2

    def prob(x):
        return math.comb(row1, x) * math.comb(row2, col1 - x) / math.comb(n, col1)

    observed = prob(a)
    lo, hi = max(0, col1 - row2), min(row1, col1)
    return min(1.0, sum(p for p in (prob(x) for x in range(lo, hi + 1)) if p <= observed * (1 + 1e-9)))


EXACT_SPLITS = 200_000  # up to this many ways to split the pooled sample, ties get an exact permutation p


def mann_whitney(x, y) -> tuple[float, float]:
    """(U of x, two-sided p) of the Mann-Whitney U test.

    Exact: without ties, the distribution of U by counting (both samples of
    at most 25); with ties, the permutation distribution of U over every
    split of the pooled sample (midranks), while there are at most
    EXACT_SPLITS of them (n = 10 + 10 has 184,756). Otherwise the normal
    approximation with tie and continuity corrections, which small tied
    samples would fool (one run against ten gives p >= 2/11 exactly).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n1, n2 = len(x), len(y)
    if not n1 or not n2:
        return (math.nan, math.nan)
    both = np.concatenate([x, y])
    ranks = _ranks(both)
    u = float(ranks[:n1].sum() - n1 * (n1 + 1) / 2)
    ties = len(np.unique(both)) < len(both)
    if not ties and n1 <= 25 and n2 <= 25:
        counts = _u_distribution(n1, n2)
        total = counts.sum()
        k = int(round(min(u, n1 * n2 - u)))
        return (u, float(min(1.0, 2 * counts[: k + 1].sum() / total)))
    mean = n1 * n2 / 2
    if math.comb(n1 + n2, n1) <= EXACT_SPLITS:
        splits = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(n1 + n2), n1)),
                             dtype=np.int64).reshape(-1, n1)
        us = ranks[splits].sum(axis=1) - n1 * (n1 + 1) / 2
        extreme = np.abs(us - mean) >= abs(u - mean) - 1e-9
        return (u, float(extreme.mean()))
    _, t = np.unique(both, return_counts=True)
    n = n1 + n2
    var = n1 * n2 / 12 * ((n + 1) - (t**3 - t).sum() / (n * (n - 1)))
    if var <= 0:
        return (u, 1.0)
    z = (abs(u - mean) - 0.5) / math.sqrt(var)
    return (u, float(min(1.0, math.erfc(max(z, 0.0) / math.sqrt(2)))))


def _ranks(values: np.ndarray) -> np.ndarray:
    """Ranks from 1, ties given their mean rank."""
    order = np.argsort(values, kind="mergesort")
    ranks = np.empty(len(values))
    sorted_values = values[order]
    i = 0
    while i < len(values):
        j = i
        while j + 1 < len(values) and sorted_values[j + 1] == sorted_values[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def _u_distribution(n1: int, n2: int) -> np.ndarray:
    """Number of arrangements giving each U = 0 .. n1 n2 (no ties)."""
    # f(m, n) over u: f(m, n, u) = f(m-1, n, u-n) + f(m, n-1, u)
    table = {}

    def f(m, n):
        if (m, n) in table:
            return table[(m, n)]
        if m == 0 or n == 0:
            out = np.zeros(m * n + 1)
            out[0] = 1
        else:
            out = np.zeros(m * n + 1)
            a = f(m - 1, n)
            out[n:n + len(a)] += a
            b = f(m, n - 1)
            out[:len(b)] += b
        table[(m, n)] = out
        return out

    return f(n1, n2)


def bootstrap_median_difference(x, y, rng: np.random.Generator, resamples: int = 10000) -> tuple[float, float, float]:
    """(median(x) - median(y), and its 95 % percentile bootstrap interval)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if not len(x) or not len(y):
        return (math.nan, math.nan, math.nan)
    bx = np.median(rng.choice(x, (resamples, len(x))), axis=1)
    by = np.median(rng.choice(y, (resamples, len(y))), axis=1)
    diff = bx - by
    return (float(np.median(x) - np.median(y)), float(np.percentile(diff, 2.5)), float(np.percentile(diff, 97.5)))


def holm(pvalues) -> list[float]:
    """Holm-adjusted p-values (S. Holm, 1979), in the given order: the k-th
    smallest of m is multiplied by m - k + 1, kept non-decreasing in that
    order, capped at 1. Rejecting where the adjusted p < alpha keeps the
    chance of any false rejection in the family below alpha."""
    p = np.asarray(pvalues, float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out = np.empty(m)
    out[order] = adjusted
    return out.tolist()
