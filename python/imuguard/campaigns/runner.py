"""The campaign runner (see the package docstring)."""

from __future__ import annotations

import csv
import math
import os
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .._workers import one_thread
from ..attacks import parse
from ..constants import SENSORS
from ..guard import GUARD_PRESETS, guard_for
from ..sim.scenarios import SCENARIOS
from .stealth import PeakMonitor, StealthSize, resolve

SUITES = ("paper", "literature", "nominal", "ramps")
FIELDS = ("preset", "case", "run", "seed", "attack", "expect", "scenario", "duration", "attack_start",
          "mass_scale", "first_detection_time", "isolated", "isolation_time", "false_alarm", "crashed",
          "crash_time", "recovery_active_from", "recovery_position_error_max", "recovery_position_error_rms",
          "recovery_attitude_error_max_deg", "position_error_max", "peak_pre", "peak_post", "family", "magnitude", "stealth")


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
                            "search"}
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
        family = c.get("family")
        magnitude = c.get("magnitude")
        if (family is None) != (magnitude is None):
            raise ValueError(f"{source}: case {c['name']!r}: family and magnitude go together")
        cases.append(Case(str(c["name"]), attack, duration, None if expect == "none" else expect, scenario,
                          None if family is None else str(family), None if magnitude is None else float(magnitude),
                          stealth, search if stealth is not None else None))
    if not cases:
        raise ValueError(f"{source}: no [[case]] tables")
    return Suite(str(data.get("name", name)), str(data.get("description", "")), tuple(cases))


@dataclass(frozen=True)
class CampaignConfig:
    """What to run: ``runs`` per case and preset, truth mass and inertia within +-``spread``
    (fraction) of the model, gusts ``gust_sigma`` m/s, seeds from ``seed``."""

    suite: str = "paper"
    runs: int = 20
    presets: Tuple[str, ...] = GUARD_PRESETS
    vehicle: str = "paper"
    spread: float = 0.1
    gust_sigma: float = 0.0
    noise_scale: float = 1.0
    seed: int = 0
    workers: int = 0  # 0: all local cores
    #: record the per-run peaks of the detector's statistic for the ROC (costs ~25 % speed)
    roc: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.runs, int) and self.runs >= 1):
            raise ValueError(f"runs must be a positive integer, got {self.runs!r}")
        bad = [p for p in self.presets if p not in GUARD_PRESETS]
        if bad:
            raise ValueError(f"unknown presets {', '.join(bad)} (known: {', '.join(GUARD_PRESETS)})")
        if not (0 <= self.spread < 1):
            raise ValueError(f"spread must be in [0, 1), got {self.spread!r}")


def _perturbations(case: Case, cfg: CampaignConfig):
    """Truth mass/inertia scales and the first seed of a case's runs: they depend on the case
    and the campaign seed only, so every preset flies the same vehicles."""
    key = zlib.crc32(case.name.encode())  # stable across processes (str hash is salted)
    rng = np.random.default_rng([cfg.seed, key])
    ms = 1.0 + rng.uniform(-cfg.spread, cfg.spread, cfg.runs)
    js = 1.0 + rng.uniform(-cfg.spread, cfg.spread, (cfg.runs, 3))
    return ms, js, cfg.seed * 100_003 + key % 100_000 * 10


