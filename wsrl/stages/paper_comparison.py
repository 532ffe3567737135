"""Stage `paper-comparison`: the paper's Table I beside the study's -> results/paper_comparison.{md,parquet}.

The paper's values are encoded once, with the table row each comes from, in the package's
paper_table1.csv. Every value of an env x expert level x method x α that both the paper and the
study have (for every behavioural source of the study) is listed with the study's value and its
interval over seeds, whether the paper's value lies in that interval, and both step budgets: the
paper's runs last 1M steps, the study's `phases.total_steps`, and a shorter run has seen less of
its recovery, so its Max and Avg are not the paper's quantity when the budgets differ (marked).
"""

from __future__ import annotations

import io
import math
from importlib import resources
from pathlib import Path

import pandas as pd

from wsrl import grid
from wsrl.io import load_parquet, save_markdown, save_parquet
from wsrl.stages.common import record_config
from wsrl.tables import PAPER_COMPARISON, typed_frame

PAPER_TABLE = "paper_table1.csv"
LABELS = {"min_return": "Min", "max_return": "Max", "avg_return": "Avg", "var_95": "VaR (95)", "var_99": "VaR (99)",
          "var_99.9": "VaR (99.9)", "cvar_95": "CVaR (95)", "cvar_99": "CVaR (99)", "cvar_99.9": "CVaR (99.9)"}


def paper_table() -> pd.DataFrame:
    text = resources.files("wsrl").joinpath(PAPER_TABLE).read_text()
    table = pd.read_csv(io.StringIO(text), comment="#", dtype={"expert_level": str, "paper_row": str})
    unknown = set(table["metric"]) - set(LABELS)
    if unknown:
        raise ValueError(f"{PAPER_TABLE}: unknown metrics {sorted(unknown)}")
    return table


def comparison(summary: pd.DataFrame, paper: pd.DataFrame, study_steps: int) -> pd.DataFrame:
    rows = []
    for p in paper.itertuples():
        match = summary[(summary["env"] == p.env) & (summary["expert_level"] == p.expert_level)
                        & (summary["method"] == p.method)]
        match = match[match["alpha"].isna()] if math.isnan(p.alpha) else match[match["alpha"] == p.alpha]
        for s in match.to_dict("records"):  # (summary columns such as var_99.9 are no attribute names)
            study, low, high = s[p.metric], s[f"{p.metric}_ci_low"], s[f"{p.metric}_ci_high"]
            rows.append({"env": p.env, "paper_env": p.paper_env, "expert_level": p.expert_level, "source": s["source"],
                         "method": p.method, "alpha": p.alpha, "metric": p.metric, "paper_value": p.value,
                         "paper_row": p.paper_row, "study_value": study, "ci_low": low, "ci_high": high,
                         "n_seeds": s["n_seeds"], "n_diverged": s["n_diverged"],
                         "paper_in_interval": bool(low <= p.value <= high),
                         "paper_steps": p.paper_steps, "study_steps": study_steps,
                         "budgets_differ": p.paper_steps != study_steps})
    return typed_frame(rows, PAPER_COMPARISON)


def _number(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:.1f}"


def markdown(table: pd.DataFrame, confidence: float, method: str) -> str:
    lines = ["# The paper's Table I beside the study's", "",
             f"Each paper value (Table I, its row) beside the study's value and its {confidence:.0%} interval over "
             f"seeds ({method}); \"in interval\" says whether the paper's value lies in it. † marks rows whose step "
             "budgets differ: the paper's runs last 1M steps, and a shorter run has seen less of its recovery, so "
             "its Max, Avg and risk values are not the paper's quantity. A row with diverged runs (seeds "
             "`k diverged`) summarises the steps every seed has (docs/outputs.md). The paper ran HalfCheetah-v3 "
             "(mujoco-py), the study HalfCheetah-v5.", "",
             "| env | expert | source | method | α | metric | paper (row) | study [interval] | seeds | in interval "
             "| budgets (paper / study) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        alpha = "" if math.isnan(r.alpha) else f"{r.alpha:g}"
        mark = " †" if r.budgets_differ else ""
        lines.append(f"| {r.env} | {r.expert_level} | {r.source} | {r.method} | {alpha} | {LABELS[r.metric]} | "
                     f"{_number(r.paper_value)} ({r.paper_row}) | {_number(r.study_value)} [{_number(r.ci_low)}, "
                     f"{_number(r.ci_high)}] | {r.n_seeds}{f' ({r.n_diverged} diverged)' if r.n_diverged else ''} | "
                     f"{'yes' if r.paper_in_interval else 'no'} | "
                     f"{r.paper_steps:,} / {r.study_steps:,}{mark} |")
    if table.empty:
        lines.append("| (the study has none of Table I's env × level × method × α) |" + " |" * 10)
    return "\n".join(lines) + "\n"


def write(config: dict, summary: pd.DataFrame, files: grid.ResultFiles = grid.STUDY_RESULTS) -> pd.DataFrame:
    table = comparison(summary, paper_table(), config["phases"]["total_steps"])
    save_parquet(table, files.paper_comparison)
    s = config["statistics"]
    save_markdown(markdown(table, s["confidence"], s["method"]), files.paper_comparison_md,
                  "The paper's Table I beside the study's")
    print(f"{len(table)} values of the paper's Table I beside the study's "
          f"({int(table['paper_in_interval'].sum())} within the study's interval)", flush=True)
    return table


def run(config: dict) -> None:
    table = write(config, load_parquet(grid.SUMMARY, what="summary table"))
    record_config(grid.RESULTS_DIR, "paper_comparison", {"rows": len(table)}, config,
                  name=Path(grid.PAPER_COMPARISON_CONFIG).name)
