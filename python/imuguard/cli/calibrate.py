"""``imuguard calibrate``: a vehicle's detector thresholds from nominal simulated flight."""

from __future__ import annotations

import argparse
import json
import sys

from ..sim.calibration import calibrate_detector, write_preset
from ..vehicles import load_preset
from ..vehicles.position import PositionSensor, of_preset
from ..guard import rate_table
from .args import (ENGINES, POSITION_SENSOR_HELP, engine, loop_rate, position_sensor, positive, refuse_position_sensor,
                   vehicle, wind, with_position_sensor)


NAME = "calibrate"
HELP = "calibrate the detector thresholds of a vehicle on nominal simulated flight, or on its real logs"
DESCRIPTION = (
    "Fly the cases of a nominal campaign suite (default: nominal, hover, waypoints "
    "and figure-8) calm and in 0.5 m/s gusts, with mass and inertia within +-10 % and the "
    "guard monitoring, and set each threshold where a peaks-over-threshold fit of the "
    "per-second maxima predicts the target false-alarm rate (docs/fdi.md). Prints the "
    "[detector] table; `imuguard campaign --suite nominal` then checks it on other seeds. "
    "With --from-logs LOG [LOG ...] --out FILE.toml [--vehicle BASE]: fit the model and the "
    "detector on the judged airborne parts of several real flights of one vehicle instead, and "
    "write a vehicle file that `imuguard replay LOG --vehicle FILE.toml` judges new flights with "
    "(docs/logs.md)."
)

#: A position sensor kind, in words.
_KIND_NAMES = {"mocap": "motion capture", "rtk": "RTK GNSS", "gnss": "GNSS"}


def arguments(c: argparse.ArgumentParser) -> None:
    c.add_argument("vehicle", type=vehicle, nargs="?",
                   help="preset name (paper, f450, hexa), a .toml vehicle file, or a RotorPy vehicle (its shipped file)")
    c.add_argument("--from-logs", nargs="+", metavar="LOG",
                   help="calibrate on these real flight logs of one vehicle (with --out) instead of simulated flight")
    c.add_argument("--out", metavar="FILE.toml", help="with --from-logs: the vehicle file to write")
    c.add_argument("--vehicle", dest="base", type=vehicle, default=None,
                   help="with --from-logs: the preset the model starts from (default f450)")
    c.add_argument("--force", action="store_true", help="with --from-logs: overwrite an existing --out file")
    c.add_argument("--engine", choices=ENGINES, default="builtin",
                   help="simulator to fly: builtin (default) or rotorpy (the vehicle file of a RotorPy vehicle; "
                   "one flight per vehicle, as RotorPy ships it)")
    c.add_argument("--suite", default="nominal", help="attack-free campaign suite to fly (default nominal)")
    c.add_argument("--vehicles", type=int, default=20, help="flights per case and gust level (default 20)")
    c.add_argument("--wind", type=wind, action="append", metavar="SPEC",
                   help="fly this wind instead of calm air and 0.5 m/s gusts; repeat for several, "
                        "none for calm (e.g. --wind none --wind dryden:sigma=0.3)")
    c.add_argument("--duration", type=positive, default=None, help="flight length, s (default: the suite's)")
    c.add_argument("--loop-rate", type=loop_rate, default=1000.0, metavar="HZ",
                   help="Hz: calibrate at this loop rate, 250 to 1000 (default 1000); --write stores the table as "
                        "[detector.loop_HZhz]")
    c.add_argument("--false-alarms-per-hour", type=positive, default=0.01,
                   help="target false-alarm rate, per flight hour (default 0.01)")
    c.add_argument("--position-sensor", type=position_sensor, default=None, metavar="SPEC",
                   help=POSITION_SENSOR_HELP + "; with --write only a kind at its defaults (its [detector.KIND] table)")
    c.add_argument("--write", action="store_true",
                   help="write the table into the preset file ([detector], or [detector.KIND] with --position-sensor KIND)")
    c.add_argument("--json", action="store_true", help="print the values and evidence as JSON")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.from_logs:
        return _from_logs(args, parser)
    if args.vehicle is None:
        parser.error("give a vehicle (preset, .toml file or RotorPy name), or --from-logs LOG ... --out FILE.toml")
    if args.out or args.base:
        parser.error("--out and --vehicle go with --from-logs")
    try:
        preset = load_preset(args.vehicle)
    except ValueError as exc:
        parser.error(str(exc))
    if args.vehicles < 1:
        parser.error("--vehicles must be at least 1")
    if args.write and not (args.vehicle.endswith(".toml") or preset.source.startswith("imuguard/")):
        parser.error("--write needs a preset name or a .toml path")
    refuse_position_sensor(parser, args.position_sensor, args.engine)
    base = preset
    preset, sensor = with_position_sensor(parser, args.position_sensor, preset)
    if args.write and preset is not base:
        _refuse_write(parser, args.position_sensor, base, sensor)
    try:
        res = calibrate_detector(preset, n=args.vehicles, duration=args.duration,
                                 false_alarms_per_hour=args.false_alarms_per_hour, suite=args.suite,
                                 fly=engine(args.engine, preset), winds=args.wind, loop_rate=args.loop_rate)
    except ValueError as exc:
        parser.error(str(exc))
    if args.write:
        options = [] if args.engine == "builtin" else [f"--engine {args.engine} --vehicles {args.vehicles}"]
        options += [f"--wind {w}" for w in args.wind or ()]
        try:
            path = write_preset(preset, res, " ".join(options))
        except ValueError as exc:
            parser.error(str(exc))
        sys.stderr.write(f"wrote the {_table(sensor, args.loop_rate)} table into {path}\n")
    if args.json:
        print(json.dumps({"position_sensor": sensor.to_dict(), "nominal": res.nominal, "threshold": res.threshold,
                          "chatter_band": res.chatter_band,
                          "heading_drift_nominal": res.heading_drift_nominal,
                          "heading_drift_threshold": res.heading_drift_threshold,
                          "ins_threshold": res.ins_threshold, "flight_seconds": res.flight_seconds, "evidence": res.evidence}, indent=2))
    else:
        if preset is not base:
            print(f"# calibrated with the position sensor {sensor}")
        print(res.to_toml().replace("[detector]", _table(sensor, args.loop_rate), 1), end="")
    return 0


