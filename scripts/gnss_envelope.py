#!/usr/bin/env python3
"""The envelope of the IMU-free recovery over the position sensor (docs/gnss.md): survival
of the paper's resonance attack and landing success, over fix rate x position noise x
delay, with and without the receiver's velocity. Writes a PNG and prints a table (or --json).

    PYTHONPATH=python python3 scripts/gnss_envelope.py --out docs/gnss_envelope.png   # ~15 min
    PYTHONPATH=python python3 scripts/gnss_envelope.py --seeds 2 --rates 10 --noises 0.5 --delays 0.15 \\
        --out /tmp/e.png                                                                # a smoke run

Each cell: the paper vehicle hovering at 10 m, `gyro-resonance:amplitude=3,freq=25,accel=5` at
5 s, 35 s; `hold` judged by survival to the end (30 s after the attack) with the IMU isolated and the recovery's position error, `land` by
a touchdown under 1 m/s within 3 m of where the IMU was isolated. The detector is
calibrated for each rate x noise x velocity (`--calibrate N` flights per case of the
calibration, at the middle delay; a user calibrates for the sensor flown, `imuguard
calibrate --position-sensor SPEC`), so that what is mapped is the recovery, not a
calibration made for another sensor; `--calibrate 0` takes the vehicle's table of the
nearest sensor kind instead (`rtk` up to 5 cm of noise, else `gnss`). Marked: the paper's motion capture (50 Hz,
0.5 mm, 25 ms) and the rtk and gnss defaults (docs/gnss.md).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from dataclasses import replace

from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, calibrate_detector, simulate
from imuguard.vehicles import PositionSensor, load_preset

ATTACK = "gyro-resonance:amplitude=3,freq=25,accel=5,start=5"
#: s: 30 s after the attack (a landing from 10 m takes 21 s).
DURATION = 35.0
#: Marked operating points: (label, rate Hz, noise m, delay s, velocity).
MARKS = (("paper (VICON)", 50.0, 0.0005, 0.025, False), ("rtk defaults", 10.0, 0.01, 0.11, True),
         ("gnss defaults", 10.0, 0.5, 0.15, True))


def floats(text: str):
    try:
        v = [float(x) for x in text.split(",") if x]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not v:
        raise argparse.ArgumentTypeError("expected at least one number")
    return v


def sensor(vehicle: str, rate: float, noise: float, delay: float, velocity: bool):
    base = load_preset(vehicle)
    kind = "rtk" if noise <= 0.05 else "gnss"
    spec = PositionSensor.parse(f"{kind}:rate={rate:g},noise={noise:g},delay={delay:g},"
                                f"vel_noise={'0.05' if velocity else 'none'}", base)
    return spec.apply(base)


def cell(vehicle: str, rate: float, noise: float, delay: float, velocity: bool, seeds: int, detector=None) -> dict:
    preset = sensor(vehicle, rate, noise, delay, velocity)
    guard = GuardConfig.preset("default", preset)
    if detector is not None:
        guard = replace(guard, detector=detector)
    out = {"rate": rate, "noise": noise, "delay": delay, "velocity": velocity}
    for mode in ("hold", "land"):
        res = simulate(SimConfig(vehicle=preset, n=seeds, seed=3000, duration=DURATION, altitude=10.0,
                                 attacks=[ATTACK], guard=guard, on_imu_loss=mode))
        rows = [res.summary(i) for i in range(seeds)]
        imu = sum(1 for r in rows if r["isolated"] == "imu")
        if mode == "hold":
            errs = [r["recovery"]["position_error_max"] for r in rows
                    if not r["crashed"] and r["recovery"]["position_error_max"] is not None]
            out.update(isolated_imu=imu, wrong=sum(1 for r in rows if r["isolated"] not in (None, "imu")),
                       held=sum(1 for r in rows if not r["crashed"] and r["isolated"] == "imu") / seeds,
                       recovery_error_max=None if not errs else round(max(errs), 3))
        else:
            ok = [r for r in rows if r["landed"] and r["touchdown_speed"] <= 1.0 and r["touchdown_offset"] <= 3.0]
            out.update(landed=len(ok) / seeds)
    return out


def plot(cells, rates, noises, delays, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(delays), figsize=(4.2 * len(delays), 7.2), squeeze=False)
    for row, velocity in enumerate((True, False)):
        for col, delay in enumerate(delays):
            ax = axes[row][col]
            held = np.full((len(noises), len(rates)), np.nan)
            landed = np.full_like(held, np.nan)
            for c in cells:
                if c["velocity"] == velocity and c["delay"] == delay:
                    i, j = noises.index(c["noise"]), rates.index(c["rate"])
                    held[i, j], landed[i, j] = c["held"], c["landed"]
            ax.imshow(held, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
            for i in range(len(noises)):
                for j in range(len(rates)):
                    if np.isfinite(held[i, j]):
                        ax.text(j, i, f"{100 * held[i, j]:.0f}/{100 * landed[i, j]:.0f}", ha="center", va="center",
                                fontsize=8)
            ax.set_xticks(range(len(rates)), [f"{r:g}" for r in rates])
            ax.set_yticks(range(len(noises)), [f"{n:g}" for n in noises])
            ax.set_xlabel("fix rate, Hz")
            ax.set_ylabel("position noise, m")
            ax.set_title(f"delay {1000 * delay:g} ms, {'with' if velocity else 'without'} velocity", fontsize=10)
            for label, r, n, d, v in MARKS:
                if v == velocity:
                    # Nearest cell in log space; marked when the delay is the panel's nearest.
                    j = int(np.argmin([abs(np.log(r / x)) for x in rates]))
                    i = int(np.argmin([abs(np.log(n / x)) for x in noises]))
                    if delay == min(delays, key=lambda x: abs(x - d)):
                        ax.plot(j, i, "o", mfc="none", mec="k", ms=22, mew=1.5)
                        ax.annotate(label, (j, i), xytext=(4, 14), textcoords="offset points", fontsize=7)
    fig.suptitle("IMU-free recovery after the paper's resonance attack, paper vehicle at 10 m: "
                 "% held 30 s after the attack / % landed", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper", help="preset (default paper)")
    ap.add_argument("--rates", type=floats, default=[5.0, 10.0, 25.0, 50.0], help="Hz (default 5,10,25,50)")
    ap.add_argument("--noises", type=floats, default=[0.001, 0.01, 0.1, 0.5, 2.0],
                    help="m (default 0.001,0.01,0.1,0.5,2)")
    ap.add_argument("--delays", type=floats, default=[0.025, 0.15, 0.3], help="s (default 0.025,0.15,0.3)")
    ap.add_argument("--seeds", type=int, default=3, help="per cell (default 3)")
    ap.add_argument("--calibrate", type=int, default=4, metavar="N",
                    help="calibrate the detector per rate x noise x velocity on N flights per case (default 4; "
                         "0: the nearest sensor kind's table)")
    ap.add_argument("--out", required=True, metavar="FILE.png", help="the figure")
    ap.add_argument("--json", action="store_true", help="print the cells as one JSON object")
    a = ap.parse_args(argv)
    if a.seeds < 1:
        ap.error("--seeds must be >= 1")
    if not a.out.endswith(".png"):
        ap.error(f"--out must end in .png, got {a.out!r}")
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(x, **_):
            return x
    grid = [(r, n, d, v) for v in (True, False) for d in a.delays for n in a.noises for r in a.rates]
    if a.calibrate < 0:
        ap.error("--calibrate must be >= 0")
    cells, detectors = [], {}
    mid = sorted(a.delays)[len(a.delays) // 2]
    for r, n, d, v in tqdm(grid, desc="envelope", disable=a.json, file=sys.stderr):
        det = None
        if a.calibrate:
            if (r, n, v) not in detectors:
                res = calibrate_detector(sensor(a.vehicle, r, n, mid, v), n=a.calibrate)
                detectors[(r, n, v)] = res.detector()
            det = detectors[(r, n, v)]
        cells.append(cell(a.vehicle, r, n, d, v, a.seeds, det))
        if not a.json:
            c = cells[-1]
            tqdm.write(f"rate {r:5g} Hz  noise {n:7g} m  delay {1000 * d:4g} ms  velocity {'yes' if v else 'no '}: "
                       f"imu {c['isolated_imu']}/{a.seeds} (other {c['wrong']}), held {100 * c['held']:.0f} %, landed "
                       f"{100 * c['landed']:.0f} %, recovery error max {c['recovery_error_max']} m", file=sys.stdout)
    plot(cells, list(a.rates), list(a.noises), list(a.delays), a.out)
    if a.json:
        print(json.dumps({"vehicle": a.vehicle, "seeds": a.seeds, "cells": cells}))
    else:
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
