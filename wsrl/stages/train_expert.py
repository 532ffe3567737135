"""Stages `train-expert` and `scratch-baseline`: a base algorithm from scratch.

`train-expert --env E --level L` runs TD3 from scratch with the env's expert seed until the
first evaluation at or above L, and saves there the expert: actor, critic (with targets and
optimiser state) and the replay buffer. Each level is its own job (the same run, stopped at
its level), so adding a level trains only that level's expert and nothing built on the others
changes. With candidate seeds (`expert.seeds`) a seed that stops short of the level (its budget
`max_steps` spent, or `plateau_evaluations` evaluations without a new best more than
`plateau_min_gain` · |level| above the last that counted) hands over to the
next; the expert is the first candidate's run that reaches the level (deterministic for a given
config; the seed used and how each candidate before it ended are in the expert's provenance).
No candidate reaching it fails the stage, naming each one's best return and step. `max_steps`
and the plateau rule are budgets, not settings: raising them continues a candidate's saved state.

`td3-baseline --env E --seed S` runs TD3 from scratch to the warm-start runs' length: the "TD3
from scratch" baseline of Figs 3 and 11 and Table I; `scratch-baseline --method M --env E --seed S`
the same for any base's from-scratch method (td3, ddpg, sac): the other bases' reference lines in Fig 12.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

from wsrl import grid, settings
from wsrl.divergence import Diverged
from wsrl.io import save_parquet, save_torch
from wsrl.loop import START_STREAM, OffPolicyRun, Phases
from wsrl.resume import RESUME_DIR, Resume
from wsrl.stages.common import (StageError, attach_curve_log, attach_resume, build_agent, finish_run,
                                handle_divergence, make_training_env, new_off_policy_run, record_config, setup_torch)
from wsrl.tables import curve_frame


def _from_scratch(config: dict, env_id: str, seed: int, budget: int, label: str,
                  method: str = grid.SCRATCH_TD3) -> tuple[OffPolicyRun, object]:
    if grid.is_scripted(config, env_id):
        raise StageError(f"{env_id} has a scripted expert (config.envs.{env_id}.expert.kind); nothing to train")
    device = setup_torch(config)
    env, spec = make_training_env(config, env_id)
    agent = build_agent(method, None, spec, config, device, seed)
    random_steps = grid.policy_start(config, method)
    run = new_off_policy_run(config, env_id, seed, agent, env, Phases.from_scratch(random_steps, budget), label=label)
    run.reset_env(START_STREAM)
    return run, spec


def _advance_to_next_evaluation(run: OffPolicyRun, budget: int, on_eval=None) -> None:
    """To the next evaluation: the run stops at the same steps whether or not it was resumed."""
    run.advance(min(budget, (run.step // run.eval_every + 1) * run.eval_every), on_eval)


@dataclass
class Candidate:
    """How one candidate seed's run for a level ended."""
    seed: int
    reached: dict | None  # the evaluation row at or above the level
    best: float
    best_step: int
    stopped: str  # reached | plateau | budget | diverged
    last_step: int
    wall_seconds: float  # the run's training time to its stop, over every resumed segment
    diverged: str = ""

    def describe(self, level: str) -> str:
        if self.stopped == "reached":
            return f"seed {self.seed}: reached {level} at step {self.reached['step']}"
        if self.stopped == "diverged":
            return (f"seed {self.seed}: {self.diverged} (best evaluation return {self.best:.1f} at step "
                    f"{self.best_step})")
        why = "a plateau" if self.stopped == "plateau" else "the budget"
        return (f"seed {self.seed}: stopped by {why} at step {self.last_step}, best evaluation return "
                f"{self.best:.1f} at step {self.best_step}")


