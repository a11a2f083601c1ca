"""Statistics across runs, after Agarwal et al. 2021 ("Deep RL at the edge of the
statistical precipice"): mean and interquartile mean with stratified-bootstrap confidence
intervals, and the probability that one policy beats another.

A *run* is one seed of a policy; its score is the mean over that run's episodes. The
bootstrap resamples runs with replacement, separately within each stratum (environment, or
environment and condition), so every stratum keeps its number of runs; intervals come from
:func:`scipy.stats.bootstrap` (percentile method, which stays defined for the IQM of few
runs, where BCa does not).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import stats

CONFIDENCE = 0.95


def iqm(values, axis=-1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (trimming 25 % at each end)."""
    return stats.trim_mean(np.asarray(values, dtype=np.float64), 0.25, axis=axis)


def bootstrap_interval(
    scores: Sequence[float], statistic=np.mean, n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """(point estimate, low, high) of ``statistic`` over runs, 95 % percentile bootstrap."""
    scores = np.asarray(scores, dtype=np.float64)
    point = float(statistic(scores, axis=-1))
    if scores.size < 2 or np.ptp(scores) == 0.0:
        return point, point, point
    result = stats.bootstrap(
        (scores,),
        lambda x, axis=-1: statistic(x, axis=axis),
        n_resamples=n_resamples,
        confidence_level=CONFIDENCE,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return point, float(result.confidence_interval.low), float(result.confidence_interval.high)


def stratified_bootstrap_interval(
    strata: Sequence[Sequence[float]], statistic=np.mean, n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """Like :func:`bootstrap_interval` over the pooled runs of several strata, resampling
    within each stratum (each environment keeps its number of runs)."""
    strata = [np.asarray(s, dtype=np.float64) for s in strata]
    pooled = np.concatenate(strata)
    point = float(statistic(pooled, axis=-1))
    rng = np.random.default_rng(seed)
    samples = np.empty(n_resamples)
    for i in range(n_resamples):
        samples[i] = statistic(np.concatenate([s[rng.integers(0, len(s), len(s))] for s in strata]), axis=-1)
    alpha = (1.0 - CONFIDENCE) / 2.0
    low, high = np.quantile(samples, [alpha, 1.0 - alpha])
    return point, float(low), float(high)


def probability_of_improvement(x: Sequence[float], y: Sequence[float]) -> float:
    """P(X > Y) for a run X of one policy and a run Y of another (ties count one half):
    the Mann-Whitney U statistic divided by ``len(x) * len(y)``."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    greater = (x[:, None] > y[None, :]).mean()
    ties = (x[:, None] == y[None, :]).mean()
    return float(greater + 0.5 * ties)


def probability_of_improvement_interval(
    x: Sequence[float], y: Sequence[float], n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """P(X > Y) with a 95 % bootstrap interval (runs of each policy resampled separately)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    point = probability_of_improvement(x, y)
    rng = np.random.default_rng(seed)
    samples = [
        probability_of_improvement(x[rng.integers(0, len(x), len(x))], y[rng.integers(0, len(y), len(y))])
        for _ in range(n_resamples)
    ]
    alpha = (1.0 - CONFIDENCE) / 2.0
    low, high = np.quantile(samples, [alpha, 1.0 - alpha])
    return point, float(low), float(high)


def half_failure_level(levels: Sequence[float], success_rates: Sequence[float]) -> float:
    """The level (e.g. push impulse) at which the success rate first crosses 50 %, by linear
    interpolation between the measured levels; ``inf`` if it never drops to 50 %, the first
    level if it starts below."""
    levels = np.asarray(levels, dtype=np.float64)
    rates = np.asarray(success_rates, dtype=np.float64)
    if rates[0] <= 0.5:
        return float(levels[0])
    for i in range(1, len(levels)):
        if rates[i] <= 0.5:
            r0, r1 = rates[i - 1], rates[i]
            return float(levels[i - 1] + (r0 - 0.5) / (r0 - r1) * (levels[i] - levels[i - 1]))
    return float("inf")


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """(low, high) of the Wilson score interval of a success rate of ``successes`` in ``trials``
    (:meth:`scipy.stats.binomtest`'s ``proportion_ci(method="wilson")``): it stays inside [0, 1]
    and is not empty at 0 or n successes, as few episodes need."""
    ci = stats.binomtest(int(successes), int(trials)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)
