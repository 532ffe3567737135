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
from pathlib import Path

from wsrl import bases, grid, methods
from wsrl.sac import SCRATCH_KEYS as SAC_SCRATCH_KEYS
from wsrl.sac import WARM_START_KEYS as SAC_WARM_START_KEYS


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


def _base(config: dict, base: str, from_scratch: bool = False) -> dict:
    """A run's base algorithm and the settings it reads (a warm start on TD3: TD3's as they always were, no rerun
    of built studies; DDPG has no smoothing and no delay; SAC reads config.td3's network and buffer sizes only,
    and its scratch_* keys from scratch only; TD3 and DDPG from scratch read td3.random_steps too)."""
    if base == bases.DEFAULT and not from_scratch:
        return {"td3": _off_policy(config)}
    unused = {"ddpg": ("policy_noise", "noise_clip", "policy_delay")}.get(base, ())
    td3 = {k: v for k, v in config["td3"].items() if k not in unused and (from_scratch or k != "random_steps")}
    sections = {s: dict(config[s]) for s in bases.get(base).sections if s != "td3"}
    if base == "sac":
        td3 = {k: td3[k] for k in ("hidden_sizes", "buffer_size")}
        # A warm start reads none of the scratch_* keys; a run from scratch reads them in place of the warm start's.
        unread = SAC_WARM_START_KEYS if from_scratch else SAC_SCRATCH_KEYS
        sections["sac"] = {k: v for k, v in sections["sac"].items() if k not in unread}
    return {"base": base, "td3": td3, **sections}


STOP_RULES = ("seeds", "max_steps", "plateau_evaluations", "plateau_min_gain")  # which candidate's run it is


@_canonical
def train_expert(config: dict, env: str, level: str) -> dict:
    """The expert of one level: TD3 from scratch with the expert seed up to the first evaluation at or above
    the level. With one seed `expert.max_steps` is a budget, not a setting: a run that reaches its level within
    it is the same run whatever the budget, and one that does not has no output (raising the budget continues
    it). With candidate seeds the budget and the plateau rule decide which candidate's run it is. A made
    expert keeps its settings when the change cannot make another candidate's run the expert (`_unaffected`)."""
    common = {**_runtime(config, env), "td3": config["td3"], "evaluation": config["evaluation"],
              "level": grid.level_value(config, env, level)}
    seeds, expert = grid.expert_seeds(config, env), config["envs"][env]["expert"]
    if len(seeds) == 1:  # one seed: what it reaches does not depend on where it would have been stopped
        rule, own = {"seeds": seeds}, {**common, "seed": seeds[0]}
    else:  # candidates: which one's run is the expert depends on where each earlier one stops
        rule = {"seeds": seeds, "max_steps": expert["max_steps"],
                "plateau_evaluations": expert.get("plateau_evaluations")}
        if expert.get("plateau_min_gain"):  # (only when not 0: a built study without it keeps its experts)
            rule["plateau_min_gain"] = expert["plateau_min_gain"]
        own = {**common, **rule}
    made = _unaffected(config, env, level, json.loads(json.dumps(common, sort_keys=True)), rule)
    return made if made is not None else own


def _unaffected(config: dict, env: str, level: str, common: dict, rule: dict) -> dict | None:
    """The settings a made expert of this level was recorded with, when the config's candidates would make the
    same run the expert; else None. That holds when the candidates tried before it are still first, in order,
    and either the stop rules are as they were, or the expert is the first candidate and, replayed on its saved
    curve, the new rules still let it reach the level where it did (`seed: 0` -> `seeds: [0, 1]`, a seed
    appended, a budget raised). Only a level the change can affect reruns."""
    directory = grid.EXPERT_DIR.format(env=env, level=level)
    recorded_path, curve_path = Path(grid.recorded_config(directory)), Path(grid.EXPERT_CURVE.format(env=env,
                                                                                                      level=level))
    if not (recorded_path.is_file() and curve_path.is_file() and Path(grid.snapshot_path(env, level)).is_file()):
        return None
    try:
        import yaml

        recorded = yaml.safe_load(recorded_path.read_text()) or {}
        made, tried = recorded["settings"], [c["seed"] for c in recorded["arguments"]["candidates"]]
    except (OSError, KeyError, TypeError, ValueError):  # no provenance to go by: the rule's own settings
        return None
    same_run = {k: v for k, v in made.items() if k not in (*STOP_RULES, "seed")} == common
    if not same_run or rule["seeds"][:len(tried)] != tried:
        return None
    if len(rule["seeds"]) == 1:
        return made  # one seed, the one that made it (a budget is no setting of a seed's own run)
    if all(made.get(k) == rule.get(k) for k in STOP_RULES if k != "seeds") and "seeds" in made:
        return made  # the same candidates stop where they stopped: only later candidates changed
    if len(tried) != 1:
        return None  # a candidate before the expert's stopped under other rules; its run is gone, so it reruns
    import pandas as pd

    from wsrl.stages.train_expert import _progress  # (the rule itself, on the saved curve; imported here: the
    # stages import this module)

    rows = pd.read_parquet(curve_path).to_dict("records")
    min_gain = rule.get("plateau_min_gain", 0.0) * abs(common["level"])
    replay = _progress(rows, common["level"], rule["plateau_evaluations"], config["evaluation"]["every_steps"],
                       config["td3"]["random_steps"], min_gain)
    reached = replay["reached"]
    return made if reached is not None and reached["step"] == rows[-1]["step"] <= rule["max_steps"] else None


