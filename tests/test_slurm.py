"""The study on a real SLURM cluster (profiles/slurm): a slice of the smoke study built through the
executor plugin, from the smoke study's expert, BC actor and pretrainings, gives the same curves as the
local build, and a job cancelled while it runs is retried, resumes from its saved state and finishes
bit-identical.

Needs the local cluster of profiles/slurm/local-cluster.sh (`.ci/run` starts it) and the plugin
(`pip install '.[slurm]'`). Without them the tests skip, unless WSRL_REQUIRE_SLURM=1 (CI).
"""

from __future__ import annotations

import os
import signal
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from helpers import REPO, SMOKE_CONFIG
from wsrl import grid
from wsrl.io import save_text

pytestmark = pytest.mark.slurm
RESULTS = grid.SUMMARY


def _cluster_up() -> str | None:
    """Why the local cluster cannot be used, or None."""
    if shutil.which("sinfo") is None:
        return "no SLURM on this machine (bash profiles/slurm/local-cluster.sh starts one)"
    try:
        import snakemake_executor_plugin_slurm  # noqa: F401
    except ImportError:
        return "the SLURM executor plugin is not installed (pip install '.[slurm]')"
    state = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True)
    if state.returncode != 0 or not any(s.startswith(("idle", "mix", "alloc")) for s in state.stdout.split()):
        return f"the SLURM cluster is not up: {state.stdout.strip()} {state.stderr.strip()}"
    return None


@pytest.fixture(scope="module")
def cluster():
    reason = _cluster_up()
    if reason is not None:
        if os.environ.get("WSRL_REQUIRE_SLURM") == "1":
            pytest.fail(reason)
        pytest.skip(reason)


@pytest.fixture(scope="module")
def slice_config(tmp_path_factory) -> Path:
    """The smoke study's expert -> BC -> ws_td3 and ccl_pqd x 2 seeds -> aggregate."""
    config = yaml.safe_load(SMOKE_CONFIG.read_text())
    config["envs"] = {"HalfCheetah-v5": {**config["envs"]["HalfCheetah-v5"], "methods": ["ws_td3", "ccl_pqd"]}}
    config["envs"]["HalfCheetah-v5"]["expert"]["levels"] = [5]
    config["envs"]["HalfCheetah-v5"].pop("level_methods", None)  # (the smoke study's level-30 subset)
    config["diagnostics"]["envs"] = []
    config["resume"]["every_steps"] = 200
    path = tmp_path_factory.mktemp("slice") / "slice.yaml"
    save_text(yaml.safe_dump(config), path)
    return path


KILLED = grid.RunKey("HalfCheetah-v5", "5", "bc", "ccl_pqd", "0.01", 0)


def _job_of(run: grid.RunKey) -> tuple[str, int] | None:
    """The SLURM job id of the task running `run`, and the stage's PID (the local cluster's node is this
    machine: the stage's process carries the id in its environment, whether the job is an array task or not)."""
    wanted = ["warmstart", "--method", run.method, "--alpha", run.alpha, "--seed", str(run.seed), "--level", run.level]
    for proc in Path("/proc").iterdir():
        try:
            args = (proc / "cmdline").read_bytes().split(b"\0")
            environ = dict(line.split(b"=", 1) for line in (proc / "environ").read_bytes().split(b"\0") if b"=" in line)
        except OSError:
            continue
        text = [a.decode(errors="replace") for a in args]
        if "wsrl" in text and all(w in text for w in wanted) and b"SLURM_JOB_ID" in environ:
            return environ[b"SLURM_JOB_ID"].decode(), int(proc.name)
    return None


@pytest.fixture(scope="module")
def local_build(smoke_study) -> Path:
    """The slice's runs built locally: the smoke study's own (the slice's jobs are a subset of its jobs, with
    the same settings: its other expert level and its resume cadence change none of them)."""
    return smoke_study


# The slice's expert, demonstrations, BC actor and pretrainings are the smoke study's (copied: no stage is built
# twice in one session); the cluster builds its warm-start runs, as a job array, and the summary.
UPSTREAM = ("experts", "demos", "minari", "bc", "pretrain")


