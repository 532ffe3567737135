"""Warm-started PPO: the on-policy reference point of the Pareto plots (paper section 6).

A Gaussian policy N(μ(s), diag σ²) whose mean μ is the behavioural actor (same architecture,
its weights loaded), a state-independent log σ, and a fresh value function. PPO with the
usual MuJoCo settings (clipped surrogate 0.2, GAE λ 0.95, 2048-step rollouts, 10 epochs of
minibatches of 64, Adam 3e-4, advantage normalisation, gradient norm 0.5), all read from
config. For a comparison on equal terms with the off-policy runs, it follows the same
phases: no updates while collecting, value-function updates only in the critic-only phase,
PPO from the first step of the policy phase on. Rollouts end at the phase boundaries, so the
rollout that ends at the first policy step (collected by the unchanged behavioural policy,
hence on-policy) gives the first policy update, and the learning rate is annealed over the
policy phase only. Value clipping is an option (`clip_value_loss`): at 0.2 on unscaled MuJoCo
returns it lets V move about 0.2 per sample and rollout, so V cannot fit its targets
(docs/methods.md). Evaluation is deterministic (the mean). Time-limit truncations bootstrap from
V(final observation); only terminations end returns.

This is not a TD3 variant: the method supplies its own `runner`.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from torch import nn

from wsrl.divergence import Diverged, non_finite_parameter
from wsrl.envs import env_state, set_env_state, training_seed, within_bounds
from wsrl.evaluation import Evaluator, evaluation_row
from wsrl.loop import COLLECTION, POLICY, START_STREAM, Phases
from wsrl.methods import ACTOR, Method
from wsrl.nets import Actor, mlp
from wsrl.resume import Resume
from wsrl.td3 import RunningMeans

OPTIONS = {
    "rollout_steps": {"type": "integer", "minimum": 1},
    "epochs": {"type": "integer", "minimum": 1},
    "minibatch_size": {"type": "integer", "minimum": 1},
    "clip": {"type": "number", "exclusiveMinimum": 0},
    "gae_lambda": {"type": "number", "minimum": 0, "maximum": 1},
    "discount": {"type": "number", "minimum": 0, "maximum": 1},
    "lr": {"type": "number", "exclusiveMinimum": 0},
    "anneal_lr": {"type": "boolean", "description": "anneal the lr linearly to 0 over the policy phase"},
    "clip_value_loss": {"type": "boolean", "description": "clip V's change per update at `clip` (CleanRL's default)"},
    "value_coef": {"type": "number", "minimum": 0},
    "entropy_coef": {"type": "number", "minimum": 0},
    "max_grad_norm": {"type": "number", "exclusiveMinimum": 0},
    "initial_std": {"type": "number", "exclusiveMinimum": 0, "description": "σ at the start, in units of max_action"},
}


class GaussianPolicy(nn.Module):
    def __init__(self, spec, hidden: list[int], initial_std: float):
        super().__init__()
        self.mean = Actor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high)
        self.log_std = nn.Parameter(torch.log(initial_std * self.mean.scale.clone()))

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean(obs), self.log_std.exp())


class PPOAgent:
    """Policy + value function + one optimiser, as CleanRL's ppo_continuous_action."""

    def __init__(self, spec, hidden: list[int], options: dict, device, seed: int):
        torch.manual_seed(seed)
        self.spec, self.options, self.device = spec, options, torch.device(device)
        self.policy = GaussianPolicy(spec, hidden, options["initial_std"]).to(self.device)
        self.value = mlp([spec.obs_dim, *hidden, 1]).to(self.device)
        self.optimizer = torch.optim.Adam([*self.policy.parameters(), *self.value.parameters()], lr=options["lr"])
        self.log = RunningMeans()

    def load_actor(self, actor_state: dict) -> None:
        self.policy.mean.load_state_dict(actor_state)

    @torch.no_grad()
    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.mean(torch.as_tensor(obs, dtype=torch.float32, device=self.device)).cpu().numpy()

    def update(self, rollout: dict, train_policy: bool, generator: torch.Generator) -> None:
        o = self.options
        n = rollout["obs"].shape[0]
        for _ in range(o["epochs"]):
            order = torch.randperm(n, generator=generator, device=self.device)
            for start in range(0, n, o["minibatch_size"]):
                idx = order[start:start + o["minibatch_size"]]
                obs, returns, old_values = rollout["obs"][idx], rollout["returns"][idx], rollout["values"][idx]
                value = self.value(obs).squeeze(-1)
                value_loss = (value - returns).square()
                if o["clip_value_loss"]:
                    clipped = old_values + (value - old_values).clamp(-o["clip"], o["clip"])
                    value_loss = torch.maximum(value_loss, (clipped - returns).square())
                value_loss = 0.5 * value_loss.mean()
                loss = o["value_coef"] * value_loss
                if train_policy:
                    dist = self.policy.distribution(obs)
                    log_ratio = dist.log_prob(rollout["actions"][idx]).sum(-1) - rollout["log_probs"][idx]
                    ratio = log_ratio.exp()
                    adv = rollout["advantages"][idx]
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                    surrogate = torch.maximum(-adv * ratio, -adv * ratio.clamp(1 - o["clip"], 1 + o["clip"])).mean()
                    loss = loss + surrogate - o["entropy_coef"] * dist.entropy().sum(-1).mean()
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if train_policy:
                    grads = [p.grad for p in self.policy.parameters() if p.grad is not None]
                    self.log.add("actor_grad_norm", torch.nn.utils.get_total_norm(grads))
                params = [*self.policy.parameters(), *self.value.parameters()]
                torch.nn.utils.clip_grad_norm_([p for p in params if p.grad is not None], o["max_grad_norm"])
                self.optimizer.step()
                self.log.add("critic_loss", value_loss)


