# Shared helpers of the rules: the resolved config every job reads, the grid, per-rule settings.

import sys

from wsrl import grid, methods
from wsrl.stages import aggregate as aggregate_stage
from wsrl.stages import plot as plot_stage
from wsrl.stages.warmstart import fork_settings

# Jobs read the exact config this invocation resolved (several --configfile merged, --config
# applied), written under a content-addressed name that no rule owns.
RESOLVED_CONFIG = study_config.dump_resolved(STUDY, ".snakemake/wsrl")
WSRL = f"{sys.executable} -m wsrl"
TRAIN_THREADS = STUDY["torch_threads"]

# One torch/BLAS thread per job unless configured otherwise: parallelism comes from jobs.
shell.prefix(f"export OMP_NUM_THREADS={TRAIN_THREADS} MKL_NUM_THREADS={TRAIN_THREADS}; ")

wildcard_constraints:
    env="[A-Za-z]+-v[0-9]+",
    level="[^/]+",
    source="bc|expert",
    method="[a-z][a-z0-9_]*",
    alpha="[^/]+",
    pretrain="[^/]+",
    seed="[0-9]+",


def env_config(env):
    return STUDY["envs"][env]


def expert_snapshots(env):
    """The snapshot directory of the env's expert run ([] for scripted experts)."""
    if grid.is_scripted(STUDY, env):
        return []
    return grid.TD3_SNAPSHOTS.format(env=env, seed=grid.expert_seed(STUDY, env))


def behavioural_actor(wildcards):
    if wildcards.source == "bc":
        return grid.BC_ACTOR.format(env=wildcards.env, level=wildcards.level)
    return expert_snapshots(wildcards.env)


# Params carry the config each job depends on, so changing a value reruns exactly the jobs
# it affects (Snakemake's params rerun trigger).
def td3_settings(wildcards):
    return {"td3": STUDY["td3"], "evaluation": STUDY["evaluation"], "phases": STUDY["phases"],
            "env": env_config(wildcards.env), "methods": list(STUDY["methods"]), "device": STUDY["device"]}


def method_options(method):
    """A method's options without its α grid (a run's α is its wildcard)."""
    return {k: v for k, v in STUDY["methods"][method].items() if k != "alphas"} if method else None


def pretrain_settings(wildcards):
    method = grid.resolve_pretrain(wildcards.pretrain)[0]
    return {**fork_settings(STUDY, wildcards.env), "method": method_options(method)}


def warmstart_settings(wildcards):
    return {**fork_settings(STUDY, wildcards.env), "method": method_options(wildcards.method),
            "checkpoint_steps": STUDY["diagnostics"]["checkpoint_steps"]}
