"""Stage `findings`: the paper's claims, computed -> results/findings.md and results/findings.parquet.

One row per claim and per env x expert level x source of the config (per method or α where
the claim has several): the study's number, its bootstrap interval over seeds, and a verdict
by one stated rule (wsrl.statistics.verdict). The claims (paper section or figure):
  a  WS-TD3 degrades: its max drop is below 0 (section 3, Fig 1)
  b  the expert's critic (ws_td3_q), or critic and buffer (ws_td3_qbuf), removes most (> 50%)
     of WS-TD3's drop (Fig 1)
  c  CCL-PQD drops less than WS-TD3, paired by seed (Table I, Fig 11)
  d  some α of CCL-PQD lies on the Pareto front, in most resamples of the seeds (Fig 12)
  e  the BC penalty on the Q-net does not remove most (> 50%) of the drop (section 4.2)
  f  warm-start PPO drops less than WS-TD3 and reaches a lower max performance (section 6)
  g  the fresh critic Q_NL ranks the behavioural action lower among perturbed actions than
     the expert's critic Q_β (Figs 5-6, mean percentile per seed)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from wsrl import grid
from wsrl.io import load_parquet, save_parquet, save_text
from wsrl.metrics import GroupCurves, pareto_front
from wsrl.stages.common import record_config
from wsrl.statistics import Bootstrap, share_verdict, verdict
from wsrl.tables import FINDINGS, typed_frame

REFERENCE = grid.REFERENCE_METHOD
MOST = 0.5  # "most of the drop": more than half of WS-TD3's max drop removed

STATEMENTS = {
    "a": "WS-TD3 degrades: max drop < 0",
    "b": "the expert's critic (and buffer) removes most of WS-TD3's drop",
    "c": "CCL-PQD drops less than WS-TD3 (paired by seed)",
    "d": "CCL-PQD lies on the Pareto front",
    "e": "the BC penalty on the Q-net does not remove most of the drop",
    "f": "warm-start PPO drops less than WS-TD3 and reaches a lower max performance",
    "g": "Q_NL ranks the behavioural action lower than Q_β does",
}

RULE = f"""A verdict compares the study's {{confidence:.0%}} bootstrap interval over seeds (scipy.stats.bootstrap,
{{method}}, {{resamples}} resamples, seeded) with the claim's threshold, in the paper's direction:
**supported** when the interval lies wholly on the paper's side, **contradicted** when it lies wholly on the
other side, **inconclusive** otherwise or with fewer than {{min_seeds}} seeds. Claim d is a share of
resamples (seeds resampled within each method x α): supported at >= {{confidence:.0%}}, contradicted at
<= {{rest:.0%}}. "Most of the drop" is more than {MOST:.0%} of WS-TD3's max drop, the drop of a method
being that of its across-seed mean curve; "paired by seed" means the mean over seeds of the per-run
difference (results/comparisons.parquet)."""


def _where(frame: pd.DataFrame, **match) -> pd.DataFrame:
    mask = np.ones(len(frame), dtype=bool)
    for key, value in match.items():
        mask &= (frame[key] == value).to_numpy()
    return frame[mask]


def _row(claim, panel, quantity, value, low, high, threshold, expected, n, decided, method=REFERENCE,
         alpha=math.nan) -> dict:
    env, level, source = panel
    return {"claim": claim, "statement": STATEMENTS[claim], "env": env, "expert_level": level, "source": source,
            "method": method, "alpha": alpha, "quantity": quantity, "value": value, "ci_low": low, "ci_high": high,
            "threshold": threshold, "expected": expected, "n_seeds": n, "verdict": decided}


def _paired_curves(curves: pd.DataFrame, a: dict, b: dict, policy_start: int):
    """Two groups' runs on their common seeds and common steps (for a ratio of their mean-curve drops)."""
    ga, gb = _where(curves, **a), _where(curves, **b)
    seeds = sorted(set(ga["seed"]) & set(gb["seed"]))
    ga, gb = ga[ga["seed"].isin(seeds)], gb[gb["seed"].isin(seeds)]
    steps = sorted(set(ga["step"]) & set(gb["step"]))
    ga, gb = ga[ga["step"].isin(steps)], gb[gb["step"].isin(steps)]
    return GroupCurves.of(ga, policy_start), GroupCurves.of(gb, policy_start), len(seeds)


