"""Pieces every training stage uses: torch setup, envs, agents, the recorded config."""

from __future__ import annotations

import platform
from pathlib import Path

import torch

from wsrl import methods
from wsrl.envs import EnvSpec, env_spec, make_env
from wsrl.io import CheckpointError, load_torch, save_yaml
from wsrl.td3 import TD3, TD3Config


class StageError(RuntimeError):
    """A stage could not do its job; the message says why."""


def setup_torch(config: dict) -> torch.device:
    torch.set_num_threads(config["torch_threads"])
    device = torch.device(config["device"])
    if device.type == "cuda" and not torch.cuda.is_available():
        raise StageError(f"config.device is {config['device']!r} but CUDA is not available on this machine")
    return device


def max_episode_steps(config: dict, env_id: str) -> int | None:
    return config["envs"][env_id].get("max_episode_steps")


def make_training_env(config: dict, env_id: str):
    env = make_env(env_id, max_episode_steps(config, env_id))
    return env, env_spec(env)


def build_agent(method: str | None, alpha: float | None, spec: EnvSpec, config: dict,
                device: torch.device, seed: int) -> TD3:
    """The agent of `method` (None: plain TD3) with its α and options from config."""
    hp = TD3Config.from_config(config["td3"])
    if method is None:
        return TD3(spec, hp, device, seed)
    method_def = methods.get(method)
    options = {k: v for k, v in config["methods"].get(method, {}).items() if k != "alphas"}
    return method_def.agent(spec, hp, device, seed, alpha=alpha, options=options)


def record_config(directory: str | Path, stage: str, arguments: dict, config: dict) -> None:
    """Write the exact resolved config a stage ran with next to its outputs."""
    save_yaml(
        {
            "stage": stage,
            "arguments": arguments,
            "versions": {"python": platform.python_version(), "torch": str(torch.__version__)},
            "config": config,
        },
        Path(directory) / "config.yaml",
    )


def load_actor_state(path: str | Path, spec: EnvSpec, config: dict, what: str) -> dict:
    """Actor weights from a BC or expert checkpoint, checked against this env and network size."""
    ckpt = load_torch(path, required=("actor", "obs_dim", "act_dim", "hidden_sizes"), what=what)
    expected = (spec.obs_dim, spec.act_dim, list(config["td3"]["hidden_sizes"]))
    found = (ckpt["obs_dim"], ckpt["act_dim"], list(ckpt["hidden_sizes"]))
    if found != expected:
        raise CheckpointError(
            f"{what} {path} has (obs, action, hidden) = {found}, but this run needs {expected}; "
            f"rebuild it with the current config"
        )
    return ckpt["actor"]
