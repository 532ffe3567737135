"""Measured coverage of the study's intervals over seeds (not a test: run it by hand).

    python benchmarks/interval_coverage.py [--studies 1000] [--seeds 3 5 10] [--method BCa] [--model outlier]
    python benchmarks/interval_coverage.py --write   # every method, model and seed count: wsrl/interval_coverage.csv

Simulated studies with a known answer: n runs around a mean curve with a clear dip and a clear peak
(R_st = μ_t + noise, evaluation noise sd 15; per-seed dip depths with sd 15%), under each noise model of
benchmarks/simulated.py (normal, skewed, t3, ar1, outlier, scaled). For each n it prints the share of studies
whose interval (config/config.yaml's statistics section; --method overrides the method) covers the true value
of each quantity the study reports with an interval: m_0, max drop, max drop / |m_0| (claim a), max
performance, Avg, final performance (mean of the last 3 evaluations), a paired difference of 5 (per-seed
differences of sd 10 under the model's seed effects) and the fraction of the drop a second group removes (its
dip is 0.4 times as deep: 0.6 removed; seeds paired, sharing their seed effects). The truth of a mean curve's
quantity is the population mean curve's (simulated.expected_curve). `--write` records every row in the
package's coverage table; results/findings.md quotes, for each line, the worst model's coverage at its method
and seed count, naming the model.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: the repository on the path, for benchmarks.simulated
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks import simulated  # noqa: E402
from wsrl import config as study_config  # noqa: E402
from wsrl.metrics import VALUE, GroupCurves  # noqa: E402
from wsrl.statistics import METHODS, Intervals  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "wsrl" / "interval_coverage.csv"
# The true mean curves: a sharp dip and peak (one evaluation each), or a flat trough and plateau (four
# evaluations each at the same value), where the mean curve's min and max are picked on the data's own noise.
SHAPES = {"sharp": np.array([100, 100, 100, 20, 50, 80, 110, 120, 125, 160.0]),
          "flat": np.array([100, 100, 100, 20, 20, 20, 20, 60, 160, 160, 160, 160.0])}
TRUE_MEAN = SHAPES["sharp"]
REMOVED = 0.6  # the second group's dip is (1 - REMOVED) times as deep
WINDOW, FINAL, NOISE, DEPTH_SD = 2, 3, 15.0, 0.15
QUANTITIES = ("m_0", "max drop", "relative drop", "max performance", "Avg", "final performance",
              "paired difference", "fraction removed")
MODELS = simulated.MODELS
SEEDS = (2, 3, 4, 5, 6, 8, 10, 15, 20)
BOOTSTRAP_SEEDS = (2, 3, 5, 10)  # --write: the bootstrap methods' resamples cost; the default method gets SEEDS


def truth(model: str, shape: str = "sharp") -> np.ndarray:
    """The quantities of the population mean curve (the estimands) under `model`."""
    mu = SHAPES[shape]
    dip = np.minimum(mu - mu[0], 0.0)
    mean, other = simulated.expected_curve(mu, model), simulated.expected_curve(mu - REMOVED * dip, model)
    drop = mean.min() - mean[0]
    return np.array([mean[0], drop, drop / abs(mean[0]), mean.max(), mean.mean(), mean[-FINAL:].mean(), 5.0,
                     1.0 - (other.min() - other[0]) / drop])


def simulate(n: int, model: str, rng: np.random.Generator, shape: str = "sharp"):
    """One study: the reference group's runs, the second group's (same seeds), the paired differences."""
    mu = SHAPES[shape]
    steps = np.arange(len(mu)) * 10
    effects = simulated.seed_effects(rng, n, model, sd_depth=DEPTH_SD, sd_eval=NOISE)
    reference = simulated.runs(rng, n, mu, model, NOISE, effects=effects)
    other = simulated.runs(rng, n, mu - REMOVED * np.minimum(mu - mu[0], 0.0), model, NOISE, effects=effects)
    differences = simulated.differences(rng, n, model, 5.0, 10.0)
    return (GroupCurves(steps, reference, WINDOW, FINAL), GroupCurves(steps, other, WINDOW, FINAL), differences)


def statistic(reference: GroupCurves, other: GroupCurves, differences: np.ndarray):
    def values(index):
        v, w = reference.values(index), other.values(index)
        drop = v[VALUE["max_drop"]]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.stack([v[VALUE["initial_return"]], drop, drop / np.abs(v[VALUE["initial_return"]]),
                             v[VALUE["max_performance"]], v[VALUE["avg_return"]], v[VALUE["final_performance"]],
                             differences[index].mean(axis=-1), 1.0 - w[VALUE["max_drop"]] / drop])
    return values


def coverage(intervals: Intervals, n: int, studies: int, model: str, shape: str = "sharp",
             seed: int = 2026) -> np.ndarray:
    """Share of `studies` simulated studies of n seeds whose interval covers each quantity's truth."""
    rng = np.random.default_rng([seed, n, MODELS.index(model), list(SHAPES).index(shape)])
    true = truth(model, shape)
    hits = np.zeros(len(true))
    for study in range(studies):
        reference, other, differences = simulate(n, model, rng, shape)
        e = intervals.estimate(n, statistic(reference, other, differences), f"{n}/{model}/{shape}/{study}")
        hits += (e.low <= true) & (true <= e.high)
    return hits / studies


def intervals_of(method: str) -> Intervals:
    config = study_config.load([ROOT / "config" / "config.yaml"])
    config["statistics"]["method"] = method
    return Intervals.from_config(study_config.validate(config))  # the schema says which methods exist


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--studies", type=int, default=1000)
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--method", help="interval method (default: the config's)")
    parser.add_argument("--model", choices=MODELS, nargs="+", default=list(MODELS), help="noise models")
    parser.add_argument("--shape", choices=list(SHAPES), nargs="+", default=list(SHAPES), help="true mean curves")
    parser.add_argument("--write", action="store_true",
                        help=f"every method, model and shape -> {TABLE.relative_to(ROOT)}")
    args = parser.parse_args()
    default = study_config.load([ROOT / "config" / "config.yaml"])["statistics"]["method"]
    methods = METHODS if args.write else [args.method or default]
    models, shapes = (MODELS, list(SHAPES)) if args.write else (args.model, args.shape)
    rows = []
    for method in methods:
        intervals = intervals_of(method)
        seeds = (SEEDS if method == default else BOOTSTRAP_SEEDS) if args.write else args.seeds
        for model in models:
            for shape in shapes:
                print(f"\n{intervals.confidence:.0%} {method} intervals ({intervals.resamples} resamples for the "
                      f"bootstrap), noise model {model}, {shape} mean curve, {args.studies} simulated studies per row",
                      flush=True)
                print(f"{'seeds':>5s} " + " ".join(f"{q:>{max(7, len(q))}s}" for q in QUANTITIES), flush=True)
                for n in seeds:
                    c = coverage(intervals, n, args.studies, model, shape)
                    print(f"{n:5d} " + " ".join(f"{v:>{max(7, len(q))}.1%}" for v, q in zip(c, QUANTITIES)),
                          flush=True)
                    rows += [{"method": method, "model": model, "shape": shape, "seeds": n, "quantity": q,
                              "coverage": f"{v:.4f}", "studies": args.studies} for q, v in zip(QUANTITIES, c)]
    if args.write:
        with open(TABLE, "w", newline="") as out:
            writer = csv.DictWriter(out, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {TABLE.relative_to(ROOT)} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
