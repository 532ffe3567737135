"""Demonstrations in and out as Minari datasets (Farama; D4RL's successor), the field's format.

Every demonstration set the study makes (`rollout`) is also written as a Minari dataset under
data/minari/, id `wsrl/<env>/expert-<level>-v0`, holding exactly the episodes, observations,
actions, rewards, terminations and truncations of the project's own demos.npz (float32
observations: a Minari episode has T + 1 of them, its last the final next observation). Another
project reads it with `minari.load_dataset(id)` and MINARI_DATASETS_PATH=<study>/data/minari.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np

from wsrl import grid

DATASETS = "data/minari"  # the study's MINARI_DATASETS_PATH


def dataset_id(env: str, level: str) -> str:
    return grid.MINARI_DATASET.format(env=env, level=level).removeprefix(DATASETS + "/")


def dataset_path(env: str, level: str) -> str:
    return grid.MINARI_DATASET.format(env=env, level=level)


def episodes_of(arrays: dict) -> list[dict]:
    """The demonstrations' transitions split into episodes (in order), each with T + 1 observations."""
    out = []
    for episode in np.unique(arrays["episode"]):
        rows = np.flatnonzero(arrays["episode"] == episode)
        out.append({"id": int(episode),
                    "observations": np.concatenate([arrays["obs"][rows], arrays["next_obs"][rows[-1:]]]),
                    "actions": arrays["action"][rows], "rewards": arrays["reward"][rows],
                    "terminations": arrays["terminated"][rows], "truncations": arrays["truncated"][rows]})
    return out


def write_dataset(arrays: dict, env, env_id: str, level: str, description: str, target: str | Path,
                  ref_min_score: float, ref_max_score: float) -> None:
    """Write the demonstrations as the Minari dataset `target` (a directory), atomically: it is built under a
    private root and moved into place, so a killed job leaves no half-written dataset."""
    import gymnasium as gym
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    obs_dim = arrays["obs"].shape[1]
    buffers = [EpisodeBuffer(id=e["id"], observations=e["observations"], actions=e["actions"], rewards=e["rewards"],
                             terminations=e["terminations"], truncations=e["truncations"], infos={})
               for e in episodes_of(arrays)]
    root = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent)).resolve()  # (Minari needs it absolute)
    previous = os.environ.get("MINARI_DATASETS_PATH")
    try:
        os.environ["MINARI_DATASETS_PATH"] = str(root)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # (Minari warns of every optional field left empty)
            minari.create_dataset_from_buffers(
                dataset_id(env_id, level), buffers, env=env.spec,
                observation_space=gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32),
                action_space=env.action_space, algorithm_name="wsrl rollout (TD3 expert or scripted, with noise)",
                author="wsrl", author_email="-", code_permalink="wsrl/stages/rollout.py", description=description,
                ref_min_score=ref_min_score, ref_max_score=ref_max_score, num_episodes_average_score=len(buffers))
        built = root / dataset_id(env_id, level)
        if target.exists():
            shutil.rmtree(target)
        os.replace(built, target)
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
        shutil.rmtree(root, ignore_errors=True)
