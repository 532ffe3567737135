"""A method from outside the package: a tiny distribution declaring an entry point in the group `wsrl.methods`
(docs/own-method.md) is installed to a directory of its own, validated by the config like an in-tree
method, and built into a slice of the smoke study by Snakemake."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from helpers import REPO, SMOKE_CONFIG

PACKAGE = "wsrl_tiny_method"
NAME = "ws_td3_damped_actor"
MODULE = '''"""WS-TD3 with a damped actor step: the actor's gradient times α (0 < α ≤ 1).

    g <- α ∇_θ Q(s, π_θ(s))

Changes relative to TD3: `actor_backward` only."""

import torch

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3


class DampedActor(TD3):
    def actor_backward(self, batch):
        super().actor_backward(batch)
        torch._foreach_mul_([p.grad for p in self.actor_params], self.alpha)


METHOD = Method(
    name="ws_td3_damped_actor",
    summary="WS-TD3 with the actor's gradient scaled by α",
    agent=DampedActor,
    loads=(ACTOR,),
    alpha="factor on the actor's gradient",
    alpha_domain={"exclusiveMinimum": 0, "maximum": 1},
)
'''
PYPROJECT = f'''[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "wsrl-tiny-method"
version = "0.1.0"

[project.entry-points."wsrl.methods"]
{NAME} = "{PACKAGE}:METHOD"
'''
UPSTREAM = ("experts", "demos", "minari", "bc", "pretrain")  # the smoke study's, copied (times kept)


def _install(tmp_path: Path, module: str) -> Path:
    """The package built and installed with pip into a directory of its own (the test's PYTHONPATH)."""
    package, site = tmp_path / "package", tmp_path / "site"
    package.mkdir(parents=True)
    (package / "pyproject.toml").write_text(PYPROJECT)
    (package / f"{PACKAGE}.py").write_text(module)
    result = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                             "--target", str(site), str(package)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return site


def _slice(tmp_path: Path, alpha: float) -> Path:
    config = yaml.safe_load(SMOKE_CONFIG.read_text())
    config["envs"] = {"HalfCheetah-v5": {**config["envs"]["HalfCheetah-v5"], "methods": ["ws_td3", NAME]}}
    config["envs"]["HalfCheetah-v5"]["expert"]["levels"] = [5]
    config["envs"]["HalfCheetah-v5"].pop("level_methods", None)  # (the smoke study's level-30 subset)
    config["diagnostics"]["envs"] = []
    config["methods"][NAME] = {"alphas": [alpha]}
    path = tmp_path / f"slice-{alpha}.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


@pytest.mark.study
def test_a_method_from_an_installed_package_is_validated_and_built(smoke_study, tmp_path):
    site = _install(tmp_path, MODULE)
    env = {**os.environ, "PYTHONPATH": str(site)}
    workdir = tmp_path / "work"
    for name in UPSTREAM:
        shutil.copytree(smoke_study / "data" / name, workdir / "data" / name)

    listed = subprocess.run([sys.executable, "-m", "wsrl", "warmstart", "--help"], env=env, capture_output=True,
                            text=True)
    assert NAME in listed.stdout
    bad = subprocess.run([sys.executable, "-m", "wsrl", "check-config", "--config", str(_slice(tmp_path, 2.0))],
                         env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and f"config.methods.{NAME}.alphas" in bad.stderr, bad.stderr  # its own α domain

    curves = [f"data/runs/HalfCheetah-v5/5/bc/{NAME}/0.5/seed{seed}/curve.parquet" for seed in (0, 1)]
    build = subprocess.run([sys.executable, "-m", "snakemake", "-j2", *curves, "-s", str(REPO / "Snakefile"),
                            "-d", str(workdir), "--configfile", str(_slice(tmp_path, 0.5))], env=env,
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    assert "rule warmstart:" in build.stdout + build.stderr
    assert not any(f"rule {rule}:" in build.stdout + build.stderr for rule in ("train_expert", "bc", "pretrain"))
    for path in curves:
        curve = pd.read_parquet(workdir / path)
        assert (curve["method"] == NAME).all() and curve["phase"].iloc[-1] == "policy" and curve["alpha"].eq(0.5).all()
    recorded = yaml.safe_load((workdir / Path(curves[0]).parent / "config.yaml").read_text())
    assert recorded["arguments"]["method"] == NAME

    # without the package the config names the method it does not know; a package that cannot load is named
    unknown = subprocess.run([sys.executable, "-m", "wsrl", "check-config", "--config", str(_slice(tmp_path, 0.5))],
                             capture_output=True, text=True)
    assert unknown.returncode == 2 and NAME in unknown.stderr and "Traceback" not in unknown.stderr, unknown.stderr
    broken = _install(tmp_path / "broken", "raise ImportError('no module named torchx')\n")
    failing = subprocess.run([sys.executable, "-m", "wsrl", "check-config", "--config", str(SMOKE_CONFIG)],
                             env={**os.environ, "PYTHONPATH": str(broken)}, capture_output=True, text=True)
    assert failing.returncode == 2 and f"entry point '{NAME}'" in failing.stderr and "wsrl-tiny-method" in \
        failing.stderr and "no module named torchx" in failing.stderr, failing.stderr[-2000:]
