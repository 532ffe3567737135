"""Demonstrations in and out as Minari datasets (Farama; D4RL's successor), the field's format.

In: a dataset source (config.behaviour, kind dataset) is read and checked here for BC.

Every demonstration set the study makes (`rollout`) is also written as a Minari dataset under
data/minari/, id `wsrl/<env>/expert-<level>-v0`, holding exactly the episodes, observations,
actions, rewards, terminations and truncations of the project's own demos.npz (float32
observations: a Minari episode has T + 1 of them, its last the final next observation). Another
project reads it with `minari.load_dataset(id)` and MINARI_DATASETS_PATH=<study>/data/minari.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wsrl import grid
from wsrl.io import CheckpointError, OutputError, write_error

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


def random_policy_return(env, seed: int, episodes: int) -> float:
    """Mean return of uniform-random actions (a dataset's reference minimum), seeded apart from the data."""
    rng = np.random.default_rng([seed, 13])
    returns = []
    for reset_seed in np.random.SeedSequence([seed, 14]).generate_state(episodes):
        env.reset(seed=int(reset_seed))
        total, done = 0.0, False
        while not done:
            action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
            _, reward, terminated, truncated, _ = env.step(action)
            total, done = total + reward, terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def write_dataset(arrays: dict, env, env_id: str, level: str, description: str, target: str | Path,
                  ref_min_score: float, ref_max_score: float, dataset_name: str | None = None,
                  algorithm: str = "wsrl rollout (TD3 expert or scripted, with noise)") -> None:
    """Write the demonstrations as the Minari dataset `target` (a directory), atomically: it is built under a
    private root and moved into place, so a killed job leaves no half-written dataset."""
    import gymnasium as gym
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    target = Path(target)
    name = dataset_name or dataset_id(env_id, level)
    obs_dim = arrays["obs"].shape[1]
    buffers = [EpisodeBuffer(id=e["id"], observations=e["observations"], actions=e["actions"], rewards=e["rewards"],
                             terminations=e["terminations"], truncations=e["truncations"], infos={})
               for e in episodes_of(arrays)]
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        root = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent)).resolve()  # (Minari: absolute)
    except OSError as exc:  # a read-only or unwritable directory
        raise write_error(target, exc) from exc
    # h5py crashes the process (a segfault in its deallocators) when the disk fills while it writes: the room it
    # needs (the arrays, with the observations twice, and HDF5's overhead) is checked before it starts.
    needed = 2 * sum(np.asarray(a).nbytes for a in arrays.values()) + (8 << 20)
    free = shutil.disk_usage(target.parent).free
    if free < needed:
        shutil.rmtree(root, ignore_errors=True)
        raise OutputError(f"cannot write {target}: no space left on device ({free / 1e6:.1f} MB free in "
                          f"{target.parent}, the dataset needs about {needed / 1e6:.1f} MB)")
    previous = os.environ.get("MINARI_DATASETS_PATH")
    try:
        os.environ["MINARI_DATASETS_PATH"] = str(root)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # (Minari warns of every optional field left empty)
            minari.create_dataset_from_buffers(
                name, buffers, env=env.unwrapped.spec,  # (the registered env: without wsrl's wrappers)
                observation_space=gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32),
                action_space=env.action_space, algorithm_name=algorithm,
                author="wsrl", author_email="-", code_permalink="wsrl/stages/rollout.py", description=description,
                ref_min_score=ref_min_score, ref_max_score=ref_max_score, num_episodes_average_score=len(buffers))
        built = root / name
        if target.exists():
            shutil.rmtree(target)
        os.replace(built, target)
    except OSError as exc:  # the disk filled, or the directory went read-only, while it was written
        raise write_error(target, exc) from exc
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
        shutil.rmtree(root, ignore_errors=True)


# --- in: a dataset as a source (config.behaviour, kind dataset) --------------------------------------------
@dataclass(frozen=True)
class Demonstrations:
    name: str  # the dataset's id or path, as configured
    path: str  # its directory
    sha256: str  # of its data files: the provenance of everything built from it
    obs: np.ndarray  # [transitions, obs_dim] float32, in episode order
    actions: np.ndarray
    episodes: int
    episode_return_mean: float


def dataset_dir(config: dict, source: str) -> Path:
    """The directory of a dataset source: a path as configured, else its id under MINARI_DATASETS_PATH (or,
    when that is unset, the study's own data/minari)."""
    entry = config["behaviour"][source]
    name = entry["dataset"]
    if entry.get("make"):  # the study's own
        return Path(grid.MADE_DATASET.format(env=entry["env"], source=source))
    if Path(name).is_dir():
        return Path(name)
    return Path(os.environ.get("MINARI_DATASETS_PATH", DATASETS)) / name


