"""CCL-BC: the CCL confidence schedule (ccl.py) with the plain BC distance instead of PQD,

    α_t · (−mean Q1(s, π(s))) + (1 − α_t) · MSE(π(s), a_buffer),   α_t from the schedule

i.e. the BC policy penalty with a scheduled α. Against ccl_pqd it isolates what PQD adds
(an ablation the paper implies but does not show). Changes relative to TD3: `actor_backward`.
"""

from wsrl.methods import ACTOR, Method
from wsrl.methods.bc_policy_penalty import penalised_actor_loss
from wsrl.methods.ccl import OPTIONS, ConfidenceSchedule
from wsrl.td3 import TD3


class CCLBC(ConfidenceSchedule, TD3):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.init_schedule()

    def actor_backward(self, batch):
        self.refresh_alpha(batch)
        action = self.actor(batch.obs)
        loss = penalised_actor_loss(self.critic.q1(batch.obs, action), action, batch.action, self.scheduled)
        loss.backward(inputs=self.actor_params)


METHOD = Method(
    name="ccl_bc",
    summary="CCL schedule with the plain BC distance (ablation of PQD)",
    agent=CCLBC,
    loads=(ACTOR,),
    alpha="α_start of the confidence schedule (as ccl_pqd)",
    options=OPTIONS,
)
