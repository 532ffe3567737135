"""DDPG from scratch: the from-scratch baseline of the DDPG base (Fig 12's reference line for ws_ddpg).

Fujimoto et al.'s OurDDPG, as the expert-training TD3 runs: uniform-random actions for `td3.random_steps`
(their 25K), then DDPG.
"""

from wsrl.ddpg import DDPG
from wsrl.methods import Method

METHOD = Method(
    name="ddpg",
    summary="DDPG from scratch (the DDPG base's baseline)",
    agent=DDPG,
    loads=(),
    from_scratch=True,
    base="ddpg",
)
