"""The expert runs of a build, as README "Runtimes" reports them: per env and level, each candidate seed's
outcome (reached at step N / stopped by a plateau or the budget / still training), its best evaluation
return and step, and its training time.

    python benchmarks/expert_runs.py --workdir . --config config/paper.yaml

Reads what the `train_expert` rule leaves: a finished level's provenance (`data/experts/<env>/<level>/
config.yaml`, every candidate tried) and curve; an unfinished level's candidates' resume states (`seed<s>/
.resume/state.pt`, the evaluations so far). Wall time is the run's own training time over every resumed
segment (the curve's `wall_seconds`), not the job's queueing or start-up.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
import torch
import yaml

from wsrl import grid
from wsrl.config import load_files, validate
from wsrl.resume import RESUME_DIR


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    minutes = round(seconds / 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def _level_rows(workdir: Path, env: str, level: str, seeds: list[int]) -> list[dict]:
    directory = workdir / grid.EXPERT_DIR.format(env=env, level=level)
    provenance = directory / "config.yaml"
    if provenance.exists():
        tried = yaml.safe_load(provenance.read_text())["arguments"]["candidates"]
        curve = pd.read_parquet(directory / "curve.parquet")
        rows = []
        for c in tried:
            wall = c.get("wall_seconds")
            if c["stopped"] == "reached" and wall is None:  # provenance written before it recorded the time
                wall = float(curve.loc[curve["step"] == c["last_step"], "wall_seconds"].iloc[0])
            rows.append({"seed": c["seed"], "outcome": c["stopped"], "step": c["last_step"],
                         "best": c["best_return"], "best_step": c["best_step"], "wall": wall})
        return rows
    rows = []
    for seed in seeds:
        state_path = directory / f"seed{seed}" / RESUME_DIR / "state.pt"
        if not state_path.exists():
            continue
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        evaluations = pd.DataFrame(state["rows"])
        best = evaluations.loc[evaluations["return_mean"].idxmax()]
        rows.append({"seed": seed, "outcome": "training (saved state)", "step": int(state["step"]),
                     "best": float(best["return_mean"]), "best_step": int(best["step"]),
                     "wall": float(state["wall_seconds"])})
    return rows


def table(workdir: Path, config: dict) -> str:
    lines = ["| env | level | seed | outcome | at step | best return (step) | training time |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for env, env_cfg in config["envs"].items():
        if env_cfg["expert"]["kind"] != "td3":
            continue
        for level in grid.levels(config, env):
            rows = _level_rows(workdir, env, level, grid.expert_seeds(config, env))
            for row in rows or [{"seed": "–", "outcome": "not started", "step": None, "best": None,
                                 "best_step": None, "wall": None}]:
                step = "–" if row["step"] is None else f"{row['step']:,}"
                best = "–" if row["best"] is None else f"{row['best']:,.0f} ({row['best_step']:,})"
                lines.append(f"| {env} | {level} | {row['seed']} | {row['outcome']} | {step} | {best} | "
                             f"{_duration(row['wall'])} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, default=Path("."))
    parser.add_argument("--config", nargs="+", default=["config/paper.yaml"])
    args = parser.parse_args()
    print(table(args.workdir, validate(load_files(args.config))))


if __name__ == "__main__":
    main()
