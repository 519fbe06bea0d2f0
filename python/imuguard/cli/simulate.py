"""``imuguard simulate``: one simulated vehicle, optionally attacked, with the guard in the loop."""

from __future__ import annotations

import argparse
import json

from ..attacks import parse
from ..attitude import RecoveryConfig
from ..guard import DETECTORS, RECOVERY_MODES, DetectorConfig, GuardConfig
from ..sim import SCENARIOS, SimConfig, simulate
from ..sim.landing import MODES as LANDING_MODES
from ..sim.plot import plot, save_log
from ..vehicles import load_preset
from ..vehicles.position import of_preset
from .args import (ENGINES, LOOP_RATE_HELP, POSITION_SENSOR_HELP, altitude, engine, loop_rate, png, position_sensor,
                   positive, refuse_overwrite, refuse_position_sensor, vehicle, wind, with_position_sensor)


NAME = "simulate"
HELP = "fly a simulated quadrotor with the paper's sensors and cascade PD control, optionally attacked"
DESCRIPTION = (
    "Simulate one vehicle at 1 kHz (truth RK4, MPU-6050-class IMU, onboard fusion, "
    "compass, delayed motion capture, cascade PD) with attacks given as KIND:key=value,... "
    "(kinds: gyro-bias, accel-bias, position-bias, heading-bias, gyro-ramp, position-drift, "
    "heading-drift, accel-ramp, gyro-resonance, imu-rocking, gyro-stuck, gyro-zero, gyro-noise, "
    "gyro-replay, position-jump, gps-glitch; common keys "
    "start, duration, axis). The guard (SVSF residuals and chattering -> detector -> "
    "recovery from position + compass) runs in the loop unless --no-fdi."
)


def arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("--vehicle", type=vehicle, default="paper",
                   help="vehicle preset (paper, f450, hexa) or a .toml vehicle file (default paper)")
    s.add_argument("--engine", choices=ENGINES, default="builtin",
                   help="simulator: builtin (default) or rotorpy (RotorPy's dynamics, sensors and SE3 controller; "
                   "--vehicle is then the vehicle file of a RotorPy vehicle)")
    s.add_argument("--scenario", choices=SCENARIOS, default="hover", help="reference trajectory, flown at --altitude (default hover)")
    s.add_argument("--altitude", type=altitude, default=1.0, metavar="H",
                   help="m above the ground where the vehicle starts and the scenario flies, 0.2 to 500 (default 1)")
    s.add_argument("--position-sensor", type=position_sensor, default=None, metavar="SPEC", help=POSITION_SENSOR_HELP)
    s.add_argument("--on-imu-loss", choices=LANDING_MODES, default="hold",
                   help="once the guard isolates the IMU: hold (fly the scenario on, default) or land "
                   "(descend at 0.5 m/s where it is, on the recovered attitude; JSON keys landed, "
                   "touchdown_speed, touchdown_offset)")
    s.add_argument("--duration", type=positive, default=10.0, help="simulated time, s (default 10)")
    s.add_argument("--loop-rate", type=loop_rate, default=1000.0, metavar="HZ", help=LOOP_RATE_HELP)
    s.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    s.add_argument("--attack", action="append", default=[], metavar="SPEC", help="attack spec, repeatable")
    s.add_argument("--wind", type=wind, default=None, metavar="SPEC",
                   help="wind, NED m/s: steady:x=,y=,z= | gust:sigma=[,tau=] | dryden:sigma=[,altitude=,airspeed=] "
                   "(default none)")
    s.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    s.add_argument("--plot", type=png, metavar="FILE.png", help="write a figure")
    s.add_argument("--log", metavar="FILE", help="write per-row arrays (.npz, or .csv for one vehicle)")
    s.add_argument("--force", action="store_true", help="overwrite existing --plot/--log files")
    s.add_argument("--fdi", action=argparse.BooleanOptionalAction, default=True,
                   help="isolate compromised sensors (default on; --no-fdi: the guard only monitors)")
    s.add_argument("--recovery", action=argparse.BooleanOptionalAction, default=True,
                   help="on IMU isolation, feed the controller the recovered attitude (default on)")
    s.add_argument("--detector", choices=DETECTORS, default="innovation",
                   help="isolation rule (default innovation; paper: residual + chattering; "
                   "residual-only: the conventional baseline)")
    s.add_argument("--recovery-mode", choices=RECOVERY_MODES, default="observer",
                   help="observer (default: 1 kHz model observer, delay-compensated) or paper (plain 50 Hz)")
    s.add_argument("--reallocate", action="store_true",
                   help="once the guard names a failing motor, the controller re-allocates with its estimated "
                        "efficiency (built-in engine)")


