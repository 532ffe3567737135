"""CCL-PQD, the paper's method (section 5, eqs. 7-12): the confidence schedule of `ccl.py`
driving a Positive Q-value Distance constraint.

In action space, per sample, with both vectors gradients of losses to minimise:
    g_D = ∂/∂a MSE(a, a_buffer)        at a = π(s)
    g_Q = ∂/∂a (-mean Q1(s, a))        at a = π(s)
    g⊥  = g_D                                  if g_D·g_Q > 0           (eq. 10)
          g_D - (g_D·g_Q / ‖g_Q‖²) g_Q         otherwise (rejection, eq. 11)
and the gradient back-propagated through π is (eq. 12)
    (1 - α) g⊥ + α g_Q
so α = 1 is exactly TD3's actor gradient, and g⊥ never opposes the Q ascent.
Changes relative to TD3: `action_gradient` only (plus the α schedule).
"""

import torch

from wsrl.methods import ACTOR, Method
from wsrl.methods.ccl import OPTIONS, ConfidenceSchedule
from wsrl.td3 import TD3


def pqd_direction(g_d: torch.Tensor, g_q: torch.Tensor, alpha) -> torch.Tensor:
    """(1 - α) g⊥ + α g_Q with g⊥ the PQD part of g_D (rows are samples)."""
    dot = (g_d * g_q).sum(dim=-1, keepdim=True)
    g_q_sq = g_q.square().sum(dim=-1, keepdim=True).clamp_min(torch.finfo(g_q.dtype).tiny)
    rejection = g_d - dot / g_q_sq * g_q
    g_perp = torch.where(dot > 0, g_d, rejection)
    return (1 - alpha) * g_perp + alpha * g_q


class CCLPQD(ConfidenceSchedule, TD3):
    def action_gradient(self, batch, action, q1, g_q):
        self.refresh_alpha(batch)
        g_d = 2 * (action - batch.action) / action.numel()  # ∂/∂a of MSE(a, a_buffer)
        return pqd_direction(g_d, g_q, self.scheduled)


METHOD = Method(
    name="ccl_pqd",
    summary="CCL-PQD: confidence-scheduled Positive Q-value Distance constraint (the paper's method)",
    agent=CCLPQD,
    loads=(ACTOR,),
    alpha="α_start of the confidence schedule (authors: 1e-2, 1e-3, 1e-4)",
    alpha_domain={"exclusiveMinimum": 0, "maximum": 1},  # log10 α_start; α = 1 is TD3
    options=OPTIONS,
)
