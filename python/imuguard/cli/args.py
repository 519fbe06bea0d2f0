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
from ..vehicles import VEHICLES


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
