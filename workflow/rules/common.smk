# Shared by the rules: the resolved config every job reads, and the input functions.
#
# Lint by design: rules declare no conda environment or container; the project pins its pip
# packages in pyproject.toml and every job runs the Python that runs Snakemake.

import os
import sys

from wsrl import methods, minari_io, resources, settings

# Jobs read the exact config this invocation resolved (several --configfile merged, --config
# applied), written under a content-addressed name that no rule owns; the CLI finds it in
# WSRL_CONFIG. Jobs run this interpreter's `python`, one torch/BLAS thread per job unless
# configured otherwise: parallelism comes from jobs.
RESOLVED_CONFIG = study_config.dump_resolved(STUDY, ".snakemake/wsrl")
TRAIN_THREADS = STUDY["torch_threads"]
shell.prefix(
    f"export PATH={os.path.dirname(sys.executable)}:$PATH WSRL_CONFIG={RESOLVED_CONFIG}"
    f" OMP_NUM_THREADS={TRAIN_THREADS} MKL_NUM_THREADS={TRAIN_THREADS}; "
)

wildcard_constraints:
    env="[A-Za-z]+-v[0-9]+",
    level="[^/]+",
    source="[a-z][a-z0-9_]*",
    method="[a-z][a-z0-9_]*",
    alpha="[^/]+",
    pretrain="[^/]+",
    seed="[0-9]+",


def log_file(pattern):
    return f"{grid.LOGS}/{pattern}.log"


def benchmark_file(pattern):
    return f"{grid.LOGS}/{pattern}.benchmark.tsv"


def behavioural_actor(wildcards):
    return grid.behavioural_actor_file(STUDY, wildcards.env, wildcards.level, wildcards.source)


def pretrain_inputs(wildcards):
    loads = grid.resolve_pretrain(wildcards.pretrain)[2]
    inputs = [behavioural_actor(wildcards)]
    if methods.CRITIC in loads:
        inputs.append(grid.snapshot_path(wildcards.env, wildcards.level))
    if methods.BUFFER in loads:
        inputs.append(grid.snapshot_buffer_path(wildcards.env, wildcards.level))
    return sorted(set(inputs))


def run_key(wildcards):
    return grid.RunKey(wildcards.env, wildcards.level, wildcards.source, wildcards.method, wildcards.alpha,
                       int(wildcards.seed))


def fig7_inputs(wildcards):
    runs = grid.diagnosed_runs(STUDY, env=wildcards.env, source=wildcards.source)
    return [*grid.diagnostic_table_paths(STUDY, env=wildcards.env, source=wildcards.source),
            *[run.reference_run.curve for run in runs]]


def reported(path, name, category, subcategory=None, labels=None):
    """An output shown in `snakemake --report`, with the caption workflow/report/<name>.rst (labels: the report
    lists a category's entries sorted by them, else by file name)."""
    return report(path, caption=f"../report/{name}.rst", category=category, subcategory=subcategory, labels=labels)


def job_resources(rule):
    """What a job of `rule` asks the scheduler for (wsrl/resources.py's cost model)."""
    return {name: (lambda wildcards, name=name: resources.rule_resources(STUDY, rule, dict(wildcards.items()))[name])
            for name in resources.resource_names(STUDY, rule)}


# While the study is incomplete (a target that is one panel, or `--keep-going` past a failed job),
# results/partial/index.md says which panels are built and which are missing, with the built ones'
# verdicts and Table I rows merged; once every result exists it is removed.
def merge_panels(failed):
    """Called at the end of every invocation that ran jobs (onsuccess, onerror in the Snakefile)."""
    from wsrl.stages import panel

    try:
        done = panel.merge(STUDY, failed=failed)
    except Exception as error:  # the report of the partial state must not hide the run's own outcome
        done = f"results/partial/ not written: {error}"
    if done:
        print(f"wsrl: {done}")