def gae(rewards, values, next_values, terminated, episode_end, discount, lam):
    """Generalised advantage estimation over one rollout (arrays of length T).

    `next_values` is V of the next state (the final observation at a truncation);
    `terminated` stops bootstrapping, `episode_end` (termination or truncation) stops the
    λ-recursion from crossing into the next episode.
    """
    advantages = np.zeros_like(rewards)
    running = 0.0
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + discount * next_values[t] * (1.0 - terminated[t]) - values[t]
        running = delta + discount * lam * (1.0 - episode_end[t]) * running
        advantages[t] = running
    return advantages


def run(options: dict, *, hidden_sizes: list[int], phases: Phases, eval_every: int, env, spec, evaluator: Evaluator,
        actor_state: dict, seed: int, device, label: str, checkpoint_steps=(), save_checkpoint=None,
        resume: Resume | None = None) -> list[dict]:
    """One warm-started PPO run with the method's `options`; returns the evaluation rows (the curve).

    At each of `checkpoint_steps` it calls save_checkpoint(step, policy state, value state). With
    `resume`, the run continues from a saved state and saves its own between rollouts.
    """
    agent = PPOAgent(spec, hidden_sizes, options, device, seed)
    agent.load_actor(actor_state)
    generator = torch.Generator(device=agent.device).manual_seed(seed)
    low, high = spec.action_low, spec.action_high
    rows, started, elapsed_before = [], time.perf_counter(), 0.0

    def evaluate(step: int) -> None:
        parameter = non_finite_parameter({"policy": agent.policy, "value": agent.value})
        if parameter is not None:
            raise Diverged(label, step, parameter, rows)
        rows.append(evaluation_row(step, phases.phase_after(step), evaluator(agent.act_batch), agent.log.pop(),
                                   wall_seconds=elapsed_before + time.perf_counter() - started))
        print(f"[{label}] step {step:>8d}/{phases.total} {rows[-1]['phase']:<11s} eval {rows[-1]['return_mean']:10.1f} "
              f"± {rows[-1]['return_std']:7.1f}  value-loss {rows[-1]['critic_loss']:10.4g}", flush=True)

    obs, _ = env.reset(seed=training_seed(seed, START_STREAM))
    step, policy_updates = 0, 0
    boundaries = (phases.collection_end, phases.critic_only_end, phases.total)
    policy_updates_total = math.ceil((phases.total - phases.critic_only_end) / options["rollout_steps"])

    def state() -> dict:
        return {"step": step, "policy_updates": policy_updates, "rows": list(rows), "obs": obs,
                "policy": agent.policy.state_dict(), "value": agent.value.state_dict(),
                "optimizer": agent.optimizer.state_dict(), "torch_rng": torch.get_rng_state(),
                "generator": generator.get_state(), "env": env_state(env), "log": agent.log.state_dict(),
                "wall_seconds": elapsed_before + time.perf_counter() - started}

    saved = resume.start() if resume is not None else None
    if saved is None:
        evaluate(0)
    else:  # between two rollouts, as saved
        step, policy_updates, rows[:], obs = saved["step"], saved["policy_updates"], saved["rows"], saved["obs"]
        agent.policy.load_state_dict(saved["policy"])
        agent.value.load_state_dict(saved["value"])
        agent.optimizer.load_state_dict(saved["optimizer"])
        torch.set_rng_state(saved["torch_rng"])
        generator.set_state(saved["generator"])
        set_env_state(env, saved["env"])
        agent.log.load_state_dict(saved["log"])
        elapsed_before = saved["wall_seconds"]
        started = time.perf_counter()

    while step < phases.total:
        rollout_end = min(step + options["rollout_steps"], min(b for b in boundaries if b > step))
        buffers = {k: [] for k in ("obs", "actions", "log_probs", "rewards", "terminated", "ends", "final_obs")}
        while step < rollout_end:
            obs_t = torch.as_tensor(obs, dtype=torch.float32, device=agent.device)
            with torch.no_grad():
                dist = agent.policy.distribution(obs_t)
                action = dist.sample()  # torch's global RNG, seeded by the agent
                log_prob = dist.log_prob(action).sum(-1)
            next_obs, reward, terminated, truncated, _ = env.step(within_bounds(action.cpu().numpy(), low, high))
            for key, value in (("obs", obs), ("actions", action.cpu().numpy()), ("log_probs", float(log_prob)),
                               ("rewards", reward), ("terminated", float(terminated)),
                               ("ends", float(terminated or truncated)), ("final_obs", next_obs)):
                buffers[key].append(value)
            obs = env.reset()[0] if terminated or truncated else next_obs
            step += 1
            if step % eval_every == 0:
                evaluate(step)
            if step in checkpoint_steps:
                save_checkpoint(step, agent.policy.state_dict(), agent.value.state_dict())
        if step == phases.total:
            break  # nothing follows the last rollout
        # The update after a rollout is that of the phase the next step is in: the rollout ending at the
        # first policy step gives the first policy update.
        phase = phases.phase(step)
        if phase != COLLECTION:
            if phase == POLICY and options["anneal_lr"]:  # annealed over the policy phase's updates only
                for group in agent.optimizer.param_groups:
                    group["lr"] = options["lr"] * (1.0 - policy_updates / policy_updates_total)
            agent.update(_rollout(agent, buffers, options), train_policy=phase == POLICY, generator=generator)
            policy_updates += phase == POLICY
            quantity = agent.log.non_finite()
            if quantity is not None:
                raise Diverged(label, step, quantity, rows)
        if resume is not None and resume.due(step):
            resume.save(state())
    evaluator.close()
    return rows


def _rollout(agent: PPOAgent, buffers: dict, options: dict) -> dict:
    """The collected rollout as tensors, with GAE advantages and returns under the current V."""
    arrays = {key: np.asarray(items, np.float32) for key, items in buffers.items()}
    tensors = {key: torch.as_tensor(array, device=agent.device) for key, array in arrays.items()}
    with torch.no_grad():
        values = agent.value(tensors["obs"]).squeeze(-1)
        next_values = agent.value(tensors["final_obs"]).squeeze(-1)
    advantages = gae(arrays["rewards"], values.cpu().numpy(), next_values.cpu().numpy(), arrays["terminated"],
                     arrays["ends"], options["discount"], options["gae_lambda"])
    advantages_t = torch.as_tensor(advantages, device=agent.device)
    return {"obs": tensors["obs"], "actions": tensors["actions"], "log_probs": tensors["log_probs"],
            "values": values, "advantages": advantages_t, "returns": advantages_t + values}


METHOD = Method(
    name="ppo_ws",
    summary="warm-started PPO (on-policy reference point): Gaussian policy with the behavioural mean",
    agent=None,
    loads=(ACTOR,),
    options=OPTIONS,
    changes_pretraining=True,
    runner=run,
)
