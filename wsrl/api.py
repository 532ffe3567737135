"""wsrl as a library: a built study's tables, and the study's metrics, summaries and findings on curves of your own
(made by this pipeline or by another code base: CleanRL, Stable-Baselines3, ...).

    from wsrl import api
    study = api.load_study(".")                     # curves, run_metrics, summary, comparisons, findings
    curves = api.prepare_curves(my_frame, step="global_step", return_="episodic_return", method="ws_td3")
    api.run_metrics(curves, policy_start=50_000)   # one row per run (docs/metrics.md)
    api.summarise(curves, policy_start=50_000)     # one row per method x α: the mean curve's metrics, intervals
    api.findings(curves, policy_start=50_000)      # the paper's claims, as results/findings.parquet has them

A curve is one row per (run, evaluation): a step and the evaluation's mean return, a seed and a method per run.
`policy_start` is the env steps a run takes before its first policy update (an int for every method, or a dict
by method): an evaluation at that step or before is its behavioural start, and the drop is counted from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from wsrl import grid, metrics
from wsrl.io import load_parquet
from wsrl.statistics import Intervals
from wsrl.tables import CURVE

# The default config's statistics and thresholds (config/config.yaml): what the functions below use unless told.
DEFAULTS = {"confidence": 0.95, "method": "student_t", "resamples": 2000, "seed": 0, "min_seeds": 3,
            "final_evaluations": 3, "severe_drop": 0.25, "most_of_the_drop": 0.5, "not_reduced_margin": 0.25}
# What a prepared curve needs and what it fills in when a frame lacks it (a run of another code base has no
# expert level or source: the study's tags for "none").
IDENTITY_DEFAULTS = {"env": "custom", "expert_level": grid.NO_LEVEL, "source": grid.NO_SOURCE, "alpha": np.nan}


class CurveError(ValueError):
    """A frame that is not a curve table: the message names what is missing or wrong."""


@dataclass
class Study:
    """A built study's tables (docs/outputs.md); a table the study has not built yet is None."""

    directory: Path
    config: dict  # the resolved config aggregate ran with
    curves: pd.DataFrame
    run_metrics: pd.DataFrame | None
    summary: pd.DataFrame | None
    comparisons: pd.DataFrame | None
    findings: pd.DataFrame | None


def load_study(directory: str | Path = ".") -> Study:
    """The tables of a built study: under `directory`/results/ (the study's work dir), or directly under
    `directory` when it is one panel's results (results/panels/<env>/<level>/<source>/) or a reference
    (reference/<name>/). Its curves are required; the other tables are None where they are not built."""
    directory = Path(directory)
    root = directory / grid.RESULTS_DIR if (directory / grid.CURVES).is_file() else directory
    files = grid.ResultFiles(str(root))
    curves_path = Path(files.curves)
    if not curves_path.is_file():
        raise FileNotFoundError(f"{directory / grid.CURVES} not found: build the study's tables first (snakemake -j2 "
                                f"{grid.CURVES} with its config, run in {directory}), or give one panel's directory "
                                f"(results/panels/<env>/<level>/<source>/, built as soon as its runs exist)")

    def table(name: str) -> pd.DataFrame | None:
        path = Path(files.file(f"{name}.parquet"))
        return load_parquet(path, what="study table") if path.is_file() else None

    recorded = Path(grid.recorded_config(str(root)))
    config = (yaml.safe_load(recorded.read_text()) or {}).get("config", {}) if recorded.is_file() else {}
    return Study(directory, config, load_parquet(curves_path, what="curves table"), table("run_metrics"),
                 table("summary"), table("comparisons"), table("findings"))


def prepare_curves(frame: pd.DataFrame, *, step: str = "step", return_: str = "return_mean", seed: str = "seed",
                   method: str | None = None, alpha: float | None = None, env: str | None = None) -> pd.DataFrame:
    """A curve table the study's functions read, from any frame with a step, a return and a seed per row.

    `step`, `return_`, `seed`: the frame's column names for them. `method`, `alpha`, `env`: one value for every
    row where the frame has no such column. A frame's own `expert_level`, `source`, `diverged_at` (the step a
    run diverged, else missing) are kept; what is absent gets IDENTITY_DEFAULTS."""
    columns = {"step": step, "return_mean": return_, "seed": seed}
    missing = [f"{name!r} (the {what})" for what, name in columns.items() if name not in frame.columns]
    if "method" not in frame.columns and method is None:
        missing.append("'method' (or give method=...: e.g. 'ws_td3' for a warm start, 'td3' for TD3 from scratch)")
    if missing:
        raise CurveError(f"the frame lacks {', '.join(missing)}; it has {', '.join(map(str, frame.columns))}")
    out = pd.DataFrame({name: frame[column].to_numpy() for name, column in columns.items()})
    for name, value in (("method", method), ("alpha", alpha), ("env", env)):
        out[name] = frame[name].to_numpy() if name in frame.columns else (
            value if value is not None else IDENTITY_DEFAULTS.get(name))
    for name in ("expert_level", "source"):
        out[name] = frame[name].astype(str).to_numpy() if name in frame.columns else IDENTITY_DEFAULTS[name]
    out["diverged_at"] = frame["diverged_at"].to_numpy() if "diverged_at" in frame.columns else pd.NA
    steps = pd.to_numeric(out["step"], errors="coerce")
    if steps.isna().any() or (steps != np.floor(steps)).any() or (steps < 0).any():
        raise CurveError(f"column {step!r}: steps must be whole numbers ≥ 0 (row {int(np.argmax(steps.isna()))} "
                         f"is {out['step'].iloc[int(np.argmax(steps.isna()))]!r})" if steps.isna().any() else
                         f"column {step!r}: steps must be whole numbers ≥ 0")
    returns = pd.to_numeric(out["return_mean"], errors="coerce")
    if not np.isfinite(returns.to_numpy(np.float64)).all():
        bad = int(np.argmax(~np.isfinite(returns.to_numpy(np.float64))))
        raise CurveError(f"column {return_!r}: every return must be a finite number (row {bad} is "
                         f"{out['return_mean'].iloc[bad]!r})")
    seeds = pd.to_numeric(out["seed"], errors="coerce")
    if seeds.isna().any() or (seeds != np.floor(seeds)).any() or (seeds < 0).any():
        bad = int(np.argmax(seeds.isna() | (seeds != np.floor(seeds)) | (seeds < 0)))
        raise CurveError(f"column {seed!r}: seeds must be whole numbers ≥ 0 (row {bad} is {out['seed'].iloc[bad]!r})")
    if out["method"].isna().any():
        raise CurveError(f"method missing in row {int(np.argmax(out['method'].isna()))}: every run needs one")
    out["step"], out["return_mean"], out["seed"] = steps.astype(np.int64), returns.astype(np.float64), \
        seeds.astype(np.int64)
    keys = [*metrics.GROUP, "seed", "step"]
    duplicated = out.duplicated(keys)
    if duplicated.any():
        row = out[duplicated].iloc[0]
        raise CurveError(f"run {row['method']} seed {row['seed']} has two rows at step {row['step']}: one "
                         f"evaluation per step (average episodes first)")
    dtypes = {k: v for k, v in CURVE.items() if k in out.columns}
    return out[list(dtypes)].astype(dtypes).sort_values(keys, kind="stable").reset_index(drop=True)


