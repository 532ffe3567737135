"""DDPG (Lillicrap et al., 2016) as Fujimoto et al.'s "OurDDPG": a warm-start base beside TD3.

TD3's networks, optimisers and settings (config `td3`: 256-256 MLPs, Adam 3e-4, batch 256,
τ 0.005, γ 0.99, exploration N(0, 0.1)); it changes exactly TD3's three additions back:
  * one critic, no clipped double Q:   y = r + γ (1 - terminated) Q'(s', π'(s'))
  * no target-policy smoothing:        the target action is π'(s') itself
  * no delayed policy update:          actor and targets update after every critic update
(config.td3's policy_noise, noise_clip and policy_delay are TD3's and unused here). The actor's
loss, -mean Q(s, π(s)), and everything else are TD3's.
"""

from __future__ import annotations

import torch

from wsrl.td3 import TD3


class DDPG(TD3):
    critic_count = 1

    @property
    def policy_delay(self) -> int:
        return 1

    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        return self.actor_target(next_obs)
