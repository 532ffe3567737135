# Warm-start runs: the shared pretraining (collection + critic-only) and the policy phase.


def pretrain_inputs(wildcards):
    loads = grid.resolve_pretrain(wildcards.pretrain)[2]
    inputs = [behavioural_actor(wildcards)]
    if methods.CRITIC in loads or methods.BUFFER in loads:
        inputs.append(expert_snapshots(wildcards.env))
    return inputs


rule pretrain:
    """Collection and critic-only phases; every method that keeps them as TD3's forks from here."""
    input:
        pretrain_inputs,
    output:
        checkpoint=grid.PRETRAIN_CHECKPOINT,
        config=grid.PRETRAIN_DIR + "/config.yaml",
    params:
        settings=pretrain_settings,
    threads: TRAIN_THREADS
    log:
        "data/logs/pretrain/{env}/{level}/{source}/{pretrain}/seed{seed}.log",
    benchmark:
        "data/logs/pretrain/{env}/{level}/{source}/{pretrain}/seed{seed}.benchmark.tsv"
    shell:
        "{WSRL} pretrain --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level}"
        " --source {wildcards.source} --pretrain {wildcards.pretrain} --seed {wildcards.seed} > {log} 2>&1"


rule warmstart:
    """The policy phase of one run (env, expert level, source, method, α, seed)."""
    input:
        checkpoint=lambda w: grid.RunKey(w.env, w.level, w.source, w.method, w.alpha, int(w.seed)).pretrain_checkpoint or [],
        actor=behavioural_actor,
    output:
        curve=grid.RUN_CURVE,
        checkpoints=expand(grid.RUN_CHECKPOINT, step=STUDY["diagnostics"]["checkpoint_steps"], allow_missing=True),
        config=grid.RUN_DIR + "/config.yaml",
    params:
        settings=warmstart_settings,
    threads: TRAIN_THREADS
    log:
        "data/logs/warmstart/{env}/{level}/{source}/{method}/{alpha}/seed{seed}.log",
    benchmark:
        "data/logs/warmstart/{env}/{level}/{source}/{method}/{alpha}/seed{seed}.benchmark.tsv"
    shell:
        "{WSRL} warmstart --config {RESOLVED_CONFIG} --env {wildcards.env} --level {wildcards.level}"
        " --source {wildcards.source} --method {wildcards.method} --alpha {wildcards.alpha}"
        " --seed {wildcards.seed} > {log} 2>&1"
