"""SAC from scratch: the from-scratch baseline of the SAC base (Fig 12's reference line for ws_sac).

CleanRL's sac_continuous_action.py: uniform-random actions for `sac.scratch_random_steps` (its 5K), the
temperature from `sac.scratch_initial_temperature` (its α = 1), the log σ head as initialised.
"""

from wsrl.methods import Method
from wsrl.sac import SAC

METHOD = Method(
    name="sac",
    summary="SAC from scratch (the SAC base's baseline)",
    agent=SAC,
    loads=(),
    from_scratch=True,
    base="sac",
)
