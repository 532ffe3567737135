"""How often `compare-reference`'s agreement mode flags a rebuild, on simulated pairs of studies with a known
answer, under several noise models.

    python benchmarks/reference_agreement.py [--studies 1000] [--seeds 2 3 5] [--model normal outlier ...]
                                             [--csv FILE]

A simulated study is the HalfCheetah 4K panel of benchmarks/verdict_rules.py (26 evaluations, the policy phase
from 50K) with the groups the default study's build measured there (its `HC4K` sizes: ws_td3, two α of
ccl_pqd, ibrl, pex, jsrl and ccl_ens at two α each); each group's runs are drawn under a noise model of
benchmarks/simulated.py, and their run metrics (the ones wsrl.reference.METRICS tests) go through
`wsrl.reference.agreement_tests` exactly as a rebuild's would.

  null     the rebuild is a second draw of the same study (what another CPU's kernels give: the same
           distribution, another trajectory): "flagged" is a false alarm; Holm over the comparison's tests
           should keep the share of studies with any flag at or below the level.
  shared   the rebuild is a second draw whose shared stages differ: every run of its panel starts from
           another behavioural actor, an offset of the whole panel's curves drawn with sd `--shared-sd`
           (default 40, the seeds' own spread of R_0): what seeds do not resample, so a flag here is the rule
           seeing a real difference of the studies' shared stages, not a false alarm.
  changed  the rebuild's ws_td3 dips `--change` times as deep (default 1.5) and the rest is a second draw:
           the share flagged is the rule's power to see that change.
It prints per model and seed count the share of studies with any flag and the share of single tests flagged
(each test's own false-alarm rate, before Holm).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a script: the repository on the path, for benchmarks.simulated
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks import simulated  # noqa: E402
from benchmarks.verdict_rules import HC4K, HC4K_START, START_SD, curves  # noqa: E402
from wsrl.metrics import outcomes  # noqa: E402
from wsrl.reference import DEFAULT_LEVEL, agreement_tests  # noqa: E402

SCENARIOS = ("null", "shared", "changed")


def run_metrics(rng, n: int, model: str, depth_factor: float = 1.0, shift: float = 0.0) -> pd.DataFrame:
    """A simulated study's run_metrics: every HC4K group's n runs (ws_td3's dip `depth_factor` times as deep),
    the whole panel `shift` higher."""
    rows = []
    for (method, alpha), (depth, final) in HC4K.items():
        depth = depth * depth_factor if method == "ws_td3" else depth
        group = curves(rng, n, depth, final + shift, model, start=HC4K_START + shift)
        values = outcomes(group.returns, group.final)
        for seed in range(n):
            rows.append({"env": "HalfCheetah-v5", "expert_level": "4000", "source": "bc", "method": method,
                         "alpha": alpha, "seed": seed, "initial_return": group.returns[seed, 0],
                         "avg_return": group.returns[seed].mean(),
                         **{name: float(v[seed]) for name, v in values.items()}})
    return pd.DataFrame(rows)


def flag_shares(studies: int, n: int, model: str, scenario: str, level: float = DEFAULT_LEVEL,
                change: float = 1.5, shared_sd: float = START_SD, seed: int = 0) -> tuple[float, float]:
    """(share of studies with any flag, share of single tests flagged at `level` before Holm)."""
    rng = np.random.default_rng([seed, n, simulated.MODELS.index(model), SCENARIOS.index(scenario)])
    any_flag, single, tests = 0, 0, 0
    for _ in range(studies):
        reference = run_metrics(rng, n, model)
        shift = shared_sd * rng.standard_normal() if scenario == "shared" else 0.0
        rebuild = run_metrics(rng, n, model, change if scenario == "changed" else 1.0, shift)
        table = agreement_tests(reference, rebuild, level)
        any_flag += bool(table["flagged"].any())
        tested = table["p_value"].notna()
        single += int((table.loc[tested, "p_value"] <= level).sum())
        tests += int(tested.sum())
    return any_flag / studies, single / max(tests, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--studies", type=int, default=1000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 5])
    parser.add_argument("--model", nargs="+", default=list(simulated.MODELS), choices=simulated.MODELS)
    parser.add_argument("--scenario", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--change", type=float, default=1.5)
    parser.add_argument("--shared-sd", type=float, default=START_SD)
    parser.add_argument("--level", type=float, default=DEFAULT_LEVEL)
    parser.add_argument("--csv", type=Path, help="also write the rows to this CSV file")
    args = parser.parse_args()
    rows = []
    print(f"{'scenario':8} {'model':8} {'seeds':>5} {'any flag':>9} {'single tests':>13}")
    for scenario in args.scenario:
        for model in args.model:
            for n in args.seeds:
                study, single = flag_shares(args.studies, n, model, scenario, args.level, args.change, args.shared_sd)
                print(f"{scenario:8} {model:8} {n:5d} {100 * study:8.1f}% {100 * single:12.1f}%", flush=True)
                rows.append({"scenario": scenario, "model": model, "seeds": n, "studies": args.studies,
                             "level": args.level, "change": args.change if scenario == "changed" else 1.0,
                             "shared_sd": args.shared_sd if scenario == "shared" else 0.0,
                             "any_flag": study, "single_tests_flagged": single})
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
