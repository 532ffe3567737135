"""Shared fixtures. `smoke_study` builds the smoke study once per session with Snakemake.

Set WSRL_SMOKE_DIR to a directory that already holds a built smoke study to validate it
without rebuilding (the fixture then only checks that Snakemake has nothing left to do).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

from helpers import SMOKE_CONFIG, snakemake
from wsrl import config as study_config

# One torch thread in the test process, as in every job of the study: the unit tests' small matrices run 2-3x
# slower on two threads (measured: the parity test of ws_td3_q 21 s -> 7 s), and the cores go to Snakemake's jobs.
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def smoke_config() -> dict:
    return study_config.load([SMOKE_CONFIG])


@pytest.fixture(scope="session")
def smoke_study(tmp_path_factory) -> Path:
    """Working directory of a complete smoke study (data/ and results/ inside)."""
    existing = os.environ.get("WSRL_SMOKE_DIR")
    workdir = Path(existing) if existing else tmp_path_factory.mktemp("smoke")
    snakemake(workdir, "-j2", "--configfile", str(SMOKE_CONFIG))
    return workdir  # artifact paths in wsrl.grid are relative to it
