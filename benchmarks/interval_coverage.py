"""Measured coverage of the study's bootstrap intervals over seeds (not a test: run it by hand).

    python benchmarks/interval_coverage.py [--studies 1000] [--seeds 3 5 10 20 50 100] [--method BCa]

Simulated studies with a known answer, as in tests/test_statistics.py: n runs whose
returns are R_st = μ_t + N(0, 15²) around a mean curve with a clear dip and a clear peak.
For each n it prints the share of studies whose interval (config/config.yaml's statistics
section: confidence, method, resamples; --method overrides the method) covers the true m_0,
max drop, max performance, Avg and a paired difference of 5 (per-seed differences N(5, 10²)).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from wsrl import config as study_config
from wsrl.metrics import GroupCurves
from wsrl.statistics import Bootstrap

TRUE_MEAN = np.array([100, 100, 100, 20, 50, 80, 110, 120, 125, 160.0])


def coverage(bootstrap: Bootstrap, n: int, studies: int, rng: np.random.Generator) -> np.ndarray:
    truth = np.array([TRUE_MEAN[0], TRUE_MEAN.min() - TRUE_MEAN[0], TRUE_MEAN.max(), TRUE_MEAN.mean(), 5.0])
    steps = np.arange(len(TRUE_MEAN)) * 10
    hits = np.zeros(len(truth))
    for study in range(studies):
        runs = GroupCurves(steps, TRUE_MEAN + 15 * rng.standard_normal((n, len(TRUE_MEAN))), 2)
        differences = 5.0 + 10 * rng.standard_normal(n)
        _, low, high = bootstrap.interval(
            n, lambda index, g=runs, d=differences: np.concatenate([g.values(index)[[0, 4, 5, 3]],
                                                                     d[index].mean(axis=-1)[None]]), f"{n}/{study}")
        hits += (low <= truth) & (truth <= high)
    return hits / studies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--studies", type=int, default=1000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 5, 10, 20, 50, 100])
    parser.add_argument("--method", help="scipy's interval method (default: the config's)")
    args = parser.parse_args()
    config = study_config.load([Path(__file__).resolve().parent.parent / "config" / "config.yaml"])
    if args.method:  # the config schema says which methods exist
        config["statistics"]["method"] = args.method
        config = study_config.validate(config)
    bootstrap = Bootstrap.from_config(config)
    print(f"{bootstrap.confidence:.0%} {bootstrap.method} intervals, {bootstrap.resamples} resamples, "
          f"{args.studies} simulated studies per row")
    print(f"{'seeds':>5s} {'m_0':>7s} {'max drop':>9s} {'max perf':>9s} {'Avg':>7s} {'paired':>7s}")
    rng = np.random.default_rng(2026)
    for n in args.seeds:
        c = coverage(bootstrap, n, args.studies, rng)
        print(f"{n:5d} " + " ".join(f"{v:>{w}.1%}" for v, w in zip(c, (7, 9, 9, 7, 7))))


if __name__ == "__main__":
    main()