def _progress(rows: list[dict], target: float, plateau: int | None, every: int, learning_from: int,
              min_gain: float = 0.0) -> dict:
    """What a candidate's evaluations so far say, read from its rows (the same for a fresh and a resumed run,
    whatever the plateau rule was when a state was saved): its best return and step, the first evaluation at
    or above the level, and the first at which `plateau` evaluations of the learning policy (from the end of
    the uniform-random steps) passed without progress: a new best more than `min_gain` above the best that
    last counted (min_gain 0: any new best). A plateau is judged only once the learner has beaten the
    untrained policy (the best evaluation up to `learning_from`): below it the learner is still climbing out
    of its first drop (Ant's untrained policy stands still for ~1,000; TD3 falls to 200-700 and climbs back
    over 100Ks of steps), and only the budget stops it there. Rows past that stop (a state saved under a
    looser rule) are not read: the outcome is the one a fresh run under this rule has. `stop` is the row
    the run stops at."""
    best, best_step, reached, plateau_at, stop = -math.inf, 0, None, None, None
    untrained = -math.inf  # the untrained policy's best evaluation (up to learning_from)
    progress, progress_step = -math.inf, None  # the learner's best that last counted as progress, and its step
    for row in rows:
        episode_return = row["return_mean"]
        if episode_return > best:
            best, best_step = episode_return, row["step"]
        if row["step"] <= learning_from:
            untrained = max(untrained, episode_return)
        elif episode_return > untrained and (progress_step is None or episode_return > progress + min_gain):
            progress, progress_step = episode_return, row["step"]
        if episode_return >= target:
            reached = stop = row
            break
        if plateau is not None and progress_step is not None and row["step"] - progress_step >= plateau * every:
            plateau_at, stop = row["step"], row
            break
    return {"best": best, "best_step": best_step, "reached": reached, "plateau_at": plateau_at, "stop": stop}


def _candidate(config: dict, env_id: str, level: str, seed: int) -> tuple[Candidate, OffPolicyRun, object]:
    """One candidate seed's TD3 run toward the level: until an evaluation reaches it, the budget ends, or
    (with expert.plateau_evaluations = N) N evaluations pass without progress (a new best more than
    plateau_min_gain · |level| above the best that last counted). Its resume state is its
    own and stays after a stop, so a rerun (or a raised budget) continues it instead of training it again."""
    expert_cfg = config["envs"][env_id]["expert"]
    target, budget = grid.level_value(config, env_id, level), expert_cfg["max_steps"]
    plateau = expert_cfg.get("plateau_evaluations")
    min_gain = expert_cfg.get("plateau_min_gain", 0.0) * abs(target)  # a fraction of the level, in return
    label = f"td3 {env_id} seed {seed} (expert {level})"
    run, spec = _from_scratch(config, env_id, seed, budget, label)
    identity = {"stage": "train-expert", "env": env_id, "level": level, "seed": seed}
    resume = Resume(grid.expert_candidate_dir(env_id, level, seed),
                    settings.expert_candidate(config, env_id, level, seed), config["resume"]["every_steps"], label,
                    identity)
    attach_resume(config, run, resume)
    # its event files under the expert's directory: the candidates' own directories go once the expert is made
    attach_curve_log(config, run, Path(grid.EXPERT_DIR.format(env=env_id, level=level)) / "tensorboard" / f"seed{seed}")

    def progress() -> dict:
        return _progress(run.rows, target, plateau, run.eval_every, config["td3"]["random_steps"], min_gain)

    diverged = ""
    try:
        # The step-0 evaluation is judged before any step: an untrained policy already at the level is the
        # expert as it is (advancing to the next evaluation first would save a later agent and buffer under it).
        run.advance(0)
        while run.step < budget and progress()["reached"] is None and progress()["plateau_at"] is None:
            _advance_to_next_evaluation(run, budget)
    except Diverged as error:  # no expert without its level, whatever config.divergence says
        diverged = str(error)
    now = progress()
    stopped = ("reached" if now["reached"] is not None else "diverged" if diverged
               else "plateau" if now["plateau_at"] is not None else "budget")
    if stopped in ("plateau", "budget"):  # kept: a rerun, or a raised budget, continues from here
        resume.save(run.resume_state(), run.buffer)
        resume.release()
    last = now["plateau_at"] if stopped == "plateau" else run.step
    wall = (now["stop"] or run.rows[-1])["wall_seconds"]
    outcome = Candidate(seed, now["reached"], now["best"], now["best_step"], stopped, last, wall, diverged)
    return outcome, run, spec


def _no_expert(env_id: str, level: str, seeds: list[int], tried: list[Candidate], budget: int) -> StageError:
    where = f"config.envs.{env_id}.expert"
    if len(tried) == 1 and tried[0].stopped == "diverged":
        return StageError(f"{tried[0].diverged}, before reaching level(s) [{level!r}] (best evaluation return "
                          f"{tried[0].best:.1f}); lower td3 learning rates or change {where}'s seed(s)")
    remedies = ["raise max_steps"] + (["raise plateau_evaluations (a candidate stopped by a plateau stops there "
                                       "again)"] if any(c.stopped == "plateau" for c in tried) else [])
    remedies += [f"add candidate seeds ({where}.seeds)", "lower the level"]
    return StageError(f"{env_id}: level(s) [{level!r}] not reached within {where}.max_steps = {budget} steps by "
                      f"candidate seed(s) {seeds} ({'; '.join(c.describe(level) for c in tried)}); "
                      f"{', '.join(remedies[:-1])} or {remedies[-1]}")


