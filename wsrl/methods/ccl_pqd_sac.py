"""CCL-PQD on SAC: the paper's constraint (ccl_pqd.py, eqs. 7-12) applied to SAC's mean action.

With μ_a(s) = center + scale · tanh(μ(s)) the mean action and α the confidence schedule of ccl.py,
    g_D = ∂/∂μ_a MSE(μ_a, a_buffer),   g_Q = ∂/∂μ_a (-mean Q1(s, μ_a))
    g⊥  = g_D where g_D·g_Q > 0, else its rejection from g_Q                    (eqs. 10-11)
and the actor's parameters descend
    α ∇_θ L_π  +  (1 - α) (∂μ_a/∂θ)ᵀ g⊥                                          (eq. 12 on SAC)
SAC's whole loss (entropy term and min Q of the sampled action) takes g_Q's place, so α = 1 is exactly SAC;
as in ccl_pqd, g⊥ never opposes Q1's ascent at the mean action (SAC's loss follows min(Q1, Q2) at a sample,
so that is the nearest statement the constraint can make). Changes relative to SAC: `actor_gradient_terms`.
"""

import torch

from wsrl.methods import ACTOR, Method
from wsrl.methods.ccl import OPTIONS, ConfidenceSchedule
from wsrl.methods.ccl_pqd import pqd_direction
from wsrl.sac import SAC


class CCLPQDSAC(ConfidenceSchedule, SAC):
    def actor_gradient_terms(self, batch, loss):
        self.refresh_alpha(batch)
        mean_action = self.actor(batch.obs)
        with torch.no_grad():
            rows = batch.obs.shape[0]
            _, g_q = self.critic.q1_input_gradient(batch.obs, mean_action.detach(), self._minus_mean(rows))
            g_d = 2 * (mean_action.detach() - batch.action) / mean_action.numel()  # ∂/∂μ_a of MSE(μ_a, a_buffer)
            g_perp = pqd_direction(g_d, g_q, 0.0)  # (1 - 0) g⊥ + 0 g_Q
        return [self.scheduled * loss, mean_action], [None, (1 - self.scheduled) * g_perp]


METHOD = Method(
    name="ccl_pqd_sac",
    summary="CCL-PQD on SAC: the confidence-scheduled PQD constraint on the mean action (base sac)",
    agent=CCLPQDSAC,
    loads=(ACTOR,),
    alpha="α_start of the confidence schedule (as ccl_pqd's)",
    alpha_domain={"exclusiveMinimum": 0, "maximum": 1},
    options=OPTIONS,
    base="sac",
)
