#!/usr/bin/env python3
"""Nominal RotorPy flights, no attack: how often the guard isolates a sensor that nothing
attacked (issue 15's flight-hour acceptance).

    python scripts/rotorpy_nominal_hour.py [--vehicles crazyflie,hummingbird] [--runs 5]
        [--wind none --wind dryden:sigma=0.3] [--presets default] [--seed 15] [--out DIR] [--json]

For every vehicle and wind, one campaign (``imuguard campaign --engine rotorpy --suite
nominal``): hover, waypoints and figure-8, 60 s each, ``--runs`` flights of each, on
RotorPy's dynamics, sensors and SE(3) controller, with the vehicle's shipped `[detector]`
table. The defaults make one flight-hour in all, half of it per vehicle (3 scenarios x 5
runs x 2 winds x 60 s), and take about 3.3 s of one core per second of flight on a machine
of this kind (3.3 core-hours); the campaigns use all
local cores and resume if interrupted (``DIR/<vehicle>-<wind>/results.csv``).

The seeds are the campaign's; the script checks that none of them is one of the calibration's
(``imuguard.sim.calibrate_detector``: ``1000 + 100 j + i``), so these flights are held out.
Exit status 1 if any flight isolated a sensor or crashed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from imuguard.campaigns import CampaignConfig, load_suite, run_campaign


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", default="crazyflie,hummingbird", help="RotorPy vehicles or vehicle files")
    ap.add_argument("--runs", type=int, default=5, help="flights per scenario, vehicle and wind (default 5)")
    ap.add_argument("--wind", action="append", metavar="SPEC",
                    help="a wind (imuguard.sim.wind spec, or none); repeat for several "
                         "(default: none and dryden:sigma=0.3)")
    ap.add_argument("--presets", default="default", help="guard presets, comma-separated (default: default)")
    ap.add_argument("--seed", type=int, default=15, help="campaign seed (default 15)")
    ap.add_argument("--suite", default="nominal", help="an attack-free suite (default nominal)")
    ap.add_argument("--workers", type=int, default=0, help="processes (default: all cores)")
    ap.add_argument("--out", default="docs/results/rotorpy-nominal",
                    help="directory for the campaigns' results (default: the committed ones, which it resumes)")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    a = ap.parse_args(argv)
    winds = a.wind or ["none", "dryden:sigma=0.3"]
    if any(c.attack for c in load_suite(a.suite).cases):
        raise SystemExit(f"suite {a.suite!r} has attacked cases: this script counts nominal flights")
    rows, report = [], []
    t0 = time.perf_counter()
    for v in a.vehicles.split(","):
        for w in winds:
            cfg = CampaignConfig(suite=a.suite, runs=a.runs, presets=tuple(a.presets.split(",")),
                                 vehicle=v,
                                 spread=0.0, wind=None if w == "none" else w, seed=a.seed, workers=a.workers,
                                 engine="rotorpy")
            tag = f"{v.rsplit('/', 1)[-1].removesuffix('.toml')}-{w.replace(':', '_').replace('=', '').replace(',', '_')}"
            t1 = time.perf_counter()
            res = run_campaign(cfg, results=f"{a.out}/{tag}/results.csv", progress=sys.stderr.isatty())
            calib = {1000 + 100 * j + i for j in range(100) for i in range(100)}
            reused = sorted({int(r["seed"]) for r in res.rows} & calib)
            if reused:
                raise SystemExit(f"seeds {reused[:5]} are calibration seeds: choose another --seed")
            for r in res.rows:
                rows.append(dict(r, vehicle=v, wind=w))
            report.append({"vehicle": v, "wind": w, "flights": len(res.rows),
                           "flight_seconds": sum(r["duration"] for r in res.rows),
                           "isolations": sum(bool(r["isolated"]) for r in res.rows),
                           "detections": sum(r["first_detection_time"] is not None for r in res.rows),
                           "crashes": sum(bool(r["crashed"]) for r in res.rows),
                           "position_error_max_m": max(r["position_error_max"] for r in res.rows),
                           "wall_seconds_this_call": time.perf_counter() - t1})
    total = {"flight_hours": sum(r["duration"] for r in rows) / 3600,
             "isolations": sum(bool(r["isolated"]) for r in rows),
             "crashes": sum(bool(r["crashed"]) for r in rows),
             "wall_seconds_this_call": time.perf_counter() - t0,
             "seeds": [min(int(r["seed"]) for r in rows), max(int(r["seed"]) for r in rows)]}
    out = {"campaigns": report, "total": total}
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        for r in report:
            print(f"{r['vehicle']:>12} {r['wind']:<18} {r['flights']:4d} flights {r['flight_seconds'] / 60:6.1f} min  "
                  f"isolations {r['isolations']}  detections {r['detections']}  crashes {r['crashes']}  "
                  f"max position error {100 * r['position_error_max_m']:.1f} cm")
        print(f"total {total['flight_hours']:.2f} flight-hours, {total['isolations']} isolations, "
              f"{total['crashes']} crashes, {total['wall_seconds_this_call'] / 60:.1f} min of wall time in this call")
    return 1 if total["isolations"] or total["crashes"] else 0


if __name__ == "__main__":
    sys.exit(main())
