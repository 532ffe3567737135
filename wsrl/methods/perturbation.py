"""Perturbation network (BCQ-like, paper eq. 4): the behavioural actor π_β is frozen and a
second network ξ learns a bounded correction of its action,

    π(s) = clip(π_β(s) + ξ(s, π_β(s))),   ξ = α · max_action · tanh(MLP(s, π_β(s)))

trained to maximise Q1(s, π(s)); TD3's target uses the target copy of the same policy,
behavioural action + target perturbation. Changes relative to TD3: `make_actor` (what the
actor is). ξ starts at 0, so π = π_β at step 0 and through the frozen phases; the run keeps
its own pretraining (its agent draws its networks' initial weights in another order).
"""

import torch
from torch import nn

from wsrl.methods import ACTOR, Method
from wsrl.nets import Actor, mlp
from wsrl.td3 import TD3


class PerturbedActor(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden, action_low, action_high, bound: float):
        super().__init__()
        self.behaviour = Actor(obs_dim, act_dim, hidden, action_low, action_high).requires_grad_(False)
        self.perturbation = mlp([obs_dim + act_dim, *hidden, act_dim])
        # ξ starts at exactly 0 (its output layer zero), so π = π_β at step 0 and the drop is measured
        # from the same start as every other method; the output layer's gradient is not zero.
        torch.nn.init.zeros_(self.perturbation[-1].weight)
        torch.nn.init.zeros_(self.perturbation[-1].bias)
        self.bound = bound

    def perturb(self, obs, behaviour_action):
        scale = self.behaviour.scale
        return self.bound * scale * torch.tanh(self.perturbation(torch.cat([obs, behaviour_action], dim=-1)))

    def forward(self, obs):
        with torch.no_grad():
            behaviour_action = self.behaviour(obs)
        action = behaviour_action + self.perturb(obs, behaviour_action)
        center, scale = self.behaviour.center, self.behaviour.scale
        return torch.clamp(action, center - scale, center + scale)


class Perturbation(TD3):
    def make_actor(self):
        spec = self.spec
        return PerturbedActor(spec.obs_dim, spec.act_dim, list(self.hp.hidden_sizes), spec.action_low,
                              spec.action_high, bound=self.alpha)

    def load_actor(self, actor_state):
        self.actor.behaviour.load_state_dict(actor_state)
        self.actor_target.load_state_dict(self.actor.state_dict())


METHOD = Method(
    name="perturbation",
    summary="frozen behavioural actor plus a learned perturbation bounded by α (BCQ-like)",
    agent=Perturbation,
    loads=(ACTOR,),
    alpha="bound of the perturbation, in units of max_action (authors: 0.01, 0.1, 0.2, 0.25, 1)",
    alpha_domain={"minimum": 0},  # a bound: α = 0 is the frozen behavioural policy
    changes_pretraining=True,
)
