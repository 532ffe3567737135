"""Divergence: a run stops at the first non-finite loss or parameter, naming the run, step and quantity.

The losses are checked through the running sums the agent logs anyway (a sum is finite only
while every value added to it is), every `divergence.check_every` environment steps, so the
check adds no work to the TD3 update itself; parameters are checked before each evaluation.
What happens next is config's choice (`divergence.on_divergence`): the job fails, or the run
is recorded as diverged (its evaluations up to that step, and `diverged_at` in its curve).
"""

from __future__ import annotations

import torch


class Diverged(RuntimeError):
    """A run produced a non-finite loss or parameter; `rows` are its evaluations before `step`."""

    def __init__(self, label: str, step: int, quantity: str, rows: list[dict]):
        super().__init__(f"{label}: diverged at step {step}: {quantity} is not finite")
        self.label, self.step, self.quantity, self.rows = label, step, quantity, list(rows)


def non_finite_parameter(modules: dict[str, torch.nn.Module]) -> str | None:
    """The name of the first parameter holding NaN or ±inf, or None."""
    for name, module in modules.items():
        for parameter_name, parameter in module.named_parameters():
            if not bool(torch.isfinite(parameter).all()):
                return f"{name} parameter {parameter_name}"
    return None
