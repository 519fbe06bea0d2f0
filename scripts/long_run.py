#!/usr/bin/env python3
"""A long simulated flight with the guard in the loop: no growth of memory and no
drift into false alarms.

    python scripts/long_run.py [--hours 1] [--scenario figure8] [--vehicles 2] [--json]

Flies the `paper` vehicle (default guard: innovation detector, observer recovery, calibrated
thresholds) for the given simulated time and samples, every simulated minute, the process's
resident memory and the guard's largest statistic over its threshold in that minute. The guard
is the no_std core (fixed-size state, no heap). The simulator's logs are kept to one row per
simulated minute: they are preallocated, and a finer log would show as resident memory
growing while its pages are first written. Exit status 1 on a false alarm, a crash, or
resident memory growing by more than 1 MiB after the first minute.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from imuguard.guard import GuardConfig
from imuguard.layout import DIAG
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="simulated hours (default 1)")
    ap.add_argument("--scenario", default="figure8", help="reference trajectory (default figure8)")
    ap.add_argument("--vehicles", type=int, default=2, help="vehicles flown side by side (default 2)")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    a = ap.parse_args(argv)
    if not (a.hours > 0 and a.vehicles >= 1):
        ap.error("--hours must be > 0 and --vehicles >= 1")
    preset = load_preset("paper")
    guard = GuardConfig.preset("default", preset)
    # The five groups' thresholds and the long-window heading test's (its bias learned once
    # and held, the gyro's random walk took it over the threshold within 15-30 min).
    thr = np.append(np.asarray(guard.detector.threshold), guard.detector.heading_drift_threshold)
    cols = np.r_[DIAG.ratio, DIAG.heading_drift]
    minute = {"next": 60.0, "peak": np.zeros(a.vehicles)}
    samples = []

    def monitor(t, d):
        np.maximum(minute["peak"], (d[:, cols] / thr).max(axis=1), out=minute["peak"])
        if t >= minute["next"]:
            samples.append({"t": round(t, 3), "rss_kib": rss_kib(), "peak_over_threshold": minute["peak"].max()})
            minute["next"] += 60.0
            minute["peak"][:] = 0.0

    t0 = time.perf_counter()
    res = simulate(SimConfig(vehicle=preset, scenario=a.scenario, duration=3600.0 * a.hours, n=a.vehicles,
                             seed=77, guard=guard, record_every=60_000), monitor=monitor)
    wall = time.perf_counter() - t0
    rss = [s["rss_kib"] for s in samples]
    growth = (max(rss[1:]) - rss[0]) if len(rss) > 1 else 0
    out = {
        "simulated_hours": a.hours,
        "vehicles": a.vehicles,
        "scenario": a.scenario,
        "wall_seconds": round(wall, 1),
        "false_alarms": sum(1 for i in range(a.vehicles) if res.isolated and res.isolated[i]),
        "detections": sum(1 for i in range(a.vehicles) if res.first_detection_time and
                          res.first_detection_time[i] is not None),
        "crashed": int(res.crashed.sum()),
        "rss_kib_first_minute": rss[0] if rss else None,
        "rss_kib_max": max(rss) if rss else None,
        "rss_growth_kib": growth,
        "peak_over_threshold_first_10_min": max((s["peak_over_threshold"] for s in samples[:10]), default=None),
        "peak_over_threshold_last_10_min": max((s["peak_over_threshold"] for s in samples[-10:]), default=None),
    }
    ok = out["false_alarms"] == 0 and out["crashed"] == 0 and growth < 1024
    out["ok"] = ok
    print(json.dumps(out) if a.json else json.dumps(out, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
