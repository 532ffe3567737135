"""PQD identities and the CCL confidence schedule (paper eqs. 8, 10-12; docs/protocol.md)."""

from __future__ import annotations

import math

import pytest
import torch

from helpers import SPEC, actor_grads, batch, td3_config
from wsrl.methods.ccl import confidence_percentile, scheduled_alpha
from wsrl.methods.ccl_pqd import CCLPQD, pqd_direction
from wsrl.td3 import TD3

CCL_OPTIONS = {"measure_every": 500, "noise_samples": 64, "start_percentile": 0.5}


def test_pqd_keeps_g_d_when_it_agrees_with_the_q_ascent_and_rejects_it_otherwise():
    g_d = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    g_q = torch.tensor([[1.0, 1.0], [-1.0, 1.0]])  # row 0: g_D·g_Q = 1 > 0; row 1: = -1
    direction = pqd_direction(g_d, g_q, alpha=0.0)
    torch.testing.assert_close(direction[0], g_d[0])
    # Rejection of g_D from g_Q: [1, 0] - (-1 / 2) [-1, 1] = [0.5, 0.5], orthogonal to g_Q.
    torch.testing.assert_close(direction[1], torch.tensor([0.5, 0.5]))
    assert float(direction[1] @ g_q[1]) == 0.0


def test_pqd_with_alpha_one_is_exactly_the_q_gradient():
    g_d, g_q = torch.randn(64, 6), torch.randn(64, 6)
    assert torch.equal(pqd_direction(g_d, g_q, alpha=1.0), g_q)


def test_pqd_direction_never_opposes_the_q_ascent_when_the_gradients_conflict():
    g = torch.Generator().manual_seed(0)
    g_d = torch.randn(4096, 6, generator=g, dtype=torch.float64)
    g_q = torch.randn(4096, 6, generator=g, dtype=torch.float64)
    conflicting = (g_d * g_q).sum(1) <= 0
    assert conflicting.any()
    for alpha in (0.0, 1e-4, 0.3, 1.0):
        direction = pqd_direction(g_d, g_q, alpha)
        # Descending along `direction` changes Q by η·(direction·g_Q) >= 0 (g_Q is ∂(-Q)/∂a).
        assert ((direction * g_q).sum(1)[conflicting] >= -1e-12).all()


def test_pqd_with_zero_q_gradient_is_finite():
    direction = pqd_direction(torch.ones(2, 3), torch.zeros(2, 3), alpha=0.5)
    assert torch.isfinite(direction).all()


def test_ccl_pqd_with_alpha_one_gives_td3_actor_gradient():
    b = batch(size=16)
    td3 = TD3(SPEC, td3_config(), seed=0)
    ccl = CCLPQD(SPEC, td3_config(), seed=0, alpha=1.0, options=CCL_OPTIONS)
    ccl.actor.load_state_dict(td3.actor.state_dict())
    ccl.critic.load_state_dict(td3.critic.state_dict())
    ccl.refresh_alpha = lambda batch: None  # hold α = α_start = 1
    for a, c in zip(actor_grads(td3, b), actor_grads(ccl, b)):
        torch.testing.assert_close(a, c, rtol=0, atol=1e-7)


@pytest.mark.parametrize("alpha_start", [1e-2, 1e-3, 1e-4])
def test_schedule_maps_percentiles_log_linearly(alpha_start):
    p = torch.tensor([0.0, 0.3, 0.4999, 0.5, 0.75, 1.0])
    alpha = scheduled_alpha(p, alpha_start, 0.5)
    assert torch.equal(alpha[:3], torch.full((3,), alpha_start))  # P < 0.5 -> α_start (float32)
    assert float(alpha[3]) == pytest.approx(alpha_start)
    assert float(alpha[4]) == pytest.approx(10 ** (0.5 * math.log10(alpha_start)))  # halfway in log space
    assert float(alpha[5]) == 1.0


def test_percentile_of_hand_built_critics():
    obs, action = torch.zeros(4, 5), torch.zeros(4, 3)
    gen = torch.Generator().manual_seed(0)
    peak = lambda o, a: -a.square().sum(-1)  # the buffer action is the maximum: P = 1
    assert float(confidence_percentile(peak, obs, action, 200, gen)) == 1.0
    flat = lambda o, a: torch.zeros(a.shape[:-1])  # ties never count: P = 0
    assert float(confidence_percentile(flat, obs, action, 200, gen)) == 0.0
    linear = lambda o, a: a.sum(-1)  # half the noise lowers Q: P ≈ 0.5
    assert float(confidence_percentile(linear, obs, action, 4000, gen)) == pytest.approx(0.5, abs=0.02)


def test_ccl_measures_every_configured_number_of_critic_updates():
    agent = CCLPQD(SPEC, td3_config(), seed=0, alpha=1e-2, options={**CCL_OPTIONS, "measure_every": 4})
    measured = []
    agent_refresh = agent.refresh_alpha

    def spy(b):
        before = agent._measured_at
        agent_refresh(b)
        if agent._measured_at != before:
            measured.append(agent.critic_updates)

    agent.refresh_alpha = spy
    for i in range(12):
        agent.update(batch(seed=i), update_policy=True)
    assert measured == [2, 6, 10]  # first actor update, then every 4 critic updates
    assert 1e-2 <= agent.current_alpha() <= 1.0
