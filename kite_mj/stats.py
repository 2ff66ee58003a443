"""Small-sample statistics for comparing conditions (n = 10 runs or so), by scipy.stats.

Independent samples: the Mann-Whitney U test (exact without ties; with ties
the exact permutation distribution of U over every split of the pooled
sample, which scipy enumerates while there are at most EXACT_SPLITS), Fisher's
exact test. Seed-paired samples (two conditions started from the same
random draw): the Wilcoxon signed-rank test (identical pairs dropped: they
say nothing about a direction; exact over every sign flip), McNemar's exact
test (the binomial test on the discordant pairs). A rate's 95 % Wilson
interval, a percentile bootstrap for a difference of medians, and Holm's
correction for a family of tests.

Each test returns NaN where it cannot say anything (an empty sample, or a
sample of one where the test needs two). Past EXACT_SPLITS (e.g. 27 pairs:
2^27 sign flips) scipy samples the permutations instead: with a fixed seed
here, so a p printed twice is the same p.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

EXACT_SPLITS = 200_000  # 10 + 10 runs have 184,756 splits, 10 pairs 1,024 sign flips: both exact


def _permutations() -> stats.PermutationMethod:
    """scipy's permutation method: exact up to EXACT_SPLITS, a seeded sample of that many beyond."""
    return stats.PermutationMethod(n_resamples=EXACT_SPLITS, random_state=np.random.default_rng(0))


def finite_median(values) -> float:
    """The median of the finite values; NaN, without numpy's warning, when there are none (every flight
    crashed, or no cycle had that phase)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate (E. B. Wilson, 1927)."""
    if n <= 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def fisher_exact(a: int, b: int, c: int, d: int) -> float:
    """Two-sided p of Fisher's exact test on [[a, b], [c, d]]."""
    return float(stats.fisher_exact([[a, b], [c, d]]).pvalue)


def _has_ties(values: np.ndarray) -> bool:
    return len(np.unique(values)) < len(values)


def mann_whitney(x, y) -> tuple[float, float]:
    """(U of x, two-sided p) of the Mann-Whitney U test: exact, ties included."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if not len(x) or not len(y):
        return (math.nan, math.nan)
    if not _has_ties(np.concatenate([x, y])):
        r = stats.mannwhitneyu(x, y, method="exact")
    elif min(len(x), len(y)) < 2:  # scipy's permutation needs two a side; count the splits here
        return _mann_whitney_one(x, y)
    else:  # scipy's "exact" ignores ties; the permutation distribution is exact once exhaustive
        r = stats.mannwhitneyu(x, y, method=_permutations())
    return (float(r.statistic), float(r.pvalue))


def _mann_whitney_one(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """A sample of one against another, ties allowed: each of the n + 1 splits is equally likely."""
    both = np.concatenate([x, y])
    n1 = len(x)
    ranks = stats.rankdata(both)

    def u(split_ranks):
        return split_ranks.sum() - n1 * (n1 + 1) / 2

    observed = u(ranks[:n1])
    centre = n1 * (len(both) - n1) / 2
    if n1 == 1:
        splits = [ranks[[i]] for i in range(len(both))]
    else:
        splits = [ranks[np.arange(len(both)) != i] for i in range(len(both))]
    extreme = [abs(u(s) - centre) >= abs(observed - centre) - 1e-9 for s in splits]
    return (float(observed), float(np.mean(extreme)))


def wilcoxon_signed_rank(x, y) -> tuple[float, float, int]:
    """(W, two-sided p, pairs left) of the Wilcoxon signed-rank test on the
    pairs (x_i, y_i); identical pairs are dropped (zero_method 'wilcox').
    Exact: every sign flip of the remaining differences."""
    d = np.asarray(x, float) - np.asarray(y, float)
    d = d[d != 0]
    if len(d) < 1:
        return (math.nan, math.nan, 0)
    if len(d) == 1:  # two sign flips, each as extreme: p = 1
        return (0.0, 1.0, 1)
    r = stats.wilcoxon(d, method=_permutations())
    return (float(r.statistic), float(r.pvalue), int(len(d)))


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """Two-sided p of McNemar's exact test from the discordant pairs: a_only
    pairs where only A succeeded, b_only where only B did (binomial, 1/2)."""
    n = int(a_only) + int(b_only)
    return 1.0 if n == 0 else float(stats.binomtest(int(a_only), n, 0.5).pvalue)


def _median_difference(x, y, axis=-1):
    return np.median(x, axis=axis) - np.median(y, axis=axis)


def bootstrap_median_difference(x, y, rng: np.random.Generator, resamples: int = 10000,
                                paired: bool = False) -> tuple[float, float, float]:
    """(median(x) - median(y), and its 95 % percentile bootstrap interval).
    paired: resample the pairs (x_i, y_i) together."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if not len(x) or not len(y):
        return (math.nan, math.nan, math.nan)
    effect = float(np.median(x) - np.median(y))
    if min(len(x), len(y)) < 2 or (np.ptp(x) == 0 and np.ptp(y) == 0):
        return (effect, effect, effect)  # nothing to resample: the interval is the point
    r = stats.bootstrap((x, y), _median_difference, paired=paired, vectorized=True, n_resamples=resamples,
                        method="percentile", rng=rng)
    return (effect, float(r.confidence_interval.low), float(r.confidence_interval.high))


def holm(pvalues) -> list[float]:
    """Holm-adjusted p-values (S. Holm, 1979), in the given order: the k-th
    smallest of m is multiplied by m - k + 1, kept non-decreasing in that
    order, capped at 1. Rejecting where the adjusted p < alpha keeps the
    chance of any false rejection in the family below alpha."""
    p = np.asarray(pvalues, float)
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate(p[order] * (len(p) - np.arange(len(p)))))
    out = np.empty(len(p))
    out[order] = adjusted
    return out.tolist()
