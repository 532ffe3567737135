"""Uncertainty over seeds: intervals, one-sided tests with Holm's correction, and the verdict rule.

A value of the study is a function of the runs of a group (one per seed). Its interval is
computed by one of four methods (config `statistics.method`, docs/statistics.md):

  student_t  (default) point ± t_{n-1} · se, with se the jackknife (leave-one-seed-out)
             standard error of the value, recomputed exactly as its point estimate is. For a
             mean over seeds of per-seed values (a paired difference, m_0, a mean percentile)
             the jackknife se is s/√n, so this is Student's t interval of those values; for the
             mean curve's minimum or maximum (max drop, max performance) it is the t interval of
             the per-seed contrasts at the mean curve's argmin / argmax whenever leaving one seed
             out does not move that step. Measured to cover 93-97% at 5 seeds where the
             bootstrap percentile interval covers ~84% (benchmarks/interval_coverage.py).
  percentile, basic, BCa   scipy.stats.bootstrap over seeds (resampled with replacement).

Verdicts are one-sided tests at level (1 - confidence) / 2 on the paper's side of a threshold,
Holm-corrected within a family of tests of one claim (e.g. "some α of CCL-PQD"): for a single
test with student_t or percentile this is "the interval lies wholly on the paper's side".
Resampling is seeded from config and from the group's own name, so a value's interval does not
depend on what else is aggregated with it.
"""

from __future__ import annotations

import functools
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.special
import scipy.stats

SUPPORTED, CONTRADICTED, INCONCLUSIVE = "supported", "contradicted", "inconclusive"


@functools.cache
def _leave_one_out(n: int) -> np.ndarray:
    """The jackknife's index sets of n runs: row i leaves run i out ([n, n - 1]; read only)."""
    index = np.array([np.delete(np.arange(n), i) for i in range(n)])
    index.flags.writeable = False
    return index


def t_sf(t: float, df: float) -> float:
    """Student's t survival function P(T > t): scipy.stats.t.sf's own special function (stdtr), called directly
    (the rules call it ~10^4 times per simulated study; the distribution object's argument checks are ~90% of it)."""
    return float(scipy.special.stdtr(df, -t))


def t_ppf(q, df):
    """Student's t quantile: scipy.stats.t.ppf's special function (stdtrit), called directly."""
    return scipy.special.stdtrit(df, q)
STUDENT_T = "student_t"
BOOTSTRAP_METHODS = ("percentile", "basic", "BCa")  # scipy.stats.bootstrap's
METHODS = (STUDENT_T, *BOOTSTRAP_METHODS)


@dataclass(frozen=True)
class Estimates:
    """k values of one group with their intervals, and what their one-sided tests need."""

    point: np.ndarray  # [k]
    low: np.ndarray
    high: np.ndarray
    n: int  # runs (seeds, or pairs) behind the values
    method: str
    se: np.ndarray  # student_t: jackknife standard errors [k] (NaN otherwise)
    distribution: np.ndarray | None  # bootstrap: the resampled values [k, resamples] (None for student_t)
    degenerate: np.ndarray  # [k] leave-one-out values or resamples that are not finite (e.g. 0/0), left out
    df: float | None = None  # student_t: the t test's degrees of freedom when not n - 1 (a stratified jackknife)

    def no_spread(self, i: int) -> bool:
        """Value i is the same whichever seeds are left out or resampled (2 seeds that agree, every run's
        pre-policy return): an interval of zero width, which a test must not read as certainty."""
        if self.method == STUDENT_T:
            return bool(self.se[i] == 0.0)
        values = self.distribution[i][np.isfinite(self.distribution[i])]
        return bool(values.size and np.all(values == values[0]))

    def p_value(self, i: int, threshold: float, expected: str) -> float:
        """One-sided p-value of value i lying on `expected`'s side ("<" or ">") of `threshold`.

        student_t: Student's t test with the jackknife se and n - 1 degrees of freedom.
        Bootstrap methods: the share of finite resamples not on that side (the percentile test).
        """
        if expected not in ("<", ">"):
            raise ValueError(f"expected is '>' or '<', not {expected!r}")
        point = self.point[i]
        if self.n < 2 or not np.isfinite(point) or not (np.isfinite(self.low[i]) and np.isfinite(self.high[i])):
            return float("nan")  # no interval, no test (e.g. BCa with an undefined resample)
        sign = 1.0 if expected == ">" else -1.0  # test sign * (value - threshold) > 0
        if self.no_spread(i):
            return float("nan")  # seeds that happen to agree say nothing about the spread: no test
        if self.method == STUDENT_T:
            se = self.se[i]
            if not np.isfinite(se):
                return float("nan")
            df = self.df if self.df is not None else max(self.n - 1 - int(self.degenerate[i]), 1)  # (the
            # leave-one-out values behind the se, less 1)
            return t_sf(sign * (point - threshold) / se, df)
        values = self.distribution[i]
        values = values[np.isfinite(values)]
        if values.size == 0:
            return float("nan")
        return float(np.mean(sign * (values - threshold) <= 0))


