"""A frozen copy of π_β beside the learner: the piece BC-Q-penalty, IBRL, PEX, JSRL and CCL-ENS share (a helper
module, not a method). Put `FrozenBehaviour` before the base algorithm in a method's bases:

    class PEX(FrozenBehaviour, TwoProposals, TD3): fresh_actor = True

`behaviour` is π_β (no gradients; part of the saved state); the actor starts as π_β too unless the method
learns a fresh policy beside it (`fresh_actor`).
"""

from __future__ import annotations

import copy

import torch


class FrozenBehaviour:
    fresh_actor = False  # True: the actor stays as initialised, π_β lives only in `behaviour`

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        attributes = getattr(cls, "state_attributes", None)  # None: another mixin (TwoProposals), no base yet
        if attributes is not None and "behaviour" not in attributes:  # checkpoints and resume state hold π_β
            cls.state_attributes = (*attributes, "behaviour")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.behaviour = copy.deepcopy(self.actor).requires_grad_(False)  # π_β once load_actor ran

    def load_actor(self, actor_state):
        if not self.fresh_actor:
            super().load_actor(actor_state)
        self.behaviour.load_state_dict(actor_state)

    def adopt_actor(self, module: torch.nn.Module) -> None:
        """A user's TorchScript π_β: the actor (unless fresh) and, frozen, `behaviour`."""
        if self.fresh_actor:
            raise ValueError("this method learns a fresh policy beside π_β and needs π_β as a wsrl actor")
        super().adopt_actor(module)
        # A copy: the actor trains, π_β does not (no optimiser holds it; used under no_grad only: a ScriptModule's
        # flags stay, as TD3's copied target's).
        self.behaviour = copy.deepcopy(module).to(self.device)
