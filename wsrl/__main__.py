"""Command line: `python -m wsrl <stage> [options]`, one subcommand per Snakemake rule.

Every stage reads the study config (`--config`, several files merge like Snakemake's
--configfile), validates it, and writes its outputs atomically under data/ or results/.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_CONFIG = "config/config.yaml"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wsrl", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="stage", required=True)

    def stage(name: str, help_: str, *args: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_)
        p.add_argument("--config", nargs="+", default=[DEFAULT_CONFIG], metavar="FILE",
                       help=f"config file(s), merged in order (default {DEFAULT_CONFIG})")
        for arg in args:
            p.add_argument(f"--{arg}", required=True, type=int if arg == "seed" else str)
        return p

    stage("check-config", "validate the config and print the size of its grid")
    stage("train-expert", "TD3 from scratch; snapshots at each expert level", "env", "seed")
    stage("rollout", "demonstrations from an expert", "env", "level")
    stage("bc", "behaviour cloning on the demonstrations", "env", "level")
    stage("pretrain", "collection + critic-only phases of warm-start runs", "env", "level", "source", "pretrain", "seed")
    stage("warmstart", "the policy phase of one warm-start run", "env", "level", "source", "method", "alpha", "seed")
    stage("aggregate", "all runs -> results/curves.parquet, results/summary.parquet").add_argument(
        "--env", help="one environment only (writes results/envs/<env>/)")
    stage("plot", "figures and Table I")
    stage("diagnose", "extrapolation-error diagnostics of one run (Figs 4-7, 9)", "env", "level", "source", "seed")
    stage("diagnostics-tables", "all diagnostics -> results/diagnostics/*.parquet")
    stage("diagnostic-figures", "Figs 4, 5, 6, 9 for one env and level", "env", "level", "source")
    stage("diagnostic-fig7", "Fig 7 for one env", "env", "source")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from wsrl import config as config_module
    from wsrl.io import CheckpointError
    from wsrl.stages.common import StageError

    try:
        config = config_module.load([Path(p) for p in args.config])
        if args.stage == "check-config":
            from wsrl import grid

            runs = grid.warmstart_runs(config)
            td3 = sum(len(grid.td3_seeds(config, env)) for env in config["envs"])
            print(f"config OK: {len(runs)} warm-start runs, {td3} TD3-from-scratch runs")
        elif args.stage == "train-expert":
            from wsrl.stages import train_expert

            train_expert.run(config, args.env, args.seed)
        elif args.stage == "rollout":
            from wsrl.stages import rollout

            rollout.run(config, args.env, args.level)
        elif args.stage == "bc":
            from wsrl.stages import bc

            bc.run(config, args.env, args.level)
        elif args.stage == "pretrain":
            from wsrl.stages import warmstart

            warmstart.pretrain(config, args.env, args.level, args.source, args.pretrain, args.seed)
        elif args.stage == "warmstart":
            from wsrl.stages import warmstart

            warmstart.warmstart(config, args.env, args.level, args.source, args.method, args.alpha, args.seed)
        elif args.stage == "aggregate":
            from wsrl.stages import aggregate

            aggregate.run(config, args.env)
        elif args.stage == "plot":
            from wsrl.stages import plot

            plot.run(config)
        elif args.stage.startswith("diagnos"):
            from wsrl.stages import diagnostics

            if args.stage == "diagnose":
                diagnostics.diagnose(config, args.env, args.level, args.source, args.seed)
            elif args.stage == "diagnostics-tables":
                diagnostics.collect(config)
            elif args.stage == "diagnostic-figures":
                diagnostics.figures(config, args.env, args.level, args.source)
            else:
                diagnostics.figure7(config, args.env, args.source)
    except (config_module.ConfigError, CheckpointError, StageError) as exc:
        print(f"wsrl {args.stage}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
