# Tables and figures.


rule aggregate:
    """Every run -> results/{curves,summary,run_metrics,comparisons}.parquet (README "Outputs")."""
    input:
        [key.curve for key in grid.study_runs(STUDY)],
    output:
        grid.aggregate_paths(),
        config=grid.recorded_config(grid.RESULTS_DIR),
    params:
        settings=settings.aggregate(STUDY),
    log:
        log_file("aggregate/all"),
    benchmark:
        benchmark_file("aggregate/all")
    resources:
        **job_resources("aggregate"),
    shell:
        "python -m wsrl aggregate > {log} 2>&1"


rule aggregate_env:
    """One environment's runs only: `snakemake -j2 results/envs/<env>/summary.parquet`."""
    input:
        lambda w: [key.curve for key in grid.study_runs(STUDY, env=w.env)],
    output:
        grid.ENV_CURVES,
        grid.ENV_SUMMARY,
        grid.ENV_RUN_METRICS,
        grid.ENV_COMPARISONS,
        config=grid.recorded_config(grid.ENV_RESULTS_DIR),
    params:
        settings=settings.aggregate(STUDY),
    log:
        log_file("aggregate/{env}"),
    resources:
        **job_resources("aggregate_env"),
    shell:
        "python -m wsrl aggregate --env {wildcards.env} > {log} 2>&1"


rule findings:
    """The paper's claims, computed: results/findings.md and results/findings.parquet."""
    input:
        grid.CURVES,
        grid.DIAGNOSTICS_TABLE.format(table="q_percentiles") if grid.diagnosed_runs(STUDY) else [],
    output:
        md=reported(grid.FINDINGS_MD, "findings", "Findings"),
        table=grid.FINDINGS,
        config=grid.FINDINGS_CONFIG,
    params:
        settings=settings.findings(STUDY),
    log:
        log_file("findings/all"),
    resources:
        **job_resources("findings"),
    shell:
        "python -m wsrl findings > {log} 2>&1"


rule paper_comparison:
    """The paper's Table I beside the study's values: results/paper_comparison.{md,parquet}."""
    input:
        grid.SUMMARY,
    output:
        md=reported(grid.PAPER_COMPARISON_MD, "paper_comparison", "Findings"),
        table=grid.PAPER_COMPARISON,
        config=grid.PAPER_COMPARISON_CONFIG,
    params:
        settings=settings.paper_comparison(STUDY),
    log:
        log_file("paper_comparison/all"),
    resources:
        **job_resources("paper_comparison"),
    shell:
        "python -m wsrl paper-comparison > {log} 2>&1"


rule plot:
    """The paper's figures (PNG) and Table I (Markdown, LaTeX, CSV)."""
    input:
        grid.CURVES,
        grid.SUMMARY,
    params:
        settings=settings.plot(STUDY),
    output:
        [reported(grid.FIGURE.format(name=name), name, "Figures (every env)") for name in grid.figure_names(STUDY)],
        [reported(path, "table1", "Table I") if path.endswith(".csv") else path for path in grid.table_paths()],
        config=grid.recorded_config(grid.FIGURES_DIR),
    log:
        log_file("plot/all"),
    benchmark:
        benchmark_file("plot/all")
    resources:
        **job_resources("plot"),
    shell:
        "python -m wsrl plot > {log} 2>&1"


rule compare_reference:
    """This study beside the shipped reference/<name>/ (README "Reference results"):
    `snakemake -j2 results/reference/<name>.md`. Identical where the config and platform are the reference's,
    else agreeing within the seeds' spread; the job fails when the study differs, its log holding the report."""
    input:
        grid.CURVES,
        grid.RUN_METRICS,
        grid.FINDINGS,
        provenance=str(Path(workflow.basedir) / "reference" / "{name}" / "provenance.yaml"),
    output:
        md="results/reference/{name}.md",
        table="results/reference/{name}.parquet",
    params:
        reference=lambda w: str(Path(workflow.basedir) / "reference" / w.name),
    log:
        log_file("compare_reference/{name}"),
    resources:
        **job_resources("compare_reference"),
    shell:
        "python -m wsrl compare-reference --reference {params.reference} > {log} 2>&1"
