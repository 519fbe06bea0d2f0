"""``imuguard demo``: one attacked flight with the guard in the loop (imuguard.experiments.demo)."""

from __future__ import annotations

import argparse
import json

from ..experiments.demo import DemoConfig, format_summary, plot, run as run_demo
from .args import png, positive, refuse_overwrite


NAME = "demo"
HELP = "run the SVSF, chattering and attitude recovery on a simulated flight with a gyro attack"
DESCRIPTION = (
    "A 125 g quadrotor flight with the paper's sensor rates; a gyro resonance "
    "attack from --attack-start; prints what the core detects and how well roll/pitch are "
    "rebuilt from position + heading alone."
)


def arguments(d: argparse.ArgumentParser) -> None:
    d.add_argument("--duration", type=positive, default=10.0, help="flight length, s (default 10)")
    d.add_argument("--attack-start", type=positive, default=6.0, help="attack onset, s (default 6)")
    d.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    d.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    d.add_argument("--plot", type=png, metavar="FILE.png", help="write a figure")
    d.add_argument("--force", action="store_true", help="overwrite an existing --plot file")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.attack_start >= args.duration:
        parser.error("--attack-start must be before the end of --duration")
    refuse_overwrite(parser, args.plot, args.force)
    result = run_demo(DemoConfig(duration=args.duration, seed=args.seed, attack_start=args.attack_start))
    if args.plot:
        plot(result, args.plot)
    if args.json:
        print(json.dumps(result["summary"], indent=2))
    else:
        print(format_summary(result["summary"]))
        if args.plot:
            print(f"  figure: {args.plot}")
    return 0