def _drop_removed(curves, panel, method, alpha, bootstrap, policy_start, key):
    """(fraction of WS-TD3's mean-curve drop the method removes, low, high, n), seeds resampled jointly."""
    env, level, source = panel
    match = {"env": env, "expert_level": level, "source": source}
    alpha_match = {} if math.isnan(alpha) else {"alpha": alpha}
    mine, reference, n = _paired_curves(curves, {**match, "method": method, **alpha_match},
                                        {**match, "method": REFERENCE}, policy_start)
    if n == 0:
        return None

    def removed(index):
        drop_mine, drop_reference = mine.values(index)[4], reference.values(index)[4]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.stack([1.0 - drop_mine / drop_reference])

    point, low, high = bootstrap.interval(n, removed, key)
    return point[0], low[0], high[0], n


def _front_share(summary: pd.DataFrame, curves: pd.DataFrame, panel, bootstrap: Bootstrap, policy_start: int,
                 key: str) -> tuple[float, int, bool]:
    """Share of resamples in which some α of ccl_pqd is on the panel's Pareto front (complete groups only)."""
    env, level, source = panel
    points = _where(summary, env=env, expert_level=level, source=source)
    points = points[(points["n_diverged"] == 0)].reset_index(drop=True)
    groups = [GroupCurves.of(_where(curves, env=env, expert_level=level, source=source, method=r.method,
                                    **({} if math.isnan(r.alpha) else {"alpha": r.alpha})), policy_start)
              for r in points.itertuples()]
    is_ccl = (points["method"] == "ccl_pqd").to_numpy()
    observed = bool(pareto_front(points["max_drop"], points["max_performance"])[is_ccl].any())
    rng = bootstrap.rng(key)
    hits = 0
    for _ in range(bootstrap.resamples):
        xy = np.array([g.values(rng.integers(0, g.returns.shape[0], g.returns.shape[0]))[[4, 5]] for g in groups])
        hits += bool(pareto_front(xy[:, 0], xy[:, 1])[is_ccl].any())
    n = int(points.loc[is_ccl, "n_seeds"].min())
    return hits / bootstrap.resamples, n, observed


