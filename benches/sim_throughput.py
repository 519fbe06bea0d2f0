"""Simulator throughput. Run: python3 benches/sim_throughput.py

Prints simulated seconds per wall second for one vehicle and vehicle-seconds per wall second
for a batch of 1,000 (median of three runs each; this machine is noisy), and a JSON line.
Floors: 20x real time for one vehicle, 1,000 vehicle-s/s batched (aims: 100x and 5,000).
"""

import json
import statistics
import time

from imuguard.sim import SimConfig, simulate


def rate(cfg: SimConfig) -> float:
    t = time.perf_counter()
    simulate(cfg)
    return cfg.n * cfg.duration / (time.perf_counter() - t)


def main() -> None:
    one = statistics.median(rate(SimConfig(duration=20.0)) for _ in range(3))
    batch = statistics.median(rate(SimConfig(duration=2.0, n=1000)) for _ in range(3))
    print(f"one vehicle:     {one:7.1f} simulated s per wall s (floor 20, aim 100)")
    print(f"1,000 vehicles:  {batch:7.0f} vehicle-s per wall s (floor 1,000, aim 5,000)")
    print(json.dumps({"single_vehicle_realtime_factor": round(one, 1), "batch_vehicle_seconds_per_s": round(batch)}))


if __name__ == "__main__":
    main()
