# Tables and figures.


rule aggregate:
    """Every run -> results/curves.parquet (one row per run x evaluation) and results/summary.parquet."""
    input:
        aggregate_stage.curve_paths(STUDY),
    output:
        curves=grid.CURVES,
        summary=grid.SUMMARY,
        config="results/config.yaml",
    params:
        settings={"total_steps": STUDY["phases"]["total_steps"], "seeds": STUDY["seeds"]},
    log:
        "data/logs/aggregate.log",
    benchmark:
        "data/logs/aggregate.benchmark.tsv"
    shell:
        "{WSRL} aggregate --config {RESOLVED_CONFIG} > {log} 2>&1"


rule aggregate_env:
    """One environment's runs only: `snakemake -j2 results/envs/<env>/summary.parquet`."""
    input:
        lambda w: aggregate_stage.curve_paths(STUDY, env=w.env),
    output:
        curves="results/envs/{env}/curves.parquet",
        summary="results/envs/{env}/summary.parquet",
        config="results/envs/{env}/config.yaml",
    log:
        "data/logs/aggregate/{env}.log",
    shell:
        "{WSRL} aggregate --config {RESOLVED_CONFIG} --env {wildcards.env} > {log} 2>&1"


rule plot:
    """The paper's figures (PNG) and Table I (Markdown, LaTeX, CSV)."""
    input:
        grid.CURVES,
        grid.SUMMARY,
    output:
        plot_stage.figure_paths(STUDY),
        plot_stage.table_paths(),
        config=plot_stage.FIGURES_DIR + "/config.yaml",
    log:
        "data/logs/plot.log",
    benchmark:
        "data/logs/plot.benchmark.tsv"
    shell:
        "{WSRL} plot --config {RESOLVED_CONFIG} > {log} 2>&1"
