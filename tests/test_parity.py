"""Parity: the project's TD3 update equals a plain CleanRL-style eager update (benchmarks/)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from benchmarks.td3_update import ACT, HIDDEN, OBS, ReferenceDDPG, ReferenceSAC, ReferenceTD3
from wsrl.buffer import Batch
from wsrl.envs import EnvSpec
from wsrl.td3 import TD3, TD3Config

SPEC = EnvSpec("HalfCheetah-v5", OBS, ACT, -np.ones(ACT, np.float32), np.ones(ACT, np.float32), 1000)


def assert_parity(mine: torch.Tensor, theirs: torch.Tensor) -> None:
    """Float tolerance for Adam: a single Adam step is ~lr = 3e-4 per weight, and its
    normalisation can amplify float rounding where a gradient is ~0, so a few elements may
    differ by a few 1e-6; the bulk must agree to float precision."""
    torch.testing.assert_close(mine, theirs, rtol=1e-4, atol=2e-5)
    assert (mine - theirs).abs().mean() < 1e-7


def copy_reference_into(agent: TD3, ref: ReferenceTD3) -> None:
    """Load the reference's weights into the project's agent (twin weights are [2, in, out])."""
    with torch.no_grad():
        for net, target in ((ref.qf1, 0), (ref.qf2, 1)):
            for i, layer in enumerate((net.fc1, net.fc2, net.fc3)):
                agent.critic.weights[i][target].copy_(layer.weight.t())
                agent.critic.biases[i][target, 0].copy_(layer.bias)
        for mine, theirs in zip([m for m in agent.actor.net if isinstance(m, torch.nn.Linear)],
                                (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mu)):
            mine.weight.copy_(theirs.weight)
            mine.bias.copy_(theirs.bias)
        agent.critic_target.load_state_dict(agent.critic.state_dict())
        agent.actor_target.load_state_dict(agent.actor.state_dict())


def test_project_update_matches_the_reference_update():
    hp = TD3Config((HIDDEN, HIDDEN), 64, 3e-4, 3e-4, 0.99, 0.005, 0.2, 0.5, 2, 0.1, 1000, 0)
    agent = TD3(SPEC, hp, "cpu", seed=1)
    ref = ReferenceTD3(seed=0)
    copy_reference_into(agent, ref)
    data = torch.Generator().manual_seed(3)
    for _ in range(6):
        obs, next_obs = torch.randn(64, OBS, generator=data), torch.randn(64, OBS, generator=data)
        act = torch.rand(64, ACT, generator=data) * 2 - 1
        rew = torch.randn(64, generator=data)
        done = (torch.rand(64, generator=data) < 0.2).float()
        # The same smoothing noise: the reference draws what the agent's generator will draw.
        probe = torch.Generator().manual_seed(0)
        probe.set_state(agent.generator.get_state())
        noise = torch.randn(64, ACT, generator=probe) * 0.2
        ref.update((obs, act, rew.unsqueeze(1), next_obs, done.unsqueeze(1)), noise)
        agent.update(Batch(obs, act, rew, next_obs, 1 - done), update_policy=True)
    for a, b in zip([m for m in agent.actor.net if isinstance(m, torch.nn.Linear)],
                                   (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mu)):
        assert_parity(a.weight, b.weight)
    for net, twin in ((ref.qf1, 0), (ref.qf2, 1)):
        for i, layer in enumerate((net.fc1, net.fc2, net.fc3)):
            assert_parity(agent.critic.weights[i][twin], layer.weight.t())
            assert_parity(agent.critic.biases[i][twin, 0], layer.bias)
    for net, twin in ((ref.qf1_target, 0), (ref.qf2_target, 1)):
        assert_parity(agent.critic_target.weights[1][twin], net.fc2.weight.t())
    # The updates moved the weights (the comparison is not between untouched copies).
    fresh = ReferenceTD3(seed=0)
    assert not torch.allclose(ref.qf1.fc2.weight, fresh.qf1.fc2.weight)
    assert not torch.allclose(ref.actor.fc2.weight, fresh.actor.fc2.weight)


# --- the hand-derived update against autograd's, every method ---------------------------------------
def _method_agents(name: str | None):
    """Two identical agents of `name` (None: plain TD3): one running the update by hand, one by autograd."""
    import copy

    from benchmarks.td3_update import ActorLike, base_hyperparameters, default_config
    from wsrl import methods

    hp = _small(base_hyperparameters(name))

    def make():
        if name is None:
            return TD3(SPEC, hp, "cpu", 0)
        options = {k: v for k, v in default_config()["methods"][name].items() if k not in ("alphas", "seeds")}
        alpha = default_config()["methods"][name].get("alphas", [None])[0]
        agent = methods.get(name).agent(SPEC, hp, "cpu", 0, alpha=alpha, options=options)
        wraps_actor = name == "perturbation" or methods.get(name).base == "sac"  # π_β inside another network
        behaviour = ActorLike(SPEC).state_dict() if wraps_actor else copy.deepcopy(agent.actor.state_dict())
        agent.load_actor(behaviour)
        return agent

    fast, eager = make(), make()
    eager.load_state_dict(fast.state_dict())
    eager.eager = True
    return fast, eager


def _off_policy_methods() -> list[str | None]:
    from wsrl import methods

    return [None] + [name for name, m in methods.registry().items()
                     if m.agent is not None and not m.from_scratch and m.runner is None]


@pytest.mark.parametrize("name", _off_policy_methods(), ids=lambda n: n or "td3")
def test_the_hand_derived_update_matches_autograds_for_every_method(name):
    """100 updates on identical batches, side by side: after every one, each parameter (actor, critic, their
    targets) within 1e-6 of the autograd update's, relative to its norm (most are bit-identical)."""
    fast, eager = _method_agents(name)
    data = torch.Generator().manual_seed(11)
    for update in range(100):
        batch = Batch(torch.randn(64, OBS, generator=data), torch.rand(64, ACT, generator=data) * 2 - 1,
                      torch.randn(64, generator=data), torch.randn(64, OBS, generator=data),
                      (torch.rand(64, generator=data) > 0.1).float())
        fast.update(batch, update_policy=True)
        eager.update(batch, update_policy=True)
        for module in ("actor", "critic", "actor_target", "critic_target"):
            for (key, mine), theirs in zip(getattr(fast, module).state_dict().items(),
                                           getattr(eager, module).state_dict().values()):
                relative = float((mine - theirs).norm() / theirs.norm().clamp_min(1e-30))
                assert relative <= 1e-6, (name, update, module, key, relative)
    assert float(fast.log.pop()["critic_loss"]) == pytest.approx(float(eager.log.pop()["critic_loss"]), rel=1e-6)


