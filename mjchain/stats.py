"""The leaderboard's statistics over instances: pure functions of arrays of per-run values
(docs/leaderboard.md, "Statistics").

- `wilson`: the Wilson score interval of a success rate (95 %: z = `Z95`).
- `bootstrap_mean`: the 95 % percentile-bootstrap interval of a mean, ``resamples`` resamples
  with replacement drawn by ``numpy.random.default_rng(seed)`` as one
  ``integers(0, n, (resamples, n))`` array; the 2.5 % and 97.5 % quantiles of the resampled
  means (numpy's default, linear, quantile).
- `bootstrap_mean_of_means`: the same for a mean of group means (the overall score: the mean of
  a controller's task scores), each group resampled on its own, in order, from one generator.
- `spread`: median, 5 % and 95 % of the finite values.
- `paired_p`: the two-sided Wilcoxon signed-rank p-value (`scipy.stats.wilcoxon`, zero
  differences dropped, the normal approximation with its tie correction: deterministic and
  fast) of two controllers' scores on the *same* instances; 1 when every difference is 0.
- `ranks`: 1 + the number of others with a larger mean that the paired test separates at
  ``alpha`` (5 %): two controllers not separated share their rank, so ranks may tie.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

__all__ = [
    "ALPHA",
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "Z95",
    "bootstrap_mean",
    "bootstrap_mean_of_means",
    "paired_p",
    "ranks",
    "spread",
    "wilson",
]

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
ALPHA = 0.05  # the paired test's level
BOOTSTRAP_SEED = 0  # every bootstrap of the board starts from this seed: the board reproduces
BOOTSTRAP_RESAMPLES = 10_000


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval ``(lo, hi)`` of ``successes`` out of ``n`` (NaNs for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    d = 1 + z * z / n
    return max(0.0, (centre - half) / d), min(1.0, (centre + half) / d)


def bootstrap_mean(
    values: Sequence[float],
    seed: int = BOOTSTRAP_SEED,
    resamples: int = BOOTSTRAP_RESAMPLES,
) -> tuple[float, float]:
    """The 95 % percentile-bootstrap interval ``(lo, hi)`` of the mean of ``values``."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, (resamples, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return float(lo), float(hi)


def bootstrap_mean_of_means(
    groups: Sequence[Sequence[float]],
    seed: int = BOOTSTRAP_SEED,
    resamples: int = BOOTSTRAP_RESAMPLES,
) -> tuple[float, float]:
    """The 95 % percentile-bootstrap interval of the mean of the groups' means, each group
    resampled within itself (in the order given, from one generator)."""
    arrays = [np.asarray(g, dtype=float) for g in groups]
    if not arrays or any(a.size == 0 for a in arrays):
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    total = np.zeros(resamples)
    for a in arrays:
        total += a[rng.integers(0, a.size, (resamples, a.size))].mean(axis=1)
    lo, hi = np.quantile(total / len(arrays), [0.025, 0.975])
    return float(lo), float(hi)


def spread(values: Sequence[float | None]) -> tuple[float, float, float]:
    """``(median, 5 %, 95 %)`` of the finite values (NaNs if there is none)."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    p05, med, p95 = np.quantile(x, [0.05, 0.5, 0.95])
    return float(med), float(p05), float(p95)


def paired_p(a: Sequence[float], b: Sequence[float]) -> float:
    """The two-sided Wilcoxon signed-rank p-value of paired ``a`` and ``b`` (equal lengths,
    the same instances in the same order); 1.0 when every difference is 0."""
    from scipy.stats import wilcoxon

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples of equal length, got {x.size} and {y.size}")
    if not np.any(x != y):
        return 1.0
    return float(wilcoxon(x, y, zero_method="wilcox", method="approx").pvalue)


def ranks(
    means: Mapping[str, float], p: Callable[[str, str], float], alpha: float = ALPHA
) -> dict[str, int]:
    """Each name's rank: 1 + the number of others whose mean is larger and whose paired test
    against it gives ``p(other, name) < alpha``."""
    return {
        c: 1 + sum(1 for o in means if o != c and means[o] > means[c] and p(o, c) < alpha)
        for c in means
    }
