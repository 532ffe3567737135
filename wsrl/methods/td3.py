"""TD3 from scratch: the paper's off-policy baseline (Figs 3, 11; Table I "TD3"; `ddpg` and `sac` are the other
bases').

No behavioural policy: uniform-random actions for `td3.random_steps`, then TD3. Its runs
are the expert-training runs of each seed, so the baseline costs nothing extra.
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