def dataset_files(config: dict, source: str) -> list[str]:
    """The files whose content makes the dataset (Snakemake's inputs, hashed into the provenance)."""
    data = dataset_dir(config, source) / "data"
    return sorted(str(p) for p in data.glob("*") if p.is_file()) if data.is_dir() else [str(data / "metadata.json")]


def content_sha256(files: list[str]) -> str:
    digest = hashlib.sha256()
    for file in files:
        digest.update(Path(file).name.encode())
        digest.update(Path(file).read_bytes())
    return digest.hexdigest()


def read_dataset(config: dict, source: str, spec) -> Demonstrations:
    """A dataset source's demonstrations, checked: it exists, its spaces match the env's, its env id matches
    (unless config.behaviour.<source>.env_differs says why it may not), its episodes are non-empty and finite.
    Every failure names the dataset and what is wrong."""
    import minari

    entry = config["behaviour"][source]
    name, directory = entry["dataset"], dataset_dir(config, source)
    where = f"dataset {name!r} (config.behaviour.{source}.dataset, at {directory})"
    if not (directory / "data" / "metadata.json").is_file():
        raise CheckpointError(f"{where} not found: no Minari dataset there (MINARI_DATASETS_PATH="
                              f"{os.environ.get('MINARI_DATASETS_PATH', '(unset: data/minari)')})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dataset = minari.MinariDataset(directory / "data")
    except Exception as exc:  # a corrupt file: say which dataset
        raise CheckpointError(f"{where} is unreadable ({type(exc).__name__}: {exc})") from exc
    obs_space, act_space = dataset.observation_space, dataset.action_space
    if getattr(obs_space, "shape", None) != (spec.obs_dim,):
        raise CheckpointError(f"{where}: its observation space {obs_space} does not match {spec.env_id}'s "
                              f"({spec.obs_dim} values)")
    if getattr(act_space, "shape", None) != (spec.act_dim,) or not (
            np.allclose(act_space.low, spec.action_low) and np.allclose(act_space.high, spec.action_high)):
        raise CheckpointError(f"{where}: its action space {act_space} does not match {spec.env_id}'s "
                              f"(Box({spec.action_low}, {spec.action_high}))")
    recorded = dataset.storage.metadata.get("env_spec")
    recorded_id = json.loads(recorded)["id"] if recorded else None
    if recorded_id != spec.env_id and not entry.get("env_differs"):
        raise CheckpointError(f"{where}: it was recorded on env {recorded_id!r}, not {spec.env_id}; if it may differ, "
                              f"say why in config.behaviour.{source}.env_differs")
    try:
        episodes = list(dataset.iterate_episodes())
    except Exception as exc:  # a truncated or garbage HDF5 file (h5py's OSError, RuntimeError): say which dataset
        raise CheckpointError(f"{where}: its episodes are unreadable ({type(exc).__name__}: {exc}); the dataset's "
                              f"files are truncated or corrupt: make or download it again") from exc
    if not episodes:
        raise CheckpointError(f"{where} holds no episode")
    obs, actions, returns = [], [], []
    for e in episodes:
        if len(e.actions) == 0:
            raise CheckpointError(f"{where}: episode {e.id} is empty")
        for field, values in (("observations", e.observations), ("actions", e.actions), ("rewards", e.rewards)):
            if not np.all(np.isfinite(values)):
                raise CheckpointError(f"{where}: episode {e.id} has non-finite {field}")
        excess = float(max(np.max(e.actions - act_space.high), np.max(act_space.low - e.actions), 0.0))
        if excess > 1e-6:  # BC would clone actions no env step takes (the study bounds every action it simulates)
            raise CheckpointError(f"{where}: episode {e.id}'s actions leave the dataset's own action space "
                                  f"[{act_space.low.min():g}, {act_space.high.max():g}] (by up to {excess:.3g}); "
                                  f"clip them to the bounds where the dataset is made, or record the actions the "
                                  f"env was stepped with")
        obs.append(np.asarray(e.observations[:-1], np.float32))
        actions.append(np.asarray(e.actions, np.float32))
        returns.append(float(np.sum(e.rewards)))
    return Demonstrations(name, str(directory), content_sha256(dataset_files(config, source)), np.concatenate(obs),
                          np.concatenate(actions), len(episodes), float(np.mean(returns)))
