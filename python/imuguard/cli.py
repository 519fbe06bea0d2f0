"""The ``imuguard`` command line. ``imuguard --help`` lists the subcommands."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import List, Optional


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit status 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def _png(text: str) -> str:
    if not text.lower().endswith(".png"):
        raise argparse.ArgumentTypeError(f"plot file must end in .png, got {text!r}")
    return text


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="imuguard",
        description="Sensor-attack detection and IMU-free flight recovery for small drones "
        "(after Tu et al., Flight Recovery of MAVs with Compromised IMU). Units SI, frames NED/FRD.",
    )
    from . import __version__

    p.add_argument("--version", action="version", version=f"imuguard {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    d = sub.add_parser(
        "demo",
        help="run the SVSF, chattering and attitude recovery on a simulated flight with a gyro attack",
        description="A 125 g quadrotor flight with the paper's sensor rates; a gyro resonance "
        "attack from --attack-start; prints what the core detects and how well roll/pitch are "
        "rebuilt from position + heading alone.",
    )
    d.add_argument("--duration", type=_positive, default=10.0, help="flight length, s (default 10)")
    d.add_argument("--attack-start", type=_positive, default=6.0, help="attack onset, s (default 6)")
    d.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    d.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    d.add_argument("--plot", type=_png, metavar="FILE.png", help="write a figure")
    d.add_argument("--force", action="store_true", help="overwrite an existing --plot file")

    from .sim.scenarios import SCENARIOS
    from .vehicles import VEHICLES

    s = sub.add_parser(
        "simulate",
        help="fly a simulated quadrotor with the paper's sensors and cascade PD control, optionally attacked",
        description="Simulate one vehicle at 1 kHz (truth RK4, MPU-6050-class IMU, onboard fusion, "
        "compass, delayed motion capture, cascade PD) with attacks given as KIND:key=value,... "
        "(kinds: gyro-bias, accel-bias, position-bias, heading-bias, gyro-ramp, position-drift, "
        "gyro-resonance, imu-rocking, gyro-stuck, gyro-zero, gyro-noise, gyro-replay; common keys "
        "start, duration, axis). The guard (SVSF residuals and chattering -> detector -> "
        "recovery from position + compass) runs in the loop unless --no-fdi.",
    )
    s.add_argument("--vehicle", choices=VEHICLES, default="paper", help="vehicle preset (default paper)")
    s.add_argument("--scenario", choices=SCENARIOS, default="hover", help="reference trajectory (default hover, 1 m above the start)")
    s.add_argument("--duration", type=_positive, default=10.0, help="simulated time, s (default 10)")
    s.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    s.add_argument("--attack", action="append", default=[], metavar="SPEC", help="attack spec, repeatable")
    s.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    s.add_argument("--plot", type=_png, metavar="FILE.png", help="write a figure")
    s.add_argument("--log", metavar="FILE", help="write per-row arrays (.npz, or .csv for one vehicle)")
    s.add_argument("--force", action="store_true", help="overwrite existing --plot/--log files")
    from .guard import DETECTORS, RECOVERY_MODES
    from .guard import GUARD_PRESETS as PRESETS_ALL

    s.add_argument("--fdi", action=argparse.BooleanOptionalAction, default=True,
                   help="isolate compromised sensors (default on; --no-fdi: the guard only monitors)")
    s.add_argument("--recovery", action=argparse.BooleanOptionalAction, default=True,
                   help="on IMU isolation, feed the controller the recovered attitude (default on)")
    s.add_argument("--detector", choices=DETECTORS, default="innovation",
                   help="isolation rule (default innovation; paper: residual + chattering; "
                   "residual-only: the conventional baseline)")
    s.add_argument("--recovery-mode", choices=RECOVERY_MODES, default="observer",
                   help="observer (default: 1 kHz model observer, delay-compensated) or paper (plain 50 Hz)")

    c = sub.add_parser(
        "calibrate",
        help="calibrate the detector thresholds of a vehicle on nominal simulated flight",
        description="Fly the cases of a nominal campaign suite (default: nominal, hover, waypoints "
        "and figure-8) calm and in 0.5 m/s gusts, with mass and inertia within +-10 % and the "
        "guard monitoring, and set each threshold where a peaks-over-threshold fit of the "
        "per-second maxima predicts the target false-alarm rate (docs/fdi.md). Prints the "
        "[detector] table; `imuguard campaign --suite nominal` then checks it on other seeds.",
    )
    c.add_argument("vehicle", help="preset name (paper, f450) or a .toml path")
    c.add_argument("--suite", default="nominal", help="attack-free campaign suite to fly (default nominal)")
    c.add_argument("--vehicles", type=int, default=10, help="flights per case and gust level (default 10)")
    c.add_argument("--duration", type=_positive, default=None, help="flight length, s (default: the suite's)")
    c.add_argument("--false-alarms-per-hour", type=_positive, default=0.01,
                   help="target false-alarm rate, per flight hour (default 0.01)")
    c.add_argument("--write", action="store_true", help="write the table into the preset file")
    c.add_argument("--json", action="store_true", help="print the values and evidence as JSON")

    k = sub.add_parser(
        "campaign",
        help="run an attack suite x seeds x vehicle perturbations for every guard preset, with metrics",
        description="Monte Carlo over a suite (paper, literature, nominal, or a .toml path): every case "
        "x --runs runs (truth mass and inertia within +-spread, own noise seed) for the guard presets "
        "none, residual-only, paper and default, in batches on all local cores. Writes DIR/results.csv "
        "(each batch as it finishes; an interrupted campaign resumes) and DIR/report.md + report.png.",
    )
    k.add_argument("--suite", default="paper", help="suite name (paper, literature, nominal, ramps) or .toml path")
    k.add_argument("--runs", type=int, default=20, help="runs per case and preset (default 20)")
    k.add_argument("--presets", default=",".join(PRESETS_ALL), help="comma-separated guard presets (default all)")
    k.add_argument("--spread", type=float, default=0.1, help="mass/inertia spread, fraction (default 0.1)")
    k.add_argument("--gust", type=float, default=0.0, help="gust sigma, m/s (default 0)")
    k.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    k.add_argument("--workers", type=int, default=0, help="processes (default: all cores)")
    k.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed scheduler (tcp://host:8786)")
    k.add_argument("--out", default="imuguard-campaign", metavar="DIR", help="output directory (default ./imuguard-campaign)")
    k.add_argument("--roc", action="store_true",
                   help="record the detector statistic's peaks for the ROC over threshold scales (slower)")
    k.add_argument("--json", action="store_true", help="print the summary as JSON")
    k.add_argument("--force", action="store_true",
                   help="start over: drop the results already in DIR instead of resuming them")

    r = sub.add_parser(
        "reproduce",
        help="regenerate the paper's simulation results (figures + table) in a directory",
        description="Runs the paper's simulated cases (isolation: x-position bias against q-gyro bias; "
        "recovery: the IMU isolated with and without recovery; the experiment-like imu-rocking "
        "attack; the paper's recovery beside ours) and writes PNG figures and results.md.",
    )
    r.add_argument("--out", default="imuguard-results", metavar="DIR", help="output directory (default ./imuguard-results)")
    r.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    r.add_argument("--json", action="store_true", help="print the table as JSON")
    r.add_argument("--force", action="store_true", help="overwrite existing files in DIR")

    lg = sub.add_parser(
        "replay",
        help="run the attitude recovery and the guard over a real flight log (ULog, DataFlash, CSV)",
        description="Read a flight log (.ulg PX4 ULog, .bin ArduPilot DataFlash, .csv in the imuguard "
        "layout or a DJI layout; docs/logs.md), find its nominal (airborne) stretch, calibrate on its "
        "first part (the recovery's window, drag and wind; the model's parameter groups; the "
        "detector's thresholds), then report the attitude rebuilt from position + heading against "
        "the log's own, and the guard's detections over the whole log at the log's own rates. "
        "--inject adds attacks to the recorded sensor streams (the simulator's specs).",
    )
    lg.add_argument("log", help="the flight log")
    lg.add_argument("--inject", action="append", default=[], metavar="SPEC",
                    help="attack spec, times in s from the log's start (repeatable)")
    lg.add_argument("--vehicle", choices=VEHICLES, default="f450",
                    help="vehicle model the online calibration starts from (default f450)")
    lg.add_argument("--nominal", type=_span, metavar="T0:T1", help="the nominal stretch, s (default: airborne)")
    lg.add_argument("--calibration-fraction", type=float, default=0.5,
                    help="share of the nominal stretch used to calibrate; the rest is held out (default 0.5)")
    lg.add_argument("--json", action="store_true", help="print the report as JSON")
    lg.add_argument("--plot", type=_png, metavar="FILE.png", help="write a figure")
    lg.add_argument("--force", action="store_true", help="overwrite an existing --plot file")
    return p


def _demo(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .demo import DemoConfig, format_summary, plot, run

    if args.attack_start >= args.duration:
        parser.error("--attack-start must be before the end of --duration")
    if args.plot and os.path.exists(args.plot) and not args.force:
        parser.error(f"{args.plot} exists (use --force to overwrite)")
    result = run(DemoConfig(duration=args.duration, seed=args.seed, attack_start=args.attack_start))
    if args.plot:
        plot(result, args.plot)
    if args.json:
        print(json.dumps(result["summary"], indent=2))
    else:
        print(format_summary(result["summary"]))
        if args.plot:
            print(f"  figure: {args.plot}")
    return 0


def _guard_config(args: argparse.Namespace, preset, parser: argparse.ArgumentParser):
    """The guard of ``simulate``'s flags: --detector, --recovery-mode, --fdi/--no-fdi and
    --recovery/--no-recovery, with the thresholds calibrated for ``preset``."""
    from .guard import DetectorConfig, GuardConfig

    try:
        detector = DetectorConfig.from_preset(preset, args.detector)
    except ValueError as exc:
        parser.error(str(exc))
    return GuardConfig(detector=detector, recovery_mode=args.recovery_mode, fdi=args.fdi, recover=args.recovery)


def _simulate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .attacks import parse
    from .sim import SimConfig, simulate
    from .sim.plot import plot, save_log

    specs = []
    for text in args.attack:
        try:
            specs.append(parse(text))
        except ValueError as exc:
            parser.error(f"--attack {text!r}: {exc}")
    for opt, path in (("--plot", args.plot), ("--log", args.log)):
        if path and os.path.exists(path) and not args.force:
            parser.error(f"{path} exists (use --force to overwrite)")
    if args.log and not args.log.endswith((".npz", ".csv")):
        parser.error(f"--log must end in .npz or .csv, got {args.log!r}")
    from .vehicles import load_preset

    preset = load_preset(args.vehicle)
    guard = _guard_config(args, preset, parser)
    result = simulate(SimConfig(vehicle=preset, scenario=args.scenario, duration=args.duration,
                                seed=args.seed, attacks=specs, guard=guard))
    if args.plot:
        plot(result, args.plot)
    if args.log:
        save_log(result, args.log)
    s = result.summary()
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        state = f"CRASHED at {s['crash_time']:.2f} s ({s['crash_reason']})" if s["crashed"] else "flew"
        print(f"{s['vehicle']} / {s['scenario']} / {s['duration']:g} s: {state}; position error RMS "
              f"{100 * s['position_error_rms']:.1f} cm, max {100 * s['position_error_max']:.1f} cm; "
              f"attitude error RMS {s['attitude_error_rms_deg']:.2f} deg")
        for a in result.attacks[0]:
            print(f"  attack: {a}")
        if s["isolated"]:
            print(f"  guard: isolated {s['isolated']} at {s['isolation_time']:.3f} s"
                  + (" (FALSE ALARM)" if s["false_alarm"] else ""))
        elif s["first_detection_time"] is not None:
            print(f"  guard: anomaly at {s['first_detection_time']:.3f} s, nothing isolated")
        else:
            print("  guard: no anomaly")
        rec = s["recovery"]
        if rec["active_from"] is not None:
            print(f"  recovery from {rec['active_from']:.3f} s: position error RMS "
                  f"{100 * rec['position_error_rms']:.1f} cm, max {100 * rec['position_error_max']:.1f} cm; "
                  f"attitude estimate error max {rec['attitude_error_max_deg']:.2f} deg")
    return 0


def _calibrate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .sim.calibration import calibrate_detector, write_preset
    from .vehicles import load_preset

    try:
        preset = load_preset(args.vehicle)
    except ValueError as exc:
        parser.error(str(exc))
    if args.vehicles < 1:
        parser.error("--vehicles must be at least 1")
    if args.write and not (args.vehicle.endswith(".toml") or preset.source.startswith("imuguard/")):
        parser.error("--write needs a preset name or a .toml path")
    try:
        res = calibrate_detector(preset, n=args.vehicles, duration=args.duration,
                                 false_alarms_per_hour=args.false_alarms_per_hour, suite=args.suite)
    except ValueError as exc:
        parser.error(str(exc))
    if args.write:
        path = write_preset(preset, res)
        sys.stderr.write(f"wrote the [detector] table into {path}\n")
    if args.json:
        print(json.dumps({"nominal": res.nominal, "threshold": res.threshold, "chatter_band": res.chatter_band,
                          "flight_seconds": res.flight_seconds, "evidence": res.evidence}, indent=2))
    else:
        print(res.to_toml(), end="")
    return 0


def _campaign(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .campaigns import CampaignConfig, load_suite, run_campaign
    from .campaigns.report import write_report

    try:
        load_suite(args.suite)
        cfg = CampaignConfig(suite=args.suite, runs=args.runs, presets=tuple(p for p in args.presets.split(",") if p),
                             spread=args.spread, gust_sigma=args.gust, seed=args.seed, workers=args.workers,
                             roc=args.roc)
    except ValueError as exc:
        parser.error(str(exc))
    if not (math.isfinite(args.gust) and args.gust >= 0):
        parser.error("--gust must be >= 0")
    results = os.path.join(args.out, "results.csv")
    if args.force:
        for f in (results, results + ".json"):
            if os.path.exists(f):
                os.remove(f)
    try:
        res = run_campaign(cfg, results=results, progress=sys.stderr.isatty(), scheduler=args.scheduler)
    except (RuntimeError, OSError, ValueError) as exc:
        parser.error(str(exc))
    paths = write_report(res, args.out)
    if args.json:
        out = res.to_json()
        out["presets"] = {p: {k: v for k, v in s.items() if k != "confusion"} for p, s in out["presets"].items()}
        print(json.dumps(out, indent=2))
    else:
        print(open(paths["report"]).read())
        print(f"results in {args.out}/ (results.csv, report.md, report.png)")
    return 0


def _reproduce(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .reproduce import OUTPUTS, reproduce

    existing = [f for f in OUTPUTS if os.path.exists(os.path.join(args.out, f))]
    if existing and not args.force:
        parser.error(f"{os.path.join(args.out, existing[0])} exists (use --force to overwrite)")
    table = reproduce(args.out, seed=args.seed, progress=not args.json and sys.stderr.isatty())
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        print(open(os.path.join(args.out, "results.md")).read())
        print(f"figures and table in {args.out}/")
    return 0


def _span(text: str):
    a, sep, b = text.partition(":")
    try:
        t0, t1 = float(a), float(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, got {text!r}") from None
    if not sep or not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0 >= 0):
        raise argparse.ArgumentTypeError(f"expected T0:T1 with 0 <= T0 < T1, got {text!r}")
    return (t0, t1)


def _replay(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .attacks import parse
    from .logs import read_log
    from .logs.plot import plot_replay
    from .logs.replay import ReplayConfig, replay

    if args.plot and os.path.exists(args.plot) and not args.force:
        parser.error(f"{args.plot} exists (use --force to overwrite it)")
    try:
        for a in args.inject:
            parse(a)
        cfg = ReplayConfig(vehicle=args.vehicle, nominal=args.nominal, calibration_fraction=args.calibration_fraction)
        record = read_log(args.log)
        report = replay(record, cfg, args.inject)
    except (ValueError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    if args.plot:
        plot_replay(report, args.plot)
    report.pop("_series", None)
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return 0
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
    if g:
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
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if args.command == "demo":
        return _demo(args, parser)
    if args.command == "simulate":
        return _simulate(args, parser)
    if args.command == "calibrate":
        return _calibrate(args, parser)
    if args.command == "reproduce":
        return _reproduce(args, parser)
    if args.command == "campaign":
        return _campaign(args, parser)
    if args.command == "replay":
        return _replay(args, parser)
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
