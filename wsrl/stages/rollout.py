"""Stage `rollout`: episodes of an expert with exploration noise -> a demonstrations file.

The .npz holds per-transition arrays obs, action, reward, next_obs, terminated,
truncated, episode (id), plus episode_return (per episode) and the expert's identity.
"""

from __future__ import annotations


import numpy as np
import torch

from wsrl import grid, minari_io, settings
from wsrl.config import digest as config_digest
from wsrl.io import writing
from wsrl.nets import Actor
from wsrl.scripted import scripted_expert
from wsrl.stages.common import check_input, load_actor_state, make_training_env, record_config, setup_torch


def expert_policy(config: dict, env_id: str, level: str, spec, device):
    """A function obs -> action for the env's expert at `level` (scripted or a TD3 snapshot)."""
    if grid.is_scripted(config, env_id):
        return scripted_expert(env_id), f"scripted:{env_id}"
    path = grid.snapshot_path(env_id, level)
    check_input(config, "expert", env_id, level)
    hidden = config["td3"]["hidden_sizes"]
    actor = Actor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high).to(device)
    actor.load_state_dict(load_actor_state(path, spec, config, what="expert snapshot"))

    @torch.no_grad()
    def act(obs: np.ndarray) -> np.ndarray:
        return actor(torch.as_tensor(obs, dtype=torch.float32, device=device).unsqueeze(0))[0].cpu().numpy()

    return act, path


def run(config: dict, env_id: str, level: str) -> None:
    device = setup_torch(config)
    env, spec = make_training_env(config, env_id)
    policy, expert_name = expert_policy(config, env_id, level, spec, device)
    episodes = grid.env_setting(config, env_id, "demo_episodes", "demonstrations", "episodes")
    noise = config["demonstrations"]["exploration_noise"] * (spec.action_high - spec.action_low) / 2
    seed = config["bc"]["seed"]
    rng = np.random.default_rng([seed, 11])
    reset_seeds = np.random.SeedSequence([seed, 12]).generate_state(episodes)
    fields = {k: [] for k in ("obs", "action", "reward", "next_obs", "terminated", "truncated", "episode")}
    returns = []
    for episode, reset_seed in enumerate(reset_seeds):
        obs, _ = env.reset(seed=int(reset_seed))
        total, done = 0.0, False
        while not done:
            action = np.clip(policy(obs) + rng.normal(0.0, noise), spec.action_low, spec.action_high).astype(np.float32)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            for key, value in zip(fields, (obs, action, reward, next_obs, terminated, truncated, episode)):
                fields[key].append(value)
            total += reward
            obs, done = next_obs, terminated or truncated
        returns.append(total)
        if (episode + 1) % max(1, episodes // 10) == 0:
            print(f"rollout {env_id} level {level}: episode {episode + 1}/{episodes}, return {total:.1f}", flush=True)
    out = grid.DEMOS.format(env=env_id, level=level)
    arrays = {
        "obs": np.asarray(fields["obs"], np.float32),
        "action": np.asarray(fields["action"], np.float32),
        "reward": np.asarray(fields["reward"], np.float32),
        "next_obs": np.asarray(fields["next_obs"], np.float32),
        "terminated": np.asarray(fields["terminated"], bool),
        "truncated": np.asarray(fields["truncated"], bool),
        "episode": np.asarray(fields["episode"], np.int64),
        "episode_return": np.asarray(returns, np.float64),
    }
    with writing(out) as tmp:
        with open(tmp, "wb") as handle:  # np.savez would append ".npz" to a bare temp name
            np.savez_compressed(handle, **arrays, expert=np.asarray(expert_name))
    random_return = minari_io.random_policy_return(env, seed, episodes=10)
    minari_io.write_dataset(
        arrays, env, env_id, level, target=minari_io.dataset_path(env_id, level),
        description=f"wsrl demonstrations: {episodes} episodes of the {env_id} expert at level {level} ({expert_name}) "
                    f"with N(0, {config['demonstrations']['exploration_noise']}) exploration noise; config "
                    f"{config_digest(config)}; ref_min_score: a uniform-random policy over 10 episodes",
        ref_min_score=random_return, ref_max_score=float(np.mean(returns)))
    print(f"{episodes} episodes, {len(arrays['reward'])} transitions, mean return {np.mean(returns):.1f}", flush=True)
    record_config(grid.DEMOS_DIR.format(env=env_id, level=level), "rollout", {"env": env_id, "level": level}, config,
                  settings=settings.rollout(config, env_id))
