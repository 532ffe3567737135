"""CCL-BC: the CCL confidence schedule (ccl.py) with the plain BC distance instead of PQD,

    α_t · (−mean Q1(s, π(s))) + (1 − α_t) · MSE(π(s), a_buffer),   α_t from the schedule

i.e. the BC policy penalty with a scheduled α. Against ccl_pqd it isolates what PQD adds
(an ablation the paper implies but does not show). Changes relative to the BC policy
penalty: where its α comes from.
"""

from wsrl.methods import ACTOR, Method
from wsrl.methods.bc_policy_penalty import BCPolicyPenalty
from wsrl.methods.ccl import OPTIONS, ConfidenceSchedule


class CCLBC(ConfidenceSchedule, BCPolicyPenalty):
    def penalty_alpha(self, batch):
        self.refresh_alpha(batch)
        return self.scheduled


METHOD = Method(
    name="ccl_bc",
    summary="CCL schedule with the plain BC distance (ablation of PQD)",
    agent=CCLBC,
    loads=(ACTOR,),
    alpha="α_start of the confidence schedule (as ccl_pqd)",
    alpha_domain={"exclusiveMinimum": 0, "maximum": 1},  # log10 α_start; α = 1 is TD3
    options=OPTIONS,
)
