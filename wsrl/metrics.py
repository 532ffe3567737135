"""Study metrics: the across-seed mean curve, max drop / max performance, VaR / CVaR, Pareto front.

Definitions (README "Metrics"):
  m_t              mean over seeds of the evaluation return at evaluation t
  max drop         -(m_0 - min_t m_t), so 0 is best and more negative is worse
  max performance  max_t m_t
  Min / Max / Avg  min, max and mean of m_t
  VaR_q, CVaR_q    short-term risk (Chan et al. 2020): over the per-evaluation differences
                   d_t = R_{t+1} - R_t of each run, pooled over seeds, VaR_q is the (1 - q)
                   quantile of d and CVaR_q the mean of the d at or below it
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wsrl.tables import QUANTILES, SUMMARY, typed_frame

GROUP = ["env", "expert_level", "source", "method", "alpha"]


def value_at_risk(differences: np.ndarray, q: float) -> tuple[float, float]:
    """(VaR_q, CVaR_q) of a 1-D sample, q in percent (95 -> the 5% quantile)."""
    d = np.asarray(differences, dtype=np.float64)
    if d.size == 0:
        return float("nan"), float("nan")
    var = float(np.quantile(d, 1.0 - q / 100.0))
    return var, float(d[d <= var].mean())


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mask of the points not dominated on (x, y), both maximised.

    A point is dominated when another is at least as good on both and better on one.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    front = np.ones(len(x), dtype=bool)
    for i in range(len(x)):
        better_or_equal = (x >= x[i]) & (y >= y[i])
        strictly = (x > x[i]) | (y > y[i])
        front[i] = not np.any(better_or_equal & strictly)
    return front


def mean_curve(group: pd.DataFrame) -> pd.Series:
    """m_t: the across-seed mean return at each evaluation step every seed has.

    Steps some seed lacks (a run that diverged ends early) are left out of m_t; `summarise`
    counts the scheduled evaluations m_t lacks (n_evaluations_dropped) and the runs that
    diverged (n_diverged).
    """
    table = group.pivot_table(index="step", columns="seed", values="return_mean", aggfunc="first")
    return table.dropna().mean(axis=1).sort_index()


def run_differences(group: pd.DataFrame) -> np.ndarray:
    """d_t = R_{t+1} - R_t within each run, pooled over the group's seeds."""
    parts = [np.diff(run.sort_values("step")["return_mean"].to_numpy()) for _, run in group.groupby("seed")]
    return np.concatenate(parts) if parts else np.array([])


def evaluation_steps(config: dict) -> list[int]:
    """The evaluation schedule of every run of the study: step 0, then every `every_steps` to total_steps."""
    return list(range(0, config["phases"]["total_steps"] + 1, config["evaluation"]["every_steps"]))


def summarise(curves: pd.DataFrame, scheduled_steps: list[int]) -> pd.DataFrame:
    """One row per group (GROUP): the metrics of its across-seed mean curve, and what it lacks."""
    rows = []
    for keys, group in curves.groupby(GROUP, dropna=False, sort=True, observed=True):
        m = mean_curve(group)
        if m.empty:
            raise ValueError(f"runs of {dict(zip(GROUP, keys))} share no evaluation step")
        d = run_differences(group)
        row = dict(zip(GROUP, keys))
        row.update(
            n_seeds=group["seed"].nunique(),
            n_diverged=int(group.groupby("seed")["diverged_at"].first().notna().sum()),
            n_evaluations=len(m),
            n_evaluations_dropped=len(set(scheduled_steps) - set(m.index)),
            initial_return=m.iloc[0],
            min_return=m.min(),
            max_return=m.max(),
            avg_return=m.mean(),
            max_drop=-(m.iloc[0] - m.min()),
            max_performance=m.max(),
        )
        for q in QUANTILES:
            row[f"var_{q:g}"], row[f"cvar_{q:g}"] = value_at_risk(d, q)
        rows.append(row)
    return typed_frame(rows, SUMMARY)
