"""Environment factory: MuJoCo v5 locomotion and Fetch v4 manipulation tasks.

Fetch observations are dicts; the agent sees `observation` concatenated with
`desired_goal` (docs/protocol.md), with the sparse reward and 100-step episodes.
"""

from __future__ import annotations

import pickle
import warnings
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

MUJOCO_ENVS = ("HalfCheetah-v5", "Hopper-v5", "Ant-v5", "Humanoid-v5")
BOX2D_ENVS = ("LunarLanderContinuous-v3",)  # gymnasium's box2d extra (the paper's human-demonstration task)
FETCH_ENVS = ("FetchPush-v4", "FetchSlide-v4", "FetchPickAndPlace-v4")
FETCH_EPISODE_STEPS = 100


def is_fetch(env_id: str) -> bool:
    return env_id in FETCH_ENVS


def _register_robotics() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)


class FlattenGoal(gym.ObservationWrapper):
    """Fetch dict observation -> concat(observation, desired_goal), float64 like MuJoCo envs."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        spaces = env.observation_space
        dim = spaces["observation"].shape[0] + spaces["desired_goal"].shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float64)

    def observation(self, observation):
        return np.concatenate([observation["observation"], observation["desired_goal"]])


def fast_fetch_observations(env: gym.Env) -> None:
    """Replace a Fetch env's `generate_mujoco_observations` with the same computation on indices looked up
    once: gymnasium-robotics looks every robot joint and site up by name (mj_name2id) at every step, ~40%
    of a FetchPush step here. Observations and rewards stay bit-identical (tests/test_scripted.py)."""
    import mujoco
    from gymnasium_robotics.utils import rotations

    fetch = env.unwrapped
    model, utils = fetch.model, fetch._utils
    joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
              for name in fetch._model_names.joint_names if name.startswith("robot")]
    one_dof = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    if not all(model.jnt_type[j] in one_dof for j in joints):
        return  # another robot than the Fetch arm: keep the library's lookups
    qpos_index, qvel_index = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
    grip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
    target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "object0") if fetch.has_object else -1
    dt = fetch.n_substeps * model.opt.timestep

    def generate_mujoco_observations():
        data = fetch.data
        grip_pos = data.site_xpos[grip]
        grip_velp = utils.get_site_jacp(model, data, grip) @ data.qvel * dt
        robot_qpos, robot_qvel = data.qpos[qpos_index], data.qvel[qvel_index]
        if fetch.has_object:
            object_pos = data.site_xpos[target]
            object_rot = rotations.mat2euler(data.site_xmat[target].reshape(3, 3))
            object_velp = utils.get_site_jacp(model, data, target) @ data.qvel * dt
            object_velr = utils.get_site_jacr(model, data, target) @ data.qvel * dt
            object_rel_pos = object_pos - grip_pos
            object_velp -= grip_velp
        else:
            object_pos = object_rot = object_velp = object_velr = object_rel_pos = np.zeros(0)
        return (grip_pos, object_pos, object_rel_pos, robot_qpos[-2:], object_rot, object_velp, object_velr,
                grip_velp, robot_qvel[-2:] * dt)

    fetch.generate_mujoco_observations = generate_mujoco_observations


@dataclass(frozen=True)
class EnvSpec:
    env_id: str
    obs_dim: int
    act_dim: int
    action_low: np.ndarray
    action_high: np.ndarray
    max_episode_steps: int


def make_env(env_id: str, max_episode_steps: int | None = None) -> gym.Env:
    if env_id not in MUJOCO_ENVS + FETCH_ENVS + BOX2D_ENVS:
        raise ValueError(f"unsupported env {env_id!r}; supported: {', '.join(MUJOCO_ENVS + FETCH_ENVS + BOX2D_ENVS)}")
    if is_fetch(env_id):
        _register_robotics()
        env = gym.make(env_id, max_episode_steps=max_episode_steps or FETCH_EPISODE_STEPS)
        fast_fetch_observations(env)
        return FlattenGoal(env)
    if env_id in BOX2D_ENVS:
        return ReplayableEpisode(gym.make(env_id, **({"max_episode_steps": max_episode_steps}
                                                     if max_episode_steps else {})))
    if max_episode_steps is None:
        return gym.make(env_id)
    return gym.make(env_id, max_episode_steps=max_episode_steps)


def env_spec(env: gym.Env) -> EnvSpec:
    space = env.action_space
    return EnvSpec(
        env_id=env.spec.id,
        obs_dim=int(env.observation_space.shape[0]),
        act_dim=int(space.shape[0]),
        action_low=space.low.astype(np.float32),
        action_high=space.high.astype(np.float32),
        max_episode_steps=int(env.spec.max_episode_steps),
    )


def within_bounds(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The env's action bounds, applied to an action as training and evaluation both apply them (the MuJoCo and
    Fetch envs do not clip: an action past its bounds would be simulated as it is). Its dtype is kept."""
    return np.clip(action, low, high)


