#!/usr/bin/env python3
"""The guard at the autopilots' loop rates (docs/integration.md, "Loop rate"): the paper's
simulated cases of ``imuguard reproduce`` (the guard issue's acceptance) with the whole closed
loop at each rate, and nominal flights (wrong isolations). Prints a table (or --json); exit 1
when an acceptance fails.

    PYTHONPATH=python python3 scripts/loop_rate_eval.py                  # 400 and 250 Hz, ~4 min
    PYTHONPATH=python python3 scripts/loop_rate_eval.py --rates 1000,400,250 --nominal 4
    PYTHONPATH=python python3 scripts/loop_rate_eval.py --vehicle hexa    # another preset

Per rate the guard is the preset's (``GuardConfig.preset(name, vehicle, loop_rate)``): its
thresholds the vehicle's calibration at that rate (``imuguard calibrate paper --loop-rate HZ
--write``), its windows and counts the same times as at 1 kHz. Acceptance, per rate, for the
default guard (the innovation detector and the observer recovery): every attacked case names
its sensor, the resonance attack within 50 ms with a recovery error of at most 0.10 m and no
crash, no false alarm; and no isolation in the nominal flights (--nominal of them, 60 s each:
half hover, half figure-8, 0.5 m/s gusts, mass and inertia within 10 %).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from imuguard.experiments.reproduce import table_rows
from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset


def nominal(rate: float, flights: int, seed: int, vehicle: str = "paper") -> dict:
    """``flights`` nominal 60 s flights of ``vehicle`` at ``rate`` Hz with the default guard:
    the isolations."""
    preset = load_preset(vehicle)
    guard = GuardConfig.preset("default", preset, rate)
    rng = np.random.default_rng(seed)
    isolated, seconds = [], 0.0
    half = (flights + 1) // 2
    for scenario, n in (("hover", half), ("figure8", flights - half)):
        if n == 0:
            continue
        res = simulate(SimConfig(vehicle=preset, scenario=scenario, duration=60.0, n=n,
                                 seed=seed + (0 if scenario == "hover" else 500), gust_sigma=0.5, guard=guard,
                                 loop_rate=rate,
                                 mass_scale=1.0 + rng.uniform(-0.1, 0.1, n),
                                 inertia_scale=1.0 + rng.uniform(-0.1, 0.1, (n, 3))))
        for i in range(n):
            s = res.summary(i)
            seconds += 60.0
            if s["isolated"] is not None or s["crashed"]:
                isolated.append({"scenario": scenario, "vehicle": i, "isolated": s["isolated"],
                                 "at_s": s["isolation_time"], "crashed": s["crashed"]})
    return {"flights": flights, "seconds": seconds, "isolations": isolated}


def check(rows: list, nom: dict) -> list:
    """The failed acceptance points (empty: all hold)."""
    bad = []
    for r in rows:
        if r["guard"] != "default":
            continue
        if not r["correct"]:
            bad.append(f"{r['case']}: isolated {r['isolated']}, expected {r['expected']}")
        if r["false_alarm"]:
            bad.append(f"{r['case']}: false alarm")
        if r["case"].startswith("resonance"):
            if r["isolation_after_onset_s"] is None or r["isolation_after_onset_s"] > 0.05:
                bad.append(f"resonance isolated after {r['isolation_after_onset_s']} s (> 50 ms)")
            err = r["recovery_position_error_max_m"]
            if r["crashed"] or err is None or err > 0.10:
                bad.append(f"resonance: crashed {r['crashed']}, recovery error {err} m (> 0.10)")
    if nom["isolations"]:
        bad.append(f"{len(nom['isolations'])} isolations in {nom['flights']} nominal flights")
    return bad


def ms(v) -> str:
    return "-" if v is None else f"{1000 * v:.1f} ms"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", default="400,250", help="loop rates, Hz, comma separated (default 400,250)")
    ap.add_argument("--nominal", type=int, default=20, help="nominal 60 s flights per rate (default 20)")
    ap.add_argument("--presets", default="default,paper", help="guard presets of the cases (default default,paper)")
    ap.add_argument("--seed", type=int, default=0, help="sensor-noise seed of the cases (default 0)")
    ap.add_argument("--vehicle", default="paper", help="vehicle preset flying the cases (default paper)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    a = ap.parse_args(argv)
    try:
        rates = [float(x) for x in a.rates.split(",") if x]
    except ValueError:
        ap.error(f"--rates: not numbers: {a.rates!r}")
    presets = tuple(p for p in a.presets.split(",") if p)
    out, ok = {}, True
    for rate in rates:
        try:
            rows = table_rows(a.seed, rate, presets, a.vehicle)
        except (KeyError, ValueError, FileNotFoundError) as e:
            print(f"loop_rate_eval: {e}", file=sys.stderr)
            return 2
        nom = nominal(rate, a.nominal, 7000, a.vehicle)
        bad = check(rows, nom)
        ok &= not bad
        out[f"{rate:g}"] = {"rows": rows, "nominal": nom, "failed": bad}
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        for rate, o in out.items():
            print(f"\n## {a.vehicle}, {rate} Hz loop\n")
            print("| case | guard | isolated | after onset | crashed | recovery error max |\n|---|---|---|---|---|---|")
            for r in o["rows"]:
                err = r["recovery_position_error_max_m"]
                print(f"| {r['case']} | {r['guard']} | {r['isolated'] or '-'}{'' if r['correct'] else ' (wrong)'}"
                      f"{' (false alarm)' if r['false_alarm'] else ''} | {ms(r['isolation_after_onset_s'])} | "
                      f"{'yes' if r['crashed'] else 'no'} | {'-' if err is None else f'{100 * err:.1f} cm'} |")
            n = o["nominal"]
            print(f"\nNominal: {len(n['isolations'])} isolations in {n['flights']} flights ({n['seconds'] / 3600:.2f} h)"
                  + (f": {n['isolations']}" if n["isolations"] else ""))
            print("acceptance: " + ("holds" if not o["failed"] else "FAILS: " + "; ".join(o["failed"])))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
