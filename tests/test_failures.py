"""Failures cannot hide: diverged runs, out-of-range settings, mismatched or corrupt files, and messages
instead of tracebacks. docs/troubleshooting.md lists each case."""

from __future__ import annotations

import copy
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from helpers import REPO, SMOKE_CONFIG, snakemake, study_copy, td3_config
from wsrl import config as study_config
from wsrl import grid, methods
from wsrl.io import CheckpointError, OutputError, file_sha256, load_torch, save_json, save_torch, sidecar


def _wsrl(workdir: Path, config: dict, *args: str) -> subprocess.CompletedProcess:
    """`python -m wsrl <args>` in `workdir` with `config` written next to it."""
    path = workdir / "config-under-test.yaml"
    path.write_text(yaml.safe_dump(config))
    return subprocess.run([sys.executable, "-m", "wsrl", *args, "--config", str(path)], cwd=workdir,
                          capture_output=True, text=True)


@pytest.fixture
def smoke() -> dict:
    return study_config.load_files([SMOKE_CONFIG])


# --- 1. a diverged run --------------------------------------------------------------------------------
def test_a_diverging_run_stops_at_the_first_non_finite_loss_naming_run_step_and_quantity():
    from wsrl.buffer import ReplayBuffer
    from wsrl.divergence import Diverged
    from wsrl.envs import env_spec, make_env
    from wsrl.evaluation import Evaluator
    from wsrl.loop import START_STREAM, OffPolicyRun, Phases
    from wsrl.td3 import TD3

    env = make_env("HalfCheetah-v5", max_episode_steps=50)
    spec = env_spec(env)
    agent = TD3(spec, td3_config(batch_size=16, actor_lr=1e30, critic_lr=1e30), "cpu", 0)
    run = OffPolicyRun(agent, env, ReplayBuffer(spec.obs_dim, spec.act_dim, 1000), Phases.warm_start(
        {"collection_steps": 32, "critic_only_steps": 32, "total_steps": 400}), Evaluator("HalfCheetah-v5", 0, 1, 50),
        0, 50, label="lr-1e30 run", check_every=1)
    run.reset_env(START_STREAM)
    with pytest.raises(Diverged, match=r"lr-1e30 run: diverged at step \d+: critic_loss is not finite") as info:
        run.advance(400)
    assert 32 < info.value.step < 400
    assert all(row["step"] < info.value.step for row in info.value.rows) and info.value.rows


def _diverging(smoke: dict, on_divergence: str) -> dict:
    """The smoke config with one lr_reduction run at an actor learning rate of 1e30."""
    config = copy.deepcopy(smoke)
    config["methods"]["lr_reduction"]["alphas"] = [1e30]
    config["divergence"]["on_divergence"] = on_divergence
    return study_config.validate(config)


@pytest.mark.study
def test_a_diverged_run_is_recorded_and_counted_in_every_table(smoke_study, smoke, tmp_path, monkeypatch):
    from wsrl.stages import aggregate, plot, warmstart

    config = _diverging(smoke, "record")
    study_copy(smoke_study, tmp_path, "runs", "td3")
    monkeypatch.chdir(tmp_path)
    diverging = [k for k in grid.warmstart_runs(config) if k.method == "lr_reduction"]
    for key in diverging:
        warmstart.warmstart(config, key.env, key.level, key.source, key.method, key.alpha, key.seed)
        curve = pd.read_parquet(key.curve)
        start = config["phases"]["collection_steps"] + config["phases"]["critic_only_steps"]
        (diverged_at,) = curve["diverged_at"].unique()
        assert start < diverged_at <= start + 10  # within steps of the first actor update
        assert curve["step"].max() < diverged_at
        for step in config["diagnostics"]["checkpoint_steps"]:
            assert load_torch(key.checkpoint(step))["diverged_at"] == diverged_at
    aggregate.run(config)
    summary = pd.read_parquet(grid.SUMMARY)
    row = summary[summary["method"] == "lr_reduction"]
    assert (row["n_diverged"] == len(config["seeds"])).all()
    assert (row["n_evaluations_dropped"] > 0).all()
    assert (summary.loc[summary["method"] != "lr_reduction", "n_diverged"] == 0).all()
    plot.run(config)
    table = pd.read_csv(grid.TABLE_ONE.format(fmt="csv"))
    assert (table.loc[table["Method"] == "lr_reduction", "Diverged"] == len(config["seeds"])).all()
    assert "diverged" in Path(grid.TABLE_ONE.format(fmt="md")).read_text()


@pytest.mark.study
def test_a_diverged_run_fails_its_job_when_config_says_so(smoke_study, smoke, tmp_path):
    config = _diverging(smoke, "fail")
    study_copy(smoke_study, tmp_path, "runs")
    key = next(k for k in grid.warmstart_runs(config) if k.method == "lr_reduction")
    result = _wsrl(tmp_path, config, "warmstart", "--env", key.env, "--level", key.level, "--source", key.source,
                   "--method", key.method, "--alpha", key.alpha, "--seed", str(key.seed))
    assert result.returncode == 1, result.stderr
    assert f"lr_reduction α=1e+30 {key.env} {key.level} {key.source} s{key.seed}: diverged at step" in result.stderr
    assert re.search(r"diverged at step 12\d\d: (critic_loss|actor_grad_norm|actor parameter .*) is not finite",
                     result.stderr), result.stderr
    assert "Traceback" not in result.stderr


def test_an_expert_that_diverges_says_so(smoke, tmp_path):
    config = copy.deepcopy(smoke)
    config["td3"]["critic_lr"] = 1e30
    config["envs"] = {"HalfCheetah-v5": config["envs"]["HalfCheetah-v5"]}
    config["envs"]["HalfCheetah-v5"]["expert"]["seeds"] = [0]  # one candidate: its divergence is the failure
    config["diagnostics"]["envs"] = []
    result = _wsrl(tmp_path, config, "train-expert", "--env", "HalfCheetah-v5", "--level", "5")
    assert result.returncode == 1
    assert "diverged at step" in result.stderr and "before reaching level(s)" in result.stderr
    assert "not reached within" not in result.stderr


