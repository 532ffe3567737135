"""Stage `bc`: behaviour cloning on the demonstrations (docs/protocol.md), or on a dataset source.

A deterministic actor of the TD3 architecture regresses the demonstrated actions (MSE),
Adam with lr `bc.lr`, batch `bc.batch_size`, `bc.steps` steps (an env may override:
the protocol uses 5,000 for HalfCheetah and 50,000 elsewhere). It is evaluated like every
run, and the result goes to bc.json next to the actor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from wsrl import grid, minari_io, settings
from wsrl.evaluation import Evaluator
from wsrl.io import CheckpointError, save_json, save_torch
from wsrl.nets import Actor
from wsrl.stages.common import check_input, make_training_env, record_config, setup_torch


def load_demonstrations(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"demonstrations not found: {path}")
    try:
        with np.load(path) as data:
            demos = {key: data[key] for key in data.files}
    except Exception as exc:
        raise CheckpointError(f"demonstrations {path} are unreadable ({type(exc).__name__}: {exc})") from exc
    missing = {"obs", "action", "reward", "next_obs", "terminated", "truncated", "episode"} - set(demos)
    if missing:
        raise CheckpointError(f"demonstrations {path} lack {sorted(missing)}")
    return demos


def train(config: dict, env_id: str, obs: np.ndarray, actions: np.ndarray, label: str, device):
    """BC of a deterministic actor on (obs, action) pairs: (actor, its training MSE, its evaluation)."""
    seed = config["bc"]["seed"]
    torch.manual_seed(seed)
    generator = torch.Generator(device=device).manual_seed(seed)
    _, spec = make_training_env(config, env_id)
    obs = torch.as_tensor(obs, device=device)
    actions = torch.as_tensor(actions, device=device)
    if obs.shape[1] != spec.obs_dim or actions.shape[1] != spec.act_dim:
        raise CheckpointError(f"demonstrations for {label} have shapes {tuple(obs.shape)}, "
                              f"{tuple(actions.shape)}; the env needs obs {spec.obs_dim}, action {spec.act_dim}")
    hidden = list(config["td3"]["hidden_sizes"])
    actor = Actor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high).to(device)
    optimizer = torch.optim.Adam(actor.parameters(), lr=config["bc"]["lr"], foreach=True)
    steps = grid.env_setting(config, env_id, "bc_steps", "bc", "steps")
    batch = config["bc"]["batch_size"]
    running = torch.zeros((), device=device)
    for step in range(1, steps + 1):
        index = torch.randint(0, obs.shape[0], (batch,), generator=generator, device=device)
        loss = (actor(obs[index]) - actions[index]).square().mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        running += loss.detach()
        if step % max(1, steps // 10) == 0:
            print(f"bc {label}: step {step}/{steps}, mse {float(running) / max(1, steps // 10):.5f}", flush=True)
            running.zero_()
    with torch.no_grad():
        full_mse = float((actor(obs) - actions).square().mean())
    evaluator = Evaluator.for_run(config, env_id, seed)
    with torch.no_grad():
        result = evaluator(lambda o: actor(torch.as_tensor(o, dtype=torch.float32, device=device)).cpu().numpy())
    evaluator.close()
    return actor, spec, steps, full_mse, result


def _save(actor, spec, config, identity: dict, report: dict, actor_path: str, report_path: str) -> None:
    save_torch({"actor": actor.state_dict(), "obs_dim": spec.obs_dim, "act_dim": spec.act_dim,
                "hidden_sizes": list(config["td3"]["hidden_sizes"]), **identity}, actor_path)
    save_json({**identity, **report}, report_path)


def run(config: dict, env_id: str, level: str) -> None:
    device = setup_torch(config)
    check_input(config, "demonstrations", env_id, level)
    demos = load_demonstrations(grid.DEMOS.format(env=env_id, level=level))
    actor, spec, steps, full_mse, result = train(config, env_id, demos["obs"], demos["action"],
                                                 f"{env_id} level {level}", device)
    print(f"bc {env_id} level {level}: eval return {result.return_mean:.1f} ± {result.return_std:.1f} "
          f"(demonstrations: {demos['episode_return'].mean():.1f})", flush=True)
    _save(actor, spec, config, {"env": env_id, "level": level},
          {"steps": steps, "train_mse": full_mse, "return_mean": result.return_mean, "return_std": result.return_std,
           "success_rate": result.success_rate,  # NaN (no success signal) is written as null
           "demonstration_return_mean": float(demos["episode_return"].mean()), "transitions": int(len(demos["obs"]))},
          grid.BC_ACTOR.format(env=env_id, level=level), grid.BC_REPORT.format(env=env_id, level=level))
    record_config(grid.BC_DIR.format(env=env_id, level=level), "bc", {"env": env_id, "level": level}, config,
                  settings=settings.bc(config, env_id))


def run_source(config: dict, env_id: str, source: str) -> None:
    """BC on a dataset source of config.behaviour (a Minari dataset, checked on load)."""
    device = setup_torch(config)
    _, spec = make_training_env(config, env_id)
    data = minari_io.read_dataset(config, source, spec)
    actor, spec, steps, full_mse, result = train(config, env_id, data.obs, data.actions, f"{env_id} source {source}",
                                                 device)
    print(f"bc {env_id} source {source}: eval return {result.return_mean:.1f} ± {result.return_std:.1f} "
          f"(dataset {data.name}: {data.episode_return_mean:.1f})", flush=True)
    paths = (grid.BC_SOURCE_ACTOR.format(env=env_id, source=source),
             grid.BC_SOURCE_REPORT.format(env=env_id, source=source))
    _save(actor, spec, config, {"env": env_id, "source": source, "dataset": data.name, "dataset_sha256": data.sha256},
          {"steps": steps, "train_mse": full_mse, "return_mean": result.return_mean, "return_std": result.return_std,
           "success_rate": result.success_rate, "demonstration_return_mean": data.episode_return_mean,
           "transitions": int(len(data.obs)), "episodes": data.episodes}, *paths)
    record_config(grid.BC_SOURCE_DIR.format(env=env_id, source=source), "bc", {"env": env_id, "source": source},
                  config, settings=settings.bc_source(config, env_id, source), inputs={data.path: data.sha256})
