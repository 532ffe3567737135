"""The base algorithms a warm-start method builds on: TD3 (the paper's), DDPG and SAC.

A base is an agent class (a subclass of wsrl.td3.TD3: the loop, buffer, phases, evaluation, fork and
resume are shared) and the config section of its hyperparameters. A method names its base
(wsrl.methods.Method.base); methods on one base that leave its collection and critic-only phases
alone share one pretraining per base.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any
from collections.abc import Callable

from wsrl.ddpg import DDPG
from wsrl.sac import SAC, SACConfig
from wsrl.td3 import TD3, TD3Config


@dataclass(frozen=True)
class Base:
    name: str
    agent: type[TD3]
    # The agent's settings from a study config: hyperparameters(config, from_scratch) (SAC from scratch starts at
    # CleanRL's temperature 1 and its own log σ; a warm start at the measured ones).
    hyperparameters: Callable[[dict, bool], Any]
    sections: tuple[str, ...]  # the config sections they come from (a job's settings)
    random_steps: Callable[[dict], int]  # uniform-random steps before a run from scratch starts learning


def _td3_hyperparameters(config: dict, from_scratch: bool = False) -> TD3Config:
    return TD3Config.from_config(config["td3"])


def _td3_random_steps(config: dict) -> int:
    return config["td3"]["random_steps"]


BASES = {
    "td3": Base("td3", TD3, _td3_hyperparameters, ("td3",), _td3_random_steps),
    "ddpg": Base("ddpg", DDPG, _td3_hyperparameters, ("td3",), _td3_random_steps),  # Fujimoto's: TD3's 25K
    # (td3: hidden sizes and buffer size; CleanRL's learning_starts 5K from scratch)
    "sac": Base("sac", SAC, SACConfig.from_study, ("sac", "td3"), lambda config: config["sac"]["scratch_random_steps"]),
}
DEFAULT = "td3"


def get(name: str) -> Base:
    if name not in BASES:
        raise KeyError(f"unknown base algorithm {name!r}; known: {', '.join(BASES)}")
    return BASES[name]
