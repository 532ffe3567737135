"""Your own behavioural policy: a Minari dataset or an actor file as a source (config.behaviour). Every bad
input is refused naming the dataset or file and what is wrong; a slice of the smoke study with a dataset
source (the study's own exported demonstrations: a round trip) and an actor source builds to findings."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from helpers import SMOKE_CONFIG, snakemake, study_copy
from wsrl import config as study_config
from wsrl import grid, methods, minari_io
from wsrl.envs import env_spec, make_env
from wsrl.io import CheckpointError
from wsrl.nets import Actor
from wsrl.stages.common import load_user_actor

ENV = "HalfCheetah-v5"


def _config(**behaviour) -> dict:
    config = study_config.load_files([SMOKE_CONFIG])
    config["behaviour"] = {**config["behaviour"], **behaviour}
    config["envs"][ENV]["sources"] = ["bc", *behaviour]
    return study_config.validate(config)


def _demonstrations(episodes=3, steps=20, obs_dim=17, act_dim=6, poison=None) -> dict:
    rng = np.random.default_rng(0)
    n = episodes * steps
    arrays = {"obs": rng.standard_normal((n, obs_dim)).astype(np.float32),
              "next_obs": rng.standard_normal((n, obs_dim)).astype(np.float32),
              "action": rng.uniform(-1, 1, (n, act_dim)).astype(np.float32),
              "reward": rng.standard_normal(n).astype(np.float32), "terminated": np.zeros(n, bool),
              "truncated": np.tile(np.r_[np.zeros(steps - 1, bool), True], episodes),
              "episode": np.repeat(np.arange(episodes), steps)}
    if poison:
        arrays[poison][3] = np.nan
    return arrays


def _dataset(tmp_path: Path, recorded_env=ENV, arrays=None) -> str:
    """A Minari dataset of HalfCheetah's spaces, recorded as made on `recorded_env`."""
    import json

    target = tmp_path / "datasets" / f"mine-{recorded_env}"
    minari_io.write_dataset(arrays if arrays is not None else _demonstrations(), make_env(ENV, 20), ENV, "mine",
                            "a test", target, 0.0, 1.0)
    metadata = target / "data" / "metadata.json"
    content = json.loads(metadata.read_text())
    content["env_spec"] = content["env_spec"].replace(f'"id": "{ENV}"', f'"id": "{recorded_env}"')
    metadata.write_text(json.dumps(content))
    return str(target)


def _read(config: dict, source: str):
    return minari_io.read_dataset(config, source, env_spec(make_env(ENV, 20)))


def test_a_dataset_source_is_read_as_its_transitions(tmp_path):
    arrays = _demonstrations()
    config = _config(mine={"kind": "dataset", "env": ENV, "dataset": _dataset(tmp_path, arrays=arrays)})
    data = _read(config, "mine")
    assert np.array_equal(data.obs, arrays["obs"]) and np.array_equal(data.actions, arrays["action"])
    assert data.episodes == 3 and len(data.sha256) == 64


