# Tables and figures.


rule aggregate:
    """Every run -> results/curves.parquet (one row per run x evaluation) and results/summary.parquet."""
    input:
        [key.curve for key in grid.study_runs(STUDY)],
    output:
        curves=grid.CURVES,
        summary=grid.SUMMARY,
        config=grid.recorded_config(grid.RESULTS_DIR),
    params:
        settings=settings.aggregate(STUDY),
    log:
        log_file("aggregate/all"),
    benchmark:
        benchmark_file("aggregate/all")
    shell:
        "python -m wsrl aggregate > {log} 2>&1"


rule aggregate_env:
    """One environment's runs only: `snakemake -j2 results/envs/<env>/summary.parquet`."""
    input:
        lambda w: [key.curve for key in grid.study_runs(STUDY, env=w.env)],
    output:
        curves=grid.ENV_CURVES,
        summary=grid.ENV_SUMMARY,
        config=grid.recorded_config(grid.ENV_RESULTS_DIR),
    params:
        settings=settings.aggregate(STUDY),
    log:
        log_file("aggregate/{env}"),
    shell:
        "python -m wsrl aggregate --env {wildcards.env} > {log} 2>&1"


rule plot:
    """The paper's figures (PNG) and Table I (Markdown, LaTeX, CSV)."""
    input:
        grid.CURVES,
        grid.SUMMARY,
    output:
        grid.figure_paths(STUDY),
        grid.table_paths(),
        config=grid.recorded_config(grid.FIGURES_DIR),
    log:
        log_file("plot/all"),
    benchmark:
        benchmark_file("plot/all")
    shell:
        "python -m wsrl plot > {log} 2>&1"
