"""Is `precision: bf16` equivalent to fp32 for the study's claims? A paired comparison of two builds of one
study that differ only in `precision` (which applies to the policy phase: both fork from the same fp32
pretrainings, so their runs are paired seed by seed).

    python benchmarks/precision_equivalence.py --fp32 <study dir> --bf16 <study dir> --config <its config>

For each method × α both builds ran: per run, max drop, max and final performance (the study's own run
metrics, wsrl.metrics.run_table); the mean over seeds of the paired bf16 - fp32 difference with its Student-t
interval (scipy.stats) beside fp32's seed-to-seed standard deviation; then every findings line of the two
builds side by side (wsrl.stages.findings on each build's curves, the config's rules). The rule (issue 17):
bf16 is equivalent when no verdict differs and no mean difference is larger than the seed-to-seed spread.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats

from wsrl import config as study_config
from wsrl import grid
from wsrl.metrics import run_table
from wsrl.stages.findings import findings
from wsrl.tables import CURVE, typed_frame

METRICS = ("max_drop", "max_performance", "final_performance")


def curves_of(study: Path) -> pd.DataFrame:
    paths = sorted((study / "data" / "runs").rglob("curve.parquet"))
    if not paths:
        raise SystemExit(f"{study}: no run curves under data/runs")
    return typed_frame(pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True), CURVE)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fp32", type=Path, required=True)
    parser.add_argument("--bf16", type=Path, required=True)
    parser.add_argument("--config", type=Path, required=True, help="the config both were built with (any precision)")
    parser.add_argument("--confidence", type=float, default=0.95)
    args = parser.parse_args()
    config = study_config.load([args.config])
    fp32, bf16 = curves_of(args.fp32), curves_of(args.bf16)
    groups = ["env", "expert_level", "source", "method", "alpha"]
    runs = [*groups, "seed"]  # the runs both builds have (the pairs), and only those, on both sides
    both = fp32[runs].drop_duplicates().merge(bf16[runs].drop_duplicates(), on=runs)
    fp32, bf16 = (c.merge(both, on=runs) for c in (fp32, bf16))
    starts = {m: grid.policy_start(config, m) for m in both["method"]}
    final = config["metrics"]["final_evaluations"]
    runs = run_table(fp32, starts, final).merge(run_table(bf16, starts, final), on=runs, suffixes=("_fp32", "_bf16"))
    print(f"paired bf16 - fp32 per run; mean over seeds with its {args.confidence:.0%} Student-t interval; "
          f"fp32's seed-to-seed SD\n")
    print("| method | α | metric | seeds | fp32 mean | bf16 mean | bf16 - fp32 | interval | fp32 seed SD | within |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    within_all = True
    for keys, rows in runs.groupby(groups, dropna=False, sort=True):
        method, alpha = keys[3], keys[4]
        for metric in METRICS:
            a, b = rows[f"{metric}_fp32"].to_numpy(), rows[f"{metric}_bf16"].to_numpy()
            d = b - a
            low, high = scipy.stats.t.interval(args.confidence, len(d) - 1, d.mean(), scipy.stats.sem(d))
            spread = a.std(ddof=1)
            within = abs(d.mean()) <= spread
            within_all &= bool(within)
            alpha_text = "" if np.isnan(alpha) else f"{alpha:g}"
            print(f"| {method} | {alpha_text} | {metric} | {len(d)} | {a.mean():.1f} | {b.mean():.1f} | "
                  f"{d.mean():+.1f} | [{low:+.1f}, {high:+.1f}] | {spread:.1f} | {'yes' if within else 'NO'} |")
    verdicts = []
    for precision, curves in (("fp32", fp32), ("bf16", bf16)):
        table = findings({**config, "precision": precision}, curves, None)
        verdicts.append(table[["claim", "method", "alpha", "quantity", "value", "ci_low", "ci_high", "verdict"]])
    side = verdicts[0].merge(verdicts[1], on=["claim", "method", "alpha", "quantity"], how="outer",
                             suffixes=("_fp32", "_bf16")).set_index(["claim", "method", "alpha", "quantity"])
    print("\n| claim | method | α | quantity | fp32 value [interval] | verdict | bf16 value [interval] | verdict |")
    print("|---|---|---|---|---|---|---|---|")
    same = True
    for (claim, method, alpha, quantity), r in side.iterrows():
        same &= r["verdict_fp32"] == r["verdict_bf16"]
        alpha_text = "" if np.isnan(alpha) else f"{alpha:g}"
        print(f"| {claim} | {method} | {alpha_text} | {quantity} | {r['value_fp32']:.3g} [{r['ci_low_fp32']:.3g}, "
              f"{r['ci_high_fp32']:.3g}] | {r['verdict_fp32']} | {r['value_bf16']:.3g} [{r['ci_low_bf16']:.3g}, "
              f"{r['ci_high_bf16']:.3g}] | {r['verdict_bf16']} |")
    equivalent = same and within_all
    print(f"\nverdicts {'identical' if same else 'DIFFER'}; every mean difference within the seed-to-seed SD: "
          f"{'yes' if within_all else 'NO'} -> bf16 is {'equivalent' if equivalent else 'NOT equivalent'} "
          f"by the rule")


if __name__ == "__main__":
    main()
