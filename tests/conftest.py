"""Shared fixtures. `smoke_study` builds the smoke study once per session with Snakemake.

Set WSRL_SMOKE_DIR to a directory that already holds a built smoke study to validate it
without rebuilding (the fixture then only checks that Snakemake has nothing left to do).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from helpers import SMOKE_CONFIG, snakemake
from wsrl import config as study_config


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
