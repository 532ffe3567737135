"""Confidence Constrained Learning (paper section 5): the schedule shared by CCL-PQD and CCL-BC.

Every `measure_every` critic updates, on the sampled batch, the critic's confidence is the
percentile of the buffer action among noisy actions (eq. 8):

    P = N(Q1(s, a) > Q1(s, a + ε)) / N(Q1(s, a + ε)),   ε ~ U(-1, 1)^action_dim, no clipping

and α follows P log-linearly from α_start (at P <= start_percentile) to 1 (at P = 1):

    α = α_start                                                   if P < start_percentile
    α = 10^interp(P, [start_percentile, 1], [log10 α_start, 0])   otherwise

α stays fixed between two measurements. Both stay on the device (no host sync).
"""

from __future__ import annotations

import math

import torch

from wsrl.buffer import Batch

OPTIONS = {
    "measure_every": {"type": "integer", "minimum": 1, "description": "critic updates between two measurements of P"},
    "noise_samples": {"type": "integer", "minimum": 1, "description": "noise vectors ε per sampled state"},
    "start_percentile": {"type": "number", "minimum": 0, "exclusiveMaximum": 1,
                         "description": "P at and below which α = α_start"},
}

# Noisy Q evaluations per chunk, to bound memory at (chunk x hidden) floats.
_CHUNK_ROWS = 32768


@torch.no_grad()
def confidence_percentile(q1, obs: torch.Tensor, action: torch.Tensor, noise_samples: int,
                          generator: torch.Generator) -> torch.Tensor:
    """P of eq. 8 as a 0-d tensor: fraction of (state, noise) pairs with Q1(s, a) > Q1(s, a + ε)."""
    batch, act_dim = action.shape
    q_reference = q1(obs, action)  # [B]
    per_chunk = max(1, _CHUNK_ROWS // batch)
    above = torch.zeros((), device=action.device)
    for start in range(0, noise_samples, per_chunk):
        k = min(per_chunk, noise_samples - start)
        noise = torch.rand(batch, k, act_dim, generator=generator, device=action.device) * 2 - 1
        q_noisy = q1(obs.unsqueeze(1).expand(batch, k, obs.shape[1]), action.unsqueeze(1) + noise)  # [B, k]
        above += (q_reference.unsqueeze(1) > q_noisy).sum()
    return above / (batch * noise_samples)


def scheduled_alpha(percentile: torch.Tensor, alpha_start: float, start_percentile: float) -> torch.Tensor:
    """α from P: α_start below start_percentile, then log-linear up to 1 at P = 1."""
    log_start = math.log10(alpha_start)
    fraction = ((percentile - start_percentile) / (1 - start_percentile)).clamp(0, 1)
    interpolated = torch.pow(10.0, log_start * (1 - fraction))
    return torch.where(percentile < start_percentile, torch.full_like(interpolated, alpha_start), interpolated)


class ConfidenceSchedule:
    """Mixin for a TD3 subclass: keeps `self.scheduled` (α) up to date before each actor update."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.scheduled = torch.tensor(float(self.alpha), device=self.device)
        self._measured_at: int | None = None

    def confidence(self, batch: Batch) -> torch.Tensor:
        """The critic's confidence in [0, 1] that sets α: P of eq. 8 (CCL-ENS measures its own)."""
        percentile = confidence_percentile(self.critic.q1, batch.obs, batch.action,
                                           self.options["noise_samples"], self.generator)
        self.log.add("confidence_p", percentile)
        return percentile

    def refresh_alpha(self, batch: Batch) -> None:
        every = self.options["measure_every"]
        if self._measured_at is not None and self.critic_updates - self._measured_at < every:
            return
        self.scheduled = scheduled_alpha(self.confidence(batch), self.alpha, self.options["start_percentile"])
        self._measured_at = self.critic_updates

    def current_alpha(self) -> float:
        return float(self.scheduled)

    def extra_state(self) -> dict:
        return {"scheduled": self.scheduled.clone(), "measured_at": self._measured_at}

    def load_extra_state(self, state: dict) -> None:
        self.scheduled, self._measured_at = state["scheduled"].to(self.device), state["measured_at"]
