"""Stages `train-expert` and `td3-baseline`: TD3 from scratch.

`train-expert --env E --level L` runs TD3 from scratch with the env's expert seed until the
first evaluation at or above L, and saves there the expert: actor, critic (with targets and
optimiser state) and the replay buffer. Each level is its own job (the same run, stopped at
its level), so adding a level trains only that level's expert and nothing built on the others
changes. A level not reached within `expert.max_steps` fails the stage, naming the best return
reached; `max_steps` is a budget, not a setting, so raising it continues from the saved state.

`td3-baseline --env E --seed S` runs TD3 from scratch to the warm-start runs' length: the
"TD3 from scratch" baseline of Figs 3 and 11 and Table I.
"""

from __future__ import annotations

import math
from pathlib import Path

from wsrl import grid, settings
from wsrl.divergence import Diverged
from wsrl.io import save_parquet, save_torch
from wsrl.loop import START_STREAM, OffPolicyRun, Phases
from wsrl.resume import Resume
from wsrl.stages.common import (StageError, build_agent, handle_divergence, make_training_env, new_off_policy_run,
                                record_config, setup_torch)
from wsrl.tables import curve_frame


def _from_scratch(config: dict, env_id: str, seed: int, budget: int, label: str) -> tuple[OffPolicyRun, object]:
    if grid.is_scripted(config, env_id):
        raise StageError(f"{env_id} has a scripted expert (config.envs.{env_id}.expert.kind); nothing to train")
    device = setup_torch(config)
    env, spec = make_training_env(config, env_id)
    agent = build_agent(None, None, spec, config, device, seed)
    run = new_off_policy_run(config, env_id, seed, agent, env, Phases.from_scratch(config["td3"]["random_steps"],
                                                                                   budget), label=label)
    run.reset_env(START_STREAM)
    return run, spec


def _advance_to_next_evaluation(run: OffPolicyRun, budget: int, on_eval=None) -> None:
    """To the next evaluation: the run stops at the same steps whether or not it was resumed."""
    run.advance(min(budget, (run.step // run.eval_every + 1) * run.eval_every), on_eval)


def expert(config: dict, env_id: str, level: str) -> None:
    seed, target = grid.expert_seed(config, env_id), grid.level_value(config, env_id, level)
    budget = config["envs"][env_id]["expert"]["max_steps"]
    label = f"td3 {env_id} seed {seed} (expert {level})"
    run, spec = _from_scratch(config, env_id, seed, budget, label)
    print(f"TD3 from scratch on {env_id}, seed {seed}, until an evaluation return of {level} (budget {budget} "
          f"steps)", flush=True)
    directory = grid.EXPERT_DIR.format(env=env_id, level=level)
    identity = {"stage": "train-expert", "env": env_id, "level": level, "seed": seed}
    job_settings = settings.train_expert(config, env_id, level)
    resume = Resume(directory, job_settings, config["resume"]["every_steps"], label, identity)
    reached, best = None, -math.inf
    saved = resume.start(run.buffer)
    if saved is not None:  # (a state saved at the evaluation that reached the level holds that evaluation)
        stage = run.restore(saved, str(resume.state_path))
        reached, best = stage["reached"], stage["best"]
    run.resume, run.stage_state = resume, lambda: {"reached": reached, "best": best}

    def check(row: dict) -> None:
        nonlocal reached, best
        best = max(best, row["return_mean"])
        if reached is None and row["return_mean"] >= target:
            reached = row

    try:
        while run.step < budget and reached is None:
            _advance_to_next_evaluation(run, budget, check)
    except Diverged as diverged:  # no expert without its level, whatever config.divergence says
        raise StageError(f"{diverged}, before reaching level(s) [{level!r}] (best evaluation return {best:.1f}); "
                         f"lower td3 learning rates or change config.envs.{env_id}.expert.seed") from diverged
    if reached is None:
        raise StageError(f"{env_id} seed {seed}: level(s) [{level!r}] not reached within "
                         f"config.envs.{env_id}.expert.max_steps = {budget} steps; best evaluation return {best:.1f}")
    common = {"env": env_id, "level": target, "seed": seed, "step": reached["step"],
              "return_mean": reached["return_mean"]}
    save_torch({**common, **run.buffer.state_dict()}, grid.snapshot_buffer_path(env_id, level))
    save_torch({**common, "actor": run.agent.actor.state_dict(), "agent": run.agent.state_dict(),
                "obs_dim": spec.obs_dim, "act_dim": spec.act_dim, "hidden_sizes": list(config["td3"]["hidden_sizes"])},
               grid.snapshot_path(env_id, level))
    key = grid.RunKey.baseline(env_id, seed)
    save_parquet(curve_frame(run.rows, key.identity), grid.EXPERT_CURVE.format(env=env_id, level=level))
    record_config(Path(directory), "train-expert", identity, config, settings=job_settings)
    print(f"  reached level {level} at step {reached['step']} (return {reached['return_mean']:.1f}); expert saved",
          flush=True)
    resume.clear()
    run.evaluator.close()


def baseline(config: dict, env_id: str, seed: int) -> None:
    total = config["phases"]["total_steps"]
    label = f"td3 {env_id} seed {seed} (baseline)"
    run, _ = _from_scratch(config, env_id, seed, total, label)
    print(f"TD3 from scratch on {env_id}, seed {seed}: {total} steps", flush=True)
    key = grid.RunKey.baseline(env_id, seed)
    identity = {"stage": "td3-baseline", "env": env_id, "seed": seed}
    job_settings = settings.td3_baseline(config, env_id)
    resume = Resume(key.directory, job_settings, config["resume"]["every_steps"], label, identity,
                    extendable=("total_steps",))
    saved = resume.start(run.buffer)
    if saved is not None:
        run.restore(saved, str(resume.state_path))
    run.resume = resume
    diverged_at = None
    try:
        while run.step < total:
            _advance_to_next_evaluation(run, total)
    except Diverged as diverged:
        diverged_at = handle_divergence(config, diverged)
    save_parquet(curve_frame(run.rows, key.identity, diverged_at), key.curve)
    record_config(Path(key.directory), "td3-baseline", identity, config, settings=job_settings)
    resume.clear()
    run.evaluator.close()
