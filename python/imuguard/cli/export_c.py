"""``imuguard export-c``: a vehicle's guard as C initialisers (:mod:`imuguard.c_export`)."""

from __future__ import annotations

import argparse

from ..c_export import c_header
from ..guard import GUARD_PRESETS
from ..vehicles import load_preset
from .args import loop_rate, refuse_overwrite, vehicle

NAME = "export-c"
HELP = "write a C header with a vehicle's ImuguardParams and ImuguardConfig for firmware"
DESCRIPTION = (
    "The vehicle file's model and a guard preset with its calibrated [detector] table, as C "
    "initialisers for include/imuguard.h (imuguard_init), floats exact to the f32 the Python guard uses."
)


def arguments(e: argparse.ArgumentParser) -> None:
    e.add_argument("vehicle", type=vehicle, help="vehicle preset, RotorPy vehicle or .toml vehicle file")
    e.add_argument("--out", required=True, metavar="FILE.h", help="the header to write")
    e.add_argument("--preset", choices=[p for p in GUARD_PRESETS if p != "none"], default="default",
                   help="guard preset (default: default)")
    e.add_argument("--force", action="store_true", help="overwrite FILE.h")
    e.add_argument("--no-ins", action="store_true",
                   help="write the INS step test off (thresholds 1e30): for the Cortex-M4F library, built without "
                        "it, whose imuguard_init refuses a configuration that turns it on")
    e.add_argument("--loop-rate", type=loop_rate, default=1000.0, metavar="HZ",
                   help="Hz: the guard for a loop at this rate, 250 to 1000 (default 1000; the vehicle's "
                        "calibration at that rate)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if not args.out.endswith(".h"):
        parser.error(f"--out must end in .h, got {args.out!r}")
    refuse_overwrite(parser, args.out, args.force)
    try:
        text = c_header(load_preset(args.vehicle), args.preset, args.loop_rate, ins=not args.no_ins)
    except ValueError as exc:
        parser.error(str(exc))
    with open(args.out, "w") as f:
        f.write(text)
    print(f"wrote {args.out}")
    return 0
