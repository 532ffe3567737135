"""The expert runs of a build, as docs/runtimes.md reports them: per env and level, each candidate seed's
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
from wsrl.stages.train_expert import _progress


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes = round(seconds / 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def _level_rows(workdir: Path, config: dict, env: str, level: str) -> list[dict]:
    directory = workdir / grid.EXPERT_DIR.format(env=env, level=level)
    provenance = directory / "config.yaml"
    if provenance.exists():
        arguments = yaml.safe_load(provenance.read_text())["arguments"]
        curve = pd.read_parquet(directory / "curve.parquet")
        if "candidates" not in arguments:  # written before candidate seeds existed: the one seed reached it
            last = curve.iloc[-1]
            return [{"seed": arguments["seed"], "outcome": "reached", "step": int(last["step"]),
                     "best": float(curve["return_mean"].max()),
                     "best_step": int(curve.loc[curve["return_mean"].idxmax(), "step"]),
                     "wall": float(last["wall_seconds"])}]
        rows = []
        for c in arguments["candidates"]:
            wall = c.get("wall_seconds")
            if c["stopped"] == "reached" and wall is None:  # provenance written before it recorded the time
                wall = float(curve.loc[curve["step"] == c["last_step"], "wall_seconds"].iloc[0])
            rows.append({"seed": c["seed"], "outcome": c["stopped"], "step": c["last_step"],
                         "best": c["best_return"], "best_step": c["best_step"], "wall": wall})
        return rows
    # No expert yet: each candidate's kept state, read with the config's stop rules (a stopped one keeps it too).
    expert = config["envs"][env]["expert"]
    target = grid.level_value(config, env, level)
    rows = []
    for seed in grid.expert_seeds(config, env):
        state_path = directory / f"seed{seed}" / RESUME_DIR / "state.pt"
        if not state_path.exists():
            continue
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        now = _progress(state["rows"], target, expert.get("plateau_evaluations"), config["evaluation"]["every_steps"],
                        config["td3"]["random_steps"], expert.get("plateau_min_gain", 0.0) * abs(target))
        if now["stop"] is not None:
            outcome, step, wall = "plateau", now["plateau_at"], now["stop"]["wall_seconds"]
        elif state["step"] >= expert["max_steps"]:
            outcome, step, wall = "budget", int(state["step"]), float(state["wall_seconds"])
        else:
            outcome, step, wall = "training (saved state)", int(state["step"]), float(state["wall_seconds"])
        rows.append({"seed": seed, "outcome": outcome, "step": step, "best": now["best"],
                     "best_step": now["best_step"], "wall": wall})
    return rows


def table(workdir: Path, config: dict) -> str:
    lines = ["| env | level | seed | outcome | at step | best return (step) | training time |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for env, env_cfg in config["envs"].items():
        if env_cfg["expert"]["kind"] != "td3":
            continue
        for level in grid.levels(config, env):
            rows = _level_rows(workdir, config, env, level)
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
