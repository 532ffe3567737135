"""TD3 from scratch: the paper's off-policy baseline (Figs 3, 11; Table I "TD3"; `ddpg` and `sac` are the other
bases').

No behavioural policy: uniform-random actions for `td3.random_steps`, then TD3: the expert-training run
of a seed, run to the warm-start runs' length (rule td3_baseline).
"""

from wsrl.methods import Method
from wsrl.td3 import TD3

METHOD = Method(
    name="td3",
    summary="TD3 from scratch (the expert-training run of each seed)",
    agent=TD3,
    loads=(),
    from_scratch=True,
)