def _table(sensor: PositionSensor, loop_rate: float = 1000.0) -> str:
    """The preset file's detector table for ``sensor``'s kind (:meth:`DetectorConfig.from_preset`):
    ``[detector]`` for motion capture, ``[detector.KIND]`` for another kind, each with
    ``.loop_HZhz`` at a loop rate other than 1 kHz."""
    parts = [] if sensor.kind == "mocap" else [sensor.kind]
    rate = rate_table(loop_rate)
    return "[" + ".".join(["detector", *parts, *([rate] if rate else [])]) + "]"


def _refuse_write(parser: argparse.ArgumentParser, text: str, base, sensor: PositionSensor) -> None:
    """Bad usage: ``--write`` of a calibration with a position sensor other than the vehicle's
    own, unless it is a kind's defaults (its ``[detector.KIND]`` table; the ``[detector]``
    table stays the vehicle's own motion-capture calibration). Checked before flying."""
    own = of_preset(base)
    if sensor.kind == "mocap" or sensor != PositionSensor.default(sensor.kind):
        parser.error(f"--write with --position-sensor {text}: the [detector] table of {base.source} is its "
                     f"calibration for its own position sensor ({_KIND_NAMES[own.kind]}, {own}) and a "
                     "[detector.KIND] table a kind's at its defaults; this sensor is neither (drop --write: the "
                     "table is printed)")
    if not any(not isinstance(v, dict) for v in base.detector.values()):
        parser.error(f"--write with --position-sensor {text}: {base.source} has no [detector] table; calibrate "
                     "its own position sensor first")


def _from_logs(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from ..logs import read_log
    from ..logs.fleet import calibrate_from_logs, write_vehicle
    from ..logs.replay import ReplayConfig
    from .args import refuse_overwrite

    if args.vehicle is not None:
        parser.error("with --from-logs the base vehicle is --vehicle BASE, not a positional argument")
    if args.position_sensor is not None:
        parser.error("--position-sensor goes with simulated calibration: a real flight's logs carry their own")
    if not args.out:
        parser.error("--from-logs needs --out FILE.toml (the vehicle file to write)")
    if not args.out.endswith(".toml"):
        parser.error(f"--out must be a .toml file, got {args.out!r}")
    refuse_overwrite(parser, args.out, args.force, " it")
    base = args.base or "f450"
    try:
        records = [read_log(p) for p in args.from_logs]
        params, det, report = calibrate_from_logs(
            records, ReplayConfig(vehicle=base, false_alarms_per_hour=args.false_alarms_per_hour))
        path = write_vehicle(args.out, base, params, det)
    except (ValueError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    if args.json:
        print(json.dumps({"out": path, "rate_hz": det.rate_hz, "nominal": list(det.nominal),
                          "threshold": list(det.threshold), "window": det.window, "seconds": det.seconds,
                          "logs": report["logs"]}, indent=2))
    else:
        for x in report["logs"]:
            print(f"{x['log']}: " + (f"{x['judged_s']:.1f} s judged at {x['rate_hz']:g} Hz, refined "
                                      f"{', '.join(x['refined']) or 'nothing'}" if x["used"] else f"not used: {x['why']}"))
        print(f"wrote {path}: [log_detector] at {det.rate_hz:g} Hz from {det.seconds:.0f} s of flight")
    return 0