def eval_seeds(run_seed: int, episodes: int) -> list[int]:
    """Fixed initial states for evaluation, separate from training (authors: seed + 100).

    Every evaluation of a run uses the same episodes, so successive evaluations (and runs
    of different methods with the same seed) are compared on identical starts.
    """
    return [int(s) for s in np.random.SeedSequence([run_seed, 100]).generate_state(episodes)]


def training_seed(run_seed: int, stream: int) -> int:
    """Seed of a training env reset; `stream` separates the run's start from the policy-phase fork."""
    return int(np.random.SeedSequence([run_seed, stream]).generate_state(1)[0])


# --- the training env's state, for resuming a run bit-identically --------------------------------------
def _time_limit(env: gym.Env):
    while not hasattr(env, "_elapsed_steps"):
        env = env.env
    return env


class ReplayableEpisode(gym.Wrapper):
    """Box2D's world cannot be saved, but it is deterministic: the episode's state is its start (the env's
    RNG before the reset, and the reset's seed) and the actions taken since, which `replay` steps again."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.start, self.actions = None, []

    def reset(self, *, seed=None, options=None):
        self.start = {"np_random": self.env.unwrapped.np_random.bit_generator.state
                      if self.env.unwrapped._np_random is not None else None, "seed": seed}
        self.actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self.actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def episode(self) -> dict:
        return {"start": self.start, "actions": list(self.actions)}

    def replay(self, episode: dict) -> None:
        start = episode["start"]
        if start["np_random"] is not None:
            self.env.unwrapped.np_random.bit_generator.state = start["np_random"]
        self.reset(seed=start["seed"])
        for action in episode["actions"]:
            self.step(action)


def env_state(env: gym.Env) -> dict:
    """Everything the env's future depends on: MuJoCo's whole MjData (state, warm start and the derived
    quantities the next step reads), the env's RNG, the time limit's counter, a Fetch task's goal; for a
    Box2D env the episode so far (ReplayableEpisode)."""
    if isinstance(env, ReplayableEpisode):
        return {"episode": env.episode()}
    unwrapped = env.unwrapped
    state = {"data": pickle.dumps(unwrapped.data), "np_random": unwrapped.np_random.bit_generator.state,
             "elapsed_steps": _time_limit(env)._elapsed_steps}
    if hasattr(unwrapped, "goal"):
        state["goal"] = np.array(unwrapped.goal, copy=True)
    return state


def set_env_state(env: gym.Env, state: dict) -> None:
    """Restore env_state into an env of the same id that has been reset once."""
    import mujoco

    if "episode" in state:
        env.replay(state["episode"])
        return
    unwrapped = env.unwrapped
    mujoco.mj_copyData(unwrapped.data, unwrapped.model, pickle.loads(state["data"]))
    unwrapped.np_random.bit_generator.state = state["np_random"]
    _time_limit(env)._elapsed_steps = state["elapsed_steps"]
    if "goal" in state:
        unwrapped.goal = np.array(state["goal"], copy=True)
