# Experts, demonstrations and behaviour cloning.


rule train_expert:
    """TD3 from scratch on one env and seed; snapshots at each expert level (expert seed only)."""
    output:
        curve=grid.TD3_CURVE,
        snapshots=directory(grid.TD3_SNAPSHOTS),
        config=grid.TD3_DIR + "/config.yaml",
    params:
        settings=td3_settings,
    threads: TRAIN_THREADS
    log:
        "data/logs/train_expert/{env}/seed{seed}.log",
    benchmark:
        "data/logs/train_expert/{env}/seed{seed}.benchmark.tsv"
    shell:
        "{WSRL} train-expert --config {RESOLVED_CONFIG} --env {wildcards.env} --seed {wildcards.seed} > {log} 2>&1"


rule rollout:
    """Demonstrations: episodes of the expert at one level, with exploration noise."""
    input:
        lambda w: expert_snapshots(w.env),
    output:
        demos=grid.DEMOS,
        config="data/demos/{env}/{level}/config.yaml",
    params:
        settings=lambda w: {"demonstrations": STUDY["demonstrations"], "seed": STUDY["bc"]["seed"],
                            "env": env_config(w.env)},
    threads: TRAIN_THREADS
    log:
        "data/logs/rollout/{env}/{level}.log",
    benchmark:
        "data/logs/rollout/{env}/{level}.benchmark.tsv"
    shell:
        "{WSRL} rollout --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level} > {log} 2>&1"


rule bc:
    """Behaviour cloning on the demonstrations: the behavioural actor of source `bc`."""
    input:
        grid.DEMOS,
    output:
        actor=grid.BC_ACTOR,
        report=grid.BC_REPORT,
        config="data/bc/{env}/{level}/config.yaml",
    params:
        settings=lambda w: {"bc": STUDY["bc"], "hidden_sizes": STUDY["td3"]["hidden_sizes"],
                            "evaluation": STUDY["evaluation"], "env": env_config(w.env)},
    threads: TRAIN_THREADS
    log:
        "data/logs/bc/{env}/{level}.log",
    benchmark:
        "data/logs/bc/{env}/{level}.benchmark.tsv"
    shell:
        "{WSRL} bc --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level} > {log} 2>&1"
