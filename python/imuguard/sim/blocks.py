"""The block loop of :func:`imuguard.sim.simulate`: blocks of ticks of the whole closed loop
(physics, sensors, attacks, guard, controller, logging) in one Rust call each
(``_core.Sim.run_block``, GIL released, one thread task per vehicle per block).

It is the default engine of the built-in simulator; the per-tick Python loop of
:mod:`imuguard.sim.runner` remains for what needs Python between the guard and the
controller of every tick (an ``override`` hook, ``on_imu_loss="land"``). The two agree bit for
bit (``tests/test_sim_blocks.py``), but for the seeded noise of the ``gyro-noise`` and
``gps-glitch`` attacks: the block loop draws it from each vehicle's own stream.

What changes for ``monitor(t, diag)``: it is called for every tick, with the same ``t`` and
diagnostics rows, but after the block that contains the tick has run (up to a block of ticks
late: it observes, it cannot steer). A monitor with a ``block(t, diag)`` method gets each
block in one call instead, ``t`` (K,) and ``diag`` (K, N, width) (the campaigns' ROC monitor,
:class:`imuguard.campaigns.stealth.PeakMonitor`, vectorised). Units: SI, NED/FRD, rad.
"""

from __future__ import annotations

from typing import Callable, Dict, Optional, Tuple

import numpy as np

from ..layout import BUS, CONTROL, DIAG, RECORD, TRUTH
from .scenarios import reference

#: Vehicle-ticks per block (the wind, reference and monitor arrays of a block hold this many
#: rows), and ticks per block at most (10 s at 1 kHz: the arrays of a long flight of a few
#: vehicles stay small).
BLOCK_ROWS = 500_000
BLOCK_TICKS = 10_000


def block_ticks(n: int) -> int:
    """Ticks per block for ``n`` vehicles: about :data:`BLOCK_ROWS` vehicle-ticks, at most
    :data:`BLOCK_TICKS`, at least one (a log row may span blocks)."""
    return max(1, min(BLOCK_TICKS, BLOCK_ROWS // max(n, 1)))


def run(sim, guard, ticks: int, dt: float, n: int, cfg, ref_origin, wind_at: Callable[[int], np.ndarray],
        steady_wind: Optional[np.ndarray], monitor=None) -> Tuple[np.ndarray, np.ndarray]:
    """Fly ``ticks`` ticks of ``dt`` s; returns the times of the log rows (rows,) and the
    record (rows, n, ``RECORD.width``). ``wind_at(K)``: the next ``K`` ticks' wind
    (K, n, 3), unless ``steady_wind`` (n, 3)."""
    re = int(cfg.record_every)
    rows = (ticks + re - 1) // re
    rec = np.zeros((rows, n, RECORD.width))
    kb = block_ticks(n)
    diag = None
    for k0 in range(0, ticks, kb):
        k = min(kb, ticks - k0)
        t = (np.arange(k0, k0 + k) + 1) * dt
        ref = np.ascontiguousarray(reference(cfg.scenario, t, ref_origin), dtype=float)
        wind = steady_wind[None] if steady_wind is not None else np.ascontiguousarray(wind_at(k))
        if monitor is not None and guard is not None:
            if diag is None or diag.shape[0] != k:
                diag = np.zeros((k, n, DIAG.width))
        sim.run_block(k0, wind, ref, rec, ticks, re, guard=guard, reallocate=bool(cfg.reallocate),
                      diag=diag if monitor is not None and guard is not None else None)
        if monitor is not None and guard is not None:
            feed(monitor, t, diag)
    return log_times(ticks, re, dt), rec


def feed(monitor, t: np.ndarray, diag: np.ndarray) -> None:
    """A block's ticks to ``monitor``: its ``block(t, diag)`` if it has one (``t`` (K,),
    ``diag`` (K, N, width)), else ``monitor(t, diag)`` tick by tick."""
    if hasattr(monitor, "block"):
        monitor.block(t, diag)
    else:
        for j in range(t.size):
            monitor(float(t[j]), diag[j])


def log_times(ticks: int, record_every: int, dt: float) -> np.ndarray:
    """The times (s) of a flight's log rows: every ``record_every`` ticks, and its last tick."""
    ks = np.arange(record_every - 1, ticks, record_every)
    if ks.size < (ticks + record_every - 1) // record_every:
        ks = np.append(ks, ticks - 1)
    return (ks + 1) * dt


def log_of(rec: np.ndarray, with_guard: bool) -> Dict[str, np.ndarray]:
    """The log arrays of a record (the layout :func:`imuguard.sim.runner.new_log` gives):
    views into ``rec``, but the fresh flags (bool)."""
    tr, bus, ctl = rec[..., RECORD.truth], rec[..., RECORD.bus], rec[..., RECORD.control]
    log = {
        "p": tr[..., TRUTH.p], "q": tr[..., TRUTH.q], "omega": tr[..., TRUTH.omega],
        "gyro": bus[..., BUS.gyro], "accel": bus[..., BUS.accel], "fused": ctl[..., CONTROL.fused],
        "u": ctl[..., CONTROL.u], "ref": rec[..., RECORD.reference],
        "heading": bus[..., BUS.heading], "heading_fresh": bus[..., BUS.heading_fresh] != 0,
        "position": bus[..., BUS.position], "position_fresh": bus[..., BUS.position_fresh] != 0,
        "position_time": bus[..., BUS.position_time],
        "velocity": bus[..., BUS.velocity], "velocity_fresh": bus[..., BUS.velocity_fresh] != 0,
    }
    if with_guard:
        log["guard"] = rec[..., RECORD.diag]
        log["feedback"] = rec[..., RECORD.feedback]
    return log


__all__ = ["run", "log_of", "block_ticks", "feed", "log_times"]
