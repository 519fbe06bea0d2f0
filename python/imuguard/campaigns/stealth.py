"""Stealthy attacks: an attack sized so that the detector's statistic peaks at ``level`` (for
example 0.99) times its threshold.

The attacker is white-box: it knows the vehicle model, the estimator and the calibrated
thresholds, but not the truth vehicle's mass and inertia nor the sensor noise of the flight
it attacks. It sizes its attack offline, on its own design flights of the same vehicle model
(the same spread of mass and inertia, other seeds): a geometric bisection on the attack's
magnitude finds the largest one whose statistic, over all design flights, stays at or below
``level``. The statistic is the one the anomaly tests read (each group's ratio, and the
long-window heading test's, held for ``persist`` ticks, over its threshold, the largest).
Every rule of the detectors acts on those tests' anomaly bits, so an attack that holds them
all below its level is stealthy for every guard preset, and the guard changes nothing in the
flight before an isolation.

On another engine (``engine = "rotorpy"``) the attacker still designs on the built-in
engine with the vehicle file, its own model of the vehicle, and the attack then flies in the
foreign world: a transfer from the attacker's model to a vehicle it did not simulate.

The campaign then flies that magnitude on its own runs (other seeds, other vehicles): how
often the attack is still detected, and how far it moved the vehicle, are what is measured.
A suite case asks for this with ``stealth = 0.99`` and ``search = [lo, hi]``, and writes
``{magnitude}`` where the magnitude goes in its attack spec.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, replace
from typing import Dict, List, Sequence, Tuple

import numpy as np

from .._workers import one_thread
from ..attacks import parse
from ..guard import GuardConfig
from ..sim import SimConfig, simulate
from ..layout import DIAG

#: Design flights per case, and bisection steps (the bracket shrinks to (hi/lo)^(2^-steps):
#: under 1 % for a search range of 10^4).
DESIGN_RUNS = 8
STEPS = 11
#: Stealthy cases sized together in one batched simulation (fixed, so that the result does
#: not depend on the number of workers).
CHUNK = 3


@dataclass(frozen=True)
class StealthSize:
    """The magnitude chosen for a stealthy case and the design statistic behind it: ``peak``
    is the largest design-flight peak at ``magnitude`` (over the threshold); ``bracket`` the
    (lo, hi) the search ended with; ``note`` says when the search range did not bracket."""

    magnitude: float
    peak: float
    bracket: Tuple[float, float]
    note: str = ""
    #: vehicle-seconds flown by the design flights of the search
    design_seconds: float = 0.0


class PeakMonitor:
    """Per vehicle, the peak of the held statistic (over its threshold) before and after each
    vehicle's attack onset: a ``simulate(monitor=...)`` callback."""

    def __init__(self, detector, starts: Sequence[float]):
        # Every test the detector reads: the five groups, the long-window heading test and the
        # INS step test's two GLRs (already over their thresholds; 0 when it is off).
        self.thr = np.concatenate([np.asarray(detector.threshold, float), [detector.heading_drift_threshold],
                                   np.ones(2)])
        self.persist = int(detector.persist)
        self.warmup_s = (detector.warmup + 0.5) / 1000.0
        self.starts = np.asarray(starts, float)
        n = self.starts.size
        self.pre = np.zeros(n)
        self.post = np.zeros(n)
        self._ring = np.zeros((self.persist, n, self.thr.size))
        self._k = 0

    def __call__(self, t: float, diag: np.ndarray) -> None:
        ratio = np.concatenate([diag[:, DIAG.ratio], diag[:, DIAG.heading_drift, None], diag[:, DIAG.ins]], axis=1)
        self._ring[self._k % self.persist] = ratio / self.thr
        self._k += 1
        if self._k < self.persist or t <= self.warmup_s:
            return
        held = self._ring.min(axis=0).max(axis=1)
        pre = t < self.starts
        np.maximum(self.pre, np.where(pre, held, 0.0), out=self.pre)
        np.maximum(self.post, np.where(pre, 0.0, held), out=self.post)

    def block(self, t: np.ndarray, diag: np.ndarray) -> None:
        """``K`` ticks at once (``t`` (K,), ``diag`` (K, N, width)): the same peaks as ``K``
        calls (the simulator's block loop calls this when a monitor has it)."""
        ratio = np.concatenate([diag[..., DIAG.ratio], diag[..., DIAG.heading_drift, None], diag[..., DIAG.ins]],
                               axis=2) / self.thr
        p, k0 = self.persist, self._k
        # The ring in time order (its oldest entry first), then the block: each tick's held
        # value is the least of its last `persist` rows.
        order = [(k0 + j) % p for j in range(p)] if k0 >= p else list(range(k0))
        rows = np.concatenate([self._ring[order], ratio], axis=0)
        start = rows.shape[0] - ratio.shape[0]
        self._k += ratio.shape[0]
        for j in range(min(p, ratio.shape[0])):  # the ring keeps the newest `persist` rows
            self._ring[(self._k - 1 - j) % p] = ratio[-1 - j]
        first = max(0, p - 1 - start)  # (the block's ticks before the ring has filled)
        use = (np.arange(ratio.shape[0]) >= first) & (np.asarray(t) > self.warmup_s)
        if not use.any():
            return
        win = np.lib.stride_tricks.sliding_window_view(rows, p, axis=0)  # (rows - p + 1, N, tests, p)
        held = win[start - (p - 1) + np.flatnonzero(use)].min(axis=-1).max(axis=-1)  # (K', N)
        pre = np.asarray(t)[use, None] < self.starts[None, :]
        np.maximum(self.pre, np.where(pre, held, 0.0).max(axis=0), out=self.pre)
        np.maximum(self.post, np.where(pre, 0.0, held).max(axis=0), out=self.post)


