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
    hyperparameters: Callable[[dict], Any]  # the agent's settings from a study config
    sections: tuple[str, ...]  # the config sections they come from (a job's settings)


BASES = {
    "td3": Base("td3", TD3, lambda config: TD3Config.from_config(config["td3"]), ("td3",)),
    "ddpg": Base("ddpg", DDPG, lambda config: TD3Config.from_config(config["td3"]), ("td3",)),
    "sac": Base("sac", SAC, SACConfig.from_study, ("sac", "td3")),  # (td3: hidden sizes and buffer size)
}
DEFAULT = "td3"


def get(name: str) -> Base:
    if name not in BASES:
        raise KeyError(f"unknown base algorithm {name!r}; known: {', '.join(BASES)}")
    return BASES[name]
