"""The Fetch scripted experts solve their tasks (they are the behavioural policies of the Fetch runs)."""

from __future__ import annotations

import numpy as np
import pytest

from wsrl.envs import FETCH_ENVS, make_env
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


@pytest.mark.parametrize("env_id", FETCH_ENVS)
def test_fetch_observations_by_index_are_the_librarys_bit_for_bit(env_id):
    """wsrl.envs.fast_fetch_observations looks joints and sites up once: over a 1,000-step rollout of random
    actions (with resets), every observation and reward equals gymnasium-robotics' own."""
    import gymnasium as gym

    from wsrl.envs import FlattenGoal, _register_robotics, make_env

    _register_robotics()
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (1000, 4)).astype(np.float32)
    rollouts = []
    for env in (make_env(env_id, 100), FlattenGoal(gym.make(env_id, max_episode_steps=100))):
        obs, _ = env.reset(seed=3)
        seen, rewards = [obs], []
        for action in actions:
            obs, reward, terminated, truncated, _ = env.step(action)
            seen.append(obs)
            rewards.append(reward)
            if terminated or truncated:
                seen.append(env.reset()[0])
        rollouts.append((np.array(seen), np.array(rewards)))
    (mine, my_rewards), (theirs, their_rewards) = rollouts
    assert mine.shape == theirs.shape and np.array_equal(mine, theirs) and np.array_equal(my_rewards, their_rewards)
    assert make_env(env_id, 100).unwrapped.generate_mujoco_observations.__module__ == "wsrl.envs"
