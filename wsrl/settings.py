"""The settings each job's outputs depend on.

Snakemake's params carry them (its params rerun trigger: changing a value reruns exactly the
jobs it affects), and a warm-start run refuses a pretraining checkpoint whose settings differ
from its own.
"""

from __future__ import annotations

from wsrl import grid


def fork(config: dict, env: str) -> dict:
    """The config a pretraining checkpoint depends on; a fork from a stale one is refused."""
    return {key: config[key] for key in ("td3", "phases", "evaluation", "device")} | {"env": config["envs"][env]}


def train_expert(config: dict, env: str) -> dict:
    return {"td3": config["td3"], "evaluation": config["evaluation"], "phases": config["phases"],
            "env": config["envs"][env], "methods": list(config["methods"]), "device": config["device"]}


def rollout(config: dict, env: str) -> dict:
    return {"demonstrations": config["demonstrations"], "seed": config["bc"]["seed"], "env": config["envs"][env]}


def bc(config: dict, env: str) -> dict:
    return {"bc": config["bc"], "hidden_sizes": config["td3"]["hidden_sizes"], "evaluation": config["evaluation"],
            "env": config["envs"][env]}


def _options(config: dict, method: str | None) -> dict | None:
    return grid.method_options(config, method) if method else None


def pretrain(config: dict, env: str, pretrain_id: str) -> dict:
    method = grid.resolve_pretrain(pretrain_id)[0]
    return {**fork(config, env), "method": _options(config, method)}


def warmstart(config: dict, env: str, method: str) -> dict:
    return {**fork(config, env), "method": _options(config, method),
            "checkpoint_steps": config["diagnostics"]["checkpoint_steps"]}


def diagnose(config: dict) -> dict:
    return {"diagnostics": config["diagnostics"], "td3": config["td3"]}


def aggregate(config: dict) -> dict:
    return {"total_steps": config["phases"]["total_steps"], "seeds": config["seeds"]}
