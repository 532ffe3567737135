"""Learning-rate reduction (paper section 3.4): the actor's Adam learning rate is α instead of
td3.actor_lr, θ_{t+1} = θ_t + α ∇_θ Q(s, π_θ(s)) in spirit. Changes relative to TD3: `actor_lr`."""

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3


class LRReduction(TD3):
    @property
    def actor_lr(self) -> float:
        return self.alpha


METHOD = Method(
    name="lr_reduction",
    summary="WS-TD3 with a lowered actor learning rate α",
    agent=LRReduction,
    loads=(ACTOR,),
    alpha="the actor's learning rate (authors: 3e-7, 3e-6, 3e-5, 3e-4)",
    alpha_domain={"exclusiveMinimum": 0},  # a learning rate
)
