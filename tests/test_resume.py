"""Resume inside a job: a run killed (kill -9 at a random step, or SIGTERM) and restarted finishes
bit-identical to one that was never interrupted: curve, snapshots, checkpoints."""

from __future__ import annotations

import copy
import os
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

from helpers import study_copy
from wsrl import grid
from wsrl.io import content_digest, load_torch, save_text
from wsrl.resume import RESUME_DIR

pytestmark = pytest.mark.study
PREEMPTED_EXIT = 3


def _stage(workdir: Path, config: dict, *args: str) -> subprocess.Popen:
    path = workdir / "config-under-test.yaml"
    save_text(yaml.safe_dump(config), path)
    return subprocess.Popen([sys.executable, "-m", "wsrl", *args, "--config", str(path)], cwd=workdir,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})


def _finish(process: subprocess.Popen) -> tuple[int, str, str]:
    out, err = process.communicate(timeout=600)
    return process.returncode, out, err


def _interrupt(workdir: Path, config: dict, args: tuple[str, ...], resume_dir: Path, how: int, seed: int) -> str:
    """Start the stage, wait for its state to be saved a random number of times, then send `how`."""
    rng = np.random.default_rng(seed)
    saves = int(rng.integers(1, 4))
    process = _stage(workdir, config, *args)
    deadline = time.time() + 300
    seen, last = 0, None
    while seen < saves and time.time() < deadline and process.poll() is None:
        state = resume_dir / "state.pt"
        stamp = state.stat().st_mtime_ns if state.exists() else None
        if stamp is not None and stamp != last:
            seen, last = seen + 1, stamp
        time.sleep(0.02)
    time.sleep(float(rng.uniform(0, 0.3)))
    assert process.poll() is None, "the run ended before it could be interrupted: make it longer"
    process.send_signal(how)
    code, _, err = _finish(process)
    if how == signal.SIGKILL:
        assert code == -signal.SIGKILL
    else:
        assert code == PREEMPTED_EXIT and "stopped by SIGTERM" in err, err
    assert (resume_dir / "state.pt").exists()
    code, out, err = _finish(_stage(workdir, config, *args))
    assert code == 0, err
    assert "resuming from step" in out
    assert not resume_dir.exists(), "success removes the resume state"
    return out


def _curve(path: Path) -> pd.DataFrame:
    return pd.read_parquet(path).drop(columns="wall_seconds")


def _content(path: Path) -> str:
    """A torch file's content digest, wall-clock entries aside."""
    obj = load_torch(path)

    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k != "wall_seconds"}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return content_digest(strip(obj))


def _no_temporaries(root: Path) -> None:
    leftovers = [p for p in root.rglob(".*.tmp")]
    assert not leftovers, leftovers


@pytest.fixture
def fast_resume(smoke_config) -> dict:
    config = copy.deepcopy(smoke_config)
    config["resume"]["every_steps"] = 100
    return config


def _compare_run(reference: Path, resumed: Path, key: grid.RunKey, steps) -> None:
    pd.testing.assert_frame_equal(_curve(resumed / key.curve), _curve(reference / key.curve))
    for step in steps:
        assert _content(resumed / key.checkpoint(step)) == _content(reference / key.checkpoint(step))


def _warmstart_args(key: grid.RunKey) -> tuple[str, ...]:
    return ("warmstart", "--env", key.env, "--level", key.level, "--source", key.source, "--method", key.method,
            "--alpha", key.alpha, "--seed", str(key.seed))