@_canonical
def expert_candidate(config: dict, env: str, level: str, seed: int) -> dict:
    """One candidate seed's run: what its resume state must match (its seed, not the list it is tried from;
    the plateau rule decides only where it stops, like max_steps)."""
    job = train_expert(config, env, level)
    return {**{k: v for k, v in job.items() if k not in STOP_RULES}, "seed": seed}


@_canonical
def scratch_baseline(config: dict, env: str, method: str) -> dict:
    """A base from scratch to the warm-start runs' length (the seed is the job's own)."""
    base = methods.get(method).base
    if base == bases.DEFAULT:
        return td3_baseline(config, env)
    return {**_runtime(config, env), "evaluation": config["evaluation"], "total_steps": config["phases"]["total_steps"],
            **_base(config, base, from_scratch=True)}


@_canonical
def td3_baseline(config: dict, env: str) -> dict:
    """TD3 from scratch to the warm-start runs' length: the settings it always had (no rerun of built studies)."""
    return {**_runtime(config, env), "td3": config["td3"], "evaluation": config["evaluation"],
            "total_steps": config["phases"]["total_steps"]}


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
def make_dataset(config: dict, env: str, source: str) -> dict:
    return {**_runtime(config, env), "make": config["behaviour"][source]["make"]}


@_canonical
def bc_source(config: dict, env: str, source: str) -> dict:
    """BC on a dataset source: the bc settings and the dataset's content (a changed dataset reruns the BC)."""
    from wsrl import minari_io

    files = [f for f in minari_io.dataset_files(config, source) if Path(f).is_file()]
    entry = config["behaviour"][source]
    return {**bc(config, env), "dataset": entry["dataset"], "env_differs": entry.get("env_differs"),
            "dataset_sha256": minari_io.content_sha256(files) if files else None}


@_canonical
def pretrain(config: dict, env: str, pretrain_id: str) -> dict:
    """The collection and critic-only phases: stored in the checkpoint, compared at every fork."""
    method, _, _, base = grid.resolve_pretrain(pretrain_id)
    phases = config["phases"]
    return {**_runtime(config, env), **_base(config, base), "evaluation": config["evaluation"],
            "phases": {k: phases[k] for k in ("collection_steps", "critic_only_steps")},
            "method": grid.method_options(config, method) if method else None}


@_canonical
def warmstart(config: dict, key: grid.RunKey) -> dict:
    run = {"total_steps": config["phases"]["total_steps"], "method": grid.method_options(config, key.method),
           "checkpoint_steps": config["diagnostics"]["checkpoint_steps"], "precision": config["precision"]}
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


def _intervals(config: dict) -> dict:
    """What an interval over seeds depends on (statistics.min_seeds is a rule of the findings and Fig 12)."""
    return {k: v for k, v in config["statistics"].items() if k != "min_seeds"}


@_canonical
def aggregate(config: dict) -> dict:
    scratch = [m for m in config["methods"] if methods.get(m).from_scratch]
    return {"phases": config["phases"], "evaluation_every": config["evaluation"]["every_steps"],
            "policy_starts": {m: grid.policy_start(config, m) for m in scratch}, "statistics": _intervals(config),
            "metrics": config["metrics"]}


@_canonical
def findings(config: dict) -> dict:
    # The diagnosed runs as a set (sorted): claim g pairs their percentiles by seed, in no order.
    diagnosed = sorted((run.fields for run in grid.diagnosed_runs(config)), key=lambda f: json.dumps(f, sort_keys=True))
    return {**aggregate(config), "statistics": config["statistics"], "findings": config["findings"],
            "diagnosed": diagnosed, "precision": config["precision"]}


@_canonical
def paper_comparison(config: dict) -> dict:
    return {"total_steps": config["phases"]["total_steps"], "confidence": config["statistics"]["confidence"],
            "method": config["statistics"]["method"]}


@_canonical
def plot(config: dict) -> dict:
    return {"statistics": config["statistics"]}  # the learning curves' bands; Fig 12's min_seeds


@_canonical
def panel(config: dict, cut: dict) -> dict:
    """One panel's results (`cut`: the config cut to it, grid.panel_config): what its aggregate, findings, paper
    comparison and figures read, of that panel only (another env's diagnostics change none of it)."""
    return {"findings": findings(cut), "paper_comparison": paper_comparison(cut), "plot": plot(cut)}


@_canonical
def diagnostic_figures(config: dict) -> dict:
    """Figs 4, 5, 6 and 9 show the first configured diagnostics seed's episode, state and histograms."""
    seeds = config["diagnostics"]["seeds"]
    return {"shown_seed": seeds[0] if seeds else None}


@_canonical
def diagnostic_fig7(config: dict) -> dict:
    """Fig 7 marks the phases and draws the configured band over seeds."""
    return {"policy_start": grid.policy_start(config, grid.REFERENCE_METHOD),
            "collection_steps": config["phases"]["collection_steps"], "statistics": _intervals(config)}
