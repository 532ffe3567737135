"""Per-run metrics, intervals, paired comparisons and verdicts on hand-computed arrays; the intervals'
coverage on simulated studies with a known answer."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from wsrl.metrics import GroupCurves, compare, run_metrics, summarise, tail_mean
from wsrl.statistics import CONTRADICTED, INCONCLUSIVE, SUPPORTED, Bootstrap, probability_greater, verdict

BOOTSTRAP = Bootstrap(confidence=0.95, resamples=999, method="percentile", seed=0)


def _run(returns, every=10, method="m", seed=0, alpha=math.nan, diverged_at=None):
    return pd.DataFrame({"env": "E", "expert_level": "1", "source": "bc", "method": method, "alpha": alpha,
                         "seed": seed, "step": np.arange(len(returns)) * every,
                         "return_mean": np.asarray(returns, dtype=float),
                         "diverged_at": pd.array([diverged_at] * len(returns), dtype="Int64")})


# --- per run -------------------------------------------------------------------------------------------------
def test_run_metrics_on_a_hand_computed_curve():
    # steps 0..70, policy from step 20: R_0 = 10, drops to 2 at step 30, back at >= 10 at step 50
    r = run_metrics(_run([10, 10, 10, 2, 6, 12, 8, 14]), policy_start=20)
    assert r["initial_return"] == 10 and r["min_return"] == 2 and r["max_return"] == 14
    assert r["max_drop"] == -8 and r["max_performance"] == 14
    assert r["avg_return"] == pytest.approx(72 / 8)
    assert r["recovery_steps"] == 50 - 20 and r["recovered"]
    # policy-phase evaluations: steps 30..70 -> max(0, 10 - R) = 8, 4, 0, 2, 0
    assert r["dip_area"] == pytest.approx(14 / 5)
    # differences from the last pre-policy evaluation (step 20) on: -8, 4, 6, -4, 6; the pre-policy zeros are out
    assert r["var_95"] == pytest.approx(-8 + 0.05 * 4 * 4)  # linear 5% quantile of [-8, -4, 4, 6, 6]
    assert r["cvar_95"] == pytest.approx(-8)
    # Chan et al.: lower 5% tail of dR/dsteps = the worst slope -0.8; worst 5% tail of the drawdown:
    # running max 10, 10, 10, 12, 12, 14 minus R -> 0, 8, 4, 0, 4, 0; its 95% quantile is 7 -> mean of {8}
    assert r["short_term_risk"] == pytest.approx(-0.8)
    assert r["long_term_risk"] == pytest.approx(8)


def test_recovery_is_zero_without_a_drop_and_nan_without_a_comeback():
    never_below = run_metrics(_run([5, 5, 6, 7]), policy_start=10)
    assert never_below["recovery_steps"] == 0 and never_below["recovered"] and never_below["dip_area"] == 0
    never_back = run_metrics(_run([5, 5, 1, 2, 4]), policy_start=10)
    assert math.isnan(never_back["recovery_steps"]) and not never_back["recovered"]
    assert never_back["dip_area"] == pytest.approx((4 + 3 + 1) / 3)


def test_tail_means_follow_chan_et_al():
    values = np.arange(1.0, 101.0)  # 1..100
    assert tail_mean(values, 0.05, lower=True) == pytest.approx(np.mean(values[values <= np.quantile(values, 0.05)]))
    assert tail_mean(values, 0.05, lower=False) == pytest.approx(np.mean([96, 97, 98, 99, 100]))


# --- per group, with intervals ------------------------------------------------------------------------------
def test_group_values_are_those_of_the_mean_curve_and_pool_policy_phase_differences():
    group = pd.concat([_run([10, 10, 2, 8, 14], seed=0), _run([12, 12, 4, 10, 12], seed=1)])
    values = GroupCurves.of(group, policy_start=10).values(np.arange(2))
    # m = [11, 11, 3, 9, 13]; differences from step 10 on: seed 0: -8, 6, 6; seed 1: -8, 6, 2
    initial, low, high, avg, drop, perf, var95, *_ = values
    assert (initial, low, high, drop, perf) == (11, 3, 13, -8, 13) and avg == pytest.approx(47 / 5)
    assert var95 == pytest.approx(-8.0)


def test_summary_intervals_bracket_the_estimate_and_are_reproducible():
    rng = np.random.default_rng(3)
    curves = pd.concat([_run(100 + 10 * rng.standard_normal(6), seed=s) for s in range(8)])
    first = summarise(curves, list(range(0, 60, 10)), {"m": 20}, BOOTSTRAP).iloc[0]
    again = summarise(curves, list(range(0, 60, 10)), {"m": 20}, BOOTSTRAP).iloc[0]
    pd.testing.assert_series_equal(first, again)
    for name in ("initial_return", "max_drop", "avg_return", "var_95"):
        assert first[f"{name}_ci_low"] <= first[name] <= first[f"{name}_ci_high"]
        assert first[f"{name}_ci_low"] < first[f"{name}_ci_high"]


def test_a_value_every_resample_gives_alike_has_a_point_interval():
    curves = pd.concat([_run([7, 7, 7 + s], seed=s) for s in range(4)])  # every seed starts at 7
    row = summarise(curves, [0, 10, 20], {"m": 20}, Bootstrap(0.95, 999, "BCa", 0)).iloc[0]
    assert row["initial_return"] == row["initial_return_ci_low"] == row["initial_return_ci_high"] == 7


def test_one_seed_has_no_interval():
    row = summarise(_run([1, 2, 3]), [0, 10, 20], {"m": 10}, BOOTSTRAP).iloc[0]
    assert math.isnan(row["max_drop_ci_low"]) and math.isnan(row["max_drop_ci_high"])


# --- coverage ---------------------------------------------------------------------------------------------
TRUE_MEAN = np.array([100, 100, 100, 20, 50, 80, 110, 120, 125, 160.0])  # a clear dip, a clear peak


def test_intervals_cover_the_true_value_in_about_95_percent_of_simulated_studies():
    """1,000 studies of 100 seeds, R_st = μ_t + N(0, 15²): the 95% intervals of m_0, max drop, max
    performance, Avg and of a paired difference must cover the truth in 92-98% of them. (With
    few seeds the same intervals cover less: README "Statistics" gives the measured coverage.)"""
    rng = np.random.default_rng(2026)
    bootstrap = Bootstrap(0.95, 499, "percentile", 7)
    truth = np.array([TRUE_MEAN[0], TRUE_MEAN.min() - TRUE_MEAN[0], TRUE_MEAN.max(), TRUE_MEAN.mean()])
    hits, paired_hits, studies, n = np.zeros(4), 0, 1000, 100
    steps = np.arange(len(TRUE_MEAN)) * 10
    for study in range(studies):
        runs = GroupCurves(steps, TRUE_MEAN + 15 * rng.standard_normal((n, len(TRUE_MEAN))), 2)
        _, low, high = bootstrap.interval(n, lambda index, g=runs: g.values(index)[[0, 4, 5, 3]], f"study {study}")
        hits += (low <= truth) & (truth <= high)
        differences = 5.0 + 10 * rng.standard_normal(n)  # a paired effect of 5
        _, low, high = bootstrap.interval(n, lambda index, d=differences: np.stack([d[index].mean(axis=-1)]),
                                          f"paired {study}")
        paired_hits += low[0] <= 5.0 <= high[0]
    coverage = [*(hits / studies), paired_hits / studies]
    assert all(0.92 <= c <= 0.98 for c in coverage), coverage


# --- paired comparisons ----------------------------------------------------------------------------------------
def _run_rows(method, values, recovered=True):
    n = len(values)
    return pd.DataFrame({"env": "E", "expert_level": "1", "source": "bc", "method": method, "alpha": math.nan,
                         "seed": np.arange(n), "max_drop": values, "max_performance": np.asarray(values) + 100.0,
                         "recovery_steps": np.where(recovered, 1000.0, np.nan), "recovered": recovered,
                         "dip_area": -np.asarray(values, dtype=float),
                         "diverged_at": pd.array([None] * n, dtype="Int64")})


def test_paired_comparison_against_the_reference_by_seed():
    runs = pd.concat([_run_rows("ws_td3", [-50.0, -40.0, -60.0, -30.0]), _run_rows("ccl", [-10.0, -20.0, -5.0, -25.0])])
    table = compare(runs, "ws_td3", censored_recovery=5000, bootstrap=BOOTSTRAP).set_index("metric")
    drop = table.loc["max_drop"]
    assert drop["mean_difference"] == pytest.approx(np.mean([40, 20, 55, 5]))
    assert drop["ci_low"] <= drop["mean_difference"] <= drop["ci_high"] and drop["n_pairs"] == 4
    # every ccl run (at worst -25) drops less than every ws_td3 run (at best -30): P = 1
    assert drop["prob_greater"] == pytest.approx(1.0) and drop["prob_improvement"] == pytest.approx(1.0)
    dip = table.loc["dip_area"]  # lower is better: ccl's dip areas are all smaller
    assert dip["prob_greater"] == pytest.approx(0.0) and dip["prob_improvement"] == pytest.approx(1.0)
    assert probability_greater([1, 2], [2, 3]) == pytest.approx((0 + 0.5 + 0 + 0) / 4)


def test_a_run_that_never_recovers_is_censored_and_counted():
    runs = pd.concat([_run_rows("ws_td3", [-50.0, -40.0]), _run_rows("ccl", [-10.0, -20.0], recovered=[True, False])])
    row = compare(runs, "ws_td3", censored_recovery=5000, bootstrap=BOOTSTRAP).set_index("metric").loc["recovery_steps"]
    assert row["n_censored"] == 1 and row["mean_difference"] == pytest.approx((0 + 4000) / 2)


def test_a_study_without_the_reference_method_has_an_empty_typed_comparison_table():
    from wsrl.tables import COMPARISONS

    table = compare(_run_rows("ppo_ws", [-10.0, -20.0, -5.0]), "ws_td3", censored_recovery=5000, bootstrap=BOOTSTRAP)
    assert table.empty and list(table.columns) == list(COMPARISONS)
    assert table.dtypes.astype(str).to_dict() == COMPARISONS


# --- verdicts -----------------------------------------------------------------------------------------------------
def test_verdict_rule_on_constructed_intervals():
    assert verdict(-30.0, -5.0, "<", n=5, min_seeds=3) == SUPPORTED  # wholly below 0: the paper's side
    assert verdict(2.0, 9.0, "<", n=5, min_seeds=3) == CONTRADICTED  # wholly on the other side
    assert verdict(-4.0, 3.0, "<", n=5, min_seeds=3) == INCONCLUSIVE  # straddles 0
    assert verdict(-30.0, -5.0, "<", n=2, min_seeds=3) == INCONCLUSIVE  # too few seeds
    assert verdict(0.6, 0.9, ">", n=5, min_seeds=3, threshold=0.5) == SUPPORTED
    assert verdict(0.1, 0.4, ">", n=5, min_seeds=3, threshold=0.5) == CONTRADICTED
    assert verdict(float("nan"), 1.0, ">", n=5, min_seeds=3) == INCONCLUSIVE


def test_findings_give_each_verdict_on_constructed_studies():
    """WS-TD3 dips deep (a: supported); CCL-PQD dips deeper on every seed (c: contradicted); PPO
    dips like WS-TD3 give or take noise (f, max drop: inconclusive)."""
    from wsrl.metrics import compare, run_table
    from wsrl.stages.findings import findings

    config = {"phases": {"collection_steps": 10, "critic_only_steps": 10, "total_steps": 60},
              "td3": {"random_steps": 10}, "statistics": {"confidence": 0.95, "resamples": 999,
                                                          "method": "percentile", "seed": 0, "min_seeds": 3}}
    rng = np.random.default_rng(0)
    shapes = {("ws_td3", math.nan): [100, 100, 100, 20, 60, 110, 120],
              ("ccl_pqd", 0.01): [100, 100, 100, 0, 30, 90, 100],
              ("ppo_ws", math.nan): [100, 100, 100, 20, 60, 80, 90]}
    curves = []
    for (method, alpha), shape in shapes.items():
        for seed in range(6):
            noise = np.r_[0, 0, 0, rng.normal(0, 2 if method != "ppo_ws" else 40, 4)]
            curves.append(_run(np.asarray(shape, float) + noise, method=method, seed=seed, alpha=alpha))
    curves = pd.concat(curves, ignore_index=True)
    starts = {m: 20 for m, _ in shapes}
    summary = summarise(curves, list(range(0, 70, 10)), starts, BOOTSTRAP)
    comparisons = compare(run_table(curves, starts), "ws_td3", censored_recovery=50, bootstrap=BOOTSTRAP)
    table = findings(config, summary, comparisons, curves, None).set_index(["claim", "quantity"])["verdict"]
    assert table.loc[("a", "max drop of the mean curve")] == SUPPORTED
    assert table.loc[("c", "paired difference of max drop vs WS-TD3")] == CONTRADICTED
    assert table.loc[("f", "paired difference of max drop vs WS-TD3")] == INCONCLUSIVE
    assert set(table.index.get_level_values("claim")) == {"a", "c", "d", "f"}
