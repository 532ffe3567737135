"""Stage `train-expert`: TD3 from scratch on one env and seed.

The first time the evaluation return reaches each configured level, the run snapshots
actor, critic (with targets and optimiser state) and the replay buffer. One run serves
every level of an env, and its learning curve is the "TD3 from scratch" baseline: the
run goes on until every level is reached and, when the baseline is configured, until
the warm-start runs' length. A level not reached within `expert.max_steps` fails the
stage, naming the best return reached.
"""

from __future__ import annotations

import math

from wsrl import grid, settings
from wsrl.divergence import Diverged
from wsrl.grid import format_number
from wsrl.io import atomic_path, save_parquet, save_torch
from wsrl.loop import START_STREAM, Phases
from wsrl.resume import Resume
from wsrl.stages.common import (StageError, build_agent, handle_divergence, make_training_env, new_off_policy_run,
                                record_config, setup_torch)
from wsrl.tables import curve_frame


def plan(config: dict, env_id: str, seed: int) -> grid.TD3Plan:
    """What the TD3 run of `seed` must do, or a StageError when it has nothing to do."""
    if grid.is_scripted(config, env_id):
        raise StageError(f"{env_id} has a scripted expert (config.envs.{env_id}.expert.kind); nothing to train")
    td3_plan = grid.td3_plan(config, env_id, seed)
    if not td3_plan.levels and not td3_plan.baseline_steps:
        raise StageError(
            f"seed {seed} of {env_id} is neither the expert seed ({grid.expert_seed(config, env_id)}) nor a "
            f"baseline run ({grid.baseline_method()!r} is not among the env's methods)"
        )
    return td3_plan


def run(config: dict, env_id: str, seed: int) -> None:
    device = setup_torch(config)
    levels, baseline_steps, budget = plan(config, env_id, seed)
    key = grid.RunKey.baseline(env_id, seed)
    env, spec = make_training_env(config, env_id)
    agent = build_agent(None, None, spec, config, device, seed)
    phases = Phases.from_scratch(config["td3"]["random_steps"], budget)
    label = f"td3 {env_id} seed {seed}"
    train = new_off_policy_run(config, env_id, seed, agent, env, phases, label=label)
    buffer, every = train.buffer, train.eval_every
    train.reset_env(START_STREAM)
    print(f"TD3 from scratch on {env_id}, seed {seed}: levels {levels or 'none'}, "
          f"baseline {baseline_steps} steps, budget {budget} steps", flush=True)

    pending = sorted(levels)
    best = -math.inf
    resume = Resume(key.directory, settings.train_expert(config, env_id, seed), config["resume"]["every_steps"],
                    label)
    saved = resume.start(buffer)
    if saved is not None:
        stage = train.restore(saved, str(resume.state_path))
        pending[:], best = stage["pending"], stage["best"]
    train.resume, train.stage_state = resume, lambda: {"pending": list(pending), "best": best}

    def snapshot_reached_levels(row: dict) -> None:
        """Snapshots wait in the resume directory until the run ends (a failed job's outputs are deleted)."""
        nonlocal best
        best = max(best, row["return_mean"])
        for level in [lv for lv in pending if row["return_mean"] >= lv]:
            tag = format_number(level)
            common = {"env": env_id, "level": level, "step": row["step"], "return_mean": row["return_mean"]}
            save_torch({**common, "actor": agent.actor.state_dict(), "agent": agent.state_dict(),
                        "obs_dim": spec.obs_dim, "act_dim": spec.act_dim,
                        "hidden_sizes": list(config["td3"]["hidden_sizes"])}, resume.staged(f"{tag}.pt"))
            save_torch({**common, **buffer.state_dict()}, resume.staged(f"{tag}.buffer.pt"))
            pending.remove(level)
            print(f"  reached level {tag} at step {row['step']} (return {row['return_mean']:.1f}); snapshot saved",
                  flush=True)

    diverged_at = None
    try:
        while train.step < budget and (pending or train.step < baseline_steps):
            # To the next evaluation: the run stops at the same steps whether or not it was resumed.
            train.advance(min(budget, (train.step // every + 1) * every), snapshot_reached_levels)
    except Diverged as diverged:
        if pending:  # no expert without its levels, whatever config.divergence says
            raise StageError(f"{diverged}, before reaching level(s) {[format_number(lv) for lv in pending]} "
                             f"(best evaluation return {best:.1f}); lower td3 learning rates or change "
                             f"config.envs.{env_id}.expert.seed") from diverged
        diverged_at = handle_divergence(config, diverged)
    if pending:
        raise StageError(
            f"{env_id} seed {seed}: level(s) {[format_number(lv) for lv in pending]} not reached within "
            f"config.envs.{env_id}.expert.max_steps = {budget} steps; best evaluation return {best:.1f}"
        )
    with atomic_path(grid.TD3_SNAPSHOTS.format(env=env_id, seed=seed), directory=True) as snapshots:
        resume.place({name: snapshots / name for level in levels
                      for name in (f"{format_number(level)}.pt", f"{format_number(level)}.buffer.pt")})
    save_parquet(curve_frame(train.rows, key.identity, diverged_at), key.curve)
    record_config(key.directory, "train-expert", {"env": env_id, "seed": seed}, config)
    resume.clear()
    train.evaluator.close()