def findings(config: dict, summary: pd.DataFrame, comparisons: pd.DataFrame, curves: pd.DataFrame,
             percentiles: pd.DataFrame | None) -> pd.DataFrame:
    bootstrap, min_seeds = Bootstrap.from_config(config), config["statistics"]["min_seeds"]
    policy_start = grid.policy_start(config, REFERENCE)
    rows = []
    panels = summary.loc[summary["method"] == REFERENCE, ["env", "expert_level", "source"]].drop_duplicates()
    for panel in panels.itertuples(index=False, name=None):
        env, level, source = panel
        here = _where(summary, env=env, expert_level=level, source=source)
        paired = _where(comparisons, env=env, expert_level=level, source=source)
        ws = _where(here, method=REFERENCE).iloc[0]
        rows.append(_row("a", panel, "max drop of the mean curve", ws.max_drop, ws.max_drop_ci_low,
                         ws.max_drop_ci_high, 0.0, "<", ws.n_seeds,
                         verdict(ws.max_drop_ci_low, ws.max_drop_ci_high, "<", ws.n_seeds, min_seeds)))
        for claim, method_names, expected in (("b", ("ws_td3_q", "ws_td3_qbuf"), ">"), ("e", ("bc_q_penalty",), "<")):
            for r in here[here["method"].isin(method_names)].itertuples():
                result = _drop_removed(curves, panel, r.method, r.alpha, bootstrap, policy_start,
                                       f"{claim}|{env}|{level}|{source}|{r.method}|{r.alpha}")
                if result is None:
                    continue
                value, low, high, n = result
                rows.append(_row(claim, panel, "fraction of WS-TD3's drop removed", value, low, high, MOST,
                                 expected, n, verdict(low, high, expected, n, min_seeds, MOST), r.method, r.alpha))
        for claim, method, metric, expected in (("c", "ccl_pqd", "max_drop", ">"), ("f", "ppo_ws", "max_drop", ">"),
                                                ("f", "ppo_ws", "max_performance", "<")):
            for r in _where(paired, method=method, metric=metric).itertuples():
                rows.append(_row(claim, panel, f"paired difference of {metric.replace('_', ' ')} vs WS-TD3",
                                 r.mean_difference, r.ci_low, r.ci_high, 0.0, expected, r.n_pairs,
                                 verdict(r.ci_low, r.ci_high, expected, r.n_pairs, min_seeds), method, r.alpha))
        if (here["method"] == "ccl_pqd").any():
            share, n, observed = _front_share(here, curves, panel, bootstrap, policy_start,
                                              f"d|{env}|{level}|{source}")
            rows.append(_row("d", panel, f"share of resamples with CCL-PQD on the front (observed: "
                             f"{'on' if observed else 'off'})", share, math.nan, math.nan,
                             config["statistics"]["confidence"], "share", n,
                             share_verdict(share, config["statistics"]["confidence"], n, min_seeds), "ccl_pqd"))
        if percentiles is not None:
            per_seed = _where(percentiles, env=env, expert_level=level, source=source)
            if not per_seed.empty:
                table = per_seed.pivot_table(index="seed", columns="critic", values="percentile", aggfunc="mean")
                differences = (table["Q_NL"] - table["Q_beta"]).to_numpy(dtype=np.float64)
                point, low, high = bootstrap.interval(len(differences),
                                                      lambda index, d=differences: np.stack([d[index].mean(axis=-1)]),
                                                      f"g|{env}|{level}|{source}")
                rows.append(_row("g", panel, "mean percentile of a_β, Q_NL minus Q_β (points)", point[0], low[0],
                                 high[0], 0.0, "<", len(differences),
                                 verdict(low[0], high[0], "<", len(differences), min_seeds), "diagnostics"))
    if not rows:
        return typed_frame(pd.DataFrame(columns=list(FINDINGS)), FINDINGS)
    table = typed_frame(rows, FINDINGS)
    return table.sort_values(["env", "expert_level", "source", "claim"], kind="stable").reset_index(drop=True)


def _number(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:.3g}" if abs(value) < 10 else f"{value:.0f}"


def markdown(table: pd.DataFrame, config: dict) -> str:
    s = config["statistics"]
    lines = ["# The paper's claims, computed", "",
             RULE.format(confidence=s["confidence"], method=s["method"], resamples=s["resamples"],
                         min_seeds=s["min_seeds"], rest=1 - s["confidence"]), "",
             "Measured coverage of these intervals is below nominal with few seeds (README \"Statistics\").", "",
             "| claim | env | expert | source | method | α | quantity | value | interval | rule | seeds | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        interval = "" if r.expected == "share" else f"[{_number(r.ci_low)}, {_number(r.ci_high)}]"
        rule = f"≥ {r.threshold:.0%} of resamples" if r.expected == "share" else f"{r.expected} {r.threshold:g}"
        alpha = "" if math.isnan(r.alpha) else f"{r.alpha:g}"
        lines.append(f"| {r.claim}: {r.statement} | {r.env} | {r.expert_level} | {r.source} | {r.method} | {alpha} | "
                     f"{r.quantity} | {_number(r.value)} | {interval} | {rule} | {r.n_seeds} | **{r.verdict}** |")
    if table.empty:
        lines.append("| (no claim applies: the config runs no ws_td3) |" + " |" * 11)
    return "\n".join(lines) + "\n"


def run(config: dict) -> None:
    summary = load_parquet(grid.SUMMARY, what="summary table")
    comparisons = load_parquet(grid.COMPARISONS, what="comparisons table")
    curves = load_parquet(grid.CURVES, what="curves table")
    percentiles = (load_parquet(grid.DIAGNOSTICS_TABLE.format(table="q_percentiles"), what="diagnostics table")
                   if grid.diagnosed_runs(config) else None)
    table = findings(config, summary, comparisons, curves, percentiles)
    save_parquet(table, grid.FINDINGS)
    save_text(markdown(table, config), grid.FINDINGS_MD)
    record_config(grid.RESULTS_DIR, "findings", {}, config, name=Path(grid.FINDINGS_CONFIG).name)
    counts = table["verdict"].value_counts().to_dict()
    print(f"{len(table)} findings: {counts}", flush=True)
