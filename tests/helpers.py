"""Shared test helpers: Snakemake in a work dir, tiny agents and batches for the update math."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from wsrl.buffer import Batch
from wsrl.envs import EnvSpec
from wsrl.td3 import TD3Config

REPO = Path(__file__).resolve().parent.parent
SMOKE_CONFIG = REPO / "config" / "smoke.yaml"


def snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir), *args]
    result = subprocess.run(command, capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}")
    return result


def study_copy(study: Path, workdir: Path, *copied: str) -> Path:
    """A work dir that reads a built study's data/: the `copied` dirs are copies (a test may write
    there), the others links (read only). The study itself is never written."""
    (workdir / "data").mkdir(parents=True)
    for entry in (study / "data").iterdir():
        if entry.name in copied:
            shutil.copytree(entry, workdir / "data" / entry.name)
        else:
            (workdir / "data" / entry.name).symlink_to(entry)
    return workdir


OBS, ACT = 5, 3
SPEC = EnvSpec("Test-v0", OBS, ACT, -np.ones(ACT, np.float32), np.ones(ACT, np.float32), 100)


def td3_config(**overrides) -> TD3Config:
    values = dict(hidden_sizes=(16, 16), batch_size=8, actor_lr=3e-4, critic_lr=3e-4, discount=0.99, tau=0.005,
                  policy_noise=0.2, noise_clip=0.5, policy_delay=2, exploration_noise=0.1, buffer_size=1000,
                  random_steps=10)
    values.update(overrides)
    return TD3Config(**values)


def batch(size: int = 8, seed: int = 0, terminal_every: int = 3) -> Batch:
    g = torch.Generator().manual_seed(seed)
    not_done = torch.ones(size)
    not_done[::terminal_every] = 0.0
    return Batch(torch.randn(size, OBS, generator=g), torch.rand(size, ACT, generator=g) * 2 - 1,
                 torch.randn(size, generator=g), torch.randn(size, OBS, generator=g), not_done)


def actor_grads(agent, b: Batch) -> list[torch.Tensor]:
    agent.actor_opt.zero_grad(set_to_none=True)
    agent.actor_backward(b)
    return [p.grad.clone() for p in agent.actor.parameters()]
