"""Simulated runs with a known answer, under several noise models: what the coverage and verdict benchmarks
(interval_coverage.py, verdict_rules.py) and the rule tests feed through the study's own statistics.

A group's run s at evaluation t is

    R_st = μ_t + a_s + (b_s - 1) · d_t + ε_st,

μ the group's true mean curve, d_t = min(μ_t - μ_0, 0) the part of it below its start (the dip), a_s a seed's
offset of its start, b_s its dip's depth relative to the group's, ε the evaluation noise. The noise models
differ in how these are drawn (sd: the standard deviations a benchmark gives):

  normal    a_s ~ N(0, sd_start²), b_s ~ N(1, sd_depth²), ε_st ~ N(0, sd_eval²), all independent.
  skewed    b_s ~ Exp(1): a few seeds dip far deeper than the rest.
  t3        a_s and b_s - 1 Student-t with 3 degrees of freedom at the normal model's standard deviations:
            heavy-tailed seed effects.
  ar1       ε an AR(1) process over the evaluations with ρ = 0.8 (stationary sd_eval): a run that evaluates
            low stays low for several evaluations.
  outlier   one seed in five (each seed with probability 1/5) is an outlier: its dip three times as deep and
            its evaluations twice as noisy.
  scaled    ε's standard deviation in proportion to the return level, sd_eval · |μ_t| / |μ_0|.

Every model keeps E[a_s] = 0; E[b_s] is 1 but under `outlier` (1.4), so `expected_curve` gives the group's true
mean curve, the truth of every quantity of the mean curve. Evaluations before the policy phase (`frozen`) are
the behavioural start of the run itself (a deterministic policy on the same episodes): no ε there.
"""

from __future__ import annotations

import numpy as np

MODELS = ("normal", "skewed", "t3", "ar1", "outlier", "scaled")
RHO = 0.8  # ar1
OUTLIER_SHARE, OUTLIER_DEPTH, OUTLIER_NOISE = 0.2, 3.0, 2.0


def mean_depth(model: str) -> float:
    """E[b_s]: how much deeper than μ's dip the population's mean dip is."""
    return 1.0 + OUTLIER_SHARE * (OUTLIER_DEPTH - 1.0) if model == "outlier" else 1.0


def expected_curve(mu: np.ndarray, model: str) -> np.ndarray:
    """E[R_t] of a group whose runs `runs` draws around μ: the truth of its mean curve's quantities."""
    mu = np.asarray(mu, dtype=np.float64)
    return mu + (mean_depth(model) - 1.0) * np.minimum(mu - mu[0], 0.0)


def _t3(rng: np.random.Generator, sd: float, size) -> np.ndarray:
    return sd * rng.standard_t(3, size) / np.sqrt(3.0)  # (t with 3 d.o.f. has variance 3)


def seed_effects(rng: np.random.Generator, n: int, model: str, sd_start: float = 0.0, sd_depth: float = 0.0,
                 sd_eval: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a_s, b_s, the sd of ε_s) of n seeds under `model`, each [n, 1]: groups paired by seed may share them."""
    if model not in MODELS:
        raise ValueError(f"noise model {model!r}: one of {MODELS}")
    noise_sd = np.full((n, 1), float(sd_eval))
    if model == "t3":
        return _t3(rng, sd_start, (n, 1)), 1.0 + _t3(rng, sd_depth, (n, 1)), noise_sd
    start = sd_start * rng.standard_normal((n, 1))
    depth = rng.exponential(1.0, (n, 1)) if model == "skewed" else 1.0 + sd_depth * rng.standard_normal((n, 1))
    if model == "outlier":
        outlier = rng.random((n, 1)) < OUTLIER_SHARE
        depth = np.where(outlier, OUTLIER_DEPTH * depth, depth)
        noise_sd = np.where(outlier, OUTLIER_NOISE * noise_sd, noise_sd)
    return start, depth, noise_sd


def runs(rng: np.random.Generator, n: int, mu: np.ndarray, model: str, sd_eval: float, sd_start: float = 0.0,
         sd_depth: float = 0.0, frozen: int = 0, effects=None) -> np.ndarray:
    """[n, T] returns of n seeds around the mean curve μ [T] under `model`; the first `frozen` evaluations are
    each run's start, without evaluation noise. `effects`: the seeds' (a_s, b_s, sd of ε_s) to use, from
    seed_effects (a group paired with another by seed), else drawn here."""
    mu = np.asarray(mu, dtype=np.float64)
    start, depth, noise_sd = effects if effects is not None else seed_effects(rng, n, model, sd_start, sd_depth,
                                                                              sd_eval)
    steps = mu.size
    dip = np.minimum(mu - mu[0], 0.0)
    if model == "ar1":
        shocks = rng.standard_normal((n, steps))
        eps = np.empty((n, steps))
        eps[:, 0] = shocks[:, 0]
        for t in range(1, steps):
            eps[:, t] = RHO * eps[:, t - 1] + np.sqrt(1.0 - RHO**2) * shocks[:, t]
        eps *= noise_sd
    elif model == "scaled":
        eps = noise_sd * np.abs(mu) / max(abs(mu[0]), 1e-12) * rng.standard_normal((n, steps))
    else:
        eps = noise_sd * rng.standard_normal((n, steps))
    eps[:, :frozen] = 0.0
    return mu + start + (depth - 1.0) * dip + eps


def differences(rng: np.random.Generator, n: int, model: str, mean: float, sd: float) -> np.ndarray:
    """n per-seed values of mean `mean` (a paired difference's per-seed differences) under `model`'s seed
    effects: normal for normal, ar1 and scaled (no time structure); Exp(1) - 1 for skewed; t with 3 degrees of
    freedom for t3; one seed in five three times as spread for outlier."""
    if model == "skewed":
        z = rng.exponential(1.0, n) - 1.0
    elif model == "t3":
        z = rng.standard_t(3, n) / np.sqrt(3.0)
    else:
        z = rng.standard_normal(n)
        if model == "outlier":
            z = np.where(rng.random(n) < OUTLIER_SHARE, OUTLIER_DEPTH * z, z)
    return mean + sd * z
