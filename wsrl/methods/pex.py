"""PEX (Zhang, Xu & Yu, ICLR 2023, "Policy Expansion for Bridging Offline-to-Online RL") on TD3.

The policy set {π_β, π}: π_β frozen, π a **new** policy (freshly initialised, not π_β) that learns with TD3.
Each step acts with one of the two proposals, drawn by a Boltzmann distribution over the **online** critics'
values, as the reference's `select_action` (inv_temperature 10 there; wsrl/methods/proposals.py):

    P(π_β's action) = sigmoid(α (Q(s, a_β) − Q(s, π(s) + ε))),  Q = min_i Q_i

and the TD target bootstraps from the same composite choice at s' (its value the target critics'): an
adaptation, since the reference builds on IQL, whose target is V(s′) with no policy in it. The reference acts
ε-greedily (ε = 0.1) over that distribution in evaluation; here evaluation takes the greedy choice,
deterministic like every method's, once the critic has had an update: before that (step 0 and the
collection phase) a fresh critic's greedy choice is arbitrary, so evaluation acts with π_β, and every warm
start's R_0 is π_β's return: PEX's max drop counts the composite's fall below π_β (wsrl.metrics).
There is no offline critic to load: the critics are fresh, as every warm start's. Changes relative to TD3:
the two proposals when acting, evaluating and bootstrapping, and an actor that does not start from π_β. Its
own pretraining (collection acts with the composite).
"""

import torch

from wsrl.methods import ACTOR, Method
from wsrl.methods.proposals import TwoProposals
from wsrl.td3 import TD3


class PEX(TwoProposals, TD3):
    fresh_actor = True  # π_β joins the policy set (`behaviour`); the new policy starts fresh

    def choosing_critic(self) -> torch.nn.Module:
        return self.critic

    @torch.no_grad()
    def act_batch(self, obs):
        if self.critic_updates == 0:  # the critic knows nothing yet: the start is π_β, as every warm start's
            return self.behaviour(torch.as_tensor(obs, dtype=torch.float32, device=self.device)).cpu().numpy()
        return super().act_batch(obs)


METHOD = Method(
    name="pex",
    summary="PEX: a frozen π_β beside a new policy; the critic's Boltzmann choice acts and bootstraps",
    agent=PEX,
    loads=(ACTOR,),
    alpha="inverse temperature of the choice between π_β and the new policy (reference: 10)",
    alpha_domain={"minimum": 0},  # 0: a fair coin between the policies
    changes_pretraining=True,
    since_paper=True,
)
