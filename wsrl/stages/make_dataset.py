"""Stage `make-dataset`: a dataset source the study makes itself (config.behaviour.<source>.make).

The demonstrator (wsrl.demonstrator: LunarLander's heuristic with a noisy hand, lapses and corrective
takeovers, a stand-in for a human) flies `make.episodes` episodes; they are written as the Minari
dataset wsrl/<env>/<source>-v0 under data/minari, which the source's BC then reads like any dataset.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wsrl import grid, minari_io, settings
from wsrl.demonstrator import imperfect_episodes
from wsrl.stages.common import make_training_env, record_config, setup_torch


def run(config: dict, env_id: str, source: str) -> None:
    setup_torch(config)
    options = config["behaviour"][source]["make"]
    env, _ = make_training_env(config, env_id)
    arrays = imperfect_episodes(env, options)
    actor = arrays.pop("actor")
    shares = {who: float(np.mean(actor == code)) for code, who in enumerate(("pilot", "lapse", "takeover"))}
    target = grid.MADE_DATASET.format(env=env_id, source=source)
    minari_io.write_dataset(
        arrays, env, env_id, source, target=target, dataset_name=f"wsrl/{env_id}/{source}-v0",
        algorithm="wsrl demonstrator: gymnasium's lunar_lander.heuristic, noisy, with lapses and takeovers",
        description=f"imperfect demonstrations (a stand-in for a human pilot, wsrl/demonstrator.py): {options}; "
                    f"steps by the noisy pilot {shares['pilot']:.1%}, in lapses {shares['lapse']:.1%}, by the "
                    f"corrective takeover {shares['takeover']:.1%}; ref_min_score: a uniform-random policy",
        ref_min_score=minari_io.random_policy_return(env, options["seed"], episodes=10),
        ref_max_score=float(np.mean(arrays["episode_return"])))
    record_config(Path(target).parent, f"make-dataset {source}", {"env": env_id, "source": source}, config,
                  name=f"{source}-v0.config.yaml", settings=settings.make_dataset(config, env_id, source))
    print(f"{options['episodes']} episodes, {len(arrays['reward'])} transitions, mean return "
          f"{np.mean(arrays['episode_return']):.1f}; pilot {shares['pilot']:.1%}, lapses {shares['lapse']:.1%}, "
          f"takeovers {shares['takeover']:.1%}", flush=True)
