"""Stages `pretrain` and `warmstart`: one warm-start run, forked after its critic-only phase.

A warm-start run (docs/protocol.md) has three phases: collection with the behavioural
actor plus exploration noise, critic-only updates, then policy updates as the method defines.
`pretrain` runs the first two and saves everything the rest depends on (agent, optimiser
and RNG states, buffer, evaluations). For every method that leaves those phases as
TD3's, the pretraining is shared: their runs fork from one checkpoint, which saves the
compute and pairs the methods (they differ only from the first policy update on).
`warmstart` restores the checkpoint into the method's agent, starts a fresh training
episode (seeded from the run seed) and runs the policy phase.
"""

from __future__ import annotations

from pathlib import Path

import torch

from wsrl import grid, methods, settings
from wsrl.divergence import Diverged
from wsrl.evaluation import Evaluator
from wsrl.io import CheckpointError, load_torch, save_parquet, save_torch
from wsrl.loop import FORK_STREAM, START_STREAM, Phases
from wsrl.resume import Resume
from wsrl.stages.common import (StageError, attach_resume, behavioural_actor_path, build_agent, check_input,
                                finish_run, handle_divergence, load_behavioural_actor, make_training_env,
                                new_off_policy_run, record_config, setup_torch, start_from_behaviour)
from wsrl.tables import curve_frame


def pretrain(config: dict, env_id: str, level: str, source: str, pretrain_id: str, seed: int) -> None:
    device = setup_torch(config)
    method, alpha_tag, loads, base = grid.resolve_pretrain(pretrain_id)
    identity = {"env": env_id, "level": level, "source": source, "pretrain": pretrain_id, "seed": seed}
    out = grid.PRETRAIN_CHECKPOINT.format(**identity)
    job_settings = settings.pretrain(config, env_id, pretrain_id)
    label = f"pretrain {env_id} {level} {source} {pretrain_id} s{seed}"
    resume = Resume(Path(out).parent, job_settings, config["resume"]["every_steps"], label,
                    {"stage": "pretrain", **identity})
    env, spec = make_training_env(config, env_id)
    agent = build_agent(method, grid.parse_alpha(alpha_tag), spec, config, device, seed, base)
    start_from_behaviour(agent, config, env_id, level, source, spec, resume, method)
    run = new_off_policy_run(config, env_id, seed, agent, env, Phases.warm_start(config["phases"]), label=label)
    if methods.CRITIC in loads or methods.BUFFER in loads:
        check_input(config, "expert", env_id, level)
    if methods.CRITIC in loads:
        path = grid.snapshot_path(env_id, level)
        required = tuple(f"agent.{name}" for name in ("critic", "critic_target", "critic_opt"))
        expert = load_torch(path, required=required, what="expert snapshot")
        resume.depends_on(path, expert.checksum)
        try:
            agent.load_critic(expert["agent"])
        except (RuntimeError, ValueError) as exc:
            raise CheckpointError(f"expert snapshot {path}: its critic does not fit this run's ({exc})") from exc
    if methods.BUFFER in loads:
        path = grid.snapshot_buffer_path(env_id, level)
        expert_buffer = load_torch(path, required=("rows", "obs_dim", "act_dim"), what="expert buffer")
        resume.depends_on(path, expert_buffer.checksum)
        run.buffer.load_state_dict(expert_buffer, path)
        print(f"loaded {run.buffer.size} expert transitions from {path}", flush=True)
    run.reset_env(START_STREAM)
    attach_resume(config, run, resume)
    diverged_at = None
    try:
        run.advance(run.phases.critic_only_end)
    except Diverged as diverged:  # every run forked from here is recorded as diverged at that step
        diverged_at = handle_divergence(config, diverged)
    save_torch({"identity": identity, "settings": job_settings, "inputs": resume.inputs, "run": run.state_dict(),
                "diverged_at": diverged_at}, out)
    record_config(Path(out).parent, "pretrain", identity, config, settings=job_settings, inputs=resume.inputs)
    resume.clear()
    finish_run(run)


