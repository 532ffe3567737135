# Tables and figures: per panel, and of the whole study.

import re


rule aggregate:
    """Every run -> results/{curves,summary,run_metrics,comparisons}.parquet (docs/outputs.md)."""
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


# One rule per panel (its figures depend on the methods it runs): `snakemake -j2
# results/panels/<env>/<level>/<source>/tables/table1.md` builds one panel from its own runs
# (docs/running.md, "Results per panel"); `snakemake --keep-going` builds every panel it can.
for PANEL in grid.panels(STUDY):
    rule:
        name:
            "panel_" + "_".join(re.sub(r"\W", "_", part) for part in (PANEL.env, PANEL.level, PANEL.source))
        input:
            [key.curve for key in grid.study_runs(grid.panel_config(STUDY, PANEL))],
            [run.table(name) for run in grid.diagnosed_runs(grid.panel_config(STUDY, PANEL))
             for name in ["q_percentiles"]],
        output:
            grid.panel_outputs(STUDY, PANEL),
            config=grid.recorded_config(PANEL.files.directory),
        params:
            settings=settings.panel(STUDY, grid.panel_config(STUDY, PANEL)),
            env=PANEL.env,  # the shell command is formatted when the job runs, after the loop: from params
            level=PANEL.level,
            source=PANEL.source,
        log:
            log_file(f"panel/{PANEL.env}/{PANEL.level}/{PANEL.source}"),
        resources:
            **job_resources("panel"),
        shell:
            "python -m wsrl panel --env {params.env} --level {params.level} --source {params.source} > {log} 2>&1"


rule findings:
    """The paper's claims, computed: results/findings.md and results/findings.parquet."""
    input:
        grid.CURVES,
        grid.DIAGNOSTICS_TABLE.format(table="q_percentiles") if grid.diagnosed_runs(STUDY) else [],
    output:
        md=grid.FINDINGS_MD,
        html=reported(grid.html_twin(grid.FINDINGS_MD), "findings", "Findings"),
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
        md=grid.PAPER_COMPARISON_MD,
        html=reported(grid.html_twin(grid.PAPER_COMPARISON_MD), "paper_comparison", "Findings"),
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
        [reported(grid.FIGURE.format(name=name), name, "Figures (every env)", labels=grid.figure_label(name))
         for name in grid.figure_names(STUDY)],
        grid.table_paths(),
        reported(grid.html_twin(grid.TABLE_ONE.format(fmt="md")), "table1", "Table I"),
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
    """This study beside the shipped reference/<name>/ (docs/reproducibility.md ("Reference results")):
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