@pytest.fixture(scope="module")
def references(smoke_study, smoke_config, tmp_path_factory):
    """Uninterrupted runs, built once: the warm starts, a longer pretraining, an expert run."""
    config = copy.deepcopy(smoke_config)
    config["resume"]["every_steps"] = 100
    built = {}

    def build(name: str, run_config: dict, args: tuple[str, ...], copied=("runs",), unlink=()):
        if name not in built:
            workdir = tmp_path_factory.mktemp(f"reference-{name}")
            if copied is not None:
                study_copy(smoke_study, workdir, *copied)
            for link in unlink:
                (workdir / "data" / link).unlink()
            code, _, err = _finish(_stage(workdir, run_config, *args))
            assert code == 0, err
            built[name] = workdir
        return built[name]

    return config, build


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
@pytest.mark.parametrize("method", ["ccl_pqd", "ppo_ws"])
def test_a_killed_warm_start_run_resumes_bit_identical(smoke_study, references, tmp_path, how, method):
    config, build = references
    key = next(k for k in grid.warmstart_runs(config) if k.method == method and k.env == "HalfCheetah-v5")
    args = _warmstart_args(key)
    reference = build(method, config, args)
    resumed = study_copy(smoke_study, tmp_path / "resumed", "runs")
    seed = {"ccl_pqd": 1, "ppo_ws": 2}[method]
    _interrupt(resumed, config, args, resumed / key.directory / RESUME_DIR, how, seed=seed)
    _compare_run(reference, resumed, key, config["diagnostics"]["checkpoint_steps"])
    _no_temporaries(resumed / key.directory)


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
def test_a_killed_pretraining_resumes_bit_identical(smoke_study, references, tmp_path, how):
    config, build = references
    config = copy.deepcopy(config)
    config["phases"].update(critic_only_steps=1800, total_steps=3600)  # long enough to be interrupted
    config["diagnostics"]["checkpoint_steps"] = [3000]
    key = next(k for k in grid.warmstart_runs(config) if k.method == "ws_td3" and k.env == "HalfCheetah-v5")
    args = ("pretrain", "--env", key.env, "--level", key.level, "--source", key.source, "--pretrain", key.pretrain,
            "--seed", str(key.seed))
    reference = build("pretrain", config, args, unlink=("pretrain",))
    resumed = study_copy(smoke_study, tmp_path / "resumed", "runs")
    (resumed / "data" / "pretrain").unlink()
    checkpoint = Path(key.pretrain_checkpoint)
    _interrupt(resumed, config, args, resumed / checkpoint.parent / RESUME_DIR, how, seed=7)
    assert _content(resumed / checkpoint) == _content(reference / checkpoint)
    _no_temporaries(resumed / checkpoint.parent)


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
def test_a_killed_expert_run_resumes_bit_identical(references, tmp_path, how):
    config, build = references
    config = copy.deepcopy(config)
    config["resume"]["every_steps"] = 500
    config["envs"] = {"HalfCheetah-v5": {**config["envs"]["HalfCheetah-v5"], "methods": ["ws_td3"]}}
    config["envs"]["HalfCheetah-v5"]["expert"]["levels"] = [5]
    args = ("train-expert", "--env", "HalfCheetah-v5", "--seed", "0")
    reference = build("expert", config, args, copied=None)
    resumed = tmp_path / "resumed"
    resumed.mkdir()
    key = grid.RunKey.baseline("HalfCheetah-v5", 0)
    _interrupt(resumed, config, args, resumed / key.directory / RESUME_DIR, how, seed=11)
    pd.testing.assert_frame_equal(_curve(resumed / key.curve), _curve(reference / key.curve))
    for name in ("5.pt", "5.buffer.pt"):
        snapshot = Path(grid.TD3_SNAPSHOTS.format(env="HalfCheetah-v5", seed=0)) / name
        assert _content(resumed / snapshot) == _content(reference / snapshot), name
    _no_temporaries(resumed / key.directory)


def test_a_resume_state_of_other_settings_is_refused(smoke_study, fast_resume, tmp_path):
    key = next(k for k in grid.warmstart_runs(fast_resume) if k.method == "ws_td3" and k.env == "HalfCheetah-v5")
    args = ("warmstart", "--env", key.env, "--level", key.level, "--source", key.source, "--method", key.method,
            "--alpha", key.alpha, "--seed", str(key.seed))
    workdir = study_copy(smoke_study, tmp_path / "run", "runs")
    process = _stage(workdir, fast_resume, *args)
    state = workdir / key.directory / RESUME_DIR / "state.pt"
    while not state.exists() and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGTERM)
    assert _finish(process)[0] == PREEMPTED_EXIT
    changed = copy.deepcopy(fast_resume)
    changed["phases"]["total_steps"] = 2700
    code, _, err = _finish(_stage(workdir, changed, *args))
    assert code == 2 and "was saved with other settings" in err
    assert f"delete {state.parent.relative_to(workdir)} to start the run over" in err


def test_outputs_honour_the_umask(tmp_path):
    from wsrl.io import atomic_path, save_torch

    path = tmp_path / "out" / "checkpoint.pt"
    save_torch({"x": torch.zeros(3)}, path)
    assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()
    with atomic_path(tmp_path / "snapshots", directory=True) as directory:
        (directory / "a").write_text("a")
    assert (tmp_path / "snapshots").stat().st_mode & 0o777 == 0o777 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