@pytest.fixture(scope="module")
def slurm_build(cluster, slice_config, smoke_study, tmp_path_factory) -> tuple[Path, str, float, str]:
    """The slice through profiles/slurm; one warm-start job is cancelled (scancel) while it runs."""
    workdir = tmp_path_factory.mktemp("slurm")
    for name in UPSTREAM:  # copy2 keeps the files' times: Snakemake takes them as up to date
        if (smoke_study / "data" / name).exists():
            shutil.copytree(smoke_study / "data" / name, workdir / "data" / name)
    env = {**os.environ, "WSRL_SLURM_PARTITION": "main", "WSRL_SLURM_ACCOUNT": "root"}
    command = [sys.executable, "-m", "snakemake", RESULTS, "-s", str(REPO / "Snakefile"), "-d", str(workdir),
               "--profile", str(REPO / "profiles" / "slurm"), "--slurm-init-seconds-before-status-checks", "3",
               "--configfile", str(slice_config)]
    started = time.perf_counter()
    build = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    state = workdir / KILLED.directory / ".resume" / "state.pt"
    killed = None
    while build.poll() is None and killed is None:
        found = _job_of(KILLED)
        if found is not None and state.exists():
            # SIGTERM to the stage, as SLURM sends at a time limit or preemption: the run saves its state and
            # exits non-zero. (A plain scancel leaves the job "CANCELLED by <uid>", which executor plugin 2.8.0
            # never reports; `scancel --signal=TERM` reaches only job steps, and an array task's stage runs
            # in none, so the signal goes to the process itself.)
            job, pid = found
            os.kill(pid, signal.SIGTERM)
            killed = job
        time.sleep(0.2)
    output, _ = build.communicate(timeout=1800)
    assert build.returncode == 0, output[-6000:]
    assert killed is not None, "the run finished before it could be cancelled"
    return workdir, killed, time.perf_counter() - started, output


def _curves(workdir: Path) -> dict[str, pd.DataFrame]:
    return {str(path.relative_to(workdir)): pd.read_parquet(path).drop(columns="wall_seconds")
            for path in sorted((workdir / "data" / "runs").rglob("curve.parquet"))}


def test_a_slurm_build_gives_the_local_builds_curves(slurm_build, local_build):
    workdir, _, seconds, output = slurm_build
    # the profile submits the warm-start runs (4 here) as a job array: one sbatch per array
    assert "Submitted array job" in output
    rebuilt = [rule for rule in ("train_expert", "rollout", "bc", "pretrain") if f"rule {rule}:" in output]
    assert not rebuilt, f"the smoke study's {rebuilt} were built again"
    submissions = output.count("Submitted array job") + output.count("has been submitted with SLURM jobid")
    mine, local = _curves(workdir), _curves(local_build)
    assert len(mine) == 4 and set(mine) <= set(local)
    for path, curve in mine.items():
        pd.testing.assert_frame_equal(curve, local[path], obj=path)
    summary, local_summary = pd.read_parquet(workdir / RESULTS), pd.read_parquet(local_build / RESULTS)
    keys = ["env", "expert_level", "source", "method", "alpha"]
    local_summary = summary[keys].merge(local_summary, on=keys, how="left")[summary.columns]  # the slice's groups
    pd.testing.assert_frame_equal(summary, local_summary)
    print(f"SLURM build of the slice: {seconds:.0f} s, {submissions} sbatch submissions")


def test_a_cancelled_slurm_job_is_retried_and_resumes(slurm_build):
    workdir, killed, _, _ = slurm_build
    state = subprocess.run(["sacct", "-n", "-X", "-j", killed, "-o", "State"], capture_output=True, text=True)
    assert "FAILED" in state.stdout, state.stdout  # it stopped on SIGTERM with its state saved (exit code 3)
    log = (workdir / grid.LOGS / "warmstart" / "HalfCheetah-v5/5/bc/ccl_pqd/0.01/seed0.log").read_text()
    assert "resuming from step" in log
    assert not (workdir / KILLED.directory / ".resume").exists()