def _design(case, cfg, runs: int):
    key = zlib.crc32(("stealth:" + case.name).encode())
    rng = np.random.default_rng([cfg.seed, key])
    ms = 1.0 + rng.uniform(-cfg.spread, cfg.spread, runs)
    js = 1.0 + rng.uniform(-cfg.spread, cfg.spread, (runs, 3))
    seeds = [900_000_007 + cfg.seed * 100_003 + key % 100_000 * 10 + i for i in range(runs)]
    return ms, js, seeds


def design_peaks(cases, cfg, magnitudes: Sequence[float], runs: int = DESIGN_RUNS) -> np.ndarray:
    """Per case, the largest peak after the onset, over its ``runs`` design flights, of the
    held statistic over its threshold, with the attack at ``magnitudes`` (one per case; all
    cases of one scenario, duration and wind, flown in one batch). The guard monitors only."""
    vehicle = cfg.vehicle_preset()
    guard = GuardConfig.preset("default", vehicle, fdi=False, recover=False)
    design = [_design(c, cfg, runs) for c in cases]
    attacks = [[c.attack_for(m)] for c, m in zip(cases, magnitudes) for _ in range(runs)]
    mon = PeakMonitor(guard.detector, [parse(a[0]).start for a in attacks])
    gust, wind = cases[0].air(cfg.gust_sigma, cfg.wind)
    simulate(SimConfig(vehicle=vehicle, scenario=cases[0].scenario, duration=cases[0].duration, n=len(attacks),
                       seed=0, seeds=tuple(s for d in design for s in d[2]), attacks=attacks,
                       mass_scale=np.concatenate([d[0] for d in design]),
                       inertia_scale=np.concatenate([d[1] for d in design]), gust_sigma=gust, wind_model=wind,
                       noise_scale=cfg.noise_scale, guard=guard, record_every=100), monitor=mon)
    return mon.post.reshape(len(cases), runs).max(axis=1)


