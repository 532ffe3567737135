"""Measured coverage of the study's intervals over seeds (not a test: run it by hand).

    python benchmarks/interval_coverage.py [--studies 1000] [--seeds 3 5 10] [--method BCa] [--variant skewed]
    python benchmarks/interval_coverage.py --write   # every method, variant and seed count: wsrl/interval_coverage.csv

Simulated studies with a known answer: n runs whose returns are R_st = μ_t + N(0, 15²) around a
mean curve with a clear dip and a clear peak (variant "normal"), or with each seed's dip depth
scaled by an Exp(1) draw (variant "skewed": a few seeds dip far deeper than the rest). For each n
it prints the share of studies whose interval (config/config.yaml's statistics section; --method
overrides the method) covers the true value of each quantity the study reports with an interval:
m_0, max drop, max drop / |m_0| (claim a), max performance, Avg, final performance (mean of the
last 3 evaluations), a paired difference of 5 (per-seed differences N(5, 10²), or 5 + 10 (Exp(1) - 1)
when skewed) and the fraction of the drop a second group removes (its dip is 0.4 times as deep:
0.6 removed; seeds paired). `--write` records every row in the package's coverage table, which
results/findings.md quotes for each finding's method and seed count.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from wsrl import config as study_config
from wsrl.metrics import VALUE, GroupCurves
from wsrl.statistics import METHODS, Intervals

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "wsrl" / "interval_coverage.csv"
TRUE_MEAN = np.array([100, 100, 100, 20, 50, 80, 110, 120, 125, 160.0])
DIP = np.minimum(TRUE_MEAN - TRUE_MEAN[0], 0.0)  # the part of the curve below its start
REMOVED = 0.6  # the second group's dip is (1 - REMOVED) times as deep
WINDOW, FINAL, NOISE = 2, 3, 15.0
QUANTITIES = ("m_0", "max drop", "relative drop", "max performance", "Avg", "final performance",
              "paired difference", "fraction removed")
VARIANTS = ("normal", "skewed")
SEEDS = (2, 3, 4, 5, 6, 8, 10, 15, 20)


def truth() -> np.ndarray:
    drop = TRUE_MEAN.min() - TRUE_MEAN[0]
    return np.array([TRUE_MEAN[0], drop, drop / abs(TRUE_MEAN[0]), TRUE_MEAN.max(), TRUE_MEAN.mean(),
                     TRUE_MEAN[-FINAL:].mean(), 5.0, REMOVED])


def simulate(n: int, variant: str, rng: np.random.Generator):
    """One study: the reference group's runs, the second group's (same seeds), the paired differences."""
    scale = rng.exponential(1.0, (n, 1)) if variant == "skewed" else np.ones((n, 1))
    steps = np.arange(len(TRUE_MEAN)) * 10
    reference = TRUE_MEAN + (scale - 1.0) * DIP + NOISE * rng.standard_normal((n, len(TRUE_MEAN)))
    other = TRUE_MEAN - REMOVED * DIP + (scale - 1.0) * (1 - REMOVED) * DIP \
        + NOISE * rng.standard_normal((n, len(TRUE_MEAN)))
    if variant == "skewed":
        differences = 5.0 + 10.0 * (rng.exponential(1.0, n) - 1.0)
    else:
        differences = 5.0 + 10.0 * rng.standard_normal(n)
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


def coverage(intervals: Intervals, n: int, studies: int, variant: str, seed: int = 2026) -> np.ndarray:
    """Share of `studies` simulated studies of n seeds whose interval covers each quantity's truth."""
    rng = np.random.default_rng([seed, n, VARIANTS.index(variant)])
    true = truth()
    hits = np.zeros(len(true))
    for study in range(studies):
        reference, other, differences = simulate(n, variant, rng)
        e = intervals.estimate(n, statistic(reference, other, differences), f"{n}/{variant}/{study}")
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
    parser.add_argument("--variant", choices=VARIANTS, default="normal")
    parser.add_argument("--write", action="store_true", help=f"every method and variant -> {TABLE.relative_to(ROOT)}")
    args = parser.parse_args()
    default = study_config.load([ROOT / "config" / "config.yaml"])["statistics"]["method"]
    runs = ([(m, v) for m in METHODS for v in VARIANTS] if args.write else [(args.method or default, args.variant)])
    rows = []
    for method, variant in runs:
        intervals = intervals_of(method)
        print(f"\n{intervals.confidence:.0%} {method} intervals ({intervals.resamples} resamples for the bootstrap), "
              f"variant {variant}, {args.studies} simulated studies per row", flush=True)
        print(f"{'seeds':>5s} " + " ".join(f"{q:>{max(7, len(q))}s}" for q in QUANTITIES), flush=True)
        for n in args.seeds:
            c = coverage(intervals, n, args.studies, variant)
            print(f"{n:5d} " + " ".join(f"{v:>{max(7, len(q))}.1%}" for v, q in zip(c, QUANTITIES)), flush=True)
            rows += [{"method": method, "variant": variant, "seeds": n, "quantity": q, "coverage": f"{v:.4f}",
                      "studies": args.studies} for q, v in zip(QUANTITIES, c)]
    if args.write:
        with open(TABLE, "w", newline="") as out:
            writer = csv.DictWriter(out, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {TABLE.relative_to(ROOT)} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
