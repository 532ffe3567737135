"""Pieces every training stage uses: torch setup, envs, agents and runs, the recorded config."""

from __future__ import annotations

import platform
from pathlib import Path

import torch

from wsrl import grid, methods
from wsrl.buffer import ReplayBuffer
from wsrl.divergence import Diverged
from wsrl.envs import EnvSpec, env_spec, make_env
from wsrl.evaluation import Evaluator
from wsrl.io import CheckpointError, load_torch, save_yaml
from wsrl.loop import OffPolicyRun, Phases
from wsrl.nets import Actor
from wsrl.td3 import TD3, TD3Config


class StageError(RuntimeError):
    """A stage could not do its job; the message says why."""


def setup_torch(config: dict) -> torch.device:
    torch.set_num_threads(config["torch_threads"])
    device = torch.device(config["device"])
    if device.type == "cuda" and not torch.cuda.is_available():
        raise StageError(f"config.device is {config['device']!r} but CUDA is not available on this machine")
    return device


def make_training_env(config: dict, env_id: str):
    env = make_env(env_id, grid.max_episode_steps(config, env_id))
    return env, env_spec(env)


def build_agent(method: str | None, alpha: float | None, spec: EnvSpec, config: dict,
                device: torch.device, seed: int) -> TD3:
    """The agent of `method` (None: plain TD3) with its α and options from config."""
    hp = TD3Config.from_config(config["td3"])
    if method is None:
        return TD3(spec, hp, device, seed)
    return methods.get(method).agent(spec, hp, device, seed, alpha=alpha, options=grid.method_options(config, method))


def new_off_policy_run(config: dict, env_id: str, seed: int, agent: TD3, env, phases: Phases,
                       label: str) -> OffPolicyRun:
    """A run of `agent` from step 0: an empty buffer of td3.buffer_size, the run's evaluator."""
    buffer = ReplayBuffer(agent.spec.obs_dim, agent.spec.act_dim, config["td3"]["buffer_size"], agent.device)
    return OffPolicyRun(agent, env, buffer, phases, Evaluator.for_run(config, env_id, seed), seed,
                        config["evaluation"]["every_steps"], label=label,
                        check_every=config["divergence"]["check_every"])


def handle_divergence(config: dict, diverged: Diverged) -> int:
    """Fail the job (on_divergence: fail), or return the step at which the run diverged (record)."""
    if config["divergence"]["on_divergence"] == "fail":
        raise StageError(f"{diverged} (config.divergence.on_divergence: fail)") from diverged
    print(f"{diverged}; recorded as diverged (config.divergence.on_divergence: record)", flush=True)
    return diverged.step


def record_config(directory: str | Path, stage: str, arguments: dict, config: dict, name: str = "config.yaml") -> None:
    """Write the exact resolved config a stage ran with next to its outputs (as `name`)."""
    save_yaml(
        {
            "stage": stage,
            "arguments": arguments,
            "versions": {"python": platform.python_version(), "torch": str(torch.__version__)},
            "config": config,
        },
        Path(directory) / name,
    )


def behavioural_actor_path(config: dict, env_id: str, level: str, source: str) -> tuple[str, str]:
    """(path, description) of the behavioural actor of a source: the BC actor or the expert snapshot."""
    if source == "bc":
        return grid.BC_ACTOR.format(env=env_id, level=level), "BC actor"
    if grid.is_scripted(config, env_id):
        raise CheckpointError(f"{env_id} has a scripted expert: source 'expert' has no actor to load")
    return grid.snapshot_path(env_id, grid.expert_seed(config, env_id), level), "expert snapshot"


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
    try:  # the weights fit the network they are for
        Actor(spec.obs_dim, spec.act_dim, list(config["td3"]["hidden_sizes"]), spec.action_low,
              spec.action_high).load_state_dict(ckpt["actor"])
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{what} {path}: its actor weights do not fit the actor network ({exc})") from exc
    return ckpt["actor"]


def load_behavioural_actor(config: dict, env_id: str, level: str, source: str, spec: EnvSpec) -> dict:
    """The actor state a warm-start run starts from."""
    path, what = behavioural_actor_path(config, env_id, level, source)
    return load_actor_state(path, spec, config, what)