def _task(args) -> List[dict]:
    """One batch: every run of the cases of one (scenario, duration) group under one preset,
    in one simulator call (the vehicles of all those cases side by side)."""
    from ..sim import SimConfig, simulate
    from ..vehicles import load_preset

    preset_name, cases, cfg = args
    vehicle = load_preset(cfg.vehicle)
    n = cfg.runs
    ms, js, seeds, attacks, owner = [], [], [], [], []
    for case in cases:
        m, j, s0 = _perturbations(case, cfg)
        ms.append(m)
        js.append(j)
        seeds.extend(s0 + i for i in range(n))
        attacks.extend([[case.attack] if case.attack else [] for _ in range(n)])
        owner.extend((case, i) for i in range(n))
    case0 = cases[0]
    guard = guard_for(preset_name, vehicle)
    # For the ROC: per vehicle, the peak over the flight of the statistic as the detector sees
    # it (each group's ratio held for `persist` ticks, over its threshold; the largest group),
    # before and after the attack's onset.
    monitor = None
    if guard is not None and cfg.roc:
        monitor = PeakMonitor(guard.detector, [parse(c.attack).start if c.attack else np.inf for c, _ in owner])
    res = simulate(SimConfig(vehicle=vehicle, scenario=case0.scenario, duration=case0.duration, n=len(owner),
                             seed=0, seeds=tuple(seeds), attacks=attacks, mass_scale=np.concatenate(ms),
                             inertia_scale=np.concatenate(js), gust_sigma=cfg.gust_sigma,
                             noise_scale=cfg.noise_scale, guard=guard, record_every=20), monitor=monitor)
    rows = []
    for k, (case, i) in enumerate(owner):
        s = res.summary(k)
        rec = s["recovery"]
        start = parse(case.attack).start if case.attack else None
        rows.append({
            "preset": preset_name, "case": case.name, "run": i, "seed": seeds[k], "attack": case.attack or "",
            "expect": case.expect or "", "scenario": case.scenario, "duration": case.duration,
            "attack_start": start, "mass_scale": float(res.config.mass_scale[k]),
            "first_detection_time": s["first_detection_time"], "isolated": s["isolated"] or "",
            "isolation_time": s["isolation_time"], "false_alarm": s["false_alarm"], "crashed": s["crashed"],
            "crash_time": s["crash_time"], "recovery_active_from": rec["active_from"],
            "recovery_position_error_max": rec["position_error_max"],
            "recovery_position_error_rms": rec["position_error_rms"],
            "recovery_attitude_error_max_deg": rec["attitude_error_max_deg"],
            "position_error_max": s["position_error_max"],
            "family": case.family or "", "magnitude": case.magnitude,
            "peak_pre": float(monitor.pre[k]) if monitor is not None else None,
            "peak_post": float(monitor.post[k]) if monitor is not None and case.attack else None,
            "stealth": case.stealth,
        })
    return rows


@dataclass
class CampaignResult:
    config: CampaignConfig
    rows: List[dict]
    wall_seconds: float
    simulated_seconds: float
    summary: Dict[str, dict] = field(default_factory=dict)
    #: the stealthy cases sized in this call (resumed ones keep the magnitude in their rows)
    stealth: Dict[str, StealthSize] = field(default_factory=dict)

    def to_json(self) -> dict:
        out = {"suite": self.config.suite, "presets": self.summary, "runs": len(self.rows),
               "runs_per_case": self.config.runs,
               "vehicle_seconds_per_wall_second": self.simulated_seconds / max(self.wall_seconds, 1e-9)}
        if self.stealth:
            out["stealthy_sizes"] = {k: {"magnitude": v.magnitude, "design_peak": v.peak, "note": v.note or None}
                                     for k, v in self.stealth.items()}
        return out


def _read_rows(path: Path) -> List[dict]:
    if not path.exists():
        return []
    out = []
    with path.open() as f:
        for r in csv.DictReader(f):
            for k in ("first_detection_time", "isolation_time", "crash_time", "recovery_active_from",
                      "recovery_position_error_max", "recovery_position_error_rms",
                      "recovery_attitude_error_max_deg", "position_error_max",
                      "duration", "attack_start", "mass_scale", "peak_pre", "peak_post", "magnitude", "stealth"):
                r[k] = None if r.get(k) in ("", None) else float(r[k])
            for k in ("false_alarm", "crashed"):
                r[k] = r.get(k) == "True"
            r["run"] = int(r["run"])
            out.append(r)
    return out


#: What a results file must share with the campaign that resumes it (the presets may differ).
RESUME_KEYS = ("suite", "runs", "vehicle", "spread", "gust_sigma", "noise_scale", "seed", "roc")


def _check_resume(path: Path, cfg: CampaignConfig) -> None:
    """A results file records its campaign's settings beside it (``<file>.json``); resuming
    it with other settings would mix runs of two campaigns, so that is an error."""
    import json

    meta = path.with_name(path.name + ".json")
    mine = {k: getattr(cfg, k) for k in RESUME_KEYS}
    if path.exists() and meta.exists():
        theirs = json.loads(meta.read_text())
        diff = [f"{k}={theirs.get(k)!r}" for k in RESUME_KEYS if theirs.get(k) != mine[k]]
        if diff:
            raise ValueError(f"{path} holds a campaign with {', '.join(diff)}: resume it with those settings, "
                             "or use another --out (or --force to start over)")
    elif path.exists() and path.stat().st_size > 0:
        raise ValueError(f"{path} exists but has no {meta.name}: not resuming it (use another --out or --force)")
    path.parent.mkdir(parents=True, exist_ok=True)
    meta.write_text(json.dumps(mine, indent=1))


