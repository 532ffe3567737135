"""Evaluation: N episodes stepped side by side, one batched forward of the policy per step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from wsrl.envs import eval_seeds, make_env


@dataclass(frozen=True)
class EvalResult:
    return_mean: float
    return_std: float
    success_rate: float  # NaN for tasks without an `is_success` signal
    returns: tuple[float, ...]


class Evaluator:
    """Separate envs seeded from the run seed; each evaluation replays the same initial states."""

    def __init__(self, env_id: str, run_seed: int, episodes: int, max_episode_steps: int | None = None):
        self.envs = [make_env(env_id, max_episode_steps) for _ in range(episodes)]
        self.seeds = eval_seeds(run_seed, episodes)

    def __call__(self, act_batch: Callable[[np.ndarray], np.ndarray]) -> EvalResult:
        n = len(self.envs)
        obs = np.stack([env.reset(seed=seed)[0] for env, seed in zip(self.envs, self.seeds)])
        returns = np.zeros(n)
        success = np.full(n, np.nan)
        active = np.ones(n, dtype=bool)
        while active.any():
            idx = np.flatnonzero(active)
            actions = act_batch(obs[idx])
            for j, i in enumerate(idx):
                next_obs, reward, terminated, truncated, info = self.envs[i].step(actions[j])
                returns[i] += reward
                obs[i] = next_obs
                if terminated or truncated:
                    active[i] = False
                    if "is_success" in info:
                        success[i] = float(info["is_success"])
        return EvalResult(
            return_mean=float(returns.mean()),
            return_std=float(returns.std()),
            success_rate=float(np.nan if np.isnan(success).all() else np.nanmean(success)),
            returns=tuple(float(r) for r in returns),
        )

    def close(self) -> None:
        for env in self.envs:
            env.close()
