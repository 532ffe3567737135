"""Stage `aggregate`: every run's curve -> results/curves.parquet and results/summary.parquet.

The TD3-from-scratch baseline comes from the expert-training runs of the configured
seeds, cut at the warm-start runs' length so every method covers the same steps.
"""

from __future__ import annotations

import pandas as pd

from wsrl import grid
from wsrl.io import CheckpointError, load_parquet, save_parquet
from wsrl.metrics import summarise
from wsrl.stages.common import StageError, record_config
from wsrl.tables import CURVE, typed_frame


def run(config: dict, env: str | None = None) -> None:
    if env is not None and env not in config["envs"]:
        raise StageError(f"--env {env} is not in config.envs ({', '.join(config['envs'])})")
    frames = []
    for key in grid.study_runs(config, env):
        frame = load_parquet(key.curve, what="run curve")
        missing = set(CURVE) - set(frame.columns)
        if missing:
            raise CheckpointError(f"run curve {key.curve} lacks columns {sorted(missing)}")
        frames.append(frame)
    curves = typed_frame(pd.concat(frames, ignore_index=True), CURVE)
    curves = curves[curves["step"] <= config["phases"]["total_steps"]].reset_index(drop=True)
    summary = summarise(curves)
    if env is None:
        out, curves_path, summary_path = grid.RESULTS_DIR, grid.CURVES, grid.SUMMARY
    else:
        out, curves_path, summary_path = (p.format(env=env) for p in (grid.ENV_RESULTS_DIR, grid.ENV_CURVES,
                                                                       grid.ENV_SUMMARY))
    save_parquet(curves, curves_path)
    save_parquet(summary, summary_path)
    record_config(out, "aggregate", {"runs": len(frames), "env": env}, config)
    print(f"aggregated {len(frames)} runs: {len(curves)} evaluations, {len(summary)} summary rows", flush=True)
