"""BC policy penalty (paper eq. 6/7, Fig 10): the actor minimises

    α · (−mean Q1(s, π(s))) + (1 − α) · MSE(π(s), a_buffer)

so α = 1 is TD3's actor loss and α = 0 behaviour cloning on the buffer. Changes relative to
TD3: `actor_backward` only.
"""

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3


def penalised_actor_loss(q1, action, buffer_action, alpha):
    return alpha * -q1.mean() + (1 - alpha) * (action - buffer_action).square().mean()


class BCPolicyPenalty(TD3):
    def actor_backward(self, batch):
        action = self.actor(batch.obs)
        loss = penalised_actor_loss(self.critic.q1(batch.obs, action), action, batch.action, self.alpha)
        loss.backward(inputs=self.actor_params)


METHOD = Method(
    name="bc_policy_penalty",
    summary="WS-TD3 with a behaviour-cloning penalty in the actor loss",
    agent=BCPolicyPenalty,
    loads=(ACTOR,),
    alpha="weight of the Q term; 1 - α weighs the MSE to buffer actions (authors: 1e-4, 1e-2, 0.1, 0.5)",
)
