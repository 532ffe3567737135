"""A stand-in for a human demonstrator: imperfect demonstrations of LunarLanderContinuous-v3.

The paper ran CCL-PQD from human corrective trajectories on continuous Lunar Lander. No human is
at hand, so gymnasium's own heuristic controller (`gymnasium.envs.box2d.lunar_lander.heuristic`)
stands in for a competent pilot who is imperfect in two ways, and a supervisor corrects:

  * a noisy hand: the pilot's action is the heuristic's + N(0, noise²), clipped to [-1, 1];
  * lapses: at each step, with probability `lapse_probability`, the pilot lapses for `lapse_steps`
    steps and holds a uniform-random action drawn at the lapse's start;
  * corrective takeovers: when during a lapse the lander tilts more than `takeover_angle` rad or
    falls faster than `takeover_speed` (its observation's vertical speed), the supervisor takes over
    with the noiseless heuristic for `takeover_steps` steps (and the lapse ends).

Everything is seeded from `seed`: episode starts, the hand's noise, lapses and their actions. The
episodes are written as a Minari dataset (wsrl.minari_io), the env's π_β coming from BC on it.
"""

from __future__ import annotations

import numpy as np

LANDER = "LunarLanderContinuous-v3"
ANGLE, VERTICAL_SPEED = 4, 3  # indices in the lander's observation


def imperfect_episodes(env, options: dict) -> dict:
    """Transitions of `options["episodes"]` episodes (the demos.npz arrays, with who acted at each step)."""
    from gymnasium.envs.box2d.lunar_lander import heuristic

    rng = np.random.default_rng([options["seed"], 21])
    starts = np.random.SeedSequence([options["seed"], 22]).generate_state(options["episodes"])
    fields = {k: [] for k in ("obs", "action", "reward", "next_obs", "terminated", "truncated", "episode", "actor")}
    returns = []
    for episode, start in enumerate(starts):
        obs, _ = env.reset(seed=int(start))
        lapse = takeover = 0
        lapse_action = np.zeros(2, np.float32)
        total, done = 0.0, False
        while not done:
            if takeover == 0 and lapse == 0 and rng.random() < options["lapse_probability"]:
                lapse, lapse_action = options["lapse_steps"], rng.uniform(-1, 1, 2).astype(np.float32)
            if lapse and (abs(obs[ANGLE]) > options["takeover_angle"]
                          or obs[VERTICAL_SPEED] < -options["takeover_speed"]):
                lapse, takeover = 0, options["takeover_steps"]
            if takeover:
                action, who = np.asarray(heuristic(env.unwrapped, obs), np.float32), 2
                takeover -= 1
            elif lapse:
                action, who = lapse_action, 1
                lapse -= 1
            else:
                noisy = heuristic(env.unwrapped, obs) + rng.normal(0.0, options["noise"], 2)
                action, who = np.clip(noisy, -1.0, 1.0).astype(np.float32), 0
            next_obs, reward, terminated, truncated, _ = env.step(action)
            for key, value in zip(fields, (obs, action, reward, next_obs, terminated, truncated, episode, who)):
                fields[key].append(value)
            total += reward
            obs, done = next_obs, terminated or truncated
        returns.append(total)
    arrays = {key: np.asarray(values, dtype) for (key, values), dtype in zip(
        fields.items(), (np.float32, np.float32, np.float32, np.float32, bool, bool, np.int64, np.int8))}
    arrays["episode_return"] = np.asarray(returns, np.float64)
    return arrays
