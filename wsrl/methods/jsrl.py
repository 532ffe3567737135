"""JSRL (Uchendu et al., ICML 2023, "Jump-Start Reinforcement Learning") on TD3.

Two policies: the guide π_β (frozen) and an exploration policy π (a **new**, freshly initialised actor that
learns with TD3 from every transition, the guide's included). Each training episode, the guide acts for its
first h steps and π after:

    a_t = π_β(s_t) + ε    if t < h          (ε: TD3's exploration noise, as ws_td3's collection around π_β)
    a_t = π(s_t) + ε      otherwise

and h follows the paper's curriculum of n stages (`stages`), h_i = round(H (1 − i / n)), H the episode's time
limit: it starts at h_0 = H (the guide alone) and moves to the next stage after an evaluation of the policy
phase whose return holds within the tolerance of the best return so far (the step-0 evaluation included):

    R ≥ R_best − α · |R_best|   →   i ← min(i + 1, n)

The evaluation runs the same combined policy at the current h, without noise (so step 0 is π_β's return, as
ws_td3's, tested). α, the knob swept, is the tolerance and not n: the tolerance is what bounds the drop the
curriculum accepts before handing the learner more of the episode, the very quantity on the max-drop axis of
Fig 12; n only sets how fine the steps are. Changes relative to TD3: who acts (by the step of the episode), the
curriculum, and an actor that does not start from π_β. Its own pretraining (the critic-only phase's TD target
is the fresh actor's).
"""

import math

import numpy as np
import torch

from wsrl.loop import POLICY
from wsrl.methods import ACTOR, Method
from wsrl.methods.frozen_behaviour import FrozenBehaviour
from wsrl.td3 import TD3


def guide_steps(horizon: int, stage: int, stages: int) -> int:
    """h_i = round(H (1 − i / n)): the steps of an episode the guide acts at curriculum stage i."""
    return round(horizon * (1 - stage / stages))


def advances(episode_return: float, best: float, tolerance: float) -> bool:
    """The curriculum's test: the return holds within the tolerance of the best so far."""
    return episode_return >= best - tolerance * abs(best)


class JSRL(FrozenBehaviour, TD3):
    fresh_actor = True  # π_β guides (`behaviour`); the exploration policy starts fresh

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.stage, self.best = 0, -math.inf  # curriculum stage i; best evaluation return so far
        self.episode_step = self.evaluation_step = 0

    @property
    def guided_steps(self) -> int:
        return guide_steps(self.spec.max_episode_steps, self.stage, self.options["stages"])

    def begin_episode(self) -> None:
        self.episode_step = 0

    @torch.no_grad()
    def explore(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        guided = self.episode_step < self.guided_steps
        self.episode_step += 1
        if not guided:
            return super().explore(obs, rng)
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0)
        return self.with_exploration_noise(self.behaviour(obs_t)[0].cpu().numpy(), rng)

    def begin_evaluation(self) -> None:
        self.evaluation_step = 0

    @torch.no_grad()
    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        policy = self.behaviour if self.evaluation_step < self.guided_steps else self.actor
        self.evaluation_step += 1
        return policy(torch.as_tensor(obs, dtype=torch.float32, device=self.device)).cpu().numpy()

    def end_evaluation(self, row: dict) -> None:
        episode_return = row["return_mean"]
        if row["phase"] == POLICY and advances(episode_return, self.best, self.alpha):
            self.stage = min(self.stage + 1, self.options["stages"])
        self.best = max(self.best, episode_return)

    def extra_state(self) -> dict:
        return {"stage": self.stage, "best": self.best, "episode_step": self.episode_step}

    def load_extra_state(self, state: dict) -> None:
        self.stage, self.best, self.episode_step = state["stage"], state["best"], state["episode_step"]


METHOD = Method(
    name="jsrl",
    summary="JSRL: π_β acts for the first h steps of each episode, a new policy after; h lowered by a curriculum",
    agent=JSRL,
    loads=(ACTOR,),
    alpha="tolerance of the curriculum: the next stage after an evaluation ≥ best − α·|best|",
    alpha_domain={"minimum": 0},  # 0: only an evaluation as good as the best so far moves it on
    options={"stages": {"type": "integer", "minimum": 1,
                        "description": "n stages of the curriculum: h_i = round(H (1 - i / n))"}},
    changes_pretraining=True,
    since_paper=True,
)
