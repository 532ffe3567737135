"""BC policy penalty (paper eq. 6/7, Fig 10): the actor minimises

    α · (−mean Q1(s, π(s))) + (1 − α) · MSE(π(s), a_buffer)

so α = 1 is TD3's actor loss and α = 0 behaviour cloning on the buffer. Changes relative to
TD3: `actor_loss` only.
"""

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3


class BCPolicyPenalty(TD3):
    def penalty_alpha(self, batch):
        """The α weighing the two terms (constant here; CCL-BC schedules it)."""
        return self.alpha

    def actor_loss(self, batch, action, q1):
        alpha = self.penalty_alpha(batch)
        return alpha * -q1.mean() + (1 - alpha) * (action - batch.action).square().mean()


METHOD = Method(
    name="bc_policy_penalty",
    summary="WS-TD3 with a behaviour-cloning penalty in the actor loss",
    agent=BCPolicyPenalty,
    loads=(ACTOR,),
    alpha="weight of the Q term; 1 - α weighs the MSE to buffer actions (authors: 1e-4, 1e-2, 0.1, 0.5)",
    alpha_domain={"minimum": 0, "maximum": 1},  # a convex combination of the two losses
)
