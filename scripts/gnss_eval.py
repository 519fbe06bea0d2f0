#!/usr/bin/env python3
"""The guard and the recovery on GNSS-class position (docs/gnss.md): the IMU attacks of the
paper at altitude, per position sensor kind and vehicle, with the guard in the loop, and the
nominal flights of each kind (false isolations). Prints a table (or --json).

    PYTHONPATH=python python3 scripts/gnss_eval.py                 # all, ~5 min
    PYTHONPATH=python python3 scripts/gnss_eval.py --seeds 4 --nominal-hours 0.1   # quick

Each attacked flight: hover at --altitude m (10), the attack at 5 s, 65 s long; the recovery
is judged from 0.5 s after the isolation on. Nominal flights: the campaign ``nominal``
suite's scenarios (hover, waypoints, figure-8), 60 s each, with 0.5 m/s gusts and mass and
inertia within 10 %, until --nominal-hours are flown.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import PositionSensor, load_preset

ATTACKS = {
    "resonance": "gyro-resonance:amplitude=3,freq=25,accel=5,start=5",
    "rocking": "imu-rocking:start=5",
}


def attacked(vehicle: str, sensor: str, attack: str, seeds: int, altitude: float, on_imu_loss: str = "hold",
             duration: float = 65.0) -> dict:
    preset = PositionSensor.parse(sensor, load_preset(vehicle)).apply(load_preset(vehicle))
    guard = GuardConfig.preset("default", preset)
    res = simulate(SimConfig(vehicle=preset, n=seeds, seed=2000, duration=duration, altitude=altitude,
                             attacks=[ATTACKS[attack]], guard=guard, on_imu_loss=on_imu_loss))
    rows = [res.summary(i) for i in range(seeds)]
    landing = {}
    if on_imu_loss == "land":
        ok = [r for r in rows if r["landed"] and r["touchdown_speed"] <= 1.0 and r["touchdown_offset"] <= 3.0]
        sp = [r["touchdown_speed"] for r in rows if r["touchdown_speed"] is not None]
        off = [r["touchdown_offset"] for r in rows if r["touchdown_offset"] is not None]
        landing = {"landed": sum(1 for r in rows if r["landed"]), "landed_within_1ms_3m": len(ok),
                   "touchdown_speed_max": None if not sp else round(max(sp), 3),
                   "touchdown_offset_max": None if not off else round(max(off), 3)}
    iso = [r["isolation_time"] for r in rows if r["isolated"] == "imu"]
    rec = [r["recovery"]["position_error_max"] for r in rows]
    held = [not r["crashed"] for r in rows]
    return {
        "vehicle": vehicle, "sensor": sensor, "attack": attack, "seeds": seeds, "altitude": altitude,
        "on_imu_loss": on_imu_loss, **landing,
        "isolated_imu": len(iso), "wrong": sum(1 for r in rows if r["isolated"] not in (None, "imu")),
        "isolation_delay_max": None if not iso else round(max(iso) - 5.0, 4),
        "held": int(sum(held)), "crash_times": sorted(round(r["crash_time"], 2) for r in rows if r["crashed"]),
        "recovery_error_max": None if not all(v is not None for v in rec) else round(max(rec), 3),
        # With hold, the recovery's error before a loss (the summary's recovery metrics stop there).
    }


def nominal(vehicle: str, sensor: str, hours: float, seed: int = 5000) -> dict:
    preset = PositionSensor.parse(sensor, load_preset(vehicle)).apply(load_preset(vehicle))
    guard = GuardConfig.preset("default", preset)
    scenarios = ("hover", "waypoints", "figure8")
    per = max(1, int(round(hours * 3600 / 60 / len(scenarios))))
    rng = np.random.default_rng(7)
    isolations, seconds = [], 0.0
    for j, sc in enumerate(scenarios):
        ms = 1 + rng.uniform(-0.1, 0.1, per)
        js = 1 + rng.uniform(-0.1, 0.1, (per, 3))
        res = simulate(SimConfig(vehicle=preset, scenario=sc, n=per, seed=seed + 1000 * j, duration=60.0,
                                 gust_sigma=0.5, mass_scale=ms, inertia_scale=js, guard=guard))
        seconds += 60.0 * per
        isolations += [(sc, s, t) for s, t in zip(res.isolated, res.isolation_time) if s is not None]
    return {"vehicle": vehicle, "sensor": sensor, "flight_hours": round(seconds / 3600, 2),
            "isolations": len(isolations), "which": [f"{sc}: {s} at {t:.2f} s" for sc, s, t in isolations[:5]]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", default="paper,f450", help="comma-separated presets (default paper,f450)")
    ap.add_argument("--sensors", default="rtk", help="comma-separated position sensor specs (default rtk)")
    ap.add_argument("--attacks", default="resonance,rocking", help="comma-separated: resonance, rocking")
    ap.add_argument("--on-imu-loss", default="hold", help="comma-separated: hold, land (default hold)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per case (default 20)")
    ap.add_argument("--altitude", type=float, default=10.0, help="m (default 10)")
    ap.add_argument("--nominal-hours", type=float, default=1.0, help="nominal flight-hours per sensor (default 1; 0: none)")
    ap.add_argument("--nominal-seed", type=int, default=5000,
                    help="first seed of the nominal flights (default 5000; scenario j adds 1000 j)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    if a.seeds < 1:
        ap.error("--seeds must be >= 1")
    vehicles = [v for v in a.vehicles.split(",") if v]
    sensors = [s for s in a.sensors.split(",") if s]
    attacks = [x for x in a.attacks.split(",") if x]
    for x in attacks:
        if x not in ATTACKS:
            ap.error(f"--attacks: unknown {x!r} (known: {', '.join(ATTACKS)})")
    out = {"attacked": [], "nominal": []}
    modes = [m for m in a.on_imu_loss.split(",") if m]
    for m in modes:
        if m not in ("hold", "land"):
            ap.error(f"--on-imu-loss: unknown {m!r} (known: hold, land)")
    for v in vehicles:
        for s in sensors:
            for x in attacks:
                for m in modes:
                    out["attacked"].append(attacked(v, s, x, a.seeds, a.altitude, m))
                    if a.json:
                        continue
                    r = out["attacked"][-1]
                    line = (f"{v:6s} {s:10s} {x:10s} {m:4s} imu {r['isolated_imu']}/{r['seeds']} (wrong {r['wrong']}), "
                            f"delay max {r['isolation_delay_max']} s, ")
                    if m == "hold":
                        line += (f"held {r['held']}/{r['seeds']} {r['crash_times'] or ''}, recovery error max "
                                 f"{r['recovery_error_max']} m")
                    else:
                        line += (f"landed {r['landed']}/{r['seeds']} ({r['landed_within_1ms_3m']} within 1 m/s and "
                                 f"3 m), touchdown speed max {r['touchdown_speed_max']} m/s, offset max "
                                 f"{r['touchdown_offset_max']} m")
                    print(line, flush=True)
            if a.nominal_hours > 0:
                out["nominal"].append(nominal(v, s, a.nominal_hours, a.nominal_seed))
                if not a.json:
                    r = out["nominal"][-1]
                    print(f"{v:6s} {s:10s} nominal {r['flight_hours']} h: {r['isolations']} isolations {r['which']}",
                          flush=True)
    if a.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
