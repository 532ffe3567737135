"""The Fetch scripted experts solve their tasks (they are the behavioural policies of the Fetch runs)."""

from __future__ import annotations

import numpy as np
import pytest

from wsrl.envs import make_env
from wsrl.scripted import scripted_expert


def success_rate(env_id: str, episodes: int, first_seed: int = 1000) -> float:
    env, policy = make_env(env_id), scripted_expert(env_id)
    successes = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=first_seed + episode)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        successes.append(info["is_success"])
    env.close()
    return float(np.mean(successes))


# Measured on 200 episodes (seeds 1000-1099 and 5000-5099): Push 1.00,
# PickAndPlace 1.00, Slide 0.33-0.38 (the puck is launched to coast to a goal out of reach).
@pytest.mark.parametrize("env_id, at_least", [("FetchPush-v4", 0.9), ("FetchPickAndPlace-v4", 0.9),
                                              ("FetchSlide-v4", 0.2)])
def test_scripted_expert_success_rate(env_id, at_least):
    assert success_rate(env_id, episodes=40) >= at_least


def test_unknown_env_has_no_scripted_expert():
    with pytest.raises(ValueError, match="no scripted expert for Hopper-v5"):
        scripted_expert("Hopper-v5")
