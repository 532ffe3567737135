"""Stage `aggregate`: every run's curve -> results/{curves,summary,run_metrics,comparisons}.parquet.

The TD3-from-scratch baseline comes from the expert-training runs of the configured
seeds, cut at the warm-start runs' length so every method covers the same steps. Each
curve is checked against its path before it is used (wsrl.metrics defines the values).
"""

from __future__ import annotations

import pandas as pd

from wsrl import grid
from wsrl.io import CheckpointError, load_parquet, save_parquet
from wsrl.metrics import compare, evaluation_steps, run_table, summarise
from wsrl.statistics import Bootstrap
from wsrl.stages.common import StageError, record_config
from wsrl.tables import CURVE, typed_frame


def check_curve(frame: pd.DataFrame, key: grid.RunKey, config: dict) -> pd.DataFrame:
    """A run's curve as read from its path: its identity columns must be the path's run, and it must
    cover the run (to total_steps, or to its divergence); otherwise say which file and why."""
    path = key.curve
    missing = set(CURVE) - set(frame.columns)
    if missing:
        raise CheckpointError(f"run curve {path} lacks columns {sorted(missing)}")
    frame = typed_frame(frame, CURVE)
    for column, expected in key.identity.items():
        found = frame[column].unique()
        same = (len(found) == 1 and (found[0] == expected or (pd.isna(found[0]) and pd.isna(expected))))
        if not same:
            raise CheckpointError(f"run curve {path} holds {column} = {list(found)}, but its path is the run with "
                                  f"{column} = {expected!r}: the file belongs to another run; rebuild it")
    steps = frame["step"]
    if not (steps.is_monotonic_increasing and steps.is_unique):
        raise CheckpointError(f"run curve {path} has repeated or unordered steps; rebuild it")
    diverged = frame["diverged_at"].dropna().unique()
    if len(diverged) > 1 or (len(diverged) == 0 and frame["diverged_at"].notna().any()):
        raise CheckpointError(f"run curve {path} has several diverged_at values {list(diverged)}; rebuild it")
    total = config["phases"]["total_steps"]
    if len(diverged) == 0 and steps.iloc[-1] < total:
        raise CheckpointError(f"run curve {path} ends at step {steps.iloc[-1]}, before config.phases.total_steps = "
                              f"{total}, and did not diverge: it was made with another config; rebuild it")
    return frame[frame["step"] <= total]


def run(config: dict, env: str | None = None) -> None:
    if env is not None and env not in config["envs"]:
        raise StageError(f"--env {env} is not in config.envs ({', '.join(config['envs'])})")
    keys = grid.study_runs(config, env)
    if len(set(keys)) != len(keys):
        raise StageError("the study lists a run twice; two configured values share a path")
    frames = [check_curve(load_parquet(key.curve, what="run curve"), key, config) for key in keys]
    curves = pd.concat(frames, ignore_index=True)
    bootstrap = Bootstrap.from_config(config)
    policy_starts = {m: grid.policy_start(config, m) for m in curves["method"].unique()}
    summary = summarise(curves, evaluation_steps(config), policy_starts, bootstrap)
    runs = run_table(curves, policy_starts)
    phases = config["phases"]
    censored = phases["total_steps"] - grid.policy_start(config, grid.REFERENCE_METHOD) + config["evaluation"][
        "every_steps"]
    comparisons = compare(runs, grid.REFERENCE_METHOD, censored, bootstrap)
    for table, path in zip((curves, summary, runs, comparisons), grid.aggregate_paths(env)):
        save_parquet(table, path)
    record_config(grid.RESULTS_DIR if env is None else grid.ENV_RESULTS_DIR.format(env=env), "aggregate",
                  {"runs": len(frames), "env": env}, config)
    diverged = int(summary["n_diverged"].sum())
    print(f"aggregated {len(frames)} runs ({diverged} diverged): {len(curves)} evaluations, "
          f"{len(summary)} summary rows, {len(comparisons)} comparisons", flush=True)
