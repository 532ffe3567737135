"""VaR / CVaR, the Pareto front and the summary on hand-computed arrays."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from wsrl.metrics import pareto_front, summarise, value_at_risk
from wsrl.statistics import Intervals

BOOTSTRAP = Intervals(confidence=0.95, resamples=200, method="percentile", seed=0)


def test_value_at_risk_on_a_hand_computed_sample():
    d = np.array([-10.0, -5.0, 0.0, 5.0, 10.0])
    var, cvar = value_at_risk(d, 95)  # 5% quantile, linear interpolation: -10 + 0.05·4·5 = -9
    assert var == pytest.approx(-9.0) and cvar == pytest.approx(-10.0)
    var, cvar = value_at_risk(d, 50)  # the median; CVaR is the mean of {-10, -5, 0}
    assert var == pytest.approx(0.0) and cvar == pytest.approx(-5.0)


def test_pareto_front_keeps_only_non_dominated_points():
    x = np.array([0.0, -1.0, -2.0, -0.5, 0.0])
    y = np.array([1.0, 2.0, 1.5, 0.5, 1.0])
    # (-2, 1.5) is dominated by (-1, 2); (-0.5, 0.5) by (0, 1); the duplicate (0, 1) points dominate nothing
    assert pareto_front(x, y).tolist() == [True, True, False, False, True]


def _curve(method, seed, returns, alpha=float("nan"), diverged_at=None):
    return pd.DataFrame({"env": "E", "expert_level": "1", "source": "bc", "method": method, "alpha": alpha,
                         "seed": seed, "step": np.arange(len(returns)) * 10, "return_mean": returns,
                         "diverged_at": pd.array([diverged_at] * len(returns), dtype="Int64")})


def test_summary_from_hand_built_curves():
    curves = pd.concat([_curve("m", 0, [10.0, 2.0, 8.0, 14.0]), _curve("m", 1, [12.0, 4.0, 10.0, 12.0])])
    row = summarise(curves, [0, 10, 20, 30], {"m": 0}, BOOTSTRAP, 2).iloc[0]
    # mean curve m = [11, 3, 9, 13]
    assert row["initial_return"] == 11 and row["min_return"] == 3 and row["max_return"] == 13
    assert row["final_performance"] == pytest.approx(11.0)  # mean of its last 2 evaluations
    assert row["avg_return"] == pytest.approx(9.0)
    assert row["max_drop"] == -8 and row["max_performance"] == 13
    # d pooled over seeds (policy from step 0): [-8, 6, 6, -8, 6, 2]; 5% quantile = -8
    assert row["var_95"] == pytest.approx(-8.0) and row["cvar_95"] == pytest.approx(-8.0)
    assert row["n_seeds"] == 2 and row["n_evaluations"] == 4
    assert row["n_diverged"] == 0 and row["n_evaluations_dropped"] == 0


def test_table_one_risk_starts_at_the_last_evaluation_before_the_first_policy_update():
    """Before the policy phase a warm-start run's returns are constant: those zeros do not count."""
    curves = pd.concat([_curve("m", 0, [10.0, 10.0, 10.0, 2.0, 8.0]), _curve("m", 1, [12.0, 12.0, 12.0, 10.0, 12.0])])
    row = summarise(curves, [0, 10, 20, 30, 40], {"m": 20}, BOOTSTRAP, 1).iloc[0]
    # differences from step 20 on: seed 0: -8, 6; seed 1: -2, 2 -> 5% quantile of [-8, -2, 2, 6] = -8 + 0.15 * 6
    assert row["var_95"] == pytest.approx(-7.1) and row["cvar_95"] == pytest.approx(-8.0)
    # counting the four pre-policy zeros too, as before: [-8, -2, 0, 0, 0, 0, 2, 6] -> -8 + 0.35 * 6
    everything = summarise(curves, [0, 10, 20, 30, 40], {"m": 0}, BOOTSTRAP, 1).iloc[0]
    assert everything["var_95"] == pytest.approx(-5.9)


def test_a_diverged_seed_is_counted_not_hidden():
    """Seed 1 diverged at step 25 (its last evaluation is step 20): the group says so."""
    curves = pd.concat([_curve("m", 0, [10.0, 2.0, 8.0, 14.0]), _curve("m", 1, [12.0, 4.0, 10.0], diverged_at=25)])
    row = summarise(curves, [0, 10, 20, 30], {"m": 0}, BOOTSTRAP, 1).iloc[0]
    assert row["n_seeds"] == 2 and row["n_diverged"] == 1
    assert row["n_evaluations"] == 3 and row["n_evaluations_dropped"] == 1  # m over steps 0-20 only
