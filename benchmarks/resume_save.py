"""The cost of saving a run's resume state (not a test: run it by hand).

    python benchmarks/resume_save.py [--every 25000] [--dir /tmp]

For a HalfCheetah-v5 run of the default config (1M-row buffer, 0.17 GB) and a Humanoid-v5 run of
the paper's (1M rows of 715 floats, 2.9 GB), in one process: the time and size of one save as
wsrl.resume does it (the agent, RNGs, env state and rows, plus the buffer rows added since the
last save) against saving the whole buffer each time (the baseline), with the buffer full; and
the share of a run's time that saving every `--every` steps costs, from the cost model's
seconds per step (wsrl.resources).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from wsrl import config as study_config
from wsrl.buffer import ReplayBuffer
from wsrl.envs import env_spec, env_state, make_env
from wsrl.io import save_torch
from wsrl.resources import ENV_DIMS, run_seconds
from wsrl.resume import Resume
from wsrl.td3 import TD3, TD3Config

CASES = (("default", "config.yaml", "HalfCheetah-v5"), ("paper", "paper.yaml", "Humanoid-v5"))


def timed(action) -> float:
    start = time.perf_counter()
    action()
    return time.perf_counter() - start


def size_mb(directory: Path) -> float:
    return sum(p.stat().st_size for p in directory.rglob("*") if p.is_file()) / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--every", type=int, default=25000, help="env steps between two saves")
    parser.add_argument("--dir", default=None, help="where to write (default: a temp dir)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    root = Path(args.dir or tempfile.mkdtemp(prefix="resume-bench-"))
    repo = Path(__file__).resolve().parent.parent
    print(f"saving every {args.every} steps, into {root}")
    for name, config_file, env_id in CASES:
        config = study_config.load([repo / "config" / config_file])
        obs, act = ENV_DIMS[env_id]
        capacity = config["td3"]["buffer_size"]
        buffer = ReplayBuffer(obs, act, capacity)
        buffer.storage.normal_()  # a full buffer
        buffer.added = buffer.size = capacity
        env = make_env(env_id)
        env.reset(seed=0)
        agent = TD3(env_spec(env), TD3Config.from_config(config["td3"]))
        state = {"step": capacity, "agent": agent.state_dict(), "env": env_state(env), "rows": [{}] * 200,
                 "rng": {}, "log": {}}
        full = timed(lambda b=buffer, n=name: save_torch({"rows": b.storage}, root / f"{n}-full.pt"))
        full_mb = (root / f"{name}-full.pt").stat().st_size / 2**20
        resume = Resume(root / name, {}, args.every, name)
        resume._saved_mark = capacity - args.every  # the last save was `every` steps ago
        incremental = timed(lambda r=resume, s=state, b=buffer: r.save(s, b))
        saved_mb = size_mb(root / name / ".resume")
        run = run_seconds(config, env_id, "ws_td3", 0, 0, args.every)
        print(f"{name:8s} {env_id:15s} buffer {capacity * (2 * obs + act + 2) * 4 / 1e9:.2f} GB | whole buffer: "
              f"{full:6.2f} s, {full_mb:7.0f} MB | wsrl.resume: {incremental:6.3f} s, {saved_mb:6.1f} MB "
              f"({full / incremental:.0f}x faster) | {args.every} steps take ~{run:.0f} s: saving costs "
              f"{100 * incremental / run:.2f}% (whole buffer: {100 * full / run:.1f}%)")


if __name__ == "__main__":
    main()
