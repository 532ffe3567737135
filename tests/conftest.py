"""Shared fixtures. `smoke_study` builds the smoke study once per session with Snakemake.

Set WSRL_SMOKE_DIR to a directory that already holds a built smoke study to validate it
without rebuilding (the fixture then only checks that Snakemake has nothing left to do).

Under pytest-xdist (README's test command: `-n 2`, whole files per worker) the workers share one smoke
study: the first to need it builds it under a lock. test_study.py runs first, so one worker builds the study
from the start while the other runs the files that do not need it; the other files with the study follow.
"""

from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path

import pytest
import torch

from helpers import SMOKE_CONFIG, snakemake
from wsrl import config as study_config

# One torch thread in the test process, as in every job of the study: the unit tests' small matrices run 2-3x
# slower on two threads (measured: the parity test of ws_td3_q 21 s -> 7 s), and the cores go to Snakemake's jobs.
torch.set_num_threads(1)

# Files that need the smoke study. Under -n 2 the first starts its build at once (Snakemake -j2) while the other
# worker runs the files without the study; the rest follow, the longest first (measured in CI's --durations),
# so a worker that takes the last long one does not leave the other idle at the end.
BUILDS_THE_STUDY = "test_study.py"
SMOKE_FILES_LONGEST_FIRST = ["test_slurm.py", "test_resume.py", "test_failures.py", "test_sources.py",
                             "test_reference.py", "test_external_method.py", "test_diagnostics.py", "test_resources.py",
                             "test_api.py"]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """test_study.py first, then the files without the smoke study, then the other files with it."""
    needs_study = {item.path.name for item in items if "smoke_study" in item.fixturenames}
    unlisted = needs_study - {BUILDS_THE_STUDY, *SMOKE_FILES_LONGEST_FIRST}
    if unlisted:
        raise pytest.UsageError(f"tests/conftest.py: add {sorted(unlisted)} to SMOKE_FILES_LONGEST_FIRST")

    def rank(item) -> int:
        name = item.path.name
        if name == BUILDS_THE_STUDY:
            return 0
        return SMOKE_FILES_LONGEST_FIRST.index(name) + 2 if name in needs_study else 1

    items.sort(key=rank)  # stable: the order within a file is kept


@pytest.fixture(scope="session")
def smoke_config() -> dict:
    return study_config.load([SMOKE_CONFIG])


@contextmanager
def _exclusive(lock: Path):
    with open(lock, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)  # released when the file closes, also if the build fails
        yield


@pytest.fixture(scope="session")
def smoke_study(tmp_path_factory) -> Path:
    """Working directory of a complete smoke study (data/ and results/ inside)."""
    existing = os.environ.get("WSRL_SMOKE_DIR")
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        workdir = Path(existing) if existing else tmp_path_factory.mktemp("smoke")
        snakemake(workdir, "-j2", "--configfile", str(SMOKE_CONFIG))
        return workdir  # artifact paths in wsrl.grid are relative to it
    shared = tmp_path_factory.getbasetemp().parent  # the same for every worker of this session
    workdir = Path(existing) if existing else shared / "smoke"
    built, failed = shared / "smoke.built", shared / "smoke.failed"
    with _exclusive(shared / "smoke.lock"):
        if failed.exists():  # the other worker's build failed: its message, not a second build
            raise AssertionError(failed.read_text())
        if not built.exists():
            workdir.mkdir(exist_ok=True)
            try:
                snakemake(workdir, "-j2", "--configfile", str(SMOKE_CONFIG))
            except AssertionError as error:
                failed.write_text(str(error))
                raise
            built.touch()
    return workdir