# --- 2. a config change reruns only what it changes --------------------------------------------------------
def _planned(workdir: Path, config: dict) -> dict[str, int]:
    path = workdir / "changed.yaml"
    path.write_text(yaml.safe_dump(config))
    result = snakemake(workdir, "-n", "-j1", "--configfile", str(path), "--quiet", "rules")
    counts = {}
    for line in result.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    counts.pop("total", None)
    return counts


RESULTS = {"aggregate", "findings", "paper_comparison", "plot", "all"}
DIAGNOSTICS = {"diagnose", "diagnostics_tables", "diagnostic_figures", "diagnostic_fig7", "findings", "all"}
RUNS = {"pretrain", "warmstart"}
# each panel's own rule (its results from its runs): a change reruns the panels whose runs or results it changes
HC5, HC30 = "panel_HalfCheetah_v5_5_bc", "panel_HalfCheetah_v5_30_bc"
FETCH, LANDER = "panel_FetchPush_v4_scripted_bc", "panel_LunarLanderContinuous_v3_external_lander_demos"
HC, PANELS = {HC5, HC30}, {HC5, HC30, FETCH, LANDER}


@pytest.mark.study
@pytest.mark.parametrize("change, rules", [
    # adding a method to an env plans only its runs and the results
    (lambda c: c["envs"]["FetchPush-v4"]["methods"].append("bc_policy_penalty"), {"warmstart", FETCH} | RESULTS),
    (lambda c: c["methods"]["ccl_pqd"]["alphas"].append(1e-3), {"warmstart"} | RESULTS | PANELS),
    (lambda c: c["methods"]["ccl_pqd"].update(noise_samples=60), {"warmstart"} | RESULTS | PANELS),
    (lambda c: c["phases"].update(critic_only_steps=900), RUNS | RESULTS | DIAGNOSTICS | PANELS),
    # the experts and pretrainings do not read the runs' length: only the runs and the baseline rerun
    (lambda c: c["phases"].update(total_steps=2700),
     {"td3_baseline", "scratch_baseline", "warmstart", "diagnostic_fig7"} | RESULTS | PANELS),
    # SAC from scratch reads only the scratch_* keys of config.sac, a warm start only the others
    (lambda c: c["sac"].update(scratch_initial_temperature=0.5), {"scratch_baseline"} | RESULTS | HC),
    (lambda c: c["sac"].update(initial_temperature=0.003), RUNS | RESULTS | {HC5}),  # ws_sac runs at level 5
    (lambda c: c["diagnostics"].update(noise_samples=100), DIAGNOSTICS | HC),  # claim g's percentiles
    (lambda c: c["diagnostics"].update(checkpoint_steps=[1500]), {"warmstart"} | RESULTS | {"diagnostic_fig7"}
     | PANELS),
    (lambda c: c["statistics"].update(resamples=400), RESULTS | PANELS | {"diagnostic_fig7"}),  # Fig 7's band
    (lambda c: c["findings"].update(severe_drop=0.3), {"findings", "all"} | PANELS),
    (lambda c: c["metrics"].update(final_evaluations=2), RESULTS | PANELS),
    # min_seeds is a rule of the findings and of Fig 12's front, not of the intervals aggregate computes
    (lambda c: c["statistics"].update(min_seeds=3), {"findings", "plot", "all"} | PANELS),
    # the diagnostics figures show the first configured seed; the findings pair seeds in no order
    (lambda c: c["diagnostics"].update(seeds=c["diagnostics"]["seeds"][::-1]), {"diagnostic_figures", "all"}),
    (lambda c: c["bc"].update(steps=200), {"bc"} | RUNS | RESULTS | DIAGNOSTICS | HC | {FETCH}),
    # (FetchPush's demonstrations are its own demo_episodes)
    (lambda c: c["demonstrations"].update(episodes=4), {"rollout", "bc"} | RUNS | RESULTS | DIAGNOSTICS | HC),
])
def test_a_config_change_reruns_only_what_it_changes(smoke_study, smoke, change, rules):
    config = copy.deepcopy(smoke)
    change(config)
    assert set(_planned(smoke_study, config)) == rules


@pytest.mark.study
def test_adding_a_method_to_an_env_plans_exactly_its_runs(smoke_study, smoke):
    config = copy.deepcopy(smoke)
    config["envs"]["FetchPush-v4"]["methods"].append("bc_policy_penalty")
    planned = _planned(smoke_study, config)
    assert planned["warmstart"] == len(config["methods"]["bc_policy_penalty"]["alphas"]) * len(config["seeds"])
    assert {k: v for k, v in planned.items() if k != "warmstart"} == {"aggregate": 1, "findings": 1, "plot": 1,
                                                                       "paper_comparison": 1, "all": 1, FETCH: 1}


@pytest.mark.study
def test_adding_an_expert_level_plans_only_that_levels_jobs(smoke_study, smoke):
    """Levels [5, 30] -> [5, 30, 31]: the new level's expert, demonstrations, BC, pretrainings, runs and
    diagnostics, and the results; nothing of levels 5 and 30."""
    config = copy.deepcopy(smoke)
    config["envs"]["HalfCheetah-v5"]["expert"]["levels"] = [5, 30, 31]
    planned = _planned(smoke_study, config)
    new = [k for k in grid.warmstart_runs(study_config.validate(config)) if k.level == "31"]
    assert planned["train_expert"] == planned["rollout"] == planned["bc"] == 1
    assert planned["warmstart"] == len(new)
    assert planned["pretrain"] == len({k.pretrain_checkpoint for k in new} - {None})
    assert planned["diagnose"] == len(config["diagnostics"]["seeds"])
    assert "td3_baseline" not in planned and "scratch_baseline" not in planned
    assert {rule for rule in planned if rule.startswith("panel_")} == {"panel_HalfCheetah_v5_31_bc"}  # its own


