"""What the subcommands share: the parser class (bad usage: one line, exit status 2) and the
argument types."""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Optional, Tuple

from ..rotorpy.vehicle import VEHICLES as ROTORPY_VEHICLES, shipped_file
from ..sim.engines import ENGINES, flight_function
from ..sim.wind import parse_wind
from ..vehicles import VEHICLES, Preset
from ..vehicles.position import PositionSensor, of_preset


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit status 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def vehicle(text: str) -> str:
    """A built-in vehicle preset's name, the path of a vehicle file (``.toml``), or the name of
    a RotorPy vehicle (``crazyflie``, ``hummingbird``: its shipped, calibrated vehicle file)."""
    if text in VEHICLES or (text.endswith(".toml") and os.path.isfile(text)):
        return text
    if text in ROTORPY_VEHICLES:
        return shipped_file(text)
    choices = ", ".join(repr(v) for v in VEHICLES + ROTORPY_VEHICLES)
    raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from {choices}, or a .toml vehicle file)")


def vehicle_name(text: str) -> str:
    """As :func:`vehicle`, but a RotorPy vehicle stays its name (for a campaign's results file,
    which then resumes wherever the package is installed)."""
    return text if text in ROTORPY_VEHICLES else vehicle(text)


def wind(text: str) -> str:
    """A wind spec (:mod:`imuguard.sim.wind`), checked here and passed on as text."""
    try:
        parse_wind(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


#: ``--position-sensor``'s help (simulate, calibrate, campaign).
POSITION_SENSOR_HELP = (
    "position sensor KIND[:key=value,...]: kinds mocap (the vehicle's rate, noise and delay), rtk (10 Hz, 1 cm, "
    "110 ms) and gnss (10 Hz, 0.5 m, 150 ms; rtk and gnss also report velocity, 0.05 m/s, and fly nav=ins); "
    "keys rate (Hz), noise (m per axis), vel_noise (m/s, or none), delay (s), dropout (probability a fix is "
    "lost), nav (fixes or ins: the flight software's position filter); e.g. gnss:rate=5,dropout=0.1 "
    "(default: the vehicle preset's own motion capture)")


def position_sensor(text: str) -> str:
    """A position sensor spec (:mod:`imuguard.vehicles.position`), its kind, keys and values
    checked here and passed on as text: a ``mocap`` sensor's defaults are the vehicle's, so
    :func:`with_position_sensor` parses it again once the vehicle is loaded."""
    try:
        PositionSensor.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def with_position_sensor(parser: argparse.ArgumentParser, text: Optional[str],
                         preset: Preset) -> Tuple[Preset, PositionSensor]:
    """``preset`` flying the position sensor ``text`` (None, or a spec equal to the preset's
    own: ``preset`` unchanged) and that sensor; bad usage naming --position-sensor for a spec
    the vehicle refuses."""
    own = of_preset(preset)
    if text is None:
        return preset, own
    try:
        spec = PositionSensor.parse(text, preset)
    except ValueError as exc:
        parser.error(f"argument --position-sensor: {exc}")
    return (preset if spec == own else spec.apply(preset)), spec


def refuse_position_sensor(parser: argparse.ArgumentParser, text: Optional[str], engine_name: str) -> None:
    """Bad usage: ``--position-sensor`` on an engine other than the built-in one (RotorPy flies
    its own motion capture, at the vehicle file's rate and delay)."""
    if text is not None and engine_name != "builtin":
        parser.error(f"--position-sensor {text}: the {engine_name} engine flies RotorPy's own motion capture "
                     "(the vehicle file's rate and delay); position sensors need --engine builtin")


def altitude(text: str) -> float:
    """A flight altitude, m above the ground (0.2 to 500)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and 0.2 <= v <= 500):
        raise argparse.ArgumentTypeError(f"must be 0.2 to 500 m, got {text!r}")
    return v


LOOP_RATE_HELP = ("Hz: the whole closed loop (physics, sensors, controller, guard) ticks at this rate, "
                  "250 to 1000 (default 1000; PX4 and ArduPilot run 400); the guard's thresholds are the "
                  "vehicle's calibration at that rate (imuguard calibrate VEHICLE --loop-rate HZ --write)")


def loop_rate(text: str) -> float:
    """A loop rate, Hz (250 to 1000)."""
    from ..sim.runner import loop_dt

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    try:
        loop_dt(v)
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("loop_rate must be", "must be")) from None
    return v


def engine(name: str, preset):
    """The flight function of engine ``name`` for ``preset`` (None: the built-in simulator);
    ``ValueError`` naming ``--engine`` for a vehicle the engine cannot fly."""
    try:
        return flight_function(name, preset)
    except ValueError as exc:
        raise ValueError(f"--{exc}") from None


def png(text: str) -> str:
    if not text.lower().endswith(".png"):
        raise argparse.ArgumentTypeError(f"plot file must end in .png, got {text!r}")
    return text


def span(text: str) -> Tuple[float, float]:
    a, sep, b = text.partition(":")
    try:
        t0, t1 = float(a), float(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, got {text!r}") from None
    if not sep or not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0 >= 0):
        raise argparse.ArgumentTypeError(f"expected T0:T1 with 0 <= T0 < T1, got {text!r}")
    return (t0, t1)


def refuse_overwrite(parser: argparse.ArgumentParser, path: Optional[str], force: bool, what: str = "") -> None:
    """Bad usage when ``path`` exists and --force was not given: ``PATH exists (use --force to
    overwrite[ what])``."""
    if path and os.path.exists(path) and not force:
        parser.error(f"{path} exists (use --force to overwrite{what})")
