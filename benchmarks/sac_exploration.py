"""How a warm-started SAC starts: the σ at which it explores as much as TD3 does, and its temperature.

During collection (and the critic-only phase) the actor is frozen, so how much a warm start explores is set
by the Gaussian's σ alone. TD3 collects with clip(π_β(s) + N(0, exploration_noise · max_action)); SAC with
center + scale · tanh(μ(s) + σ ε), where π_β(s) = center + scale · tanh(μ(s)). Where π_β saturates, tanh
shrinks SAC's spread, so the matching σ is measured on π_β's own states (its demonstrations), not derived:
the root-mean-square deviation of the executed action from π_β(s), over states and action dimensions, for
TD3's noise and for SAC at a grid of σ; the σ whose deviation equals TD3's is `sac.initial_log_std`.

The temperature starts where the entropy term changes the soft value by `--entropy-share` (1%) of the
reward per step under π_β: α0 = share · mean|r| / |E[log π(ã|s)]| at that σ, so the warm-started critic learns
nearly the Q that ws_td3's does and automatic tuning moves α from there (docs/methods.md).

    python benchmarks/sac_exploration.py --workdir <a built study> --env HalfCheetah-v5 --level 4000
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import torch

from wsrl import config as study_config
from wsrl import grid
from wsrl.envs import env_spec, make_env
from wsrl.nets import Actor, GaussianActor


def rms_deviation(actions: torch.Tensor, reference: torch.Tensor) -> float:
    return float((actions - reference).square().mean().sqrt())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workdir", type=Path, required=True, help="a study directory with its demos and BC actor")
    parser.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config" / "config.yaml")
    parser.add_argument("--env", default="HalfCheetah-v5")
    parser.add_argument("--level", default="4000")
    parser.add_argument("--states", type=int, default=20000, help="demonstration states measured on")
    parser.add_argument("--entropy-share", type=float, default=0.01)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = study_config.load([args.config])
    env = make_env(args.env)
    spec = env_spec(env)
    env.close()
    demos = np.load(args.workdir / grid.DEMOS.format(env=args.env, level=args.level))
    bc = torch.load(args.workdir / grid.BC_ACTOR.format(env=args.env, level=args.level), weights_only=False)
    hidden = list(config["td3"]["hidden_sizes"])
    actor = Actor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high)
    actor.load_state_dict(bc["actor"])
    rng = np.random.default_rng(0)
    rows = rng.choice(len(demos["obs"]), size=min(args.states, len(demos["obs"])), replace=False)
    obs = torch.as_tensor(demos["obs"][rows], dtype=torch.float32)
    low, high = torch.as_tensor(spec.action_low), torch.as_tensor(spec.action_high)
    with torch.no_grad():
        behaviour = actor(obs)
        noise = torch.as_tensor(rng.standard_normal(behaviour.shape), dtype=torch.float32)
        scale = (high - low) / 2
        td3 = torch.clamp(behaviour + config["td3"]["exploration_noise"] * scale * noise, low, high)
        target = rms_deviation(td3, behaviour)
        saturated = float(((behaviour - actor.center).abs() / scale > 0.99).float().mean())
        print(f"{args.env} {args.level}: π_β on {len(rows)} demonstration states; saturated (|tanh u| > 0.99): "
              f"{saturated:.1%}")
        noise_level = config["td3"]["exploration_noise"]
        print(f"TD3 collection (exploration_noise {noise_level}): RMS |a - π_β(s)| = {target:.4f}")
        sac = config["sac"]
        print(f"{'log σ':>7s} {'σ':>7s} {'RMS |a - π_β(s)|':>18s} {'E[log π]':>9s}")
        grid_points = []
        for log_std in np.arange(-4.0, 1.01, 0.25):
            gaussian = GaussianActor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high,
                                     sac["log_std_min"], sac["log_std_max"], float(log_std))
            gaussian.load_state_dict({**gaussian.state_dict(), **bc["actor"]})
            action, log_prob = gaussian.sample(obs, noise)
            spread = rms_deviation(action, behaviour)
            grid_points.append((log_std, spread, float(log_prob.mean())))
            print(f"{log_std:7.2f} {math.exp(log_std):7.3f} {spread:18.4f} {float(log_prob.mean()):9.2f}")
    spreads = np.array([p[1] for p in grid_points])
    if not spreads.min() <= target <= spreads.max():
        raise SystemExit(f"TD3's deviation {target:.4f} is outside the grid's "
                         f"[{spreads.min():.4f}, {spreads.max():.4f}]")
    chosen = float(np.interp(target, spreads, [p[0] for p in grid_points]))  # the deviation grows with σ
    gaussian = GaussianActor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high,
                             sac["log_std_min"], sac["log_std_max"], chosen)
    gaussian.load_state_dict({**gaussian.state_dict(), **bc["actor"]})
    with torch.no_grad():
        action, log_prob = gaussian.sample(obs, noise)
    reward = float(np.abs(demos["reward"]).mean())
    temperature = args.entropy_share * reward / abs(float(log_prob.mean()))
    print(f"chosen: sac.initial_log_std = {chosen:.2f} (σ {math.exp(chosen):.3f}; RMS deviation "
          f"{rms_deviation(action, behaviour):.4f} vs TD3's {target:.4f})")
    print(f"mean |reward| per step under π_β {reward:.3f}, E[log π] at that σ {float(log_prob.mean()):.2f}: "
          f"sac.initial_temperature = {temperature:.4g} (entropy share {args.entropy_share:.0%})")


if __name__ == "__main__":
    main()