def expert(config: dict, env_id: str, level: str) -> None:
    seeds, budget = grid.expert_seeds(config, env_id), config["envs"][env_id]["expert"]["max_steps"]
    plateau = config["envs"][env_id]["expert"].get("plateau_evaluations")
    print(f"TD3 from scratch on {env_id}, candidate seed(s) {seeds}, until an evaluation return of {level} (budget "
          f"{budget} steps{'' if plateau is None else f', plateau after {plateau} evaluations without progress'})",
          flush=True)
    tried = []
    for seed in seeds:
        outcome, run, spec = _candidate(config, env_id, level, seed)
        tried.append(outcome)
        if outcome.stopped == "reached":
            break
        finish_run(run)
        run.env.close()
        run = None  # (its buffer goes before the next candidate allocates one)
        print(f"  {outcome.describe(level)}" + ("; trying the next candidate" if seed != seeds[-1] else ""),
              flush=True)
    else:
        raise _no_expert(env_id, level, seeds, tried, budget)
    reached, seed = outcome.reached, outcome.seed
    common = {"env": env_id, "level": grid.level_value(config, env_id, level), "seed": seed, "step": reached["step"],
              "return_mean": reached["return_mean"]}
    save_torch({**common, **run.buffer.state_dict()}, grid.snapshot_buffer_path(env_id, level))
    save_torch({**common, "actor": run.agent.actor.state_dict(), "agent": run.agent.state_dict(),
                "obs_dim": spec.obs_dim, "act_dim": spec.act_dim, "hidden_sizes": list(config["td3"]["hidden_sizes"])},
               grid.snapshot_path(env_id, level))
    key = grid.RunKey.baseline(env_id, seed)
    save_parquet(curve_frame(run.rows, key.identity), grid.EXPERT_CURVE.format(env=env_id, level=level))
    # The provenance names the seed used and how every candidate before it ended.
    identity = {"stage": "train-expert", "env": env_id, "level": level, "seed": seed,
                "candidates": [{"seed": c.seed, "stopped": c.stopped, "best_return": c.best, "best_step": c.best_step,
                                "last_step": c.last_step, "wall_seconds": c.wall_seconds} for c in tried]}
    record_config(Path(grid.EXPERT_DIR.format(env=env_id, level=level)), "train-expert", identity, config,
                  settings=settings.train_expert(config, env_id, level))
    print(f"  reached level {level} with seed {seed} at step {reached['step']} (return {reached['return_mean']:.1f}); "
          f"expert saved", flush=True)
    # The level has its expert: no candidate's state is needed again (nor one saved before candidates existed).
    for directory in [*Path(grid.EXPERT_DIR.format(env=env_id, level=level)).glob("seed*"),
                      Path(grid.EXPERT_DIR.format(env=env_id, level=level)) / RESUME_DIR]:
        shutil.rmtree(directory, ignore_errors=True)
    finish_run(run)


def baseline(config: dict, method: str, env_id: str, seed: int) -> None:
    total = config["phases"]["total_steps"]
    label = f"{method} {env_id} seed {seed} (baseline)"
    run, _ = _from_scratch(config, env_id, seed, total, label, method)
    print(f"{method} from scratch on {env_id}, seed {seed}: {total} steps", flush=True)
    key = grid.RunKey.baseline(env_id, seed, method)
    # (TD3's stage and identity as they always were: its provenance and a saved resume state stay valid.)
    stage = "td3-baseline" if method == grid.SCRATCH_TD3 else "scratch-baseline"
    identity = {"stage": stage, "env": env_id, "seed": seed} if stage == "td3-baseline" else {
        "stage": stage, "method": method, "env": env_id, "seed": seed}
    job_settings = settings.scratch_baseline(config, env_id, method)
    resume = Resume(key.directory, job_settings, config["resume"]["every_steps"], label, identity,
                    extendable=("total_steps",))
    attach_resume(config, run, resume)
    diverged_at = None
    try:
        while run.step < total:
            _advance_to_next_evaluation(run, total)
    except Diverged as diverged:
        diverged_at = handle_divergence(config, diverged)
    save_parquet(curve_frame(run.rows, key.identity, diverged_at), key.curve)
    record_config(Path(key.directory), stage, identity, config, settings=job_settings)
    resume.finish(run.resume_state(), run.buffer, keep=config["resume"]["keep_finished"] and diverged_at is None)
    finish_run(run)


def td3_baseline(config: dict, env_id: str, seed: int) -> None:
    baseline(config, grid.SCRATCH_TD3, env_id, seed)
