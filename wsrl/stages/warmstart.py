"""Stages `pretrain` and `warmstart`: one warm-start run, forked after its critic-only phase.

A warm-start run (protocol.md) has three phases: collection with the behavioural actor
plus exploration noise, critic-only updates, then policy updates as the method defines.
`pretrain` runs the first two and saves everything the rest depends on (agent, optimiser
and RNG states, buffer, evaluations). For every method that leaves those phases as
TD3's, the pretraining is shared: their runs fork from one checkpoint, which saves the
compute and pairs the methods (they differ only from the first policy update on).
`warmstart` restores the checkpoint into the method's agent, starts a fresh training
episode (seeded from the run seed) and runs the policy phase.
"""

from __future__ import annotations

from pathlib import Path

from wsrl import grid, methods
from wsrl.buffer import ReplayBuffer
from wsrl.evaluation import Evaluator
from wsrl.io import CheckpointError, load_torch, save_parquet, save_torch
from wsrl.loop import FORK_STREAM, START_STREAM, OffPolicyRun, Phases
from wsrl.stages.common import (build_agent, load_actor_state, make_training_env, max_episode_steps,
                                record_config, setup_torch)
from wsrl.tables import curve_frame


def behavioural_actor_path(config: dict, env_id: str, level: str, source: str) -> tuple[str, str]:
    if source == "bc":
        return grid.BC_ACTOR.format(env=env_id, level=level), "BC actor"
    if grid.is_scripted(config, env_id):
        raise CheckpointError(f"{env_id} has a scripted expert: source 'expert' has no actor to load")
    return grid.snapshot_path(env_id, grid.expert_seed(config, env_id), level), "expert snapshot"


def fork_settings(config: dict, env_id: str) -> dict:
    """The config a pretraining checkpoint depends on; a fork from a stale one is refused."""
    return {key: config[key] for key in ("td3", "phases", "evaluation", "device")} | {"env": config["envs"][env_id]}


def _new_run(config, env_id, seed, agent, spec, env, label) -> OffPolicyRun:
    buffer = ReplayBuffer(spec.obs_dim, spec.act_dim, config["td3"]["buffer_size"], agent.device)
    evaluator = Evaluator(env_id, seed, config["evaluation"]["episodes"], max_episode_steps(config, env_id))
    return OffPolicyRun(agent, env, buffer, Phases.warm_start(config["phases"]), evaluator, seed,
                        config["evaluation"]["every_steps"], label=label)


def pretrain(config: dict, env_id: str, level: str, source: str, pretrain_id: str, seed: int) -> None:
    device = setup_torch(config)
    method, alpha_tag, loads = grid.resolve_pretrain(pretrain_id)
    env, spec = make_training_env(config, env_id)
    agent = build_agent(method, grid.parse_alpha(alpha_tag), spec, config, device, seed)
    actor_path, what = behavioural_actor_path(config, env_id, level, source)
    agent.load_actor(load_actor_state(actor_path, spec, config, what))
    run = _new_run(config, env_id, seed, agent, spec, env, label=f"pretrain {env_id} {level} {source} {pretrain_id} s{seed}")
    expert_seed = grid.expert_seed(config, env_id)
    if methods.CRITIC in loads:
        path = grid.snapshot_path(env_id, expert_seed, level)
        agent.load_critic(load_torch(path, required=("agent",), what="expert snapshot")["agent"])
    if methods.BUFFER in loads:
        path = grid.snapshot_buffer_path(env_id, expert_seed, level)
        run.buffer.load_state_dict(load_torch(path, required=("rows", "obs_dim", "act_dim"), what="expert buffer"), path)
        print(f"loaded {run.buffer.size} expert transitions from {path}", flush=True)
    run.reset_env(START_STREAM)
    run.advance(run.phases.critic_only_end)
    identity = {"env": env_id, "level": level, "source": source, "pretrain": pretrain_id, "seed": seed}
    out = grid.PRETRAIN_CHECKPOINT.format(**identity)
    save_torch({"identity": identity, "settings": fork_settings(config, env_id), "run": run.state_dict()}, out)
    record_config(Path(out).parent, "pretrain", identity, config)
    run.evaluator.close()


def warmstart(config: dict, env_id: str, level: str, source: str, method: str, alpha_tag: str, seed: int) -> None:
    device = setup_torch(config)
    key = grid.RunKey(env_id, level, source, method, alpha_tag, seed)
    identity = {"env": env_id, "expert_level": level, "source": source, "method": method,
                "alpha": grid.alpha_value(alpha_tag), "seed": seed}
    steps = config["diagnostics"]["checkpoint_steps"]

    def save_checkpoint(step: int, actor: dict, critic: dict) -> None:
        """Actor and critic at a configured step of the policy phase, for later analysis."""
        save_torch({"identity": key.fields, "step": step, "actor": actor, "critic": critic},
                   grid.RUN_CHECKPOINT.format(**key.fields, step=step))

    runner = methods.get(method).runner
    if runner is not None:  # not a TD3 variant: the method runs every phase itself
        env, spec = make_training_env(config, env_id)
        actor_path, what = behavioural_actor_path(config, env_id, level, source)
        rows = runner(config, env, spec, load_actor_state(actor_path, spec, config, what), seed, device,
                      label=f"{method} {env_id} {level} {source} s{seed}", checkpoint_steps=steps,
                      save_checkpoint=save_checkpoint)
    else:
        rows = _forked_run(config, key, device, steps, save_checkpoint)
    save_parquet(curve_frame(rows, identity), key.curve)
    record_config(Path(key.curve).parent, "warmstart", key.fields, config)


def _forked_run(config: dict, key: grid.RunKey, device, checkpoint_steps, save_checkpoint) -> list[dict]:
    env_id, level, source, method, alpha_tag, seed = (key.env, key.level, key.source, key.method, key.alpha, key.seed)
    path = key.pretrain_checkpoint
    checkpoint = load_torch(path, required=("identity", "settings", "run"), what="pretraining checkpoint")
    if checkpoint["settings"] != fork_settings(config, env_id):
        raise CheckpointError(f"pretraining checkpoint {path} was made with another config "
                              f"(td3/phases/evaluation/env settings differ); rebuild it")
    env, spec = make_training_env(config, env_id)
    agent = build_agent(method, grid.parse_alpha(alpha_tag), spec, config, device, seed)
    actor_path, what = behavioural_actor_path(config, env_id, level, source)
    agent.load_actor(load_actor_state(actor_path, spec, config, what))  # methods may keep a frozen copy
    run = _new_run(config, env_id, seed, agent, spec, env, label=f"{method} α={alpha_tag} {env_id} {level} {source} s{seed}")
    run.load_state_dict(checkpoint["run"], source=path)
    run.reset_env(FORK_STREAM)
    for step in sorted(checkpoint_steps):
        run.advance(step)
        save_checkpoint(step, agent.actor.state_dict(), agent.critic.state_dict())
    run.advance(run.phases.total)
    run.evaluator.close()
    return run.rows
