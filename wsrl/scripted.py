"""Hand-written experts for the Fetch tasks (protocol.md: scripted experts instead of TD3 ones).

Each is a stateless function of the flattened observation (observation ⊕ desired_goal).
Fetch `observation` layout (25): grip_pos 0:3, object_pos 3:6, object_rel_pos 6:9,
gripper_state 9:11, object_rot 11:14, object_velp 14:17, object_velr 17:20,
grip_velp 20:23, gripper_vel 23:25; the goal follows at 25:28. Actions are
(dx, dy, dz, gripper) in [-1, 1]; gripper +1 opens, -1 closes.
"""

from __future__ import annotations

import numpy as np

GAIN = 10.0  # position error (m) -> action; the env scales actions by 5 cm


def _parts(obs: np.ndarray):
    return obs[0:3], obs[3:6], obs[9:11], obs[25:28]


def _move(grip: np.ndarray, target: np.ndarray, gripper: float) -> np.ndarray:
    return np.clip(np.append(GAIN * (target - grip), gripper), -1.0, 1.0)


def _pusher(obs: np.ndarray, behind: float, follow_through: float) -> np.ndarray:
    """Approach the object from the side opposite the goal, then push it toward the goal.

    While pushing, the gripper aims `follow_through` times the remaining distance past its
    contact point (1 = stop with the object on the goal; more = strike it so it slides).
    """
    grip, obj, _, goal = _parts(obs)
    to_goal = goal[:2] - obj[:2]
    distance = np.linalg.norm(to_goal)
    unit = to_goal / (distance + 1e-8)
    start = np.append(obj[:2] - behind * unit, obj[2])
    if np.linalg.norm(grip[:2] - start[:2]) > 0.02 and np.dot(grip[:2] - obj[:2], unit) > -behind * 0.5:
        return _move(grip, start + [0, 0, 0.06], -1.0)  # go around: over the object, behind it
    if np.linalg.norm(grip[:2] - start[:2]) > 0.02 and grip[2] > obj[2] + 0.02:
        return _move(grip, start + [0, 0, 0.06], -1.0)
    if grip[2] > obj[2] + 0.01 and np.linalg.norm(grip[:2] - start[:2]) <= 0.02:
        return _move(grip, start, -1.0)  # descend behind the object
    target = start + np.append(follow_through * distance * unit, 0.0)
    return _move(grip, target, -1.0)


def push(obs: np.ndarray) -> np.ndarray:
    return _pusher(obs, behind=0.06, follow_through=1.0)


def slide(obs: np.ndarray) -> np.ndarray:
    # The puck slides on a low-friction table: strike it harder along the goal direction.
    return _pusher(obs, behind=0.08, follow_through=1.5)


def pick_and_place(obs: np.ndarray) -> np.ndarray:
    grip, obj, fingers, goal = _parts(obs)
    offset = obj - grip
    holding = np.linalg.norm(offset) < 0.02 and fingers.sum() < 0.065
    if holding:
        return _move(grip, goal, -1.0)
    if np.linalg.norm(offset[:2]) > 0.01:
        return _move(grip, obj + [0, 0, 0.05], 1.0)  # above the object, gripper open
    if offset[2] < -0.005:
        return _move(grip, obj, 1.0)  # descend, open
    return _move(grip, obj, -1.0)  # close around it


EXPERTS = {"FetchPush-v4": push, "FetchSlide-v4": slide, "FetchPickAndPlace-v4": pick_and_place}


def scripted_expert(env_id: str):
    if env_id not in EXPERTS:
        raise ValueError(f"no scripted expert for {env_id}; scripted experts exist for {', '.join(EXPERTS)}")
    return EXPERTS[env_id]