def _policy_starts(curves: pd.DataFrame, policy_start: int | dict[str, int]) -> dict[str, int]:
    names = sorted(curves["method"].unique())
    if isinstance(policy_start, dict):
        missing = [m for m in names if m not in policy_start]
        if missing:
            raise CurveError(f"policy_start has no step for method(s) {', '.join(missing)}")
        return {m: int(policy_start[m]) for m in names}
    return dict.fromkeys(names, int(policy_start))


def _checked(curves: pd.DataFrame) -> pd.DataFrame:
    missing = [c for c in (*metrics.GROUP, "seed", "step", "return_mean", "diverged_at") if c not in curves.columns]
    if missing:
        raise CurveError(f"not a curve table (it lacks {', '.join(missing)}): pass your frame through "
                         f"api.prepare_curves first")
    for keys, group in curves.groupby(metrics.GROUP, dropna=False, observed=True):
        shared = len(metrics.returns_matrix(group))
        fewest = int(group.groupby("seed")["step"].nunique().min())
        if shared < min(2, fewest):  # the group's mean curve is over the steps every seed has
            raise CurveError(f"the runs of {dict(zip(metrics.GROUP, keys))} share {shared} evaluation step(s): a "
                             f"mean curve needs its seeds evaluated at the same steps (an episode-end log such as "
                             f"CleanRL's episodic_return is not; evaluate on a schedule, or bin the steps first)")
    return curves


def run_metrics(curves: pd.DataFrame, policy_start: int | dict[str, int],
                final_evaluations: int = DEFAULTS["final_evaluations"]) -> pd.DataFrame:
    """One row per run: its max drop, max and final performance, recovery, risk, ... (results/run_metrics.parquet)."""
    curves = _checked(curves)
    return metrics.run_table(curves, _policy_starts(curves, policy_start), final_evaluations)


def _intervals(settings: dict) -> Intervals:
    return Intervals(settings["confidence"], settings["method"], settings["resamples"], settings["seed"])


def summarise(curves: pd.DataFrame, policy_start: int | dict[str, int], **settings) -> pd.DataFrame:
    """One row per group (env x level x source x method x α): its mean curve's metrics with their intervals over
    seeds (results/summary.parquet). `settings`: any of DEFAULTS."""
    curves, s = _checked(curves), {**DEFAULTS, **settings}
    steps = sorted(curves["step"].unique())
    return metrics.summarise(curves, steps, _policy_starts(curves, policy_start), _intervals(s),
                             s["final_evaluations"])


def findings(curves: pd.DataFrame, policy_start: int | dict[str, int], **settings) -> pd.DataFrame:
    """The paper's claims on these curves, as results/findings.parquet has them: each panel (env x level x source)
    with a ws_td3 group, and across envs. Method names are the study's (ws_td3, ws_td3_q, ccl_pqd, ppo_ws, ...:
    docs/methods.md), since each claim names the methods it compares. `settings`: any of DEFAULTS."""
    from wsrl import methods
    from wsrl.stages.findings import findings as study_findings

    curves, s = _checked(curves), {**DEFAULTS, **settings}
    unknown = sorted(set(curves["method"]) - set(methods.registry()))
    if unknown:
        raise CurveError(f"method(s) {', '.join(unknown)} are not the study's: the claims compare named methods "
                         f"({', '.join(methods.registry())}); rename your runs or leave them out")
    if grid.REFERENCE_METHOD not in set(curves["method"]):
        raise CurveError(f"no {grid.REFERENCE_METHOD} runs: every claim is read against the warm start "
                         f"{grid.REFERENCE_METHOD}")
    config = {"statistics": {k: s[k] for k in ("confidence", "method", "resamples", "seed", "min_seeds")},
              "findings": {k: s[k] for k in ("severe_drop", "most_of_the_drop", "not_reduced_margin")},
              "metrics": {"final_evaluations": s["final_evaluations"]}}
    return study_findings(config, curves, None, _policy_starts(curves, policy_start))
