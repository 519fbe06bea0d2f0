#!/usr/bin/env python3
"""Motor faults against the guard: each motor in turn, each scenario, several seeds (issue 17's
acceptance table, docs/fdi.md "Actuators").

    python scripts/motor_faults.py [--vehicle paper] [--value 0.7] [--seeds 10]
        [--scenarios hover,figure8] [--duration 15] [--start 5] [--preset default] [--reallocate]
        [--json OUT]

One batch per scenario (motors x seeds vehicles, the default guard in the loop, the fault
``motor-efficiency:motor=K,value=E,start=S``). A run is **right** when the first isolation is
``"actuator"`` with motor K within 1 s of the onset. The table gives, per motor and scenario,
right / runs, the isolations seen, the median and largest time to the isolation, the median
estimated efficiency, crashes and the largest position error. Exit status 1 when any run
isolates the IMU. Takes about 1 s of wall time per 10 vehicle-seconds on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter

import numpy as np

from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset


def run(vehicle: str, value: float, seeds: int, scenario: str, duration: float, start: float,
        preset: str, reallocate: bool = False, seed0: int = 17) -> list:
    """One row per (motor, seed) of the flights of ``scenario``."""
    v = load_preset(vehicle)
    n_m = v.rotor_count
    kind = "motor-loss" if value == 0 else "motor-efficiency"
    spec = lambda k: (f"motor-loss:motor={k},start={start}" if value == 0  # noqa: E731
                      else f"{kind}:motor={k},value={value},start={start}")
    attacks = [[spec(k)] for k in range(1, n_m + 1) for _ in range(seeds)]
    seed_list = [seed0 + 1000 * (k - 1) + s for k in range(1, n_m + 1) for s in range(seeds)]
    cfg = SimConfig(n=len(attacks), vehicle=v, scenario=scenario, duration=duration, attacks=attacks,
                    guard=GuardConfig.preset(preset, v), seeds=seed_list, seed=seed0, reallocate=reallocate)
    res = simulate(cfg)
    rows = []
    for i in range(len(attacks)):
        s = res.summary(i)
        k = i // seeds + 1
        dt = None if s["isolation_time"] is None else s["isolation_time"] - start
        right = s["isolated"] == "actuator" and s["isolated_motor"] == k and dt is not None and 0 <= dt <= 1.0
        rows.append({"motor": k, "seed": seed_list[i], "scenario": scenario, "isolated": s["isolated"],
                     "isolated_motor": s["isolated_motor"], "motor_efficiency": s["motor_efficiency"],
                     "after_onset_s": dt, "right": right, "crashed": s["crashed"],
                     "position_error_max": s["position_error_max"]})
    return rows


def table(rows: list, value: float, vehicle: str) -> str:
    out = [f"vehicle {vehicle}, efficiency {value:g}",
           "| scenario | motor | right | isolated | after onset, median / max | efficiency (est.) | crashed | position error max |",
           "|---|---|---|---|---|---|---|---|"]
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        for k in sorted({r["motor"] for r in rows}):
            g = [r for r in rows if r["scenario"] == sc and r["motor"] == k]
            seen = Counter(f"{r['isolated']}{'' if r['isolated_motor'] is None else ' ' + str(r['isolated_motor'])}"
                           for r in g)
            t = [r["after_onset_s"] for r in g if r["after_onset_s"] is not None]
            e = [r["motor_efficiency"] for r in g if r["motor_efficiency"] is not None]
            tt = f"{1000 * np.median(t):.0f} / {1000 * max(t):.0f} ms" if t else "-"
            out.append(f"| {sc} | {k} | {sum(r['right'] for r in g)}/{len(g)} | "
                       f"{', '.join(f'{a} x{b}' for a, b in seen.items())} | {tt} | "
                       f"{np.median(e):.3f} | {sum(r['crashed'] for r in g)} | "
                       f"{max(r['position_error_max'] for r in g):.2f} m |")
    right = sum(r["right"] for r in rows)
    imu = sum(r["isolated"] == "imu" for r in rows)
    out.append(f"\nright {right}/{len(rows)} ({100 * right / len(rows):.1f} %); imu {imu}; "
               f"crashed {sum(r['crashed'] for r in rows)}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicle", default="paper")
    ap.add_argument("--value", type=float, default=0.7, help="the motor's efficiency, 0 to 1 (0: motor-loss)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--scenarios", default="hover,figure8")
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--start", type=float, default=5.0)
    ap.add_argument("--preset", default="default", help="the guard preset")
    ap.add_argument("--reallocate", action="store_true",
                    help="the controller re-allocates with the guard's estimate of the weak motor")
    ap.add_argument("--json", default=None, help="write the rows here")
    a = ap.parse_args(argv)
    if not 0.0 <= a.value <= 1.0 or a.seeds < 1:
        ap.error("--value must be in [0, 1] and --seeds at least 1")
    rows = []
    for sc in a.scenarios.split(","):
        rows += run(a.vehicle, a.value, a.seeds, sc, a.duration, a.start, a.preset, a.reallocate)
    print(table(rows, a.value, a.vehicle + (", re-allocating" if a.reallocate else "")))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 1 if any(r["isolated"] == "imu" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