def guard_config(args: argparse.Namespace, preset, parser: argparse.ArgumentParser) -> GuardConfig:
    """The guard of ``simulate``'s flags: --detector, --recovery-mode, --fdi/--no-fdi and
    --recovery/--no-recovery, with the thresholds calibrated for ``preset`` and the recovery's
    fit and history for its position sensor (for the presets' motion capture, the defaults)."""
    try:
        detector = DetectorConfig.from_preset(preset, args.detector, args.loop_rate)
    except ValueError as exc:
        parser.error(str(exc))
    recovery = RecoveryConfig.for_position_sensor(of_preset(preset))
    return GuardConfig(detector=detector, recovery=recovery, recovery_mode=args.recovery_mode, fdi=args.fdi,
                       recover=args.recovery).at_rate(args.loop_rate)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    specs = []
    for text in args.attack:
        try:
            specs.append(parse(text))
        except ValueError as exc:
            parser.error(f"--attack {text!r}: {exc}")
    for path in (args.plot, args.log):
        refuse_overwrite(parser, path, args.force)
    if args.log and not args.log.endswith((".npz", ".csv")):
        parser.error(f"--log must end in .npz or .csv, got {args.log!r}")
    refuse_position_sensor(parser, args.position_sensor, args.engine)
    if args.on_imu_loss == "land" and (args.engine != "builtin" or not args.fdi):
        parser.error("--on-imu-loss land: the vehicle lands when the guard isolates the IMU; it needs "
                     "--engine builtin and isolation on (not --no-fdi)")
    if args.engine != "builtin" and args.loop_rate != 1000.0:
        parser.error(f"--loop-rate {args.loop_rate:g}: the RotorPy engine ticks at 1 kHz; other loop rates need "
                     "--engine builtin")
    if args.engine != "builtin" and args.altitude != 1.0:
        parser.error(f"--altitude {args.altitude:g}: the {args.engine} engine flies its vehicle 1 m above the ground; "
                     "other altitudes need --engine builtin")
    try:
        preset = load_preset(args.vehicle)
    except ValueError as exc:
        parser.error(str(exc))
    # The sensor first: the guard's thresholds are read from the vehicle as it flies.
    preset, sensor = with_position_sensor(parser, args.position_sensor, preset)
    guard = guard_config(args, preset, parser)
    try:
        fly = engine(args.engine, preset) or simulate
        result = fly(SimConfig(vehicle=preset, scenario=args.scenario, duration=args.duration,
                               seed=args.seed, attacks=specs, guard=guard, wind_model=args.wind,
                               reallocate=args.reallocate, altitude=args.altitude,
                               on_imu_loss=args.on_imu_loss, loop_rate=args.loop_rate))
    except ValueError as exc:
        parser.error(str(exc))
    if args.plot:
        plot(result, args.plot)
    if args.log:
        save_log(result, args.log)
    s = result.summary()
    s.update(position_sensor=sensor.to_dict(), altitude=args.altitude)
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        _print_summary(s, result.attacks[0], sensor)
    return 0


def _print_summary(s: dict, attacks, sensor) -> None:
    state = f"CRASHED at {s['crash_time']:.2f} s ({s['crash_reason']})" if s["crashed"] else "flew"
    print(f"{s['vehicle']} / {s['scenario']} / {s['duration']:g} s at {s['altitude']:g} m: {state}; position error RMS "
          f"{100 * s['position_error_rms']:.1f} cm, max {100 * s['position_error_max']:.1f} cm; "
          f"attitude error RMS {s['attitude_error_rms_deg']:.2f} deg")
    print(f"  position sensor: {sensor}")
    for a in attacks:
        print(f"  attack: {a}")
    if s["isolated"]:
        motor = (f" (motor {s['isolated_motor']} at {100 * s['motor_efficiency']:.0f} % of its thrust)"
                 if s.get("isolated_motor") else "")
        print(f"  guard: isolated {s['isolated']}{motor} at {s['isolation_time']:.3f} s"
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
    if s.get("landed") is not None:
        touch = ("no touchdown" if s["touchdown_speed"] is None else
                 f"touchdown at {s['touchdown_speed']:.2f} m/s, {s['touchdown_offset']:.2f} m from where the IMU "
                 "was isolated")
        print(f"  landing: {'landed' if s['landed'] else 'NOT landed'}; {touch}")
