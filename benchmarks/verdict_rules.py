"""How often each rule of results/findings.md says "supported", on simulated studies with a known answer.

    python benchmarks/verdict_rules.py [--studies 1000] [--seeds 3 5 10] [--method student_t]

A simulated study has the default config's shape on HalfCheetah-v5 at the 4K level: 26 evaluations
(every 5K steps to 125K), the policy phase from 50K; before it each run is its behavioural start
R_0 (4000 + N(0, 40²) per seed), then it dips at the first policy evaluation by its group's depth
(times 1 + N(0, 0.15²) per seed) and recovers linearly to its group's final level, with N(0, 250²)
per evaluation (the spread of the default study's HalfCheetah 4K runs). Groups: ws_td3, ws_td3_q,
bc_q_penalty, ppo_ws, two α of ccl_pqd and 12 other constraint points (the default grid's 16 points
that start from π_β), per-seed percentile differences for claim g, and IBRL and PEX (claim i).

Scenarios:
  null        every claim's hypothesis false at its boundary: no drop at all for a; for the rest a
              drop of the paper's size with ws_td3_q removing none of it (b1) or exactly half (b2),
              CCL-PQD dropping as WS-TD3 (c), bc_q_penalty removing exactly the margin (e), PPO
              alike WS-TD3 (f), percentiles alike (g), and every point of the front, CCL-PQD's
              included, drawn at random along a plain trade-off between drop and performance (d),
              and IBRL and PEX alike CCL-PQD and WS-TD3 (i: its paired lines and its front);
  paper       effects of the paper's size (Table I, HalfCheetah 4K: WS-TD3 Min -589, CCL-PQD 2690
              from a start of about 4000; PPO and the expert's critic as in Fig 1 and section 6; IBRL
              and PEX dropping as WS-TD3, a stand-in: the paper has no numbers of them).
It prints, per claim line and seed count, the share of studies whose verdict is "supported": the
false-positive rate under null (at most 2.5% by construction, 5% is the bound tests/test_claims.py
checks) and the power under paper.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter

import numpy as np

from wsrl.claims import Group, Thresholds, panel_findings
from wsrl.metrics import GroupCurves
from wsrl.statistics import SUPPORTED, Intervals

STEPS = np.arange(0, 125_001, 5_000)
POLICY_START = 50_000
START, START_SD, NOISE, DEPTH_SD = 4000.0, 40.0, 250.0, 0.15
THRESHOLDS = Thresholds(severe_drop=0.25, most_of_the_drop=0.5, not_reduced_margin=0.25, final_evaluations=3)
PAPER_DROP = START - (-589.2)  # WS-TD3's drop in Table I, HalfCheetah 4K: Min -589 from about 4000
PAPER_CCL_DROP = START - 2689.8  # CCL-PQD's: Min 2690
WS_FINAL, PPO_FINAL = 5000.0, 4000.0  # the default study's WS-TD3 and PPO levels at 125K steps
OTHERS = 12  # the default grid's other points that start from π_β


def curves(rng, n: int, depth: float, final: float) -> GroupCurves:
    """n runs dipping by `depth` at the first policy evaluation, then back up to `final` at the end."""
    start = START + START_SD * rng.standard_normal((n, 1))
    policy = STEPS > POLICY_START
    fraction = np.clip((STEPS - POLICY_START - 5_000) / (STEPS[-1] - POLICY_START - 5_000), 0, 1)
    seed_depth = depth * (1 + DEPTH_SD * rng.standard_normal((n, 1)))
    bottom = start - seed_depth
    shape = np.where(policy, bottom + (final - bottom) * fraction, start)
    returns = shape + np.where(policy, NOISE * rng.standard_normal((n, len(STEPS))), 0.0)
    window = int(np.flatnonzero(STEPS <= POLICY_START)[-1])
    return GroupCurves(STEPS, returns, window, THRESHOLDS.final_evaluations)


def trade_off(position: float) -> tuple[float, float]:
    """(depth, final level) of a point `position` of the way from WS-TD3 (0) to PPO (1)."""
    ppo_depth = 0.1 * PAPER_DROP
    return PAPER_DROP + (ppo_depth - PAPER_DROP) * position, WS_FINAL + (PPO_FINAL - WS_FINAL) * position


def _groups(rng, n: int, specs) -> list[Group]:
    seeds = np.arange(n)
    return [Group(method, alpha, seeds, curves(rng, n, depth, final)) for method, alpha, depth, final in specs]


def _others(rng) -> list[tuple[str, float, float, float]]:
    """The other constraint points: along the trade-off, a little behind it (α tells them apart)."""
    points = []
    for i in range(OTHERS):
        depth, final = trade_off(rng.uniform())
        points.append(("grad_clip", float(i), depth, final - abs(rng.normal(0, 150))))
    return points


def panels(rng, n: int, scenario: str) -> list[tuple[tuple[str, ...], list[Group], np.ndarray | None]]:
    """(the claims read from it, its groups, its percentile differences) of each simulated panel."""
    ws = ("ws_td3", math.nan, PAPER_DROP, WS_FINAL)
    if scenario == "paper":
        specs = [ws, ("ws_td3_q", math.nan, 0.0, WS_FINAL + 1000), ("ws_td3_qbuf", math.nan, 0.0, WS_FINAL + 1000),
                 ("bc_q_penalty", 0.3, PAPER_DROP, WS_FINAL), ("ppo_ws", math.nan, *trade_off(1.0)),
                 # CCL-PQD at Table I's drop, above the trade-off by the performance it keeps
                 ("ccl_pqd", 0.01, PAPER_CCL_DROP, WS_FINAL - 100.0),
                 ("ccl_pqd", 0.0001, 0.5 * (PAPER_DROP + PAPER_CCL_DROP), WS_FINAL),
                 ("ws_ddpg", math.nan, PAPER_DROP, WS_FINAL), ("ws_sac", math.nan, PAPER_DROP, WS_FINAL),  # h
                 ("ibrl", 10.0, PAPER_DROP, WS_FINAL), ("pex", 10.0, PAPER_DROP, WS_FINAL)]  # i
        return [(tuple("a b1 b2 c d e f g h i".split()), _groups(rng, n, specs + _others(rng)),
                 rng.normal(-20.0, 8.0, n))]
    # null: each claim's hypothesis false at its boundary
    no_drop = [("ws_td3", math.nan, 0.0, START)]
    boundaries = [ws, ("ws_td3_q", math.nan, PAPER_DROP, WS_FINAL),  # b1: removes none of the drop
                  ("ws_td3_qbuf", math.nan, 0.5 * PAPER_DROP, WS_FINAL),  # b2: removes exactly half
                  ("bc_q_penalty", 0.3, (1 - THRESHOLDS.not_reduced_margin) * PAPER_DROP, WS_FINAL),  # e: the margin
                  ("ppo_ws", math.nan, PAPER_DROP, WS_FINAL),  # f: alike WS-TD3
                  ("ccl_pqd", 0.01, PAPER_DROP, WS_FINAL), ("ccl_pqd", 0.0001, PAPER_DROP, WS_FINAL),  # c
                  ("ws_sac", math.nan, 0.5 * PAPER_DROP, WS_FINAL),  # h: exactly half of TD3's drop
                  ("ws_ddpg", math.nan, 2.0 * PAPER_DROP, WS_FINAL)]  # ... and exactly twice it
    front = [ws, ("ppo_ws", math.nan, *trade_off(1.0)),  # d: CCL-PQD a random point of the trade-off
             *[("ccl_pqd", a, *trade_off(rng.uniform())) for a in (0.01, 0.0001)], *_others(rng)]
    # i: CCL-PQD alike IBRL and PEX (and so its 2 of the 5 points a random draw of the front's)
    alike = [ws, *[(m, a, PAPER_DROP, WS_FINAL) for m, a in (("ccl_pqd", 0.01), ("ccl_pqd", 0.0001), ("ibrl", 10.0),
                                                            ("pex", 10.0))]]
    return [(("a",), _groups(rng, n, no_drop), None),
            (("b1", "b2", "c", "e", "f", "g", "h"), _groups(rng, n, boundaries), rng.normal(0.0, 8.0, n)),
            (("d",), _groups(rng, n, front), None),
            (("i",), _groups(rng, n, alike), None)]


# Under the null scenario, the lines whose hypothesis is false (b1 on ws_td3_qbuf, which removes half, is not).
NULL_LINES = ("a: ws_td3:", "b1: ws_td3_q:", "b2: ws_td3_qbuf:", "b2: ws_td3_q:", "c", "d", "e", "f", "g", "i",
              "h: ws_sac: ratio of its max drop to WS-TD3's (not much milder)",  # (h's drop line is a's rule)
              "h: ws_ddpg: ratio of its max drop to WS-TD3's (not much deeper)")


def supported_shares(n: int, studies: int, scenario: str, intervals: Intervals, resamples: int = 200,
                     seed: int = 0) -> dict[str, float]:
    """Share of `studies` simulated studies of n seeds in which each claim line is supported
    ("<claim>: <group>: <quantity>", and "<claim> (any line)" for claims with several lines)."""
    rng = np.random.default_rng([seed, n, ["null", "paper"].index(scenario)])
    hits, lines = Counter(), Counter()
    for s in range(studies):
        supported: dict[str, list[bool]] = {}
        for claims, groups, percentiles in panels(rng, n, scenario):
            for f in panel_findings(groups, percentiles, THRESHOLDS, intervals, 2, resamples, f"{s}|{claims}",
                                    claims):
                name = f"{f.claim}: {f.group.label if f.group else 'percentiles'}: {f.quantity}"
                lines[name] += 1
                hits[name] += f.verdict == SUPPORTED
                supported.setdefault(f.claim, []).append(f.verdict == SUPPORTED)
        # c reads "for some α", f is the conjunction of its three lines
        for name, hit in (("c (some α)", any(supported.get("c", []))),
                          ("f (every line)", all(supported.get("f", [False])))):
            lines[name] += 1
            hits[name] += hit
    return {name: hits[name] / lines[name] for name in sorted(lines)}


def is_null_line(name: str) -> bool:
    return any(name.startswith(prefix) for prefix in NULL_LINES)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--studies", type=int, default=1000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 5, 10])
    parser.add_argument("--method", default="student_t")
    parser.add_argument("--resamples", type=int, default=200, help="claim d's resamples of the seeds")
    args = parser.parse_args()
    intervals = Intervals(0.95, args.method, 2000, 0)
    for scenario in ("null", "paper"):
        print(f"\nscenario {scenario}: share of {args.studies} studies with the verdict 'supported' "
              f"({args.method}, level {intervals.test_level})", flush=True)
        shares = {n: supported_shares(n, args.studies, scenario, intervals, args.resamples) for n in args.seeds}
        names = sorted(set().union(*shares.values()))
        print(f"{'claim line':80s} " + " ".join(f"{n:>4d} seeds" for n in args.seeds))
        for name in names:
            if scenario == "null" and not is_null_line(name):
                continue  # a true effect in the null scenario (b1 on ws_td3_qbuf, which removes half)
            print(f"{name[:80]:80s} " + " ".join(f"{shares[n].get(name, math.nan):>10.1%}" for n in args.seeds),
                  flush=True)


if __name__ == "__main__":
    main()
