"""Attacks injected into a real flight at random judged times: how often the guard names the
right sensor in time, and whether it had isolated anything before.

For each attack template (an attack spec with ``{t}`` for its onset) and each of ``n`` onsets
drawn uniformly (seeded) from the flight's judged time with at least ``horizon_s`` of judged
time after it, the flight is replayed with the attack (:func:`imuguard.logs.replay.replay`,
self-calibrated on the clean flight's calibration part). An injection is

- ``correct``: the first isolation names ``expect`` within ``horizon_s`` of the onset;
- ``earlier``: a sensor was isolated before the onset (a false isolation had latched);
- ``wrong``: the first isolation after the onset names another sensor;
- ``missed``: no isolation within ``horizon_s``.

Units: s from the log's start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence

import numpy as np

from .record import FlightRecord, check_record
from .replay import ReplayConfig, replay

#: The acceptance's injections: (template, expected isolation).
DEFAULT_ATTACKS = (
    ("gyro-resonance:amplitude=3,freq=7,start={t}", "imu"),
    ("position-jump:axis=x,value=5,start={t}", "position"),
)
OUTCOMES = ("correct", "earlier", "wrong", "missed")


@dataclass(frozen=True)
class Injection:
    """One injected attack and what the guard made of it."""

    spec: str
    expect: str
    onset: float
    outcome: str
    isolated: str | None
    delay_s: float | None

    def to_dict(self) -> dict:
        return {"spec": self.spec, "expect": self.expect, "onset": round(self.onset, 3), "outcome": self.outcome,
                "isolated": self.isolated, "delay_s": None if self.delay_s is None else round(self.delay_s, 4)}


def onsets(report: dict, n: int, horizon_s: float, seed: int) -> np.ndarray:
    """``n`` onsets (s) drawn uniformly from the judged stretches of a clean ``report``,
    each with ``horizon_s`` of the same stretch after it; empty when nothing is judged."""
    g = report.get("guard") or {}
    spans = [(x["from"], x["to"] - horizon_s) for x in g.get("stretches", []) if x["judged"]]
    spans = [(a, b) for a, b in spans if b > a]
    if not spans or n <= 0:
        return np.zeros(0)
    lengths = np.array([b - a for a, b in spans])
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(spans), size=n, p=lengths / lengths.sum())
    return np.sort(np.array([rng.uniform(*spans[k]) for k in pick]))


def judge(report: dict, expect: str, onset: float, horizon_s: float) -> Injection:
    """The outcome of one injected replay (module docstring)."""
    a = report["attack"]
    spec = ", ".join(a["specs"])
    iso, delay = a["isolated"], a["isolation_delay_s"]
    if iso is not None and delay is not None and delay < 0:
        outcome = "earlier"
    elif iso is None or delay is None or delay > horizon_s:
        outcome = "missed"
    elif iso == expect:
        outcome = "correct"
    else:
        outcome = "wrong"
    return Injection(spec, expect, onset, outcome, iso, delay)


def inject_at_random(record: FlightRecord, cfg: ReplayConfig = ReplayConfig(),
                     attacks: Sequence[tuple] = DEFAULT_ATTACKS, n: int = 20, horizon_s: float = 1.0,
                     seed: int = 0, progress=None) -> dict:
    """Inject each of ``attacks`` (``(template, expected sensor)``) at ``n`` random judged
    times of ``record`` (module docstring). Returns ``{"clean": ..., "injections": [...],
    "rates": {template: {outcome: share}}}``; ``progress`` is called once per replay."""
    check_record(record)
    clean = replay(record, cfg)
    clean.pop("_series", None)
    g = clean.get("guard") or {}
    ho = (clean.get("attitude_recovery") or {}).get("held_out") or {}
    out: Dict[str, object] = {
        "log": record.path,
        "clean": {"judged_s": g.get("judged_s", 0.0), "judged_fraction": g.get("judged_fraction", 0.0),
                  "isolated": clean.get("isolated"), "judged_detections": g.get("judged_detections", 0),
                  "skipped": clean["skipped"].get("guard"),
                  "attitude_held_out_deg": [ho["roll_rms_deg"], ho["pitch_rms_deg"]] if ho else None},
        "injections": [],
        "rates": {},
    }
    times = onsets(clean, n, horizon_s, seed)
    results: List[Injection] = []
    for template, expect in attacks:
        for t in times:
            r = replay(record, cfg, [template.format(t=f"{t:.3f}")])
            results.append(judge(r, expect, float(t), horizon_s))
            if progress is not None:
                progress()
    out["injections"] = [x.to_dict() for x in results]
    for template, _ in attacks:
        mine = [x for x in results if x.spec.startswith(template.split(":")[0] + ":")]
        out["rates"][template] = ({k: sum(x.outcome == k for x in mine) / len(mine) for k in OUTCOMES} | {"n": len(mine)}
                                  if mine else {"n": 0})
    return out


__all__ = ["inject_at_random", "onsets", "judge", "Injection", "DEFAULT_ATTACKS", "OUTCOMES"]