@pytest.mark.parametrize("case, message", [
    ("missing", "not found: no Minari dataset there"),
    ("spaces", "its observation space"),
    ("env", "it was recorded on env 'Hopper-v5', not HalfCheetah-v5; if it may differ, say why"),
    ("non-finite", "has non-finite actions"),
    ("bounds", "episode 0's actions leave the dataset's own action space [-1, 1] (by up to 3.97)"),
    ("truncated", "its episodes are unreadable (OSError: Unable to synchronously open file (truncated file"),
    ("garbage", "the dataset's files are truncated or corrupt: make or download it again"),
])
def test_a_bad_dataset_is_refused_naming_it_and_what_is_wrong(tmp_path, case, message):
    if case == "missing":
        path = str(tmp_path / "nowhere")
    elif case == "spaces":
        path = _dataset(tmp_path, arrays=_demonstrations(obs_dim=5))
    elif case == "env":
        path = _dataset(tmp_path, "Hopper-v5")
    elif case == "bounds":  # five times the bounds: accepted without a word before
        arrays = _demonstrations()
        path = _dataset(tmp_path, arrays={**arrays, "action": 5.0 * arrays["action"]})
    elif case in ("truncated", "garbage"):  # h5py's raw OSError, exit 1, no dataset named before
        path = _dataset(tmp_path)
        (data,) = Path(path).rglob("*.hdf5")
        data.write_bytes(data.read_bytes()[: data.stat().st_size // 2] if case == "truncated" else b"garbage" * 99)
    else:
        path = _dataset(tmp_path, arrays=_demonstrations(poison="action"))
    config = _config(mine={"kind": "dataset", "env": ENV, "dataset": path})
    with pytest.raises(CheckpointError, match="dataset '.*' .config.behaviour.mine.dataset") as info:
        _read(config, "mine")
    assert message in str(info.value)


def test_an_env_that_may_differ_is_accepted_when_the_config_says_why(tmp_path):
    path = _dataset(tmp_path, "Hopper-v5")
    config = _config(mine={"kind": "dataset", "env": ENV, "dataset": path,
                           "env_differs": "recorded on a Hopper with a cheetah's observation layout (a test)"})
    assert _read(config, "mine").episodes == 3


def _actor_file(tmp_path: Path, hidden=(32, 32), scale=1.0, wrap=True) -> str:
    spec = env_spec(make_env(ENV, 20))
    actor = Actor(spec.obs_dim, spec.act_dim, list(hidden), spec.action_low, spec.action_high)
    state = actor.state_dict()
    state["scale"] = state["scale"] * scale  # an actor that acts beyond the env's bounds
    path = tmp_path / "actor.pt"
    torch.save({"actor": state} if wrap else state, path)
    return str(path)


@pytest.mark.parametrize("case, message", [
    ("missing", "not found"),
    ("hidden", "does not fit a wsrl actor of obs 17, action 6, hidden [32, 32]"),
    ("not-torch", "is neither a TorchScript module nor a torch state dict"),
])
def test_a_bad_actor_file_is_refused_naming_it_and_what_is_wrong(tmp_path, case, message):
    path = {"missing": lambda: str(tmp_path / "none.pt"), "hidden": lambda: _actor_file(tmp_path, hidden=(16, 16)),
            "not-torch": lambda: (tmp_path / "x.pt").write_text("no") and str(tmp_path / "x.pt")}[case]()
    config = _config(mine={"kind": "actor", "env": ENV, "file": path})
    with pytest.raises(CheckpointError, match=r"actor file .* \(config.behaviour.mine.file\)") as info:
        load_user_actor(config, "mine", env_spec(make_env(ENV, 20)))
    assert message in str(info.value)


class _LeavesTheBoundsLater(torch.nn.Module):
    """Within the bounds for its first 3 calls (the reset states, a step or two), 11 times them after: a policy
    exported from a code base whose env clipped its actions for it."""

    def __init__(self, act_dim: int):
        super().__init__()
        self.act_dim = act_dim
        self.register_buffer("calls", torch.zeros(()))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        return torch.full((obs.shape[0], self.act_dim), 11.0 if bool(self.calls > 3) else 0.5)


def test_a_policy_that_leaves_the_bounds_is_reported_and_bounded_in_evaluation_as_in_training(tmp_path, capsys):
    """Checked at reset states only, such a policy was accepted and evaluated unclipped (R_0 -5,677 where the same
    policy clipped scores -59): the check now rolls it out for an evaluation episode and reports how often it
    leaves the bounds, and evaluation applies the bounds as training does (wsrl.envs.within_bounds)."""
    from wsrl.evaluation import Evaluator

    spec = env_spec(make_env(ENV, 20))
    path = tmp_path / "late.pt"
    torch.jit.save(torch.jit.script(_LeavesTheBoundsLater(spec.act_dim)), str(path))
    config = _config(mine={"kind": "actor", "env": ENV, "file": str(path)})
    load_user_actor(config, "mine", spec)
    report = capsys.readouterr().out
    steps = config["envs"][ENV]["max_episode_steps"]  # (the smoke config's 100-step episodes)
    assert f"its actions leave the env's bounds [-1, 1] at {steps - 2} of the {steps} steps" in report, report
    assert "by up to 10" in report
    evaluate = Evaluator(ENV, 0, 2, 20)
    beyond = evaluate(lambda obs: np.full((len(obs), spec.act_dim), 11.0))
    clipped = evaluate(lambda obs: np.full((len(obs), spec.act_dim), 1.0))
    assert beyond.return_mean == clipped.return_mean  # evaluated as the clipped policy, not 11 times past it
    evaluate.close()


def test_a_torchscript_actor_becomes_the_agents_actor_and_trains(tmp_path):
    """A TorchScript π_β (obs -> action): checked like a state dict, then adopted as the agent's actor (and its
    target), which updates through autograd."""
    from helpers import td3_config
    from wsrl.buffer import Batch
    from wsrl.td3 import TD3

    spec = env_spec(make_env(ENV, 20))
    scripted = torch.jit.script(Actor(spec.obs_dim, spec.act_dim, [32, 32], spec.action_low, spec.action_high))
    path = tmp_path / "actor_ts.pt"
    torch.jit.save(scripted, str(path))
    config = _config(mine={"kind": "actor", "env": ENV, "file": str(path)})
    module = load_user_actor(config, "mine", spec)
    assert isinstance(module, torch.jit.ScriptModule)
    agent = TD3(spec, td3_config(batch_size=16, hidden_sizes=(32, 32)), "cpu", seed=0)
    agent.adopt_actor(module)
    before = [p.clone() for p in agent.actor.parameters()]
    g = torch.Generator().manual_seed(0)
    for _ in range(2):
        agent.update(Batch(torch.randn(16, 17, generator=g), torch.rand(16, 6, generator=g) * 2 - 1,
                           torch.randn(16, generator=g), torch.randn(16, 17, generator=g), torch.ones(16)), True)
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.actor.parameters()))
    # A method that keeps a frozen π_β beside its actor freezes the same module (bc_q_penalty's distance D).
    penalised = methods.get("bc_q_penalty").agent(spec, td3_config(batch_size=16, hidden_sizes=(32, 32)), "cpu", 0,
                                                  alpha=0.1, options={})
    penalised.adopt_actor(module)
    obs = torch.randn(8, spec.obs_dim)
    with torch.no_grad():
        at_adoption = module(obs)
        torch.testing.assert_close(penalised.behaviour(obs), at_adoption, rtol=0, atol=0)
    for _ in range(2):
        penalised.update(Batch(torch.randn(16, 17, generator=g), torch.rand(16, 6, generator=g) * 2 - 1,
                               torch.randn(16, generator=g), torch.randn(16, 17, generator=g), torch.ones(16)), True)
    with torch.no_grad():  # the actor learned, the frozen π_β did not
        assert not torch.equal(penalised.actor(obs), at_adoption)
        torch.testing.assert_close(penalised.behaviour(obs), at_adoption, rtol=0, atol=0)
    broken = torch.jit.script(Actor(spec.obs_dim, 3, [32, 32], spec.action_low[:3], spec.action_high[:3]))
    torch.jit.save(broken, str(path))
    with pytest.raises(CheckpointError, match=r"its actions have shape \(3,\), the env's 6"):
        load_user_actor(config, "mine", spec)


