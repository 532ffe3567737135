"""Uncertainty over seeds: bootstrap intervals (scipy.stats.bootstrap) and the verdict rule of the findings.

A value of the study is a function of the runs of a group (one per seed): its interval
comes from resampling the seeds with replacement and recomputing the value exactly as its
point estimate is computed (e.g. from the across-seed mean curve of the resample). Paired
values (a method against ws_td3, seed by seed) resample the pairs. Resampling is seeded
from config and from the group's own name, so an interval does not depend on what else is
aggregated with it.
"""

from __future__ import annotations

import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.stats

SUPPORTED, CONTRADICTED, INCONCLUSIVE = "supported", "contradicted", "inconclusive"


@dataclass(frozen=True)
class Bootstrap:
    confidence: float  # e.g. 0.95
    resamples: int
    method: str  # scipy.stats.bootstrap's: "BCa", "percentile" or "basic"
    seed: int

    @classmethod
    def from_config(cls, config: dict) -> Bootstrap:
        s = config["statistics"]
        return cls(s["confidence"], s["resamples"], s["method"], s["seed"])

    def rng(self, key: str) -> np.random.Generator:
        return np.random.default_rng([self.seed, zlib.crc32(key.encode())])

    def interval(self, n: int, statistic: Callable[[np.ndarray], np.ndarray], key: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(point, low, high) of the values `statistic` computes from the seeds picked by an index array.

        `statistic(index)` takes integer indices into the group's n runs, shape [..., n], and
        returns its k values, shape [k, ...]. With fewer than 2 runs the interval is NaN.
        """
        point = np.asarray(statistic(np.arange(n)), dtype=np.float64)
        if n < 2:
            return point, np.full(point.shape, np.nan), np.full(point.shape, np.nan)

        def resampled(index, axis=-1):
            return statistic(np.moveaxis(np.asarray(index), axis, -1).astype(np.int64))

        with warnings.catch_warnings():
            # A value every resample gives alike (a pre-policy return, say) is degenerate for BCa.
            warnings.simplefilter("ignore", scipy.stats.DegenerateDataWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            result = scipy.stats.bootstrap((np.arange(n),), resampled, n_resamples=self.resamples,
                                           confidence_level=self.confidence, method=self.method,
                                           rng=self.rng(key), vectorized=True)
        low = np.atleast_1d(np.asarray(result.confidence_interval.low, dtype=np.float64)).copy()
        high = np.atleast_1d(np.asarray(result.confidence_interval.high, dtype=np.float64)).copy()
        distribution = np.asarray(result.bootstrap_distribution).reshape(len(point.reshape(-1)), -1)
        constant = np.all(distribution == distribution[:, :1], axis=1)
        low[constant], high[constant] = point.reshape(-1)[constant], point.reshape(-1)[constant]
        return point.reshape(-1), low, high


def verdict(low: float, high: float, expected: str, n: int, min_seeds: int, threshold: float = 0.0) -> str:
    """The rule of every finding: `expected` is the paper's direction, ">" or "<" than `threshold`.

    supported     the interval lies wholly on the paper's side of the threshold;
    contradicted  it lies wholly on the other side;
    inconclusive  otherwise, or with fewer than `min_seeds` seeds, or no interval.
    """
    if n < min_seeds or not (np.isfinite(low) and np.isfinite(high)):
        return INCONCLUSIVE
    above, below = low > threshold, high < threshold
    if expected == ">":
        return SUPPORTED if above else CONTRADICTED if below else INCONCLUSIVE
    if expected == "<":
        return SUPPORTED if below else CONTRADICTED if above else INCONCLUSIVE
    raise ValueError(f"expected is '>' or '<', not {expected!r}")


def share_verdict(share: float, confidence: float, n: int, min_seeds: int) -> str:
    """For a share of resamples in which a claim holds: supported at >= confidence, contradicted at <= 1 - it."""
    if n < min_seeds or not np.isfinite(share):
        return INCONCLUSIVE
    return SUPPORTED if share >= confidence else CONTRADICTED if share <= 1 - confidence else INCONCLUSIVE


def probability_greater(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 over the runs of two groups: the Mann-Whitney U of x over len(x) len(y)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    return float(scipy.stats.mannwhitneyu(x, y).statistic) / (len(x) * len(y))
