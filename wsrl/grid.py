"""The study grid (from config alone) and the path of every artifact.

Patterns are Snakemake output patterns and `str.format` templates at once, so the DAG,
the CLI and the tests agree on where each file lives.
"""

from __future__ import annotations

from dataclasses import dataclass

from wsrl import methods
from wsrl.config import env_methods, env_sources, expert_level_tags, format_number

NO_ALPHA = "none"
NO_LEVEL = "none"  # TD3 from scratch has no expert level

# --- artifact paths (relative to the working directory) ------------------------------------------
TD3_DIR = "data/td3/{env}/seed{seed}"
TD3_CURVE = TD3_DIR + "/curve.parquet"
TD3_SNAPSHOTS = TD3_DIR + "/snapshots"
DEMOS = "data/demos/{env}/{level}/demos.npz"
BC_ACTOR = "data/bc/{env}/{level}/actor.pt"
BC_REPORT = "data/bc/{env}/{level}/bc.json"
PRETRAIN_DIR = "data/pretrain/{env}/{level}/{source}/{pretrain}/seed{seed}"
PRETRAIN_CHECKPOINT = PRETRAIN_DIR + "/checkpoint.pt"
RUN_DIR = "data/runs/{env}/{level}/{source}/{method}/{alpha}/seed{seed}"
RUN_CURVE = RUN_DIR + "/curve.parquet"
RUN_CHECKPOINT = RUN_DIR + "/checkpoints/step{step}.pt"
CURVES = "results/curves.parquet"
SUMMARY = "results/summary.parquet"


def snapshot_path(env: str, seed: int, level: str) -> str:
    return f"{TD3_SNAPSHOTS.format(env=env, seed=seed)}/{level}.pt"


def snapshot_buffer_path(env: str, seed: int, level: str) -> str:
    return f"{TD3_SNAPSHOTS.format(env=env, seed=seed)}/{level}.buffer.pt"


@dataclass(frozen=True)
class RunKey:
    env: str
    level: str
    source: str
    method: str
    alpha: str  # tag: NO_ALPHA or format_number(α)
    seed: int

    @property
    def fields(self) -> dict:
        return dict(env=self.env, level=self.level, source=self.source, method=self.method,
                    alpha=self.alpha, seed=self.seed)

    @property
    def curve(self) -> str:
        return RUN_CURVE.format(**self.fields)

    @property
    def pretrain(self) -> str | None:
        return pretrain_id(self.method, self.alpha)

    @property
    def pretrain_checkpoint(self) -> str | None:
        """The checkpoint the run forks from (None for methods with their own runner)."""
        return None if self.pretrain is None else PRETRAIN_CHECKPOINT.format(**self.fields, pretrain=self.pretrain)


def alpha_tags(config: dict, method: str) -> list[str]:
    if methods.get(method).alpha is None:
        return [NO_ALPHA]
    return [format_number(a) for a in config["methods"][method]["alphas"]]


def parse_alpha(tag: str) -> float | None:
    return None if tag == NO_ALPHA else float(tag)


def alpha_value(tag: str) -> float:
    """α as a table value: NaN for methods without one."""
    return float("nan") if tag == NO_ALPHA else float(tag)


def expert_seed(config: dict, env: str) -> int | None:
    expert = config["envs"][env]["expert"]
    return expert["seed"] if expert["kind"] == "td3" else None


def is_scripted(config: dict, env: str) -> bool:
    return config["envs"][env]["expert"]["kind"] == "scripted"


def td3_seeds(config: dict, env: str) -> list[int]:
    """Seeds of the TD3-from-scratch runs of an env: the baseline's seeds and the expert's seed."""
    if is_scripted(config, env):
        return []
    seeds = set(config["seeds"]) if "td3" in env_methods(config, env) else set()
    needs_expert = any(not methods.get(m).from_scratch for m in env_methods(config, env))
    if needs_expert:
        seeds.add(expert_seed(config, env))
    return sorted(seeds)


def levels(config: dict, env: str) -> list[str]:
    return expert_level_tags(config, env)


def warmstart_runs(config: dict) -> list[RunKey]:
    runs = []
    for env in config["envs"]:
        for method in env_methods(config, env):
            if methods.get(method).from_scratch:
                continue
            for level in levels(config, env):
                for source in env_sources(config, env):
                    for alpha in alpha_tags(config, method):
                        for seed in config["seeds"]:
                            runs.append(RunKey(env, level, source, method, alpha, seed))
    return runs


def pretrain_id(method: str, alpha_tag: str) -> str | None:
    """Identity of a run's collection + critic-only phases.

    Methods that leave those phases as TD3's share one pretraining per set of loaded
    parts ("actor", "actor+critic", "actor+critic+buffer"); a method that changes them
    gets its own, named "<method>-<alpha>"; a method with its own runner (PPO) has none.
    """
    method_def = methods.get(method)
    if method_def.runner is not None:
        return None
    if method_def.changes_pretraining:
        return f"{method}-{alpha_tag}"
    return "+".join(method_def.loads)


def resolve_pretrain(pretrain: str) -> tuple[str | None, str, tuple[str, ...]]:
    """(method or None for plain TD3, alpha tag, loaded parts) of a pretraining id."""
    if "-" in pretrain:
        method, alpha_tag = pretrain.split("-", 1)
        return method, alpha_tag, methods.get(method).loads
    parts = tuple(pretrain.split("+"))
    unknown = set(parts) - {methods.ACTOR, methods.CRITIC, methods.BUFFER}
    if unknown or methods.ACTOR not in parts:
        raise ValueError(f"bad pretraining id {pretrain!r}")
    return None, NO_ALPHA, parts