def size_stealthy(cases, cfg, runs: int = DESIGN_RUNS, steps: int = STEPS) -> Dict[str, StealthSize]:
    """Size every stealthy case of ``cases`` (all of one scenario and duration) for the
    campaign ``cfg``: one batched design simulation per bisection step for all of them."""
    cases = [c for c in cases if c.stealth is not None]
    if not cases:
        return {}

    def peaks(mags: Sequence[float]) -> np.ndarray:
        return design_peaks(cases, cfg, mags, runs)

    lo = np.array([c.search[0] for c in cases], float)
    hi = np.array([c.search[1] for c in cases], float)
    p_lo, p_hi = peaks(lo), peaks(hi)
    level = np.array([c.stealth for c in cases], float)
    notes = [""] * len(cases)
    for i, c in enumerate(cases):
        if p_lo[i] > level[i]:
            notes[i] = f"detected already at the search's low end {lo[i]:g}"
        elif p_hi[i] <= level[i]:
            notes[i] = f"still below the level at the search's high end {hi[i]:g}"
    for _ in range(steps):
        mid = np.sqrt(lo * hi)
        p_mid = peaks(mid)
        below = p_mid <= level
        lo = np.where(below, mid, lo)
        p_lo = np.where(below, p_mid, p_lo)
        hi = np.where(below, hi, mid)
    out = {}
    for i, c in enumerate(cases):
        if notes[i].startswith("still below"):
            m, pk = float(c.search[1]), float(p_hi[i])
        else:
            m, pk = float(lo[i]), float(p_lo[i])
        out[c.name] = StealthSize(_round(m), pk, (float(lo[i]), float(hi[i])), notes[i],
                                  (steps + 2) * runs * c.duration)
    return out


def _round(m: float) -> float:
    """Three significant digits, rounded down (the attack stays inside the bracket's low end)."""
    if m <= 0 or not math.isfinite(m):
        return m
    d = 2 - int(math.floor(math.log10(m)))
    return float(math.floor(m * 10**d) / 10**d)


def _size_chunk(args):
    cases, cfg = args
    return size_stealthy(cases, cfg)


def resolve(cases, cfg, known: Dict[str, float], progress: bool = False,
            workers: int = 1) -> Tuple[List, Dict[str, StealthSize]]:
    """The suite's cases with every stealthy case's magnitude filled in: from ``known`` (the
    magnitudes of a results file being resumed) or sized here, in chunks of :data:`CHUNK`
    cases on ``workers`` processes. Returns the cases and the sizes found here."""
    todo: Dict[Tuple[str, float], List] = {}
    for c in cases:
        if c.stealth is not None and c.name not in known:
            todo.setdefault((c.scenario, c.duration, c.wind), []).append(c)
    chunks = [(g[i:i + CHUNK], cfg) for g in todo.values() for i in range(0, len(g), CHUNK)]
    sizes: Dict[str, StealthSize] = {}
    if chunks:
        from tqdm import tqdm

        with tqdm(total=len(chunks), desc="sizing stealthy attacks", unit="batch", disable=not progress) as bar:
            if workers <= 1 or len(chunks) == 1:
                for ch in chunks:
                    sizes.update(_size_chunk(ch))
                    bar.update()
            else:
                from concurrent.futures import ProcessPoolExecutor, as_completed


                with ProcessPoolExecutor(max_workers=min(workers, len(chunks)), initializer=one_thread) as ex:
                    for fut in as_completed([ex.submit(_size_chunk, ch) for ch in chunks]):
                        sizes.update(fut.result())
                        bar.update()
    mags = dict(known)
    mags.update({k: v.magnitude for k, v in sizes.items()})
    out = []
    for c in cases:
        if c.stealth is None:
            out.append(c)
        else:
            m = mags[c.name]
            out.append(replace(c, attack=c.attack_for(m), magnitude=m))
    return out, sizes


__all__ = ["StealthSize", "PeakMonitor", "design_peaks", "size_stealthy", "resolve", "DESIGN_RUNS", "STEPS", "CHUNK"]
