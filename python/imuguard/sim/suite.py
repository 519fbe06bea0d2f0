"""Attack suites: named lists of cases (an attack spec or none, a flight length, a scenario,
the sensor that should be isolated), read from ``suites/<name>.toml`` beside this module or
from a TOML path of the same layout. Campaigns (:mod:`imuguard.campaigns`) and the
threshold calibration (:mod:`imuguard.sim.calibration`) fly them. Units: SI, s.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Optional, Tuple

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ..attacks import parse
from ..constants import SENSORS
from .scenarios import SCENARIOS
from .wind import parse_wind

#: The built-in suites (``suites/<name>.toml``).
SUITES = ("paper", "literature", "nominal", "ramps", "foreign", "slow", "stealth-ramps")


@dataclass(frozen=True)
class Case:
    """One scenario of a suite: ``attack`` spec (None: nominal), ``duration`` s, ``expect`` the
    sensor that should be isolated (None: nothing)."""

    name: str
    attack: Optional[str]
    duration: float
    expect: Optional[str]
    scenario: str = "hover"
    #: for the smallest detectable magnitude: cases of one family ordered by magnitude
    family: Optional[str] = None
    magnitude: Optional[float] = None
    #: stealthy cases (:mod:`.stealth`): the attack is sized so that the detector's statistic
    #: peaks at ``stealth`` x its threshold, searching magnitudes in ``search`` (lo, hi); the
    #: attack spec then has ``{magnitude}`` where the size goes.
    stealth: Optional[float] = None
    search: Optional[Tuple[float, float]] = None
    #: the case's own wind (an :mod:`imuguard.sim.wind` spec), replacing the campaign's wind
    #: and gusts for this case
    wind: Optional[str] = None

    def air(self, gust_sigma: float, wind: Optional[str]) -> Tuple[float, Optional[str]]:
        """The gust sigma (m/s) and wind spec this case flies in a campaign of ``gust_sigma``
        and ``wind``: its own wind if it has one."""
        return (0.0, self.wind) if self.wind is not None else (gust_sigma, wind)

    def attack_for(self, magnitude: float) -> str:
        """The attack spec with ``{magnitude}`` filled in."""
        return (self.attack or "").replace("{magnitude}", repr(float(magnitude)))


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    cases: Tuple[Case, ...]


def load_suite(name) -> Suite:
    """A suite by name (``paper``, ``literature``, ``nominal``) or from a TOML path."""
    if isinstance(name, str) and name in SUITES:
        text = resources.files(__package__).joinpath("suites", f"{name}.toml").read_text()
        source = f"suite {name}"
    else:
        path = Path(name)
        if path.suffix != ".toml" or not path.exists():
            raise ValueError(f"unknown suite {str(name)!r} (suites: {', '.join(SUITES)}, or a .toml path)")
        text, source = path.read_text(), str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: {exc}") from None
    cases = []
    for i, c in enumerate(data.get("case", [])):
        unknown = set(c) - {"name", "attack", "duration", "expect", "scenario", "family", "magnitude", "stealth",
                            "search", "wind"}
        if unknown:
            raise ValueError(f"{source}: case {i}: unknown keys {', '.join(sorted(unknown))}")
        if "name" not in c or "duration" not in c:
            raise ValueError(f"{source}: case {i}: needs name and duration")
        attack = c.get("attack")
        stealth, search = c.get("stealth"), c.get("search")
        if stealth is not None:
            try:
                stealth = float(stealth)
                search = tuple(float(x) for x in search)
            except (TypeError, ValueError):
                search = ()
            if not (attack and "{magnitude}" in attack and len(search) == 2
                    and 0 < search[0] < search[1] < math.inf and 0 < stealth < math.inf):
                raise ValueError(f"{source}: case {c['name']!r}: a stealthy case needs stealth > 0, "
                                 "search = [lo, hi] with 0 < lo < hi, and {magnitude} in its attack")
            if "magnitude" in c or "family" in c:
                raise ValueError(f"{source}: case {c['name']!r}: a stealthy case's magnitude is searched, not given")
        elif search is not None or (attack and "{magnitude}" in attack):
            raise ValueError(f"{source}: case {c['name']!r}: search and {{magnitude}} need stealth")
        if attack is not None:
            try:
                parse(attack.replace("{magnitude}", repr(search[0])) if stealth is not None else attack)
            except ValueError as exc:
                raise ValueError(f"{source}: case {c['name']!r}: {exc}") from None
        expect = c.get("expect", "none")
        if expect not in SENSORS + ("none",):
            raise ValueError(f"{source}: case {c['name']!r}: expect must be one of {', '.join(SENSORS)} or none")
        scenario = c.get("scenario", "hover")
        if scenario not in SCENARIOS:
            raise ValueError(f"{source}: case {c['name']!r}: unknown scenario {scenario!r}")
        duration = float(c["duration"])
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"{source}: case {c['name']!r}: duration must be > 0")
        wind = c.get("wind")
        if wind is not None:
            try:
                parse_wind(str(wind))
            except ValueError as exc:
                raise ValueError(f"{source}: case {c['name']!r}: {exc}") from None
        family = c.get("family")
        magnitude = c.get("magnitude")
        if (family is None) != (magnitude is None):
            raise ValueError(f"{source}: case {c['name']!r}: family and magnitude go together")
        cases.append(Case(str(c["name"]), attack, duration, None if expect == "none" else expect, scenario,
                          None if family is None else str(family), None if magnitude is None else float(magnitude),
                          stealth, search if stealth is not None else None, None if wind is None else str(wind)))
    if not cases:
        raise ValueError(f"{source}: no [[case]] tables")
    return Suite(str(data.get("name", name)), str(data.get("description", "")), tuple(cases))


__all__ = ["SUITES", "Case", "Suite", "load_suite"]
