"""``imuguard vehicle``: vehicle files for a vehicle nobody here wrote.

``imuguard vehicle from-rotorpy NAME --out FILE.toml`` writes the vehicle file of one of
RotorPy's vehicles (:mod:`imuguard.rotorpy.vehicle`): every field with its unit and source,
what our model has no counterpart for written as a comment. The file then works wherever a
``--vehicle`` is taken (``simulate``, ``calibrate``, ``replay``, ``campaign``).
"""

from __future__ import annotations

import argparse
import json
import sys

from ..rotorpy.vehicle import VEHICLES as ROTORPY_VEHICLES
from ..rotorpy.vehicle import quad_params, vehicle_fields, vehicle_toml
from ..vehicles import load_preset
from .args import refuse_overwrite

NAME = "vehicle"
HELP = "write a vehicle file from another simulator's vehicle (RotorPy)"
DESCRIPTION = (
    "Vehicle files in the preset layout (imuguard/vehicles/presets): mass, inertia, rotor geometry, "
    "propulsion and sensors, each with its unit and source. from-rotorpy converts one of RotorPy's "
    "vehicles (needs pip install \"imuguard[rotorpy]\")."
)


def arguments(v: argparse.ArgumentParser) -> None:
    sub = v.add_subparsers(dest="action", metavar="ACTION", parser_class=type(v))
    r = sub.add_parser("from-rotorpy", help="a RotorPy vehicle as a vehicle file",
                       description="Convert RotorPy's vehicle NAME (frames, motor order and command scaling "
                       "checked) into a vehicle file; see docs/foreign-vehicle.md.")
    r.add_argument("name", choices=ROTORPY_VEHICLES, help="RotorPy vehicle")
    r.add_argument("--out", required=True, metavar="FILE.toml", help="the vehicle file to write")
    r.add_argument("--force", action="store_true", help="overwrite FILE.toml")
    r.add_argument("--json", action="store_true", help="print what was written as JSON")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.action is None:
        parser.error("vehicle needs an action (from-rotorpy)")
    if not args.out.endswith(".toml"):
        parser.error(f"--out must end in .toml, got {args.out!r}")
    refuse_overwrite(parser, args.out, args.force)
    try:
        text = vehicle_toml(args.name)
        fields, notes = vehicle_fields(quad_params(args.name))
    except RuntimeError as exc:  # RotorPy missing
        sys.stderr.write(f"imuguard: {exc}\n")
        return 1
    with open(args.out, "w") as f:
        f.write(text)
    preset = load_preset(args.out)  # the file loads (and its parameters validate)
    if args.json:
        print(json.dumps({"path": args.out, "vehicle": preset.name, "fields": fields, "notes": notes}, indent=2))
    else:
        print(f"wrote {args.out}: {preset.name}, {fields['mass']:g} kg, hover command {fields['hover_command']:.3f}")
        for n in notes:
            print(f"  note: {n}")
    return 0