def warmstart(config: dict, env_id: str, level: str, source: str, method: str, alpha_tag: str, seed: int) -> None:
    device = setup_torch(config)
    key = grid.RunKey(env_id, level, source, method, alpha_tag, seed)
    steps = sorted(config["diagnostics"]["checkpoint_steps"])
    job_settings = settings.warmstart(config, key)
    runner = methods.get(method).runner
    # A TD3-loop run's updates do not depend on its length (PPO anneals its learning rate over it).
    resume = Resume(key.directory, job_settings, config["resume"]["every_steps"],
                    f"{method} α={alpha_tag} {env_id} {level} {source} s{seed}", {"stage": "warmstart", **key.fields},
                    extendable=("total_steps",) if runner is None else ())

    def save_checkpoint(step: int, actor: dict, critic: dict) -> None:
        """Actor and critic at a configured step of the policy phase, for later analysis (staged until the end)."""
        save_torch({"identity": key.fields, "step": step, "actor": actor, "critic": critic},
                   resume.staged(Path(key.checkpoint(step)).name))

    diverged_at, final = None, {}
    try:
        if runner is not None:  # not a TD3 variant: the method runs every phase itself
            env, spec = make_training_env(config, env_id)
            actor_state = load_behavioural_actor(config, env_id, level, source, spec, resume)
            if isinstance(actor_state, torch.nn.Module):
                raise StageError(f"{method} builds π_β into its own network and needs a wsrl actor's state dict; "
                                 f"config.behaviour.{source}.file is a TorchScript module")
            rows = runner(grid.method_options(config, method), hidden_sizes=list(config["td3"]["hidden_sizes"]),
                          phases=Phases.warm_start(config["phases"]), eval_every=config["evaluation"]["every_steps"],
                          env=env, spec=spec, evaluator=Evaluator.for_run(config, env_id, seed),
                          actor_state=actor_state, seed=seed, device=device, label=resume.label,
                          checkpoint_steps=steps, save_checkpoint=save_checkpoint, resume=resume)
        else:
            rows = _forked_run(config, key, device, steps, save_checkpoint, resume, final)
    except Diverged as diverged:
        diverged_at, rows = handle_divergence(config, diverged), diverged.rows
        for step in steps:  # a diverged run has no state to analyse past diverged_at: say so in the file
            if not resume.staged(Path(key.checkpoint(step)).name).exists():
                save_torch({"identity": key.fields, "step": step, "diverged_at": diverged_at},
                           resume.staged(Path(key.checkpoint(step)).name))
    resume.place({Path(key.checkpoint(step)).name: Path(key.checkpoint(step)) for step in steps})
    save_parquet(curve_frame(rows, key.identity, diverged_at), key.curve)
    if runner is not None and config["tensorboard"]:  # a method with its own loop: its curve once it ends
        from wsrl.tensorboard import CurveLog

        log = CurveLog(Path(key.directory) / "tensorboard")
        log.write(rows)
        log.close()
    record_config(key.directory, "warmstart", key.fields, config, settings=job_settings, inputs=resume.inputs)
    keep = config["resume"]["keep_finished"] and diverged_at is None  # (a diverged run does not go on)
    resume.finish(final.get("state"), final.get("buffer"), keep=keep)


def _forked_run(config: dict, key: grid.RunKey, device, checkpoint_steps, save_checkpoint, resume: Resume,
                final: dict) -> list[dict]:
    """The policy phase of one warm-start run, forked from its pretraining; `final` gets its last state."""
    path = key.pretrain_checkpoint
    checkpoint = load_torch(path, required=("identity", "settings", "run", "diverged_at"),
                            what="pretraining checkpoint")
    resume.depends_on(path, checkpoint.checksum)
    if checkpoint["settings"] != settings.pretrain(config, key.env, key.pretrain):
        raise CheckpointError(f"pretraining checkpoint {path} was made with another config "
                              f"(td3/phases/evaluation/env settings differ); rebuild it")
    if checkpoint["diverged_at"] is not None:
        raise Diverged(f"{resume.label} (its pretraining {path})", checkpoint["diverged_at"], "the pretraining",
                       checkpoint["run"]["rows"])
    env, spec = make_training_env(config, key.env)
    agent = build_agent(key.method, grid.parse_alpha(key.alpha), spec, config, device, key.seed)
    agent.precision = config["precision"]  # the policy phase's (the pretraining ran fp32)
    # Methods may keep a frozen copy of the behavioural actor.
    start_from_behaviour(agent, config, key.env, key.level, key.source, spec, resume, key.method)
    actor_path = behavioural_actor_path(config, key.env, key.level, key.source)[0]
    if checkpoint.get("inputs", {}).get(actor_path) != resume.inputs[actor_path]:
        raise CheckpointError(f"pretraining checkpoint {path} was made from another behavioural actor than "
                              f"{actor_path} holds now (or by an older wsrl); rebuild it")
    run = new_off_policy_run(config, key.env, key.seed, agent, env, Phases.warm_start(config["phases"]),
                             label=resume.label)
    run.load_state_dict(checkpoint["run"], source=path)
    run.reset_env(FORK_STREAM)
    attach_resume(config, run, resume)
    for step in checkpoint_steps:
        staged = resume.staged(Path(key.checkpoint(step)).name).exists()
        if run.step < step or (run.step == step and not staged):  # a resumed run may have staged it already
            run.advance(step)
            save_checkpoint(step, agent.actor.state_dict(), agent.critic.state_dict())
    run.advance(run.phases.total)
    finish_run(run)
    final.update(state=run.resume_state(), buffer=run.buffer)
    return run.rows