@pytest.mark.study
def test_changing_an_experts_candidates_reruns_only_the_levels_it_can_affect(smoke_study, smoke):
    """A seed appended to the candidates, or the candidates cut to the ones tried (`seeds: [0, 1]` -> `seed: 0`
    where seed 0 made the experts), or a larger budget, cannot make another candidate's run an expert: nothing
    reruns (it re-planned every level of the env: 2 experts, 2 rollouts, 2 BC, 40 pretrainings, 72 runs). A new
    candidate put before the expert's seed may: that level's expert, and what is built on it, reruns."""
    env = "HalfCheetah-v5"
    candidates = smoke["envs"][env]["expert"]["seeds"]
    used = {level: yaml.safe_load((smoke_study / grid.recorded_config(grid.EXPERT_DIR.format(env=env, level=level))
                                   ).read_text())["arguments"] for level in grid.levels(smoke, env)}
    fresh = max(candidates) + 1
    for change in ([*candidates, fresh], None):
        config = copy.deepcopy(smoke)
        if change is None:  # the longest run's candidates and a raised budget
            tried = max((a["candidates"] for a in used.values()), key=len)
            config["envs"][env]["expert"].update(seeds=[c["seed"] for c in tried], max_steps=80000)
        else:
            config["envs"][env]["expert"]["seeds"] = change
        assert _planned(smoke_study, config) == {}, change
    config = copy.deepcopy(smoke)
    config["envs"][env]["expert"]["seeds"] = [fresh, *candidates]
    planned = _planned(smoke_study, config)
    assert planned["train_expert"] == len(used) and planned["rollout"] == len(used)


@pytest.mark.study
def test_a_study_without_diagnostics_builds_without_their_tables(smoke_study, smoke, tmp_path):
    """`diagnostics: {envs: []}`: no diagnose job, no diagnostics table or figure, and the study still builds
    (it failed with `No objects to concatenate` in diagnostics_tables)."""
    config = copy.deepcopy(smoke)
    config["diagnostics"]["envs"] = []
    study_copy(smoke_study, tmp_path)
    planned = _planned(tmp_path, config)
    assert not set(planned) & {"diagnose", "diagnostics_tables", "diagnostic_figures", "diagnostic_fig7"}
    snakemake(tmp_path, "-j2", "--configfile", str(tmp_path / "changed.yaml"))
    assert not (tmp_path / grid.DIAGNOSTICS_DIR).exists()
    findings = pd.read_parquet(tmp_path / grid.FINDINGS)
    assert "g" not in set(findings["claim"]) and {"a", "c", "d"} <= set(findings["claim"])


# --- 3. out-of-range settings ------------------------------------------------------------------------------
@pytest.mark.parametrize("edit, key", [
    (lambda c: c["methods"]["ccl_pqd"].update(alphas=[0.0]), "config.methods.ccl_pqd.alphas[0]"),
    (lambda c: c["methods"]["ccl_pqd"].update(alphas=[-0.01]), "config.methods.ccl_pqd.alphas[0]"),
    (lambda c: c["methods"]["ccl_pqd"].update(alphas=[0.01, 1.5]), "config.methods.ccl_pqd.alphas[1]"),
    (lambda c: c["methods"]["bc_policy_penalty"].update(alphas=[2.0]), "config.methods.bc_policy_penalty.alphas[0]"),
    (lambda c: c["methods"]["grad_clip"].update(alphas=[0.0]), "config.methods.grad_clip.alphas[0]"),
    (lambda c: c["methods"]["lr_reduction"].update(alphas=[-1.0]), "config.methods.lr_reduction.alphas[0]"),
    (lambda c: c["methods"]["bc_q_penalty"].update(alphas=[-3e-3]), "config.methods.bc_q_penalty.alphas[0]"),
    (lambda c: c["td3"].update(actor_lr=math.nan), "config.td3.actor_lr: must be a finite number"),
    (lambda c: c["td3"].update(critic_lr=math.inf), "config.td3.critic_lr: must be a finite number"),
    (lambda c: c["td3"].update(discount=math.nan), "config.td3.discount: must be a finite number"),
    (lambda c: c["methods"]["ccl_pqd"].update(alphas=[math.nan]), "config.methods.ccl_pqd.alphas[0]: must be finite"),
])
def test_out_of_range_settings_are_refused_naming_the_key(smoke, edit, key):
    edit(smoke)
    with pytest.raises(study_config.ConfigError) as info:
        study_config.validate(smoke)
    assert key.replace(": must be finite", ": must be a finite number") in str(info.value)


def test_yaml_nan_and_inf_are_refused_before_any_job(smoke, tmp_path):
    text = SMOKE_CONFIG.read_text().replace("actor_lr: 3.0e-4", "actor_lr: .nan", 1)
    path = tmp_path / "nan.yaml"
    path.write_text(text)
    result = snakemake(tmp_path, "-n", "-j1", "--configfile", str(path), check=False)
    assert result.returncode != 0 and "config.td3.actor_lr: must be a finite number" in result.stdout + result.stderr
    assert not (tmp_path / "data").exists()


def test_every_alpha_method_declares_its_domain():
    for name, method in methods.registry().items():
        if method.alpha is not None:
            assert method.alpha_domain, f"{name} does not declare the values its α may take"


# --- 4. two α values never share a path --------------------------------------------------------------------
def test_close_alphas_get_distinct_exact_paths(smoke, tmp_path):
    smoke["methods"]["ccl_pqd"]["alphas"] = [0.01, 0.0100000001]
    config = study_config.validate(smoke)
    tags = grid.alpha_tags(config, "ccl_pqd")
    assert tags == ["0.01", "0.0100000001"] and [float(t) for t in tags] == [0.01, 0.0100000001]
    runs = [k for k in grid.warmstart_runs(config) if k.method == "ccl_pqd"]
    panels = {(k.env, k.level, k.source) for k in runs}
    assert len({k.curve for k in runs}) == len(runs) == 2 * len(panels) * len(config["seeds"])
    planned = _planned(tmp_path, config)
    assert planned["warmstart"] == len(grid.warmstart_runs(config))