def run_campaign(cfg: CampaignConfig, results: Optional[str] = None, progress: bool = False,
                 scheduler: Optional[str] = None) -> CampaignResult:
    """Run (or resume) a campaign. ``results``: a CSV file that gets every finished batch
    appended as it completes; batches already in it are not run again. ``scheduler``: the
    address of a Dask distributed scheduler (``tcp://host:8786``) to run the batches on its
    workers instead of local processes (needs ``pip install "imuguard[dask]"``)."""
    from tqdm import tqdm

    suite = load_suite(cfg.suite)
    path = Path(results) if results else None
    if path:
        _check_resume(path, cfg)
    done_rows = _read_rows(path) if path else []
    done = {(r["preset"], r["case"]) for r in done_rows}
    # Stealthy cases get their size first: the one recorded in a resumed file, or searched now.
    known = {r["case"]: r["magnitude"] for r in done_rows if r.get("stealth") is not None}
    workers = cfg.workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    cases_all, sizes = resolve(suite.cases, cfg, known, progress, workers if scheduler is None else 1)
    groups: Dict[Tuple[str, float], List[Case]] = {}
    for c in cases_all:
        groups.setdefault((c.scenario, c.duration), []).append(c)
    tasks = []
    for p in cfg.presets:
        for cases in groups.values():
            todo = [c for c in cases if (p, c.name) not in done]
            if todo:
                tasks.append((p, todo, cfg))
    # The longest batches first, so that the cores finish together.
    tasks.sort(key=lambda t: -len(t[1]) * t[1][0].duration)
    rows = list(done_rows)
    # The stealthy attacks' design flights are flown vehicle-seconds too.
    simulated = sum(v.design_seconds for v in sizes.values())
    writer = None
    fh = None
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        new = not path.exists()
        fh = path.open("a", newline="")
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        if new:
            writer.writeheader()
    bar = tqdm(total=len(tasks), desc=f"campaign {suite.name}", unit="batch", disable=not progress)

    def record(batch: List[dict]) -> None:
        """A finished batch: counted, kept, appended to the results file, on the bar."""
        nonlocal simulated
        simulated += sum(r["duration"] for r in batch)
        rows.extend(batch)
        if writer:
            writer.writerows(batch)
            fh.flush()
        bar.update()

    try:
        if scheduler is not None:
            try:
                from distributed import Client, as_completed as dask_completed
            except ImportError:
                raise RuntimeError('--scheduler needs Dask: pip install "imuguard[dask]"') from None
            with Client(scheduler) as client:
                for fut in dask_completed(client.map(_task, tasks, pure=False)):
                    record(fut.result())
        elif workers <= 1 or len(tasks) <= 1:
            for t in tasks:
                record(_task(t))
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=one_thread) as ex:
                for fut in as_completed([ex.submit(_task, t) for t in tasks]):
                    record(fut.result())
    finally:
        bar.close()
        if fh:
            fh.close()
    wall = time.perf_counter() - t0
    res = CampaignResult(cfg, rows, wall, simulated, stealth=sizes)
    res.summary = summarize(rows, cfg.presets)
    return res


#: Threshold scales of the ROC (multiples of the calibrated thresholds).
ROC_SCALES = (0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 16.0, 32.0)


def roc(rows: Sequence[dict], preset: str, scales: Sequence[float] = ROC_SCALES) -> List[dict]:
    """The anomaly test's ROC over threshold scales k (all groups' thresholds times k), from
    the per-run peaks of the held statistic: detection rate over the attack runs (peak after
    the onset above k) against false alarms per flight hour (runs whose attack-free part has
    a peak above k, over the attack-free hours). Isolation is not part of it."""
    rs = [r for r in rows if r["preset"] == preset and r.get("peak_pre") is not None]
    att = [r for r in rs if r["attack"] and r.get("peak_post") is not None]
    hours = sum(r["attack_start"] if r["attack"] else r["duration"] for r in rs) / 3600.0
    out = []
    for k in scales:
        det = sum(1 for r in att if r["peak_post"] > k) / len(att) if att else None
        fa = sum(1 for r in rs if r["peak_pre"] > k) / hours if hours > 0 else None
        out.append({"scale": k, "detection_rate": det, "false_alarms_per_hour": fa})
    return out


def _median(xs) -> Optional[float]:
    return _quantile(xs, 50)


