"""Simulator throughput. Run: python3 benches/sim_throughput.py [--quick] [--rotorpy] [--json]

Prints, median of three runs each (this machine is noisy), for the built-in engine
(``imuguard.sim.simulate``, the block loop):
- one vehicle, 20 s of hover: simulated s per wall s, without and with the default guard;
- 1,000 vehicles, 2 s: vehicle-s per wall s, without and with the default guard;
and with ``--rotorpy`` the RotorPy engine (``imuguard.rotorpy.engine.simulate_rotorpy``,
RotorPy's own dynamics, controller and sensors), one vehicle with the guard: compiled (the
default, 20 s) and RotorPy's own Python objects every tick (``compiled=False``, the
reference, 3 s); and compiled in Dryden turbulence (``dryden:sigma=0.3``, 20 s).
Targets (issue 21): 300x for one vehicle with the guard, 5,000 vehicle-s/s for 1,000 with
the guard, 10x for the RotorPy engine. ``--quick``: one run each of shorter flights (CI's
smoke run: the figures are rough). The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace

from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset


def rate(fly, cfg: SimConfig, repeat: int) -> float:
    """Median vehicle-seconds per wall second of ``repeat`` flights of ``cfg``, after one
    untimed 10 ms flight (imports and first-call costs, e.g. RotorPy's and SciPy's, are not
    the engine's speed)."""
    fly(replace(cfg, duration=0.01))
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fly(cfg)
        out.append(cfg.n * cfg.duration / (time.perf_counter() - t))
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description="Simulator throughput (issue 21's figures).")
    ap.add_argument("--quick", action="store_true", help="one run of shorter flights (a smoke run)")
    ap.add_argument("--rotorpy", action="store_true", help="also the RotorPy engine (one vehicle)")
    ap.add_argument("--json", action="store_true", help="print only the JSON line")
    a = ap.parse_args()
    rep, one_s, batch_s, batch_n = (1, 2.0, 0.5, 200) if a.quick else (3, 20.0, 2.0, 1000)
    guard = GuardConfig.preset("default", load_preset("paper"))
    fig = {
        "single_vehicle_realtime_factor": rate(simulate, SimConfig(duration=one_s), rep),
        "single_vehicle_guard_realtime_factor": rate(simulate, SimConfig(duration=one_s, guard=guard), rep),
        "batch_vehicle_seconds_per_s": rate(simulate, SimConfig(duration=batch_s, n=batch_n), rep),
        "batch_guard_vehicle_seconds_per_s": rate(simulate, SimConfig(duration=batch_s, n=batch_n, guard=guard), rep),
        "batch_vehicles": batch_n,
    }
    if a.rotorpy:
        from imuguard.rotorpy.engine import simulate_rotorpy
        from imuguard.sim.engines import load_vehicle

        hb = load_vehicle("hummingbird")
        hb_guard = GuardConfig.preset("default", hb)
        cfg = SimConfig(vehicle=hb, duration=2.0 if a.quick else 20.0, guard=hb_guard)
        fig["rotorpy_guard_realtime_factor"] = rate(simulate_rotorpy, cfg, rep)
        fig["rotorpy_dryden_guard_realtime_factor"] = rate(
            simulate_rotorpy, replace(cfg, wind_model="dryden:sigma=0.3"), rep)
        cfg = SimConfig(vehicle=hb, duration=1.0 if a.quick else 3.0, guard=hb_guard)
        fig["rotorpy_python_guard_realtime_factor"] = rate(
            lambda c: simulate_rotorpy(c, compiled=False), cfg, rep)
    fig = {k: (round(v, 2) if isinstance(v, float) else v) for k, v in fig.items()}
    if not a.json:
        print(f"one vehicle:        {fig['single_vehicle_realtime_factor']:8.1f}x real time, "
              f"{fig['single_vehicle_guard_realtime_factor']:8.1f}x with the guard (target 300x)")
        print(f"{batch_n:,} vehicles:     {fig['batch_vehicle_seconds_per_s']:8.0f} vehicle-s/s, "
              f"{fig['batch_guard_vehicle_seconds_per_s']:8.0f} with the guard (target 5,000)")
        if a.rotorpy:
            print(f"RotorPy engine:     {fig['rotorpy_guard_realtime_factor']:8.1f}x real time with the guard "
                  f"(target 10x; in Dryden 0.3 m/s: {fig['rotorpy_dryden_guard_realtime_factor']:.1f}x; "
                  f"RotorPy's Python every tick: {fig['rotorpy_python_guard_realtime_factor']:.2f}x)")
    print(json.dumps(fig))


if __name__ == "__main__":
    main()