# --- the other bases against their plain references (benchmarks/td3_update.py) ------------------------------
def _small(hp):
    """A base's hyperparameters at the parity tests' batch of 64."""
    import dataclasses

    return dataclasses.replace(hp, batch_size=64)


def _batches(count: int, seed: int = 3):
    data = torch.Generator().manual_seed(seed)
    for _ in range(count):
        obs, next_obs = torch.randn(64, OBS, generator=data), torch.randn(64, OBS, generator=data)
        act = torch.rand(64, ACT, generator=data) * 2 - 1
        rew = torch.randn(64, generator=data)
        done = (torch.rand(64, generator=data) < 0.2).float()
        yield (obs, act, rew.unsqueeze(1), next_obs, done.unsqueeze(1)), Batch(obs, act, rew, next_obs, 1 - done)


def _copy_linears(mine: list[torch.nn.Linear], theirs) -> None:
    with torch.no_grad():
        for m, t in zip(mine, theirs):
            m.weight.copy_(t.weight)
            m.bias.copy_(t.bias)


def _copy_critics(agent, critics) -> None:
    with torch.no_grad():
        for twin, net in enumerate(critics):
            for i, layer in enumerate((net.fc1, net.fc2, net.fc3)):
                agent.critic.weights[i][twin].copy_(layer.weight.t())
                agent.critic.biases[i][twin, 0].copy_(layer.bias)
        agent.critic_target.load_state_dict(agent.critic.state_dict())


def _assert_critics(agent, critics, targets) -> None:
    for twin, (net, target) in enumerate(zip(critics, targets)):
        for i, (layer, target_layer) in enumerate(zip((net.fc1, net.fc2, net.fc3),
                                                      (target.fc1, target.fc2, target.fc3))):
            assert_parity(agent.critic.weights[i][twin], layer.weight.t())
            assert_parity(agent.critic.biases[i][twin, 0], layer.bias)
            assert_parity(agent.critic_target.weights[i][twin], target_layer.weight.t())


def test_ddpg_update_matches_the_reference_ourddpg_update():
    from benchmarks.td3_update import base_hyperparameters
    from wsrl.ddpg import DDPG

    agent, ref = DDPG(SPEC, _small(base_hyperparameters("ws_ddpg")), "cpu", seed=1), ReferenceDDPG(seed=0)
    assert agent.critic.count == 1
    _copy_critics(agent, [ref.critic])
    _copy_linears([m for m in agent.actor.net if isinstance(m, torch.nn.Linear)],
                  (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mu))
    agent.actor_target.load_state_dict(agent.actor.state_dict())
    for ref_batch, batch in _batches(6):
        ref.update(ref_batch)
        agent.update(batch, update_policy=True)
    _assert_critics(agent, [ref.critic], [ref.critic_target])
    for mine, theirs in zip([m for m in agent.actor.net if isinstance(m, torch.nn.Linear)],
                            (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mu)):
        assert_parity(mine.weight, theirs.weight)
    fresh = ReferenceDDPG(seed=0)  # the updates moved the weights
    assert not torch.allclose(ref.actor.fc2.weight, fresh.actor.fc2.weight)


def test_sac_update_matches_the_reference_cleanrl_update():
    """Six updates (three rounds of two actor and temperature steps) with the same ε as the agent draws."""
    from benchmarks.td3_update import base_hyperparameters
    from wsrl.sac import SAC

    hp = _small(base_hyperparameters("ws_sac"))
    agent, ref = SAC(SPEC, hp, "cpu", seed=1), ReferenceSAC(seed=0, initial_temperature=hp.initial_temperature)
    _copy_critics(agent, [ref.qf1, ref.qf2])
    _copy_linears([*[m for m in agent.actor.net if isinstance(m, torch.nn.Linear)], agent.actor.log_std],
                  (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mean, ref.actor.fc_logstd))
    for ref_batch, batch in _batches(6):
        noise = torch.Generator().manual_seed(0)
        noise.set_state(agent.generator.get_state())  # the reference draws the ε the agent will draw
        ref.update(ref_batch, noise)
        agent.update(batch, update_policy=True)
    _assert_critics(agent, [ref.qf1, ref.qf2], [ref.qf1_target, ref.qf2_target])
    for mine, theirs in zip([*[m for m in agent.actor.net if isinstance(m, torch.nn.Linear)], agent.actor.log_std],
                            (ref.actor.fc1, ref.actor.fc2, ref.actor.fc_mean, ref.actor.fc_logstd)):
        assert_parity(mine.weight, theirs.weight)
        assert_parity(mine.bias, theirs.bias)
    assert float(agent.temperature.value().detach()) == pytest.approx(ref.alpha, rel=1e-5)
    assert ref.alpha != pytest.approx(hp.initial_temperature, rel=1e-4)  # the temperature moved