# --- 5. aggregation checks what it reads -------------------------------------------------------------------
@pytest.mark.study
def test_a_curve_copied_to_another_runs_path_is_refused(smoke_study, smoke_config, tmp_path, monkeypatch):
    from wsrl.stages import aggregate

    study_copy(smoke_study, tmp_path, "runs", "td3")
    monkeypatch.chdir(tmp_path)
    ws_td3, ccl = (next(k for k in grid.warmstart_runs(smoke_config) if k.method == m) for m in ("ws_td3", "ccl_pqd"))
    shutil.copy(ws_td3.curve, ccl.curve)
    with pytest.raises(CheckpointError, match=rf"run curve {ccl.curve} holds method = \['ws_td3'\]"):
        aggregate.run(smoke_config)
    shutil.copy(Path(smoke_study) / ccl.curve, ccl.curve)
    other_seed = grid.RunKey(ccl.env, ccl.level, ccl.source, ccl.method, ccl.alpha, 1 - ccl.seed)
    shutil.copy(other_seed.curve, ccl.curve)
    with pytest.raises(CheckpointError, match=rf"run curve {ccl.curve} holds seed"):
        aggregate.run(smoke_config)


@pytest.mark.study
def test_a_curve_made_by_hand_with_other_settings_is_refused_naming_the_setting(smoke_study, smoke_config, tmp_path,
                                                                                  monkeypatch):
    """`python -m wsrl warmstart ... --config smoke.yaml other.yaml` replaces a run's curve; Snakemake then plans
    only the results. aggregate compares the curve's recorded settings with this config's and refuses."""
    from wsrl.stages import aggregate

    study_copy(smoke_study, tmp_path, "runs")
    key = next(k for k in grid.warmstart_runs(smoke_config) if k.method == "ccl_pqd" and k.env == "HalfCheetah-v5")
    other = copy.deepcopy(smoke_config)
    other["methods"]["ccl_pqd"]["noise_samples"] = 60
    result = _wsrl(tmp_path, other, "warmstart", "--env", key.env, "--level", key.level, "--source", key.source,
                   "--method", key.method, "--alpha", key.alpha, "--seed", str(key.seed))
    assert result.returncode == 0, result.stderr
    monkeypatch.chdir(tmp_path)
    with pytest.raises(CheckpointError, match=rf"run curve {key.curve} was made with other settings than this "
                                              r"config's \(method.noise_samples: 60 -> \d+") as info:
        aggregate.run(smoke_config)
    # the command that rebuilds it (a plain snakemake plans only the aggregation again)
    assert f"snakemake --forcerun warmstart {key.curve}" in str(info.value)


@pytest.mark.study
def test_a_bc_actor_rebuilt_by_hand_with_other_settings_is_refused_naming_the_setting(smoke_study, smoke_config,
                                                                                     tmp_path):
    """The issue's probe: `python -m wsrl bc ... --config smoke.yaml bc50.yaml` replaced the BC actor, and 12
    pretrainings and 18 runs were rebuilt from it without a word (R_0 moved from 11.3 to 46.9)."""
    study_copy(smoke_study, tmp_path, "bc", "pretrain")
    key = next(k for k in grid.warmstart_runs(smoke_config) if k.method == "ws_td3" and k.env == "HalfCheetah-v5")
    other = copy.deepcopy(smoke_config)
    other["bc"]["steps"] = 50
    assert _wsrl(tmp_path, other, "bc", "--env", key.env, "--level", key.level).returncode == 0
    result = _wsrl(tmp_path, smoke_config, "pretrain", "--env", key.env, "--level", key.level, "--source", key.source,
                   "--pretrain", key.pretrain, "--seed", str(key.seed))
    actor = grid.BC_ACTOR.format(env=key.env, level=key.level)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert (f"BC actor {actor} was made with other settings than this config's (steps: 50 -> "
            f"{smoke_config['bc']['steps']}") in result.stderr, result.stderr
    assert f"snakemake --forcerun bc {actor}" in result.stderr


@pytest.mark.study
@pytest.mark.parametrize("kind", ["expert", "demonstrations", "BC actor", "BC actor of dataset source"])
def test_every_input_made_with_other_settings_is_refused_by_the_stage_that_reads_it(smoke_study, smoke_config,
                                                                                   tmp_path, kind):
    """Each input a stage reads carries the settings its stage recorded; a file made with another config's (here:
    its record says so) is refused by name, with the setting, whatever reads it."""
    study_copy(smoke_study, tmp_path, "experts", "demos", "bc", "bc_sources", "pretrain")
    env, level = "HalfCheetah-v5", "5"
    directory, downstream = {
        "expert": (grid.EXPERT_DIR.format(env=env, level=level), ("rollout", "--env", env, "--level", level)),
        "demonstrations": (grid.DEMOS_DIR.format(env=env, level=level), ("bc", "--env", env, "--level", level)),
        "BC actor": (grid.BC_DIR.format(env=env, level=level),
                     ("pretrain", "--env", env, "--level", level, "--source", "bc", "--pretrain", "actor", "--seed",
                      "0")),
        "BC actor of dataset source": (
            grid.BC_SOURCE_DIR.format(env="LunarLanderContinuous-v3", source="lander_demos"),
            ("pretrain", "--env", "LunarLanderContinuous-v3", "--level", "external", "--source", "lander_demos",
             "--pretrain", "actor", "--seed", "0"))}[kind]
    record = tmp_path / grid.recorded_config(directory)
    content = yaml.safe_load(record.read_text())
    content["settings"]["torch_threads"] = 7  # a setting every stage records
    record.write_text(yaml.safe_dump(content))
    result = _wsrl(tmp_path, smoke_config, *downstream)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert f"{kind} " in result.stderr and "was made with other settings than this config's (torch_threads: 7 -> 1" \
        in result.stderr and str(grid.recorded_config(directory)) in result.stderr, result.stderr


