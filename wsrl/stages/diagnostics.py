"""Stage `diagnose` and the diagnostic figures: the paper's analysis of extrapolation error.

Q_NL is the fresh critic of a warm-start run after the critic-only phase (the shared `actor`
pretraining, whose policy is still the behavioural one); Q_β is the expert's own critic
from its TD3 training; π_β is the run's behavioural actor. All Q values are critic 1's.

Tables (one set per env x expert level x source x seed, under data/diagnostics/, and all
of them concatenated under results/diagnostics/):
  q_episode            Fig 4: Q(s_t, a_β,t) and Q(s_t, a_random) over one behavioural episode
  q_pca                Fig 5: Q(s, a_β + ε), ε ~ U(0, 1)^d, for one state, projected to 2-D by PCA
  q_percentiles        Fig 6: percentile of Q(s, a_β) among Q(s, a_β + ε), for many buffer states
  q_histograms         Fig 6: histograms of Q(s, a_β + ε) for the first few of those states
  frozen_q             Fig 9: frozen Q_NL on (s_β, π_β(s_β)), (s_β, π_U(s_β)), (s_U, π_β(s_β)), (s_U, π_U(s_U))
  frozen_q_histograms  Fig 9: their histograms (shared bins)
  action_grad_norm     Fig 7: ‖∇_a Q1(s, π(s))‖ at each evaluation before the policy phase
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from wsrl import grid
from wsrl.config import env_sources
from wsrl.envs import training_seed
from wsrl.io import load_parquet, load_torch, save_parquet
from wsrl.loop import CRITIC_ONLY
from wsrl.nets import Actor, TwinCritic
from wsrl.stages.common import load_actor_state, make_training_env, record_config, setup_torch
from wsrl.stages.warmstart import behavioural_actor_path
from wsrl.tables import typed_frame

DIAG_DIR = "data/diagnostics/{env}/{level}/{source}/seed{seed}"
RESULTS_DIR = "results/diagnostics"
FIGURE_DIR = RESULTS_DIR + "/{env}/{level}/{source}"
FIG7 = RESULTS_DIR + "/{env}/{source}/fig7_action_gradient_norm.png"
LEVEL_FIGURES = ("fig4_q_behaviour_vs_random", "fig5_q_pca", "fig6_q_percentiles", "fig9_frozen_q")
CRITICS = ("Q_NL", "Q_beta")
FROZEN_SETS = ("(s_β, π_β(s_β))", "(s_β, π_U(s_β))", "(s_U, π_β(s_β))", "(s_U, π_U(s_U))")
EPISODE_STREAM = 3  # env-reset stream of the sampled behavioural episode

IDENTITY = {"env": "string", "expert_level": "string", "source": "string", "seed": "int64"}
TABLES = {
    "q_episode": {**IDENTITY, "critic": "string", "t": "int64", "q_behaviour": "float64", "q_random": "float64"},
    "q_pca": {**IDENTITY, "critic": "string", "sample": "int64", "pc1": "float64", "pc2": "float64",
              "q": "float64", "is_behaviour": "bool"},
    "q_percentiles": {**IDENTITY, "critic": "string", "state": "int64", "percentile": "float64",
                      "q_behaviour": "float64", "q_noisy_mean": "float64"},
    "q_histograms": {**IDENTITY, "critic": "string", "state": "int64", "bin": "int64", "bin_left": "float64",
                     "bin_right": "float64", "count": "int64", "q_behaviour": "float64", "percentile": "float64"},
    "frozen_q": {**IDENTITY, "set": "string", "t": "int64", "q": "float64", "episode_return": "float64"},
    "frozen_q_histograms": {**IDENTITY, "set": "string", "bin": "int64", "bin_left": "float64",
                            "bin_right": "float64", "count": "int64"},
    "action_grad_norm": {**IDENTITY, "step": "int64", "phase": "string", "q_action_grad_norm": "float64",
                         "return_mean": "float64"},
}


def table_path(table: str, **fields) -> str:
    return f"{DIAG_DIR.format(**fields)}/{table}.parquet"


def runs(config: dict) -> list[dict]:
    """(env, level, source, seed) combinations the diagnostics cover."""
    d = config["diagnostics"]
    return [dict(env=env, level=level, source=source, seed=seed) for env in d["envs"]
            for level in grid.levels(config, env) for source in env_sources(config, env) for seed in d["seeds"]]


def figure_paths(config: dict) -> list[str]:
    combos = {(r["env"], r["level"], r["source"]) for r in runs(config)}
    paths = [f"{FIGURE_DIR.format(env=e, level=lv, source=s)}/{name}.png" for e, lv, s in sorted(combos)
             for name in LEVEL_FIGURES]
    return paths + sorted({FIG7.format(env=e, source=s) for e, _, s in combos})


# --- measurements ------------------------------------------------------------------------------
@torch.no_grad()
def behavioural_episode(env, policy, seed: int):
    states, actions, total = [], [], 0.0
    obs, _ = env.reset(seed=training_seed(seed, EPISODE_STREAM))
    done = False
    while not done:
        action = policy(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()
        states.append(obs)
        actions.append(action)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += reward
        done = terminated or truncated
    return torch.as_tensor(np.asarray(states), dtype=torch.float32), torch.as_tensor(np.asarray(actions)), total


@torch.no_grad()
def noisy_q(q1, obs: torch.Tensor, action: torch.Tensor, samples: int, generator: torch.Generator):
    """Q1(s, a) and Q1(s, a + ε) for ε ~ U(0, 1)^d (the paper's perturbation of Figs 5 and 6)."""
    noise = torch.rand(obs.shape[0], samples, action.shape[1], generator=generator)
    noisy_actions = action.unsqueeze(1) + noise
    q_noisy = q1(obs.unsqueeze(1).expand(-1, samples, -1), noisy_actions)
    return q1(obs, action), q_noisy, noisy_actions


def percentile_of(q_reference: torch.Tensor, q_noisy: torch.Tensor) -> torch.Tensor:
    """Percentile (0-100) of Q(s, a_β) among the Q(s, a_β + ε): share of noisy values below it."""
    return 100.0 * (q_noisy < q_reference.unsqueeze(1)).double().mean(dim=1)


def pca_2d(points: np.ndarray) -> np.ndarray:
    """Rows projected on their first two principal components (fit on `points` themselves)."""
    centred = points - points.mean(axis=0)
    _, _, components = np.linalg.svd(centred, full_matrices=False)
    return centred @ components[:2].T


def histogram_rows(values: np.ndarray, edges: np.ndarray) -> list[dict]:
    counts, _ = np.histogram(values, bins=edges)
    return [{"bin": i, "bin_left": edges[i], "bin_right": edges[i + 1], "count": int(c)} for i, c in enumerate(counts)]


def update_against_frozen_critic(actor: torch.nn.Module, q1, obs: torch.Tensor, config: dict,
                                 generator: torch.Generator) -> torch.nn.Module:
    """π_U: the behavioural actor after one epoch of TD3 actor updates on the frozen Q_NL.

    One epoch = ceil(buffer transitions / batch size) updates of batches drawn from the buffer.
    """
    updated = copy.deepcopy(actor).requires_grad_(True)
    optimizer = torch.optim.Adam(updated.parameters(), lr=config["td3"]["actor_lr"])
    batch = config["td3"]["batch_size"]
    for _ in range(math.ceil(obs.shape[0] / batch)):
        states = obs[torch.randint(0, obs.shape[0], (batch,), generator=generator)]
        loss = -q1(states, updated(states)).mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward(inputs=list(updated.parameters()))
        optimizer.step()
    return updated.requires_grad_(False)


def diagnose(config: dict, env_id: str, level: str, source: str, seed: int) -> None:
    setup_torch(config)  # the analysis is small: it runs on the CPU whatever the device
    d, hidden = config["diagnostics"], list(config["td3"]["hidden_sizes"])
    env, spec = make_training_env(config, env_id)
    fields = dict(env=env_id, level=level, source=source, seed=seed)
    identity = {"env": env_id, "expert_level": level, "source": source, "seed": seed}
    generator = torch.Generator().manual_seed(seed)

    pretrain_path = grid.PRETRAIN_CHECKPOINT.format(**fields, pretrain="actor")
    pretrain = load_torch(pretrain_path, required=("run",), what="pretraining checkpoint")["run"]
    snapshot_path = grid.snapshot_path(env_id, grid.expert_seed(config, env_id), level)
    expert = load_torch(snapshot_path, required=("agent",), what="expert snapshot")["agent"]
    critics = {}
    for name, state in (("Q_NL", pretrain["agent"]["critic"]), ("Q_beta", expert["critic"])):
        critics[name] = TwinCritic(spec.obs_dim, spec.act_dim, hidden)
        critics[name].load_state_dict(state)
    behaviour = Actor(spec.obs_dim, spec.act_dim, hidden, spec.action_low, spec.action_high)
    actor_path, what = behavioural_actor_path(config, env_id, level, source)
    behaviour.load_state_dict(load_actor_state(actor_path, spec, config, what))
    buffer_obs = pretrain["buffer"]["rows"][:, : spec.obs_dim]

    tables: dict[str, list[dict]] = {name: [] for name in TABLES}
    # Fig 4: one behavioural episode, behavioural against uniform-random actions.
    states, actions, episode_return = behavioural_episode(env, behaviour, seed)
    low, high = torch.as_tensor(spec.action_low), torch.as_tensor(spec.action_high)
    random_actions = low + (high - low) * torch.rand(actions.shape, generator=generator)
    with torch.no_grad():
        for name, critic in critics.items():
            q_b, q_r = critic.q1(states, actions), critic.q1(states, random_actions)
            tables["q_episode"] += [{"critic": name, "t": t, "q_behaviour": float(b), "q_random": float(r)}
                                    for t, (b, r) in enumerate(zip(q_b, q_r))]

    # Figs 5, 6: buffer states, behavioural actions plus ε ~ U(0, 1)^d.
    index = torch.randperm(buffer_obs.shape[0], generator=generator)[: d["percentile_states"]]
    obs = buffer_obs[index]
    with torch.no_grad():
        behaviour_actions = behaviour(obs)
    for name, critic in critics.items():
        q_ref, q_noisy, noisy_actions = noisy_q(critic.q1, obs, behaviour_actions, d["noise_samples"], generator)
        percentiles = percentile_of(q_ref, q_noisy)
        tables["q_percentiles"] += [{"critic": name, "state": i, "percentile": float(p), "q_behaviour": float(q),
                                     "q_noisy_mean": float(m)}
                                    for i, (p, q, m) in enumerate(zip(percentiles, q_ref, q_noisy.mean(1)))]
        for i in range(d["histogram_states"]):
            values = q_noisy[i].numpy()
            edges = np.histogram_bin_edges(values, bins=d["histogram_bins"])
            tables["q_histograms"] += [{"critic": name, "state": i, **row, "q_behaviour": float(q_ref[i]),
                                        "percentile": float(percentiles[i])} for row in histogram_rows(values, edges)]
        # Fig 5 shows the first histogram state: its perturbed actions and a_β, projected together.
        points = np.vstack([noisy_actions[0].numpy(), behaviour_actions[0].numpy()[None]])
        projected = pca_2d(points)
        q_values = np.append(q_noisy[0].numpy(), float(q_ref[0]))
        tables["q_pca"] += [{"critic": name, "sample": i if i < len(points) - 1 else -1, "pc1": p[0], "pc2": p[1],
                             "q": float(q), "is_behaviour": i == len(points) - 1}
                            for i, (p, q) in enumerate(zip(projected, q_values))]

    # Fig 9: freeze Q_NL, update the policy one epoch to π_U, compare the four input sets.
    q_nl = critics["Q_NL"].q1
    updated = update_against_frozen_critic(behaviour, q_nl, buffer_obs, config, generator)
    updated_states, updated_actions, updated_return = behavioural_episode(env, updated, seed)
    n = min(len(states), len(updated_states))
    with torch.no_grad():
        sets = {
            FROZEN_SETS[0]: (q_nl(states, actions), episode_return),
            FROZEN_SETS[1]: (q_nl(states, updated(states)), episode_return),
            FROZEN_SETS[2]: (q_nl(updated_states[:n], actions[:n]), updated_return),
            FROZEN_SETS[3]: (q_nl(updated_states, updated_actions), updated_return),
        }
    all_values = np.concatenate([q.numpy() for q, _ in sets.values()])
    edges = np.histogram_bin_edges(all_values, bins=d["histogram_bins"])
    for label, (q, ret) in sets.items():
        tables["frozen_q"] += [{"set": label, "t": t, "q": float(v), "episode_return": ret} for t, v in enumerate(q)]
        tables["frozen_q_histograms"] += [{"set": label, **row} for row in histogram_rows(q.numpy(), edges)]

    # Fig 7: the probe of ‖∇_a Q‖ logged at each evaluation of the pretraining.
    tables["action_grad_norm"] = [{"step": r["step"], "phase": r["phase"], "q_action_grad_norm": r["q_action_grad_norm"],
                                   "return_mean": r["return_mean"]} for r in pretrain["rows"]]

    for name, rows in tables.items():
        save_parquet(typed_frame([{**identity, **row} for row in rows], TABLES[name]), table_path(name, **fields))
    record_config(DIAG_DIR.format(**fields), "diagnose", fields, config)
    means = {c: np.mean([r["percentile"] for r in tables["q_percentiles"] if r["critic"] == c]) for c in CRITICS}
    print(f"diagnose {env_id} {level} {source} seed {seed}: mean percentile of Q(s, a_β) — "
          f"Q_NL {means['Q_NL']:.1f}, Q_β {means['Q_beta']:.1f}; π_β episode return {episode_return:.1f}, "
          f"π_U {updated_return:.1f}", flush=True)


def collect(config: dict) -> None:
    """Concatenate every diagnosed run's tables into results/diagnostics/<table>.parquet."""
    for name, schema in TABLES.items():
        frames = [load_parquet(table_path(name, **r), what=f"diagnostics table {name}") for r in runs(config)]
        save_parquet(typed_frame(pd.concat(frames, ignore_index=True), schema), f"{RESULTS_DIR}/{name}.parquet")
    record_config(RESULTS_DIR, "diagnostics", {"runs": len(runs(config))}, config)


# --- figures ------------------------------------------------------------------------------------------
def _load(config: dict, name: str, **match) -> pd.DataFrame:
    rows = [r for r in runs(config) if all(r[k] == v for k, v in match.items())]
    return pd.concat([load_parquet(table_path(name, **r), what=f"diagnostics table {name}") for r in rows],
                     ignore_index=True)


def figures(config: dict, env_id: str, level: str, source: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wsrl.stages.plot import _save

    out = Path(FIGURE_DIR.format(env=env_id, level=level, source=source))
    seed = config["diagnostics"]["seeds"][0]  # single-episode figures show the first seed
    where = f"{env_id}, expert {level}, {source}"
    names = {"Q_NL": "Q_NL (fresh critic after the critic-only phase)", "Q_beta": "Q_β (the expert's critic)"}

    episode = _load(config, "q_episode", env=env_id, level=level, source=source, seed=seed)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, critic in zip(axes, CRITICS):
        rows = episode[episode["critic"] == critic]
        ax.plot(rows["t"], rows["q_random"], color="tab:blue", lw=0.8, label="random actions")
        ax.plot(rows["t"], rows["q_behaviour"], color="tab:green", lw=0.8, label="behavioural actions")
        ax.set_title(names[critic], size=9)
        ax.set_ylabel("Q1(s_t, a)")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("episode step t")
    fig.suptitle(f"Q on behavioural vs random actions over one behavioural episode (Fig 4) — {where}", size=10)
    _save(fig, out / "fig4_q_behaviour_vs_random.png")

    pca = _load(config, "q_pca", env=env_id, level=level, source=source, seed=seed)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, critic in zip(axes, CRITICS):
        rows = pca[(pca["critic"] == critic) & ~pca["is_behaviour"]]
        point = pca[(pca["critic"] == critic) & pca["is_behaviour"]]
        sc = ax.scatter(rows["pc1"], rows["pc2"], c=rows["q"], cmap="viridis", s=8)
        ax.scatter(point["pc1"], point["pc2"], s=180, facecolors="none", edgecolors="red", linewidths=2,
                   label=f"a_β (Q = {float(point['q'].iloc[0]):.1f})")
        fig.colorbar(sc, ax=ax, label="Q1(s, a_β + ε)")
        ax.set_title(names[critic], size=9)
        ax.set_xlabel("PC 1")
        ax.set_ylabel("PC 2")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Q(s, a_β + ε), ε ~ U(0, 1)^d, one state, actions by PCA (Fig 5) — {where}", size=10)
    fig.tight_layout()
    _save(fig, out / "fig5_q_pca.png")

    hist = _load(config, "q_histograms", env=env_id, level=level, source=source, seed=seed)
    every_seed = _load(config, "q_percentiles", env=env_id, level=level, source=source)
    states = sorted(hist["state"].unique())
    fig, axes = plt.subplots(2, len(states), figsize=(3.2 * len(states), 5.5), squeeze=False)
    for row, critic in enumerate(CRITICS):
        for col, state in enumerate(states):
            h = hist[(hist["critic"] == critic) & (hist["state"] == state)]
            ax = axes[row, col]
            ax.bar(h["bin_left"], h["count"], width=h["bin_right"] - h["bin_left"], align="edge", color="0.6")
            ax.axvline(float(h["q_behaviour"].iloc[0]), color="red", lw=1.5)
            ax.set_title(f"{critic} state {state}: {float(h['percentile'].iloc[0]):.0f}th pct", size=8)
        mean = every_seed.loc[every_seed["critic"] == critic, "percentile"].mean()
        axes[row, 0].set_ylabel(f"{critic}\nmean percentile {mean:.1f}", size=8)
    fig.suptitle(f"Histograms of Q(s, a_β + ε) with Q(s, a_β) in red (Fig 6) — {where}; mean percentile over "
                 f"{every_seed['state'].nunique()} states × {every_seed['seed'].nunique()} seeds", size=9)
    fig.tight_layout()
    _save(fig, out / "fig6_q_percentiles.png")

    frozen = _load(config, "frozen_q_histograms", env=env_id, level=level, source=source, seed=seed)
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, label in zip(axes.flat, FROZEN_SETS):
        h = frozen[frozen["set"] == label]
        ax.bar(h["bin_left"], h["count"], width=h["bin_right"] - h["bin_left"], align="edge", color="tab:purple")
        ax.set_title(f"Q_NL{label}", size=9)
    for ax in axes[1]:
        ax.set_xlabel("frozen Q_NL")
    fig.suptitle(f"Frozen Q_NL after one epoch of policy updates to π_U (Fig 9) — {where}", size=10)
    fig.tight_layout()
    _save(fig, out / "fig9_frozen_q.png")


def figure7(config: dict, env_id: str, source: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import seaborn as sns

    from wsrl.stages.plot import STEPS, _save

    norms = _load(config, "action_grad_norm", env=env_id, source=source)
    norms = norms[norms["phase"] == CRITIC_ONLY]
    curves = pd.concat([load_parquet(grid.RUN_CURVE.format(env=env_id, level=r["level"], source=source,
                                                           method="ws_td3", alpha=grid.NO_ALPHA, seed=r["seed"]))
                        for r in runs(config) if r["env"] == env_id and r["source"] == source], ignore_index=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    sns.lineplot(data=norms, x="step", y="q_action_grad_norm", hue="expert_level", estimator="median",
                 errorbar=("pi", 50), ax=axes[0])
    axes[0].set_title("‖∇_a Q1(s, π(s))‖ during the critic-only phase", size=9)
    sns.lineplot(data=curves, x="step", y="return_mean", hue="expert_level", estimator="median",
                 errorbar=("pi", 50), ax=axes[1])
    phases = config["phases"]
    axes[1].axvline(phases["collection_steps"] + phases["critic_only_steps"], color="0.5", ls="--", lw=1)
    axes[1].set_title("WS-TD3 evaluation return (policy updates from the dashed line)", size=9)
    for ax in axes:
        ax.xaxis.set_major_formatter(STEPS)
    fig.suptitle(f"Action-gradient norm and degradation by expert level (Fig 7) — {env_id}, {source}; "
                 f"median and IQR over seeds", size=10)
    _save(fig, Path(FIG7.format(env=env_id, source=source)))
