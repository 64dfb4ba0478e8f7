"""Statistics of a study's metrics, with bootstrap confidence intervals.

For each metric over the runs that landed (``status == "ok"``): the mean, the standard
deviation (with Bessel's n − 1) and the 1st, 50th and 99th percentiles (numpy's
linear interpolation between order statistics). Each comes with a percentile
bootstrap interval (Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993,
ch. 13): the statistic over :data:`RESAMPLES` resamples of the runs with replacement,
its 2.5 % and 97.5 % quantiles. The resamples are drawn from
``default_rng([seed, 2**32])``, apart from every run's stream (``[seed, run]``, run <
2**32), so a summary is reproducible from the table.

A percentile interval of an extreme percentile (the 1st or 99th of a few hundred runs)
rests on the few runs beyond it: it is as wide as they are scattered, and with fewer
than 100 / (100 − 99) runs it is no more than the extreme run.
"""

from __future__ import annotations

import numpy as np

#: Bootstrap resamples per statistic.
RESAMPLES = 1000
#: The confidence of the intervals.
CONFIDENCE = 0.95
#: The percentiles reported.
PERCENTILES = (1.0, 50.0, 99.0)
#: The statistics, in table order.
STATISTICS = ("mean", "std") + tuple(f"p{p:g}" for p in PERCENTILES)


def _statistics(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean, std, percentiles of x along ``axis`` (the statistics first)."""
    std = np.std(x, axis=axis, ddof=1) if x.shape[axis] > 1 else np.full(
        np.delete(x.shape, axis), np.nan)
    return np.stack([np.mean(x, axis=axis), std,
                     *np.percentile(x, PERCENTILES, axis=axis)])


def describe(values, seed: int = 0) -> dict:
    """The statistics of one metric's values and their bootstrap intervals.

    Parameters
    ----------
    values : array_like
        The metric over the runs (NaN dropped).
    seed : int
        The study's seed (the resamples' stream).

    Returns
    -------
    dict
        ``n``; for each of :data:`STATISTICS` a tuple (value, low, high).
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    out = {"n": int(x.size)}
    if x.size == 0:
        return out | {s: (np.nan, np.nan, np.nan) for s in STATISTICS}
    rng = np.random.default_rng([seed, 2**32])
    resampled = x[rng.integers(0, x.size, size=(RESAMPLES, x.size))]
    boot = _statistics(resampled, axis=1)
    lows = np.quantile(boot, (1 - CONFIDENCE) / 2, axis=1)
    highs = np.quantile(boot, (1 + CONFIDENCE) / 2, axis=1)
    for name, value, low, high in zip(STATISTICS, _statistics(x), lows, highs):
        out[name] = (float(value), float(low), float(high))
    return out


def summarize(table, metrics, seed: int = 0) -> dict:
    """:func:`describe` of each metric column of ``table`` over its landed runs."""
    landed = table[table["status"] == "ok"]
    return {name: describe(landed[name].to_numpy(), seed) for name in metrics}
