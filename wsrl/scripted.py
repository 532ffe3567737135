"""Hand-written experts for the Fetch tasks (docs/protocol.md: scripted experts instead of TD3 ones).

Each is a stateless function of the flattened observation (observation ⊕ desired_goal).
Fetch `observation` layout (25): grip_pos 0:3, object_pos 3:6, object_rel_pos 6:9,
gripper_state 9:11, object_rot 11:14, object_velp 14:17, object_velr 17:20,
grip_velp 20:23, gripper_vel 23:25; the goal follows at 25:28. Actions are
(dx, dy, dz, gripper) in [-1, 1]; gripper +1 opens, -1 closes.
"""

from __future__ import annotations

import numpy as np

GAIN = 10.0  # position error (m) -> action; the env scales actions by 5 cm
STEP_SECONDS = 0.04  # one env step: 20 MuJoCo substeps of 2 ms
TOP_SPEED = 0.05 / STEP_SECONDS  # m/s of the gripper at action 1
PUCK_DECELERATION = 1.0  # m/s², FetchSlide's puck on its table (measured from coasting puck tracks)
STILL = 0.02  # m/s: below this the object counts as at rest
HOLD = np.array([0.0, 0.0, 0.0, -1.0])  # stay put, gripper closed


def _parts(obs: np.ndarray):
    return obs[0:3], obs[3:6], obs[9:11], obs[25:28]


def _move(grip: np.ndarray, target: np.ndarray, gripper: float, speed: float = 1.0) -> np.ndarray:
    """Proportional step toward `target`, its largest component capped at `speed`."""
    delta = GAIN * (target - grip)
    delta *= min(1.0, speed / (np.abs(delta).max() + 1e-8))
    return np.clip(np.append(delta, gripper), -1.0, 1.0)


def _pusher(obs: np.ndarray, approach: float, clearance: float, above: float):
    """The geometry every pusher shares, and its move to the start of a push.

    Returns (action to reach the push start, or None once pushing may begin), plus the
    object's distance to the goal, the unit vector toward the goal, and the gripper's
    offset along that line (negative: behind the object). The approach never sweeps through the object:
    lift straight up until clear of it, travel above it, descend `approach` behind it.
    """
    grip, obj, _, goal = _parts(obs)
    to_goal = goal[:2] - obj[:2]
    distance = float(np.linalg.norm(to_goal))
    unit = to_goal / (distance + 1e-8)
    offset = grip[:2] - obj[:2]
    along, across = offset @ unit, offset @ np.array([-unit[1], unit[0]])
    in_position = grip[2] < obj[2] + 0.02 and along < -0.01 and abs(across) < 0.012
    if in_position:
        return None, distance, unit, along
    start = np.append(obj[:2] - approach * unit, obj[2])
    if np.linalg.norm(grip[:2] - start[:2]) > 0.01:
        if grip[2] < obj[2] + above:
            return _move(grip, np.append(grip[:2], obj[2] + clearance), -1.0), distance, unit, along
        return _move(grip, np.append(start[:2], obj[2] + clearance), -1.0), distance, unit, along
    return _move(grip, start, -1.0), distance, unit, along


def push(obs: np.ndarray) -> np.ndarray:
    """Get behind the block on its line to the goal, then push it there at half speed
    (faster pushes let it slide past the goal)."""
    grip, obj, _, goal = _parts(obs)
    reposition, _, unit, along = _pusher(obs, approach=0.06, clearance=0.08, above=0.045)
    if reposition is not None:
        return reposition
    return _move(grip, np.append(goal[:2] + along * unit, obj[2]), -1.0, speed=0.5)


def slide(obs: np.ndarray) -> np.ndarray:
    """The goal lies out of reach on a low-friction table: push the puck slowly while its
    course settles onto the goal line, then speed up toward the launch speed (1.2 √(2ad), the
    factor tuned on success) and let go once the puck would coast to the goal (v² / 2a ≥ d);
    if it stops short, line up and push again."""
    grip, obj, _, goal = _parts(obs)
    velocity = (obs[14:16] + obs[20:22]) / STEP_SECONDS  # object_velp is relative to the gripper, × dt
    speed = float(np.linalg.norm(velocity))
    distance = float(np.linalg.norm(goal[:2] - obj[:2]))
    if speed < STILL and distance < 0.04:
        return HOLD  # on the goal (success within 5 cm): leave it there
    if speed > STILL and speed**2 / (2 * PUCK_DECELERATION) >= distance:
        unit = (goal[:2] - obj[:2]) / (distance + 1e-8)
        if velocity @ unit > 0.9 * speed:
            return HOLD  # it coasts to the goal: let go
    reposition, distance, unit, along = _pusher(obs, approach=0.05, clearance=0.06, above=0.035)
    if reposition is None:
        on_course = speed > 0.15 and velocity @ unit > 0.98 * speed
        launch = min(1.0, 1.2 * np.sqrt(2 * PUCK_DECELERATION * distance) / TOP_SPEED)
        return _move(grip, np.append(goal[:2] + along * unit, obj[2]), -1.0, speed=launch if on_course else 0.2)
    if speed > STILL:
        return HOLD  # wait for it to stop before lining up again
    return reposition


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
