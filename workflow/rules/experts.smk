# Experts, demonstrations and behaviour cloning.


rule train_expert:
    """TD3 from scratch on one env and seed; snapshots at each expert level (expert seed only)."""
    output:
        curve=grid.TD3_CURVE,
        snapshots=directory(grid.TD3_SNAPSHOTS),
        config=grid.recorded_config(grid.TD3_DIR),
    params:
        settings=lambda w: settings.train_expert(STUDY, w.env, int(w.seed)),
    threads: TRAIN_THREADS
    log:
        log_file("train_expert/{env}/seed{seed}"),
    benchmark:
        benchmark_file("train_expert/{env}/seed{seed}")
    resources:
        **job_resources("train_expert"),
    shell:
        "python -m wsrl train-expert --env {wildcards.env} --seed {wildcards.seed} > {log} 2>&1"


rule rollout:
    """Demonstrations: episodes of the expert at one level, with exploration noise."""
    input:
        lambda w: expert_snapshots(w.env),
    output:
        demos=grid.DEMOS,
        config=grid.recorded_config(grid.DEMOS_DIR),
    params:
        settings=lambda w: settings.rollout(STUDY, w.env),
    threads: TRAIN_THREADS
    log:
        log_file("rollout/{env}/{level}"),
    benchmark:
        benchmark_file("rollout/{env}/{level}")
    resources:
        **job_resources("rollout"),
    shell:
        "python -m wsrl rollout --env {wildcards.env} --level {wildcards.level} > {log} 2>&1"


rule bc:
    """Behaviour cloning on the demonstrations: the behavioural actor of source `bc`."""
    input:
        grid.DEMOS,
    output:
        actor=grid.BC_ACTOR,
        report=grid.BC_REPORT,
        config=grid.recorded_config(grid.BC_DIR),
    params:
        settings=lambda w: settings.bc(STUDY, w.env),
    threads: TRAIN_THREADS
    log:
        log_file("bc/{env}/{level}"),
    benchmark:
        benchmark_file("bc/{env}/{level}")
    resources:
        **job_resources("bc"),
    shell:
        "python -m wsrl bc --env {wildcards.env} --level {wildcards.level} > {log} 2>&1"
