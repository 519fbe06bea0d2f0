"""``imuguard reproduce``: the paper's simulation results (imuguard.experiments.reproduce)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from ..experiments.reproduce import OUTPUTS, reproduce
from .args import LOOP_RATE_HELP, loop_rate


NAME = "reproduce"
HELP = "regenerate the paper's simulation results (figures + table) in a directory"
DESCRIPTION = (
    "Runs the paper's simulated cases (isolation: x-position bias against q-gyro bias; "
    "recovery: the IMU isolated with and without recovery; the experiment-like imu-rocking "
    "attack; the paper's recovery beside ours) and writes PNG figures and results.md."
)


def arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("--out", default="imuguard-results", metavar="DIR", help="output directory (default ./imuguard-results)")
    r.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    r.add_argument("--loop-rate", type=loop_rate, default=1000.0, metavar="HZ", help=LOOP_RATE_HELP)
    r.add_argument("--json", action="store_true", help="print the table as JSON")
    r.add_argument("--force", action="store_true", help="overwrite existing files in DIR")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    existing = [f for f in OUTPUTS if os.path.exists(os.path.join(args.out, f))]
    if existing and not args.force:
        parser.error(f"{os.path.join(args.out, existing[0])} exists (use --force to overwrite)")
    table = reproduce(args.out, seed=args.seed, progress=not args.json and sys.stderr.isatty(),
                      loop_rate=args.loop_rate)
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        print(open(os.path.join(args.out, "results.md")).read())
        print(f"figures and table in {args.out}/")
    return 0
