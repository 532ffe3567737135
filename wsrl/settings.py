"""The settings each job's outputs depend on: exactly those, no more.

Snakemake's params carry them (its params rerun trigger: changing a value reruns exactly the
jobs whose outputs it changes, and through their outputs what depends on them), and a
warm-start run refuses a pretraining checkpoint whose settings differ from its own. What
a job reads from files (an expert snapshot, a BC actor) is its input, not a setting. The
`divergence` section is not a setting either: it decides what a job does when a run
diverges, not the numbers of one that does not.
"""

from __future__ import annotations

import functools
import json

from wsrl import grid


def _canonical(settings):
    """Keys sorted at every level: Snakemake compares params as text, and YAML files differ in key order."""

    @functools.wraps(settings)
    def wrapper(*args, **kwargs) -> dict:
        return json.loads(json.dumps(settings(*args, **kwargs), sort_keys=True))

    return wrapper


def _runtime(config: dict, env: str) -> dict:
    """What every training job's numbers depend on besides its own settings."""
    return {"device": config["device"], "torch_threads": config["torch_threads"],
            "max_episode_steps": grid.max_episode_steps(config, env)}


def _off_policy(config: dict) -> dict:
    """TD3's settings as every warm-start run uses them (random_steps is for runs from scratch only)."""
    return {k: v for k, v in config["td3"].items() if k != "random_steps"}


@_canonical
def train_expert(config: dict, env: str, seed: int) -> dict:
    plan = grid.td3_plan(config, env, seed)
    return {**_runtime(config, env), "td3": config["td3"], "evaluation": config["evaluation"],
            "levels": plan.levels, "baseline_steps": plan.baseline_steps,
            "budget": plan.budget}


@_canonical
def rollout(config: dict, env: str) -> dict:
    expert = None if grid.is_scripted(config, env) else {"hidden_sizes": config["td3"]["hidden_sizes"]}
    return {**_runtime(config, env), "expert": expert,
            "episodes": grid.env_setting(config, env, "demo_episodes", "demonstrations", "episodes"),
            "exploration_noise": config["demonstrations"]["exploration_noise"], "seed": config["bc"]["seed"]}


@_canonical
def bc(config: dict, env: str) -> dict:
    return {**_runtime(config, env), **{k: config["bc"][k] for k in ("lr", "batch_size", "seed")},
            "steps": grid.env_setting(config, env, "bc_steps", "bc", "steps"),
            "hidden_sizes": config["td3"]["hidden_sizes"], "evaluation_episodes": config["evaluation"]["episodes"]}


@_canonical
def pretrain(config: dict, env: str, pretrain_id: str) -> dict:
    """The collection and critic-only phases: stored in the checkpoint, compared at every fork."""
    method = grid.resolve_pretrain(pretrain_id)[0]
    phases = config["phases"]
    return {**_runtime(config, env), "td3": _off_policy(config), "evaluation": config["evaluation"],
            "phases": {k: phases[k] for k in ("collection_steps", "critic_only_steps")},
            "method": grid.method_options(config, method) if method else None}


@_canonical
def warmstart(config: dict, key: grid.RunKey) -> dict:
    run = {"total_steps": config["phases"]["total_steps"], "method": grid.method_options(config, key.method),
           "checkpoint_steps": config["diagnostics"]["checkpoint_steps"]}
    if key.pretrain is None:  # a method with its own runner (PPO) runs every phase itself
        return {**_runtime(config, key.env), **run, "hidden_sizes": config["td3"]["hidden_sizes"],
                "phases": config["phases"], "evaluation": config["evaluation"]}
    return {**run, "pretraining": pretrain(config, key.env, key.pretrain)}


@_canonical
def diagnose(config: dict, env: str) -> dict:
    d = config["diagnostics"]
    return {**_runtime(config, env), **{k: d[k] for k in ("noise_samples", "percentile_states", "histogram_states",
                                                          "histogram_bins")},
            **{k: config["td3"][k] for k in ("hidden_sizes", "actor_lr", "batch_size")}}


@_canonical
def aggregate(config: dict) -> dict:
    return {"phases": config["phases"], "evaluation_every": config["evaluation"]["every_steps"],
            "random_steps": config["td3"]["random_steps"], "statistics": config["statistics"]}


@_canonical
def findings(config: dict) -> dict:
    return {**aggregate(config), "diagnosed": [run.fields for run in grid.diagnosed_runs(config)]}


@_canonical
def plot(config: dict) -> dict:
    return {"statistics": config["statistics"]}  # the learning curves' bands
