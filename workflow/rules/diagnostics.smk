# The paper's diagnostics of extrapolation error (Figs 4, 5, 6, 7, 9), from the same
# checkpoints as the runs: Q_NL from the shared `actor` pretraining, Q_β from the expert.

from wsrl.stages import diagnostics as diagnostics_stage


def diagnostic_tables(**match):
    return [diagnostics_stage.table_path(name, **run) for run in diagnostics_stage.runs(STUDY)
            if all(run[k] == v for k, v in match.items()) for name in diagnostics_stage.TABLES]


rule diagnose:
    """All diagnostic measurements of one (env, expert level, source, seed)."""
    input:
        pretrain=lambda w: grid.PRETRAIN_CHECKPOINT.format(env=w.env, level=w.level, source=w.source,
                                                           pretrain="actor", seed=w.seed),
        expert=lambda w: expert_snapshots(w.env),
        actor=behavioural_actor,
    output:
        [diagnostics_stage.DIAG_DIR + f"/{name}.parquet" for name in diagnostics_stage.TABLES],
        config=diagnostics_stage.DIAG_DIR + "/config.yaml",
    params:
        settings=lambda w: {"diagnostics": STUDY["diagnostics"], "td3": STUDY["td3"]},
    threads: TRAIN_THREADS
    log:
        "data/logs/diagnose/{env}/{level}/{source}/seed{seed}.log",
    benchmark:
        "data/logs/diagnose/{env}/{level}/{source}/seed{seed}.benchmark.tsv"
    shell:
        "{WSRL} diagnose --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level}"
        " --source {wildcards.source} --seed {wildcards.seed} > {log} 2>&1"


rule diagnostics_tables:
    """Every diagnosed run's tables, concatenated: results/diagnostics/<table>.parquet."""
    input:
        diagnostic_tables(),
    output:
        [f"{diagnostics_stage.RESULTS_DIR}/{name}.parquet" for name in diagnostics_stage.TABLES],
        config=diagnostics_stage.RESULTS_DIR + "/config.yaml",
    log:
        "data/logs/diagnostics_tables.log",
    shell:
        "{WSRL} diagnostics-tables --config {RESOLVED_CONFIG} > {log} 2>&1"


rule diagnostic_figures:
    """Figs 4, 5, 6 and 9 for one env, expert level and source."""
    input:
        lambda w: diagnostic_tables(env=w.env, level=w.level, source=w.source),
    output:
        [diagnostics_stage.FIGURE_DIR + f"/{name}.png" for name in diagnostics_stage.LEVEL_FIGURES],
    log:
        "data/logs/diagnostic_figures/{env}/{level}/{source}.log",
    shell:
        "{WSRL} diagnostic-figures --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level}"
        " --source {wildcards.source} > {log} 2>&1"


rule diagnostic_fig7:
    """Fig 7: ‖∇_a Q‖ in the critic-only phase and the degradation, by expert level."""
    input:
        lambda w: diagnostic_tables(env=w.env, source=w.source),
        lambda w: [grid.RUN_CURVE.format(env=r["env"], level=r["level"], source=r["source"], method="ws_td3",
                                         alpha=grid.NO_ALPHA, seed=r["seed"])
                   for r in diagnostics_stage.runs(STUDY) if r["env"] == w.env and r["source"] == w.source],
    output:
        diagnostics_stage.FIG7,
    log:
        "data/logs/diagnostic_figures/{env}/{source}/fig7.log",
    shell:
        "{WSRL} diagnostic-fig7 --config {RESOLVED_CONFIG} --env {wildcards.env} --source {wildcards.source} > {log} 2>&1"