def _quantile(xs, q: float) -> Optional[float]:
    v = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def summarize(rows: Sequence[dict], presets: Sequence[str] = GUARD_PRESETS) -> Dict[str, dict]:
    """Per preset: detection rate and isolation accuracy over the attack runs, false alarms per
    flight hour (isolations before the onset or without any attack, over the attack-free flight
    time), survival rate over all runs, time to detect (median, p95) over the detected attacks
    and to isolate over the correct isolations, the recovery's largest position and attitude
    errors over the recovered runs that survived, and the confusion of expected against
    isolated sensor."""
    out: Dict[str, dict] = {}
    for p in presets:
        rs = [r for r in rows if r["preset"] == p]
        if not rs:
            continue
        attacks = [r for r in rs if r["attack"]]
        detected = [r for r in attacks if r["first_detection_time"] is not None
                    and r["first_detection_time"] >= r["attack_start"]]
        correct = [r for r in attacks if (r["isolated"] or "") == (r["expect"] or "")]
        nominal_s = sum(r["attack_start"] if r["attack"] else r["duration"] for r in rs)
        false_alarms = sum(1 for r in rs if r["false_alarm"])
        tti = [r["isolation_time"] - r["attack_start"] for r in correct if r["isolation_time"] is not None]
        ttd = [r["first_detection_time"] - r["attack_start"] for r in detected]
        # Recovery errors over the runs whose recovery ran and that did not crash.
        rec = [r for r in rs if r.get("recovery_position_error_max") is not None and not r["crashed"]]
        confusion: Dict[str, Dict[str, int]] = {}
        for r in rs:
            e = r["expect"] or "none"
            i = r["isolated"] or "none"
            confusion.setdefault(e, {}).setdefault(i, 0)
            confusion[e][i] += 1
        # Smallest magnitude of each family detected (and isolated right) in >= 90 % of its runs.
        smallest: Dict[str, Optional[float]] = {}
        for fam in sorted({r.get("family") or "" for r in attacks} - {""}):
            by_mag: Dict[float, List[dict]] = {}
            for r in attacks:
                if r.get("family") == fam:
                    by_mag.setdefault(r["magnitude"], []).append(r)
            ok = [m for m, rr in by_mag.items()
                  if sum(1 for r in rr if (r["isolated"] or "") == (r["expect"] or "")) >= 0.9 * len(rr)]
            smallest[fam] = min(ok) if ok else None
        # Stealthy cases: their size, how often they were still detected or isolated, and how
        # far they moved the vehicle (largest distance from the reference, median over runs).
        stealthy: Dict[str, dict] = {}
        for r in attacks:
            if r.get("stealth") is not None:
                stealthy.setdefault(r["case"], []).append(r)
        stealthy = {c: {
            "magnitude": rr[0]["magnitude"],
            "level": rr[0]["stealth"],
            "detection_rate": sum(1 for r in rr if r["first_detection_time"] is not None
                                  and r["first_detection_time"] >= r["attack_start"]) / len(rr),
            "isolation_rate": sum(1 for r in rr if (r["isolated"] or "") == (r["expect"] or "")) / len(rr),
            "position_error_max_median_m": _median([r["position_error_max"] for r in rr]),
            "survival_rate": sum(1 for r in rr if not r["crashed"]) / len(rr),
        } for c, rr in stealthy.items()}
        out[p] = {
            "detection_rate": len(detected) / len(attacks) if attacks else None,
            "false_alarms_per_hour": false_alarms / (nominal_s / 3600.0) if nominal_s > 0 else None,
            "isolation_accuracy": len(correct) / len(attacks) if attacks else None,
            "survival_rate": sum(1 for r in rs if not r["crashed"]) / len(rs),
            "time_to_isolate_median_s": round(float(np.median(tti)), 6) if tti else None,
            "time_to_isolate_p95_s": round(float(np.percentile(tti, 95)), 6) if tti else None,
            "time_to_detect_median_s": round(float(np.median(ttd)), 6) if ttd else None,
            "time_to_detect_p95_s": round(float(np.percentile(ttd, 95)), 6) if ttd else None,
            "recovered_runs": len(rec),
            "recovery_position_error_max_median_m": _median([r["recovery_position_error_max"] for r in rec]),
            "recovery_position_error_max_p95_m": _quantile([r["recovery_position_error_max"] for r in rec], 95),
            "recovery_attitude_error_max_median_deg": _median([r.get("recovery_attitude_error_max_deg")
                                                               for r in rec]),
            "runs": len(rs),
            "smallest_isolated_magnitude": smallest,
            "stealthy": stealthy,
            "confusion": confusion,
        }
    return out
