"""Stage `aggregate`: every run's curve -> results/curves.parquet and results/summary.parquet.

The TD3-from-scratch baseline comes from the expert-training runs of the configured
seeds, cut at the warm-start runs' length so every method covers the same steps.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from wsrl import grid
from wsrl.config import env_methods
from wsrl.io import CheckpointError, load_parquet, save_parquet
from wsrl.metrics import summarise
from wsrl.stages.common import StageError, record_config
from wsrl.tables import CURVE, typed_frame


def curve_paths(config: dict, env: str | None = None) -> list[str]:
    """Curves of every run of the study (or of one env)."""
    envs = [env] if env else list(config["envs"])
    paths = [key.curve for key in grid.warmstart_runs(config) if key.env in envs]
    for name in envs:
        if "td3" in env_methods(config, name) and not grid.is_scripted(config, name):
            paths += [grid.TD3_CURVE.format(env=name, seed=seed) for seed in config["seeds"]]
    return paths


def output_dir(env: str | None) -> Path:
    return Path(grid.SUMMARY).parent if env is None else Path(f"results/envs/{env}")


def run(config: dict, env: str | None = None) -> None:
    if env is not None and env not in config["envs"]:
        raise StageError(f"--env {env} is not in config.envs ({', '.join(config['envs'])})")
    frames = []
    for path in curve_paths(config, env):
        frame = load_parquet(path, what="run curve")
        missing = set(CURVE) - set(frame.columns)
        if missing:
            raise CheckpointError(f"run curve {path} lacks columns {sorted(missing)}")
        frames.append(frame)
    curves = typed_frame(pd.concat(frames, ignore_index=True), CURVE)
    curves = curves[curves["step"] <= config["phases"]["total_steps"]].reset_index(drop=True)
    summary = summarise(curves)
    out = output_dir(env)
    save_parquet(curves, out / Path(grid.CURVES).name)
    save_parquet(summary, out / Path(grid.SUMMARY).name)
    record_config(out, "aggregate", {"runs": len(frames), "env": env}, config)
    print(f"aggregated {len(frames)} runs: {len(curves)} evaluations, {len(summary)} summary rows", flush=True)
