"""BC penalty on the Q-net update (paper section 4.2): the critic's target subtracts a
behaviour distance at the next state,

    y = r + γ (1 − terminated) (min_i Q'_i(s', ã') − α D(π_β(s'), π'(s')))

with D the mean squared difference over action dimensions, π_β the frozen behavioural
actor and π' the target actor (ã' is π'(s') with TD3's smoothing noise). α = 0 is TD3's
target. The paper finds it does not reduce degradation. Changes relative to TD3:
`td_target` (and a frozen copy of the behavioural actor).

Before the policy phase π' is the behavioural actor itself, so D = 0 and the collection
and critic-only phases are TD3's: runs fork from the shared pretraining.
"""

from wsrl.methods import ACTOR, Method
from wsrl.methods.frozen_behaviour import FrozenBehaviour
from wsrl.td3 import TD3


class BCQPenalty(FrozenBehaviour, TD3):
    def td_target(self, batch):
        target = super().td_target(batch)
        distance = (self.behaviour(batch.next_obs) - self.actor_target(batch.next_obs)).square().mean(dim=-1)
        return target - self.hp.discount * batch.not_done * self.alpha * distance


METHOD = Method(
    name="bc_q_penalty",
    summary="WS-TD3 with a behaviour-distance penalty inside the critic's target",
    agent=BCQPenalty,
    loads=(ACTOR,),
    alpha="weight of the behaviour distance in the target (authors: 3e-9, 3e-8, ..., 3e-1)",
    alpha_domain={"minimum": 0},  # a penalty: α = 0 is TD3
)