@pytest.mark.study
def test_diverged_runs_are_no_evidence_in_any_table(smoke_study, smoke, tmp_path, monkeypatch):
    """ppo_ws with lr 1e30: every PPO run diverges at the first policy update. The findings said claim f was
    supported, run_metrics said recovered with a drop of 0, comparisons P(improvement) 1."""
    from wsrl.stages import aggregate, findings, warmstart

    config = copy.deepcopy(smoke)
    config["methods"]["ppo_ws"]["lr"] = 1e30
    config["diagnostics"]["envs"] = []  # (this copy has no diagnostics tables; claim g is not at stake)
    config = study_config.validate(config)
    study_copy(smoke_study, tmp_path, "runs")
    monkeypatch.chdir(tmp_path)
    ppo = [k for k in grid.warmstart_runs(config) if k.method == "ppo_ws"]
    for key in ppo:
        warmstart.warmstart(config, key.env, key.level, key.source, key.method, key.alpha, key.seed)
        assert pd.read_parquet(key.curve)["diverged_at"].notna().all()
    aggregate.run(config)
    runs = pd.read_parquet(grid.RUN_METRICS)
    mine = runs[runs["method"] == "ppo_ws"]
    assert len(mine) == len(ppo) and mine["diverged_at"].notna().all()
    assert mine["max_drop"].isna().all() and mine["recovered"].isna().all() and mine["recovery_steps"].isna().all()
    comparisons = pd.read_parquet(grid.COMPARISONS)
    paired = comparisons[comparisons["method"] == "ppo_ws"]
    assert (paired["n_pairs"] == 0).all() and paired["prob_improvement"].isna().all()
    assert (paired["n_diverged"] == len(config["methods"]["ppo_ws"].get("seeds", config["seeds"]))).all()
    findings.run(config)
    table = pd.read_parquet(grid.FINDINGS)
    f = table[table["claim"] == "f"]
    assert len(f) and (f["verdict"] == "inconclusive").all() and (f["n_diverged"] > 0).all()
    assert f["notes"].str.contains("diverged run").all()
    assert "diverged run(s) left out" in Path(grid.FINDINGS_MD).read_text()


@pytest.mark.study
def test_a_curve_of_a_shorter_run_is_refused(smoke_study, smoke_config, tmp_path, monkeypatch):
    from wsrl.stages import aggregate

    study_copy(smoke_study, tmp_path, "runs", "td3")
    monkeypatch.chdir(tmp_path)
    key = grid.warmstart_runs(smoke_config)[0]
    curve = pd.read_parquet(key.curve)
    curve[curve["step"] < 1800].to_parquet(key.curve, index=False)
    with pytest.raises(CheckpointError, match=rf"run curve {key.curve} ends at step 1500"):
        aggregate.run(smoke_config)


# --- 6. silent corruption ------------------------------------------------------------------------------------
def test_checkpoints_carry_a_checksum_verified_on_load(tmp_path):
    path = tmp_path / "ckpt.pt"
    save_torch({"rows": torch.arange(100_000, dtype=torch.float32), "step": 3}, path)
    assert load_torch(path, required=("rows", "step"))["step"] == 3
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01  # inside the tensor's bytes
    path.write_bytes(bytes(data))
    torch.load(path, weights_only=True)  # torch itself reads it without complaint
    with pytest.raises(CheckpointError, match=rf"{path} is corrupt or was replaced: its bytes do not match the "
                                              rf"checksum written beside it \({path}.sha256\); it was not read"):
        load_torch(path)
    sidecar(path).unlink()  # a file written before the checksums beside files: its content's checksum still holds
    with pytest.raises(CheckpointError, match=rf"{path} is corrupt: its content does not match"):
        load_torch(path)
    torch.save({"rows": torch.zeros(3)}, path)
    with pytest.raises(CheckpointError, match=rf"{path} carries no checksum"):
        load_torch(path)


class _Marker:
    """A pickle that runs `touch <marker>` when it is unpickled (as torch.load(weights_only=False) would)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _malicious(path: Path, marker: Path, with_sidecar: bool) -> None:
    """Replace a study file by a torch.save'd pickle that runs code, with a matching checksum beside it or none."""
    torch.save({"run": _Marker(marker), "content_sha256": "0" * 64}, path)
    if with_sidecar:
        sidecar(path).write_text(file_sha256(path) + "\n")
    else:
        sidecar(path).unlink(missing_ok=True)


@pytest.mark.study
@pytest.mark.parametrize("kind", ["resume state", "resume buffer chunk", "pretraining checkpoint", "BC actor",
                                  "expert snapshot"])
