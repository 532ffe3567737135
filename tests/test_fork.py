"""The critic-pretraining fork: forked runs are bit-identical before the policy phase."""

from __future__ import annotations

import copy

import numpy as np
import torch

from helpers import td3_config
from wsrl import methods
from wsrl.buffer import ReplayBuffer
from wsrl.envs import env_spec, make_env
from wsrl.evaluation import Evaluator
from wsrl.loop import FORK_STREAM, START_STREAM, OffPolicyRun, Phases

ENV = "HalfCheetah-v5"
PHASES = {"collection_steps": 64, "critic_only_steps": 64, "total_steps": 192}


def _run(method: str | None, alpha=None, options=None, seed=0) -> OffPolicyRun:
    env = make_env(ENV, max_episode_steps=50)
    spec = env_spec(env)
    cls = methods.get(method).agent if method else methods.get("ws_td3").agent
    agent = cls(spec, td3_config(batch_size=16), "cpu", seed, alpha=alpha, options=options or {})
    torch.manual_seed(99)  # a fixed "behavioural" actor for every run
    behaviour = copy.deepcopy(agent.make_actor().state_dict())
    agent.load_actor(behaviour)
    buffer = ReplayBuffer(spec.obs_dim, spec.act_dim, 10_000)
    return OffPolicyRun(agent, env, buffer, Phases.warm_start(PHASES), Evaluator(ENV, seed, 2, 50), seed, 32)


def _fork(state: dict, method: str, alpha=None, options=None) -> OffPolicyRun:
    run = _run(method, alpha, options)
    run.load_state_dict(copy.deepcopy(state), source="test")
    run.reset_env(FORK_STREAM)
    return run


def test_forks_are_bit_identical_at_the_fork_and_deterministic_after():
    pretrain = _run(None)
    pretrain.reset_env(START_STREAM)
    pretrain.advance(128)
    state = pretrain.state_dict()
    forks = {name: _fork(state, name, *args) for name, *args in [
        ("ws_td3",), ("ccl_pqd", 1e-2, {"measure_every": 10, "noise_samples": 8, "start_percentile": 0.5}),
        ("bc_policy_penalty", 0.1), ("grad_clip", 1e-3)]}
    reference = forks["ws_td3"]
    for name, run in forks.items():
        assert torch.equal(run.buffer.ordered(), reference.buffer.ordered()), name
        for a, b in zip(run.agent.critic.state_dict().values(), reference.agent.critic.state_dict().values()):
            assert torch.equal(a, b), name
        for a, b in zip(run.agent.actor.state_dict().values(), reference.agent.actor.state_dict().values()):
            assert torch.equal(a, b), name
        assert torch.equal(run.agent.generator.get_state(), reference.agent.generator.get_state())
        assert run.rng.bit_generator.state == reference.rng.bit_generator.state
        assert np.array_equal(run.obs, reference.obs)
        assert run.rows == reference.rows
    # After the fork the methods differ, and each is deterministic.
    twice = [_fork(state, "bc_policy_penalty", 0.1) for _ in range(2)]
    for run in (*twice, reference):
        run.advance(192)
    assert [r["return_mean"] for r in twice[0].rows] == [r["return_mean"] for r in twice[1].rows]
    assert not torch.equal(twice[0].agent.actor.net[0].weight, reference.agent.actor.net[0].weight)


def test_shared_pretraining_equals_a_run_without_the_fork():
    """Forking loses nothing: pretrain + fork gives what one uninterrupted run with the reset gives."""
    pretrain = _run(None)
    pretrain.reset_env(START_STREAM)
    pretrain.advance(128)
    forked = _fork(pretrain.state_dict(), "ws_td3")
    forked.advance(192)
    whole = _run("ws_td3")
    whole.reset_env(START_STREAM)
    whole.advance(128)
    whole.reset_env(FORK_STREAM)
    whole.advance(192)
    key = lambda rows: [(r["step"], r["return_mean"], r["critic_loss"]) for r in rows]
    assert key(forked.rows) == key(whole.rows)