@dataclass(frozen=True)
class Intervals:
    confidence: float  # e.g. 0.95
    method: str  # one of METHODS
    resamples: int  # bootstrap methods only
    seed: int

    @classmethod
    def from_config(cls, config: dict) -> Intervals:
        s = config["statistics"]
        return cls(s["confidence"], s["method"], s["resamples"], s["seed"])

    @property
    def test_level(self) -> float:
        """The one-sided level of a verdict's test: the interval's two tails, one side each."""
        return (1.0 - self.confidence) / 2.0

    def rng(self, key: str) -> np.random.Generator:
        return np.random.default_rng([self.seed, zlib.crc32(key.encode())])

    def interval(self, n: int, statistic: Callable[[np.ndarray], np.ndarray], key: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(point, low, high) of the values `statistic` computes (see `estimate`)."""
        e = self.estimate(n, statistic, key)
        return e.point, e.low, e.high

    def estimate(self, n: int, statistic: Callable[[np.ndarray], np.ndarray], key: str) -> Estimates:
        """The values `statistic` computes from the runs picked by an index array, with intervals.

        `statistic(index)` takes integer indices into the group's n runs, shape [..., m], and
        returns its k values, shape [k, ...]. With fewer than 2 runs there is no interval (NaN).
        """
        point = np.asarray(statistic(np.arange(n)), dtype=np.float64).reshape(-1)
        k = point.size
        nan = np.full(k, np.nan)
        if n < 2:
            return Estimates(point, nan, nan.copy(), n, self.method, nan.copy(), None, np.zeros(k, dtype=np.int64))
        if self.method == STUDENT_T:
            return self._student_t(n, statistic, point)
        return self._bootstrap(n, statistic, point, key)

    def _student_t(self, n: int, statistic, point: np.ndarray) -> Estimates:
        leave_one_out = _leave_one_out(n)  # [n, n-1]
        values = np.asarray(statistic(leave_one_out), dtype=np.float64).reshape(point.size, n)
        finite = np.isfinite(values)
        degenerate = (~finite).sum(axis=1)
        # An undefined leave-one-out value (a ratio's 0/0) is left out (and counted): the jackknife's sum of
        # squares over the n leave-one-outs is estimated from the m defined ones, (n - 1)/n * (n/m) * sum_m,
        # with m - 1 degrees of freedom; fewer than 2 give no interval.
        m = finite.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(finite, values, 0.0).sum(axis=1) / m
            squares = np.where(finite, (values - mean[:, None]) ** 2, 0.0).sum(axis=1)
            se = np.where(m >= 2, np.sqrt((n - 1) / m * squares), np.nan)
        half = t_ppf(0.5 + self.confidence / 2.0, np.maximum(m - 1, 1)) * se
        return Estimates(point, point - half, point + half, n, self.method, se, None, degenerate)

    def _bootstrap(self, n: int, statistic, point: np.ndarray, key: str) -> Estimates:
        def resampled(index, axis=-1):
            return statistic(np.moveaxis(np.asarray(index), axis, -1).astype(np.int64))

        with warnings.catch_warnings():
            # A value every resample gives alike (a pre-policy return, say) is degenerate for BCa;
            # a resample whose ratio is 0/0 is handled below.
            warnings.simplefilter("ignore", scipy.stats.DegenerateDataWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            result = scipy.stats.bootstrap((np.arange(n),), resampled, n_resamples=self.resamples,
                                           confidence_level=self.confidence, method=self.method,
                                           rng=self.rng(key), vectorized=True)
        low = np.atleast_1d(np.asarray(result.confidence_interval.low, dtype=np.float64)).copy()
        high = np.atleast_1d(np.asarray(result.confidence_interval.high, dtype=np.float64)).copy()
        distribution = np.asarray(result.bootstrap_distribution, dtype=np.float64).reshape(point.size, -1)
        finite = np.isfinite(distribution)
        degenerate = (~finite).sum(axis=1)
        tails = [(1.0 - self.confidence) / 2.0, (1.0 + self.confidence) / 2.0]
        for i in np.flatnonzero((degenerate > 0) & finite.any(axis=1)):
            # Some resamples are undefined (a ratio's 0/0): the interval comes from the others
            # (their count is reported), never NaN for the whole value.
            q_low, q_high = np.quantile(distribution[i][finite[i]], tails)
            if self.method == "basic":
                q_low, q_high = 2 * point[i] - q_high, 2 * point[i] - q_low
            elif self.method == "BCa":  # BCa's acceleration needs every jackknife value: no interval
                q_low = q_high = np.nan
            low[i], high[i] = q_low, q_high
        constant = np.all(distribution == distribution[:, :1], axis=1)
        low[constant], high[constant] = point[constant], point[constant]
        return Estimates(point, low, high, n, self.method, np.full(point.size, np.nan), distribution, degenerate)


def difference_p_value(a: Estimates, b: Estimates, i: int, expected: str) -> float:
    """One-sided p of value i of group a minus that of group b (independent groups, each its own seeds) lying on
    `expected`'s side of 0: Welch's t test on the two jackknife standard errors (Satterthwaite's degrees of
    freedom) for student_t; for the bootstrap methods the share of resample differences not on that side.
    NaN when either has no interval, or both have zero spread (seeds that agree say nothing)."""
    if expected not in ("<", ">"):
        raise ValueError(f"expected is '>' or '<', not {expected!r}")
    if min(a.n, b.n) < 2 or not (np.isfinite(a.point[i]) and np.isfinite(b.point[i])) or (
            a.no_spread(i) and b.no_spread(i)):
        return float("nan")
    sign = 1.0 if expected == ">" else -1.0
    if a.method == STUDENT_T:
        va, vb = a.se[i] ** 2, b.se[i] ** 2
        if not (np.isfinite(va) and np.isfinite(vb)):
            return float("nan")
        df = (va + vb) ** 2 / (va**2 / max(a.n - 1, 1) + vb**2 / max(b.n - 1, 1))
        return t_sf(sign * (a.point[i] - b.point[i]) / np.sqrt(va + vb), df)
    da, db = a.distribution[i], b.distribution[i]
    k = min(da.size, db.size)
    d = da[:k] - db[:k]
    d = d[np.isfinite(d)]
    return float(np.mean(sign * d <= 0)) if d.size else float("nan")


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjusted p-values: rejecting those ≤ a level keeps the family-wise error
    rate at that level under any dependence. NaN (no test) counts as 1."""
    p = np.nan_to_num(np.asarray(p_values, dtype=np.float64), nan=1.0)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def decide(p_support: float, p_contradict: float, level: float, n: int, min_seeds: int) -> str:
    """supported when the test on the paper's side rejects at `level`, contradicted when the test on
    the other side does, inconclusive otherwise, with fewer than `min_seeds` runs, or no test."""
    if n < min_seeds:
        return INCONCLUSIVE
    if np.isfinite(p_support) and p_support <= level:
        return SUPPORTED
    if np.isfinite(p_contradict) and p_contradict <= level:
        return CONTRADICTED
    return INCONCLUSIVE


def opposite(expected: str) -> str:
    return {"<": ">", ">": "<"}[expected]


def mean_interval(values, confidence: float) -> tuple[float, float]:
    """Student's t interval of the mean of `values` (NaN with fewer than 2): what student_t gives a mean."""
    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return float("nan"), float("nan")
    se = scipy.stats.sem(v)
    if se == 0.0:  # every seed alike (a pre-policy evaluation of the same actor)
        return float(v.mean()), float(v.mean())
    low, high = scipy.stats.t.interval(confidence, v.size - 1, loc=v.mean(), scale=se)
    return float(low), float(high)


def probability_greater(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 over the runs of two groups: the Mann-Whitney U of x over len(x) len(y)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    return float(scipy.stats.mannwhitneyu(x, y).statistic) / (len(x) * len(y))