def test_no_study_file_runs_code_when_it_is_read(smoke_study, smoke_config, tmp_path, kind):
    """A pickle that would run code, put where the study reads its own files (a colleague's .resume/, a shared
    filesystem, a downloaded expert), is refused by name and never runs, with a checksum beside it or without."""
    study_copy(smoke_study, tmp_path, "runs", "pretrain", "bc", "experts")
    config = copy.deepcopy(smoke_config)
    config["resume"]["every_steps"] = 100
    key = next(k for k in grid.warmstart_runs(config) if k.method == "ws_td3_q" and k.env == "HalfCheetah-v5")
    args = ("warmstart", "--env", key.env, "--level", key.level, "--source", key.source, "--method", key.method,
            "--alpha", key.alpha, "--seed", str(key.seed))
    resume = tmp_path / key.directory / ".resume"
    if kind.startswith("resume"):  # a run stopped after its first save leaves a state and a buffer chunk
        path = tmp_path / "config-under-test.yaml"
        path.write_text(yaml.safe_dump(config))
        process = subprocess.Popen([sys.executable, "-m", "wsrl", *args, "--config", str(path)], cwd=tmp_path,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while not (resume / "state.pt").exists() and process.poll() is None:
            time.sleep(0.02)
        process.send_signal(signal.SIGTERM)
        process.wait()
    target = {"resume state": resume / "state.pt", "resume buffer chunk": resume / "buffer-0.pt",
              "pretraining checkpoint": tmp_path / key.pretrain_checkpoint,
              "BC actor": tmp_path / grid.BC_ACTOR.format(env=key.env, level=key.level),
              "expert snapshot": tmp_path / grid.snapshot_path(key.env, key.level)}[kind]
    assert target.is_file()
    if kind == "expert snapshot":  # (a warm start reads the expert's critic from its pretraining: rollout reads it)
        args = ("rollout", "--env", key.env, "--level", key.level)
    for with_sidecar in (True, False):
        marker = tmp_path / f"marker-{with_sidecar}"
        _malicious(target, marker, with_sidecar)
        result = _wsrl(tmp_path, config, *args)
        assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
        assert str(target.relative_to(tmp_path)) in result.stderr and "refused without running them" in result.stderr
        assert not marker.exists(), "the file's code ran"


@pytest.mark.study
def test_a_flipped_byte_in_a_pretraining_checkpoint_fails_the_run_naming_the_file(smoke_study, smoke_config,
                                                                                  tmp_path):
    study_copy(smoke_study, tmp_path, "runs", "pretrain")
    key = next(k for k in grid.warmstart_runs(smoke_config) if k.method == "ws_td3")
    path = tmp_path / key.pretrain_checkpoint
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    result = _wsrl(tmp_path, smoke_config, "warmstart", "--env", key.env, "--level", key.level, "--source",
                   key.source, "--method", key.method, "--alpha", key.alpha, "--seed", str(key.seed))
    assert result.returncode == 1
    assert f"pretraining checkpoint {key.pretrain_checkpoint}" in result.stderr and "Traceback" not in result.stderr


# --- 7. messages, not tracebacks ------------------------------------------------------------------------------
def test_an_unknown_method_in_a_scripted_envs_list_names_the_key(smoke):
    smoke["envs"]["FetchPush-v4"]["methods"].append("ccl_pqdd")
    with pytest.raises(study_config.ConfigError, match=r"config.envs.FetchPush-v4.methods\[\d\]: 'ccl_pqdd'"):
        study_config.validate(smoke)


@pytest.mark.parametrize("args, message", [
    (["pretrain", "--env", "HalfCheetah-v5", "--level", "5", "--source", "bc", "--pretrain", "bogus", "--seed", "0"],
     "--pretrain bogus: HalfCheetah-v5 is configured with actor"),
    (["warmstart", "--env", "HalfCheetah-v5", "--level", "5", "--source", "bc", "--method", "ws_td3", "--alpha",
      "none", "--seed", "7"], "--seed 7: HalfCheetah-v5 is configured with 0, 1"),
    (["scratch-baseline", "--method", "sac", "--env", "HalfCheetah-v5", "--seed", "9"],
     "--seed 9: HalfCheetah-v5 is configured with 0, 1"),
    (["scratch-baseline", "--method", "ws_sac", "--env", "HalfCheetah-v5", "--seed", "0"],
     "--method ws_sac: HalfCheetah-v5 is configured with ddpg, sac, td3"),  # (the file lists methods sorted)
    (["td3-baseline", "--env", "HalfCheetah-v5", "--seed", "9"], "--seed 9: HalfCheetah-v5 is configured with 0, 1"),
    (["train-expert", "--env", "HalfCheetah-v5", "--level", "7"], "--level 7: HalfCheetah-v5 is configured with 5, 30"),
])
def test_bad_stage_arguments_get_a_message(smoke, tmp_path, args, message):
    result = _wsrl(tmp_path, smoke, *args)
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


@pytest.mark.study
def test_a_checkpoint_missing_an_inner_key_names_the_file(smoke_study, smoke_config, tmp_path):
    study_copy(smoke_study, tmp_path, "runs", "pretrain")
    key = next(k for k in grid.warmstart_runs(smoke_config) if k.method == "ws_td3")
    checkpoint = load_torch(tmp_path / key.pretrain_checkpoint)
    del checkpoint["run"]["buffer"]
    save_torch(checkpoint, tmp_path / key.pretrain_checkpoint)
    result = _wsrl(tmp_path, smoke_config, "warmstart", "--env", key.env, "--level", key.level, "--source",
                   key.source, "--method", key.method, "--alpha", key.alpha, "--seed", str(key.seed))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert key.pretrain_checkpoint in result.stderr and "'buffer'" in result.stderr


def _mount_tmpfs(where: Path, options: str) -> None:
    if os.geteuid() != 0:
        pytest.skip("mounting a small or read-only filesystem needs root (CI runs as root)")
    where.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], check=True)


@pytest.fixture
def mounts():
    mounted: list[Path] = []
    yield mounted
    for where in mounted:
        subprocess.run(["umount", str(where)], check=False)


@pytest.mark.study
@pytest.mark.parametrize("options, message", [
    ("ro,size=1m", "cannot write results/curves.parquet: directory results is not writable"),
    ("size=8k", "cannot write results/curves.parquet: no space left on device"),
], ids=["read-only", "full"])
def test_an_output_that_cannot_be_written_is_named_with_the_reason(smoke_study, smoke_config, tmp_path, mounts,
                                                                   options, message):
    study_copy(smoke_study, tmp_path)
    _mount_tmpfs(tmp_path / "results", options)
    mounts.append(tmp_path / "results")
    result = _wsrl(tmp_path, smoke_config, "aggregate")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert message in result.stderr
    assert not list((tmp_path / "results").iterdir()), "no temp file is left behind"


def test_a_full_disk_under_a_checkpoint_is_named(tmp_path, mounts):
    _mount_tmpfs(tmp_path / "small", "size=64k")
    mounts.append(tmp_path / "small")
    path = tmp_path / "small" / "checkpoint.pt"
    with pytest.raises(OutputError, match=rf"cannot write {path}: no space left on device"):
        save_torch({"rows": torch.zeros(100_000)}, path)
    assert not list(path.parent.iterdir())


@pytest.mark.parametrize("options, message", [
    ("size=256k", "no space left on device"), ("ro,size=1m", "is not writable (Read-only file system)")],
    ids=["full", "read-only"])
