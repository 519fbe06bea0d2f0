"""Flight recovery against attacks, oracle switch at the onset (5 s), 65 s flights: the
numbers of docs/recovery.md.

    python3 scripts/recovery_eval.py
"""

import numpy as np

from imuguard.sim import SimConfig, simulate
from imuguard.sim.oracle import OracleRecovery

CASES = [
    ("paper", "hover", "gyro-resonance:amplitude=3,freq=25,accel=5,start=5", {}),
    ("paper", "hover", "imu-rocking:start=5", {}),
    ("paper", "hover", "gyro-zero:start=5", {}),
    ("paper", "figure8", "gyro-zero:start=5", {}),
    ("paper", "hover", "gyro-zero:start=5", {"gust_sigma": 0.5}),
    ("paper", "hover", "gyro-zero:start=5", {"mass_scale": [1.1], "inertia_scale": [[1.1, 1.1, 1.1]]}),
    ("paper", "hover", "gyro-zero:start=5", {"mass_scale": [0.9], "inertia_scale": [[0.9, 0.9, 0.9]]}),
    ("f450", "hover", "gyro-zero:start=5", {}),
]


def main() -> None:
    print("| vehicle | scenario | attack | extra | mode | crashed | max / RMS position error after 5.5 s (m) |")
    print("|---|---|---|---|---|---|---|")
    for vehicle, scenario, attack, extra in CASES:
        for mode in ("paper", "observer"):
            o = OracleRecovery(vehicle=vehicle, mode=mode, onset=5.0)
            r = simulate(SimConfig(vehicle=vehicle, scenario=scenario, duration=65, attacks=[attack], **extra), override=o)
            s = r.summary()
            sel = r.t > 5.5
            err = np.linalg.norm(r.log["p"][sel, 0] - r.log["ref"][sel, 0, :3], axis=1)
            res = (f"lost at {s['crash_time']:.2f} s" if s["crashed"] else "no")
            e = "-" if s["crashed"] else f"{err.max():.3f} / {np.sqrt(np.mean(err ** 2)):.3f}"
            ex = ", ".join(f"{k}={v}" for k, v in extra.items()) or "-"
            print(f"| {vehicle} | {scenario} | `{attack}` | {ex} | {mode} | {res} | {e} |")


if __name__ == "__main__":
    main()
