"""Gradient clipping (paper section 3.4, Fig 8): the actor's gradient g = ∇_θ Q(s, π_θ(s)),
over all actor parameters, is rescaled to norm α whenever it exceeds it:

    if ‖g‖ > α:  g <- α g / ‖g‖

Changes relative to TD3: `actor_backward` only. (With Adam, whose ε is 1e-8, thresholds
this small still change the step size; hence the authors' grid 3e-9 ... 3e-3.)
"""

import torch

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3


class GradClip(TD3):
    def actor_backward(self, batch):
        super().actor_backward(batch)
        grads = [p.grad for p in self.actor_params]
        norm = torch.nn.utils.get_total_norm(grads)
        torch._foreach_mul_(grads, (self.alpha / norm).clamp(max=1.0))  # α g / ‖g‖ when ‖g‖ > α


METHOD = Method(
    name="grad_clip",
    summary="WS-TD3 with the actor's gradient norm clipped to α",
    agent=GradClip,
    loads=(ACTOR,),
    alpha="clipping threshold on the actor's total gradient norm (authors: 3e-9, 3e-8, 3e-6, 3e-3)",
    alpha_domain={"exclusiveMinimum": 0},  # a norm threshold
)