def test_a_dataset_export_to_a_full_or_read_only_disk_is_named_not_a_crash(tmp_path, mounts, options, message):
    """rollout's Minari export onto a full disk segfaulted (exit 139, 225 lines of h5py tracebacks) and left its
    temp dir behind; onto a read-only one it ended in a raw OSError."""
    from wsrl import minari_io
    from wsrl.envs import make_env

    rng = np.random.default_rng(0)
    n, steps = 2000, 100
    arrays = {"obs": rng.standard_normal((n, 17)).astype(np.float32),
              "next_obs": rng.standard_normal((n, 17)).astype(np.float32),
              "action": rng.uniform(-1, 1, (n, 6)).astype(np.float32), "reward": np.zeros(n, np.float32),
              "terminated": np.zeros(n, bool), "truncated": np.tile(np.r_[np.zeros(steps - 1, bool), True], n // steps),
              "episode": np.repeat(np.arange(n // steps), steps)}
    _mount_tmpfs(tmp_path / "small", options)
    mounts.append(tmp_path / "small")
    target = tmp_path / "small" / "expert-5-v0"
    code = ("import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from wsrl import minari_io; "
            "from wsrl.envs import make_env; a = dict(np.load(sys.argv[2]));"
            "minari_io.write_dataset(a, make_env('HalfCheetah-v5', 100), 'HalfCheetah-v5', '5', 'a test', sys.argv[3], "
            "0.0, 1.0)")
    np.savez(tmp_path / "arrays.npz", **arrays)
    result = subprocess.run([sys.executable, "-c", code, str(REPO), str(tmp_path / "arrays.npz"), str(target)],
                            capture_output=True, text=True)  # (its own process: a segfault must not take pytest)
    assert result.returncode == 1 and result.returncode != -11, result.stderr[-2000:]
    assert f"OutputError: cannot write {target}" in result.stderr and message in result.stderr, result.stderr[-2000:]
    assert not list((tmp_path / "small").iterdir()), "no temp dir is left behind"
    del minari_io, make_env


def test_json_reports_are_valid_json_whatever_the_numbers(tmp_path):
    path = tmp_path / "bc.json"
    save_json({"return_mean": math.nan, "success_rate": math.inf, "ok": 1.5}, path)
    text = path.read_text()
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not JSON")) == {
        "return_mean": None, "success_rate": None, "ok": 1.5}
    assert np.isfinite(json.loads(text)["ok"])


# --- 6. an expert seed that cannot reach its level: the next candidate, and a plateau stopped early ---------
def _candidates_config(smoke: dict, seeds: list[int], level: float, max_steps: int, plateau: int | None = None):
    config = copy.deepcopy(smoke)
    config["envs"] = {"HalfCheetah-v5": {**config["envs"]["HalfCheetah-v5"], "methods": ["ws_td3"]}}
    expert = config["envs"]["HalfCheetah-v5"]["expert"]
    expert.pop("seed", None)
    expert.update(seeds=seeds, levels=[level], max_steps=max_steps)
    config["envs"]["HalfCheetah-v5"].pop("level_methods", None)  # (the smoke study's level-30 subset)
    if plateau is not None:
        expert["plateau_evaluations"] = plateau
    config["diagnostics"]["envs"] = []
    return config


def _candidate_rows(workdir: Path, level: str, seed: int) -> list[dict]:
    """The evaluations a stopped candidate's kept state holds: the run's own numbers, on any machine."""
    state = load_torch(workdir / grid.expert_candidate_dir("HalfCheetah-v5", level, seed) / ".resume" / "state.pt")
    return state["rows"]


def test_a_level_one_seed_cannot_reach_is_the_next_candidates(smoke, tmp_path):
    """Constructed to hold on any CPU: within a budget of at most td3.random_steps no update happens, so every
    evaluation of a candidate is its untrained policy's return. A first try at a level no run reaches gives each
    seed's; the level half way between them is one the lower seed cannot reach and the higher one passes at step 0.
    The expert is then the second candidate's run, its provenance says why the first was passed over, and no
    candidate's state is left."""
    budget = 2 * smoke["evaluation"]["every_steps"]
    assert budget <= smoke["td3"]["random_steps"]  # no update within the budget: the construction's premise
    probe = _candidates_config(smoke, seeds=[0, 1], level=100_000, max_steps=budget)
    assert _wsrl(tmp_path, probe, "train-expert", "--env", "HalfCheetah-v5", "--level", "100000").returncode == 1
    untrained = {}
    for seed in (0, 1):
        rows = _candidate_rows(tmp_path, "100000", seed)
        assert len({row["return_mean"] for row in rows}) == 1 and rows[-1]["step"] == budget  # the same policy
        untrained[seed] = rows[0]["return_mean"]
    low, high = sorted(untrained, key=untrained.get)
    assert untrained[high] - untrained[low] > 0.2, untrained  # two seeds' untrained policies differ
    level = round((untrained[low] + untrained[high]) / 2, 1)
    tag = grid.format_number(level)
    workdir = tmp_path / "candidates"
    workdir.mkdir()
    config = _candidates_config(smoke, seeds=[low, high], level=level, max_steps=budget)
    result = _wsrl(workdir, config, "train-expert", "--env", "HalfCheetah-v5", "--level", tag)
    assert result.returncode == 0, result.stderr
    assert (f"seed {low}: stopped by the budget at step {budget}, best evaluation return {untrained[low]:.1f} at "
            f"step 0; trying the next candidate") in result.stdout, result.stdout[-2000:]
    assert f"reached level {tag} with seed {high} at step 0" in result.stdout
    snapshot = torch.load(workdir / grid.snapshot_path("HalfCheetah-v5", tag), weights_only=False)
    assert snapshot["seed"] == high and snapshot["return_mean"] == untrained[high] >= level
    # saved where it reached the level, before any step: the agent as it was and an empty buffer
    buffer = torch.load(workdir / grid.snapshot_buffer_path("HalfCheetah-v5", tag), weights_only=False)
    assert snapshot["step"] == 0 and buffer["rows"].shape[0] == 0
    recorded = yaml.safe_load((workdir / grid.recorded_config(grid.EXPERT_DIR.format(env="HalfCheetah-v5",
                                                                                     level=tag))).read_text())
    assert recorded["arguments"]["seed"] == high
    assert [(c["seed"], c["stopped"]) for c in recorded["arguments"]["candidates"]] == [(low, "budget"),
                                                                                        (high, "reached")]
    curve = pd.read_parquet(workdir / grid.EXPERT_CURVE.format(env="HalfCheetah-v5", level=tag))
    assert (curve["seed"] == high).all() and curve["step"].iloc[-1] == snapshot["step"] == 0
    passed_over, used = recorded["arguments"]["candidates"]  # each candidate's training time is on record
    assert passed_over["wall_seconds"] > 0 and used["wall_seconds"] == curve["wall_seconds"].iloc[-1]
    report = subprocess.run([sys.executable, str(REPO / "benchmarks" / "expert_runs.py"), "--workdir", str(workdir),
                             "--config", str(workdir / "config-under-test.yaml")],
                            capture_output=True, text=True, check=True).stdout  # docs/runtimes.md' table
    assert re.search(rf"\| HalfCheetah-v5 \| {re.escape(tag)} \| {low} \| budget \| {budget:,} \| .* \|\n"
                     rf"\| HalfCheetah-v5 \| {re.escape(tag)} \| {high} \| reached \| 0 \| ", report), report
    assert not any((workdir / grid.EXPERT_DIR.format(env="HalfCheetah-v5", level=tag)).glob("seed*"))


def test_the_plateau_rule_with_a_minimum_gain_is_not_held_off_by_noise():
    """Hand-built evaluations like Hopper-v5 seed 0's (docs/runtimes.md): a climb to 315 at 75K, 377 at 100K,
    then noise on the plateau with a slightly higher best, 386 at 210K. Any new best restarts the count
    (min_gain 0: no stop by 300K with 30 evaluations of 5K); with a gain of 5% of the 2,000 level (100) the
    last progress is 315 at 75K, so it stops at 225K. A real climb (+150) restarts it."""
    from wsrl.stages.train_expert import _progress

    steps = range(0, 300_001, 5_000)
    plateau = {s: 100.0 + s / 500 if s < 75_000 else 377.0 if s == 100_000 else 386.0 if s == 210_000
               else 300.0 + (s % 20_000) / 1_000 for s in steps}
    rows = [{"step": s, "return_mean": r} for s, r in plateau.items()]
    strict = _progress(rows, 2000, 30, 5_000, 25_000)
    assert strict["plateau_at"] is None and (strict["best"], strict["best_step"]) == (386.0, 210_000)
    gained = _progress(rows, 2000, 30, 5_000, 25_000, min_gain=100)
    assert gained["plateau_at"] == 225_000 and (gained["best"], gained["best_step"]) == (386.0, 210_000)
    # A state saved under a looser rule holds rows past this rule's stop: they are not read (a fresh run's outcome).
    later = [{**row, "return_mean": 500.0} if row["step"] == 260_000 else row for row in rows]
    resumed = _progress(later, 2000, 30, 5_000, 25_000, min_gain=100)
    assert (resumed["plateau_at"], resumed["best"], resumed["stop"]["step"]) == (225_000, 386.0, 225_000)
    # Below the untrained policy's return (Ant stands still for ~1,000) there is no plateau: the learner is
    # climbing out of its first drop, and only the budget stops it; once past it, the count starts there.
    standing = [{**row, "return_mean": 1000.0} if row["step"] <= 25_000 else row for row in rows]
    assert _progress(standing, 2000, 30, 5_000, 25_000, min_gain=100)["plateau_at"] is None
    past = [{**row, "return_mean": 1010.0} if row["step"] == 150_000 else row for row in standing]
    assert _progress(past, 2000, 30, 5_000, 25_000, min_gain=100)["plateau_at"] == 300_000
    climbing = [{**row, "return_mean": 530.0} if row["step"] == 200_000 else row for row in rows]
    assert _progress(climbing, 2000, 30, 5_000, 25_000, min_gain=100)["plateau_at"] is None  # 200K + 150K > 300K


def test_a_plateau_gain_without_a_plateau_rule_is_refused(smoke):
    config = _candidates_config(smoke, seeds=[0, 1], level=10, max_steps=6000)
    config["envs"]["HalfCheetah-v5"]["expert"]["plateau_min_gain"] = 0.05
    with pytest.raises(study_config.ConfigError, match=r"config.envs.HalfCheetah-v5.expert.plateau_min_gain"):
        study_config.validate(config)


def test_a_plateaued_seed_is_stopped_early_naming_its_best_return_and_step(smoke, tmp_path):
    """A plateau that must fire, on any CPU: with the level out of reach at smoke size (100,000) and a minimum gain
    of 5% of it (5,000), the learner's first evaluation above its untrained policy's return is the last progress,
    so with plateau_evaluations 5 the candidate stops five evaluations after it, wherever training takes it. The
    step, best return and best step of the message are the run's own, read from its kept state; a rerun continues
    that state and stops there again."""
    plateau, every = 5, smoke["evaluation"]["every_steps"]
    config = _candidates_config(smoke, seeds=[1], level=100_000, max_steps=40000, plateau=plateau)
    config["envs"]["HalfCheetah-v5"]["expert"]["plateau_min_gain"] = 0.05
    args = ("train-expert", "--env", "HalfCheetah-v5", "--level", "100000")
    first = _wsrl(tmp_path, config, *args)
    assert first.returncode == 1, first.stderr
    rows = _candidate_rows(tmp_path, "100000", 1)
    untrained = max(row["return_mean"] for row in rows if row["step"] <= smoke["td3"]["random_steps"])
    beaten = next(row["step"] for row in rows if row["step"] > smoke["td3"]["random_steps"]
                  and row["return_mean"] > untrained)
    stop = beaten + plateau * every
    assert rows[-1]["step"] == stop < 40000  # no evaluation past the stop
    best = max(rows, key=lambda row: row["return_mean"])  # (max takes the first of equal returns)
    best_return = re.escape(f"{best['return_mean']:.1f}")
    message = (rf"level\(s\) \['100000'\] not reached within config.envs.HalfCheetah-v5.expert.max_steps = 40000 "
               rf"steps by candidate seed\(s\) \[1\] \(seed 1: stopped by a plateau at step {stop}, best evaluation "
               rf"return {best_return} at step {best['step']}\); raise max_steps, raise plateau_evaluations")
    assert re.search(message, first.stderr), first.stderr
    again = _wsrl(tmp_path, config, *args)
    assert again.returncode == 1 and re.search(message, again.stderr), again.stderr
    assert f"resuming from step {stop}" in again.stdout


def test_collecting_diagnostics_of_an_empty_diagnostics_list_names_the_setting(smoke, tmp_path):
    """`snakemake --until diagnostics_tables` with `diagnostics: {envs: []}` ended in pandas' "No objects to
    concatenate" traceback."""
    config = copy.deepcopy(smoke)
    config["diagnostics"]["envs"] = []
    result = _wsrl(tmp_path, config, "diagnostics-tables")
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert "no run to diagnose: config.diagnostics.envs (or .seeds) is empty" in result.stderr