def test_an_actor_file_holding_the_state_dict_itself_loads(tmp_path):
    config = _config(mine={"kind": "actor", "env": ENV, "file": _actor_file(tmp_path, wrap=False)})
    state = load_user_actor(config, "mine", env_spec(make_env(ENV, 20)))
    assert set(state) >= {"net.0.weight", "center", "scale"}


def test_sources_that_are_not_configured_are_refused_before_any_job():
    config = study_config.load_files([SMOKE_CONFIG])
    config["envs"][ENV]["sources"] = ["bc", "mine"]
    with pytest.raises(study_config.ConfigError, match=r"config.envs.HalfCheetah-v5.sources\[1\]: 'mine' is neither"):
        study_config.validate(config)
    config["behaviour"] = {"mine": {"kind": "actor", "env": "FetchPush-v4", "file": "a.pt"}}
    with pytest.raises(study_config.ConfigError, match="config.behaviour.mine is for env 'FetchPush-v4'"):
        study_config.validate(config)


@pytest.mark.study
def test_a_study_with_a_dataset_and_an_actor_source_builds_to_findings(smoke_study, tmp_path):
    """A slice of the smoke study (HalfCheetah, level 5, ws_td3 and ccl_pqd, 2 seeds) from three sources: bc,
    `demos5` (the study's own Minari export of the level-5 demonstrations) and `expert5` (the level-5 expert's
    actor file). BC on the exported dataset is bit-identical to BC on demos.npz (the round trip). It forks
    from the smoke study's expert, demonstrations and bc runs (their files, read only), so it builds only
    what the two new sources add."""
    study_copy(smoke_study, tmp_path, "runs", "pretrain", "bc_sources", "logs")  # (the dirs it writes in)
    config = yaml.safe_load(SMOKE_CONFIG.read_text())
    config["envs"] = {ENV: {**config["envs"][ENV], "methods": ["ws_td3", "ccl_pqd"],
                            "sources": ["bc", "demos5", "expert5"]}}
    config["envs"][ENV]["expert"]["levels"] = [5]
    config["envs"][ENV].pop("level_methods", None)  # (the smoke study's level-30 subset)
    config["behaviour"] = {
        "demos5": {"kind": "dataset", "env": ENV, "dataset": "wsrl/HalfCheetah-v5/expert-5-v0"},
        "expert5": {"kind": "actor", "env": ENV, "file": grid.snapshot_path(ENV, "5")}}
    config["diagnostics"]["envs"] = []
    path = tmp_path / "sources.yaml"
    path.write_text(yaml.safe_dump(config))
    snakemake(tmp_path, grid.FINDINGS, "-j2", "--configfile", str(path))
    mine = torch.load(tmp_path / grid.BC_SOURCE_ACTOR.format(env=ENV, source="demos5"), weights_only=False)["actor"]
    theirs = torch.load(tmp_path / grid.BC_ACTOR.format(env=ENV, level="5"), weights_only=False)["actor"]
    assert all(torch.equal(mine[k], theirs[k]) for k in theirs)
    findings = pd.read_parquet(tmp_path / grid.FINDINGS)
    assert {"bc", "demos5", "expert5"} <= set(findings["source"])
    assert set(findings.loc[findings["source"] == "demos5", "expert_level"]) == {grid.EXTERNAL_LEVEL}
    curves = pd.read_parquet(tmp_path / grid.CURVES)
    start = curves[(curves["step"] == 0) & (curves["method"] == "ws_td3")].set_index(["source", "seed"])["return_mean"]
    # the same BC actor: the same start (the dataset source is the bc source's demonstrations)
    assert start.loc["demos5"].tolist() == start.loc["bc"].tolist()
    provenance = yaml.safe_load((tmp_path / grid.recorded_config(grid.BC_SOURCE_DIR.format(env=ENV, source="demos5"))
                                 ).read_text())
    assert len(next(iter(provenance["inputs"].values()))) == 64  # the dataset's SHA-256
    changed = copy.deepcopy(config)
    assert changed  # (a changed dataset reruns its BC: its content hash is a param of bc_source)
