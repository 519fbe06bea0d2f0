"""``imuguard replay``: the attitude recovery and the guard over a real flight log."""

from __future__ import annotations

import argparse
import json

from ..attacks import parse
from ..logs import read_log
from ..logs.plot import plot_replay
from ..logs.replay import ReplayConfig, replay

from .args import png, refuse_overwrite, span, vehicle


NAME = "replay"
HELP = "run the attitude recovery and the guard over a real flight log (ULog, DataFlash, CSV)"
DESCRIPTION = (
    "Read a flight log (.ulg PX4 ULog, .bin or .log ArduPilot DataFlash, .csv in the imuguard "
    "layout or a DJI layout; docs/logs.md), find its nominal (airborne) stretch, calibrate on its "
    "first part (the recovery's window, drag and wind; the model's parameter groups; the "
    "detector's thresholds), then report the attitude rebuilt from position + heading against "
    "the log's own, and the guard's detections over the whole log at the log's own rates. "
    "--inject adds attacks to the recorded sensor streams (the simulator's specs)."
)


def arguments(lg: argparse.ArgumentParser) -> None:
    lg.add_argument("log", help="the flight log")
    lg.add_argument("--inject", action="append", default=[], metavar="SPEC",
                    help="attack spec, times in s from the log's start (repeatable)")
    lg.add_argument("--vehicle", type=vehicle, default="f450",
                    help="vehicle model the online calibration starts from: a preset or a .toml vehicle file "
                    "(default f450); a file written by `imuguard calibrate --from-logs` also brings the "
                    "detector calibrated on other flights, and the log is judged with no calibration of its own")
    lg.add_argument("--self-calibrate", action="store_true",
                    help="calibrate on this log even when the --vehicle file has a [log_detector] table")
    lg.add_argument("--nominal", type=span, metavar="T0:T1", help="the nominal stretch, s (default: airborne)")
    lg.add_argument("--calibration-fraction", type=float, default=0.5,
                    help="share of the nominal stretch used to calibrate; the rest is held out (default 0.5)")
    lg.add_argument("--json", action="store_true", help="print the report as JSON")
    lg.add_argument("--plot", type=png, metavar="FILE.png", help="write a figure")
    lg.add_argument("--force", action="store_true", help="overwrite an existing --plot file")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    refuse_overwrite(parser, args.plot, args.force, " it")
    try:
        for a in args.inject:
            parse(a)
        cfg = ReplayConfig(vehicle=args.vehicle, nominal=args.nominal, calibration_fraction=args.calibration_fraction,
                           self_calibrate=args.self_calibrate)
        record = read_log(args.log)
        report = replay(record, cfg, args.inject)
    except (ValueError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    if args.plot:
        plot_replay(report, args.plot)
    report.pop("_series", None)
    if args.json:
        print(json.dumps(report, indent=2, default=float))
    else:
        _print_report(report)
    return 0


def _print_report(report: dict) -> None:
    print(f"{report['log']} ({report['format']}): {report['duration']:.1f} s, {report['samples']} samples")
    ns = report["nominal_stretch"]
    print(f"nominal stretch {ns['from']:.1f}-{ns['to']:.1f} s ({ns['chosen']}); calibration until "
          f"{ns['calibration_until']:.1f} s")
    ar = report["attitude_recovery"]
    if ar and ar.get("roll_rms_deg") is not None:
        ho = ar.get("held_out") or {}
        print(f"attitude from position + heading: RMS roll {ar['roll_rms_deg']:.2f} deg, pitch "
              f"{ar['pitch_rms_deg']:.2f} deg (valid {100 * ar['valid_fraction']:.0f} %)"
              + (f"; held out: {ho['roll_rms_deg']:.2f} / {ho['pitch_rms_deg']:.2f} deg" if ho else ""))
    g = report["guard"]
    if g and "judged_s" in g:
        print(f"guard judged {g['judged_s']:.1f} s of {g['airborne_s']:.1f} s airborne "
              f"({100 * g['judged_fraction']:.0f} %)" + ("; not judged: " + ", ".join(
                  f"{k} {v:.1f} s" for k, v in g["not_judged_s"].items()) if g["not_judged_s"] else ""))
    if g and g.get("calibration"):
        c = g["calibration"]
        print("calibration: " + (f"self, on {c['from']:.1f}-{c['to']:.1f} s of this log" if c["mode"] == "self" else
                                 f"vehicle file {c['file']} ({len(c['logs'])} flights, {c['seconds']:.0f} s)"))
    if g and "skipped" not in g:
        print(f"guard at {g['rate_hz']:g} Hz over {g['from']:.1f}-{g['to']:.1f} s: {len(report['detections'])} "
              f"detections, {g['false_alarms_held_out']} in the held-out nominal part; isolated: {report['isolated']}")
        for d in report["detections"][:20]:
            print(f"  {d['t']:8.2f} s  {', '.join(d['groups'])}" + (f" -> {d['isolated']}" if d["isolated"] else ""))
    if report.get("attack"):
        at = report["attack"]
        print(f"attack from {at['start']:g} s: " + ("not detected" if at["detected_at"] is None else
                                                 f"detected after {at['delay_s']:.3f} s ({', '.join(at['groups'])})"))
    for part, why in report["skipped"].items():
        print(f"skipped {part}: {why}")
